//! `report --world quadrotor`: the three laws in the flight stack through the quadrotor's five
//! scenarios, as a table (`quadrotor-table.md`, `quadrotor-table.json`) and four figures: the x–y path and
//! the altitude, the attitude against its limits, and the rotor speeds.

use super::args::ReportArgs;
use super::figures::{draw, Curve, Level, Panel, BARRIER_COLOR, LAW_COLORS};
use super::quadrotor_sim::format_flight;
use super::Failure;
use attitude_closed_loop::quadrotor::{simulate_quadrotor, Maneuver, QuadSample, QuadrotorRun, QuadrotorSummary};
use attitude_controller::Law;
use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::path::Path;

/// One law through one scenario.
struct Case {
    law: Law,
    maneuver: Maneuver,
    summary: QuadrotorSummary,
    samples: Vec<QuadSample>,
}

/// The colour of a reference curve.
const REFERENCE_COLOR: RGBColor = RGBColor(90, 90, 90);
/// The colours of rotors 1..4.
const ROTOR_COLORS: [RGBColor; 4] = [RGBColor(0, 90, 181), RGBColor(220, 50, 32), RGBColor(40, 160, 40), RGBColor(230, 160, 0)];

fn fly(law: Law, maneuver: Maneuver, duration: f64) -> Result<Case, Failure> {
    let run = QuadrotorRun { law, maneuver, duration, ..QuadrotorRun::default() };
    let mut samples = Vec::with_capacity(run.intervals() as usize + 1);
    let simulated = simulate_quadrotor(&run, |s| {
        samples.push(*s);
        Ok(())
    })
    .map_err(|e| Failure::Usage(e.to_string()))?;
    Ok(Case { law, maneuver, summary: simulated.summary, samples })
}

/// Every law through every scenario, its table, JSON and figures in `args.out`.
pub fn report(args: &ReportArgs) -> Result<(), Failure> {
    let mut cases = Vec::new();
    for maneuver in Maneuver::ALL {
        for law in Law::ALL {
            eprintln!("simulating {} {}", law.name(), maneuver.name());
            cases.push(fly(law, maneuver, args.duration)?);
        }
    }
    let fail = |e: std::io::Error| Failure::Run(e.to_string());
    std::fs::write(args.out.join("quadrotor-table.md"), table(&cases, args.duration)).map_err(fail)?;
    let summaries: Vec<&QuadrotorSummary> = cases.iter().map(|c| &c.summary).collect();
    let json = serde_json::to_string_pretty(&summaries).map_err(|e| Failure::Run(e.to_string()))?;
    std::fs::write(args.out.join("quadrotor-table.json"), json + "\n").map_err(fail)?;
    let mut written = vec!["quadrotor-table.md".to_string(), "quadrotor-table.json".to_string()];
    written.extend(figures(&cases, &args.out).map_err(Failure::Run)?);
    for case in cases.iter().filter(|c| !c.summary.tracking_pass) {
        print!("{}", format_flight(&case.summary));
    }
    println!("wrote into {}: {}", args.out.display(), written.join(", "));
    Ok(())
}

/// The table of every case.
fn table(cases: &[Case], duration: f64) -> String {
    let mut out = format!(
        "# The quadrotor table\n\nWritten by `attitude-rt report --world quadrotor --duration {duration}` (ours, not the paper's: \
         the paper stops at 3 axes). Each law is the inner loop of the flight stack (`docs/quadrotor.md`), at 1 kHz in `sim`, \
         judged from the plant's truth.\n\n\
         | scenario | law | position RMSE [m] | max error [m] | settled max [m] | max \\|roll\\| [rad] | max \\|pitch\\| [rad] \
         | max \\|λ1\\| roll, pitch, yaw [rad] (samples outside j9) | effort [N²·m²·s] | rotor command spread settled [rad/s] \
         | rotors at a limit [%] | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for case in cases {
        let s = &case.summary;
        let lambda = s.attitude.map_or("—".to_string(), |a| {
            format!(
                "{:.4}, {:.4}, {:.4} ({}, {}, {})",
                a.max_lambda1[0], a.max_lambda1[1], a.max_lambda1[2], a.outside_j9[0], a.outside_j9[1], a.outside_j9[2]
            )
        });
        let spread = s.command_spread.iter().map(|v| format!("{v:.1}")).collect::<Vec<_>>().join(", ");
        let saturated = s.saturation.fraction.iter().map(|f| format!("{:.1}", 100.0 * f)).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            out,
            "| {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {lambda} | {:.4} | {spread} | {saturated} | {} {} |",
            case.maneuver.name(),
            case.law.name(),
            s.position.rmse,
            s.position.max,
            s.position.settled_max,
            s.max_tilt[0],
            s.max_tilt[1],
            s.effort,
            if s.tracking_pass { "PASS" } else { "FAIL" },
            s.tracking_verdict.replace('|', "\\|")
        );
    }
    out
}

/// A curve of (x, y) of the samples, thinned to about 4000 points.
fn points<'a>(label: &'a str, color: RGBColor, samples: &[QuadSample], xy: impl Fn(&QuadSample) -> (f64, f64)) -> Curve<'a> {
    let step = (samples.len() / 4000).max(1);
    Curve { label, color, points: samples.iter().step_by(step).map(xy).collect() }
}

fn case(cases: &[Case], law: Law, maneuver: Maneuver) -> &Case {
    cases.iter().find(|c| c.law == law && c.maneuver == maneuver).expect("every law flew every scenario")
}

fn per_law<'a>(cases: &'a [Case], maneuver: Maneuver, value: impl Fn(&QuadSample) -> (f64, f64) + Copy) -> Vec<Curve<'a>> {
    Law::ALL.iter().zip(LAW_COLORS).map(|(&law, color)| points(law.name(), color, &case(cases, law, maneuver).samples, value)).collect()
}

fn panel<'a>(title: &str, y_label: &'a str, curves: Vec<Curve<'a>>, levels: Vec<Level<'a>>) -> Panel<'a> {
    Panel { title: title.to_string(), y_label, curves, levels, shaded: None }
}

/// The four figures; their file names.
fn figures(cases: &[Case], out: &Path) -> Result<Vec<String>, String> {
    let reference = |maneuver| {
        points("reference", REFERENCE_COLOR, &case(cases, Law::Pbntsmc, maneuver).samples, |s| {
            (s.reference.setpoint.position[0], s.reference.setpoint.position[1])
        })
    };
    let mut step = per_law(cases, Maneuver::PositionStep, |s| (s.position[0], s.position[1]));
    step.push(reference(Maneuver::PositionStep));
    let mut circle = per_law(cases, Maneuver::Circle, |s| (s.position[0], s.position[1]));
    circle.push(reference(Maneuver::Circle));
    let paths =
        [panel("position_step: the x–y path to (1, 1) m", "y [m]", step, vec![]), panel("circle: the x–y path, radius 1 m", "y [m]", circle, vec![])];
    draw(&out.join("quadrotor_path.png"), "x [m]", &paths)?;
    let altitude = |maneuver: Maneuver| {
        let mut curves = per_law(cases, maneuver, |s| (s.t, s.position[2]));
        curves.push(points("reference", REFERENCE_COLOR, &case(cases, Law::Pbntsmc, maneuver).samples, |s| (s.t, s.reference.setpoint.position[2])));
        panel(&format!("{}: altitude", maneuver.name()), "z [m]", curves, vec![])
    };
    draw(&out.join("quadrotor_altitude.png"), "t [s]", &[altitude(Maneuver::PositionStep), altitude(Maneuver::Circle), altitude(Maneuver::Gust)])?;
    let j9 = attitude_closed_loop::quadrotor::JudgeLimits::default().j9;
    let lambda = |i: usize, name: &'static str, label: &'static str| {
        let curves = per_law(cases, Maneuver::Attitude, move |s| (s.t, s.euler[i] - s.psi.map_or(f64::NAN, |p| p[i])));
        let levels = vec![Level { label: "+j9", y: j9[i], color: BARRIER_COLOR }, Level { label: "−j9", y: -j9[i], color: BARRIER_COLOR }];
        panel(&format!("attitude: {name} λ1 = η − ψ1 of the truth against j9"), label, curves, levels)
    };
    let angle_limit = attitude_closed_loop::quadrotor::JudgeLimits::default().angle_limit;
    let tilt = per_law(cases, Maneuver::PositionStep, |s| (s.t, s.euler[0].abs().max(s.euler[1].abs())));
    let tilt_levels = vec![Level { label: "angle limit", y: angle_limit, color: BARRIER_COLOR }];
    let attitude = [
        lambda(0, "roll", "λ1 roll [rad]"),
        lambda(1, "pitch", "λ1 pitch [rad]"),
        lambda(2, "yaw", "λ1 yaw [rad]"),
        panel("position_step: max(|roll|, |pitch|) against the judge's angle limit", "tilt [rad]", tilt, tilt_levels),
    ];
    draw(&out.join("quadrotor_attitude.png"), "t [s]", &attitude)?;
    let rotors = |law: Law| {
        let samples = &case(cases, law, Maneuver::Gust).samples;
        let curves =
            (0..4).map(|i| points(["rotor 1", "rotor 2", "rotor 3", "rotor 4"][i], ROTOR_COLORS[i], samples, move |s| (s.t, s.rotors[i]))).collect();
        panel(&format!("gust with {}: rotor speeds", law.name()), "ω [rad/s]", curves, vec![])
    };
    draw(&out.join("quadrotor_rotors.png"), "t [s]", &[rotors(Law::Pbntsmc), rotors(Law::Bsmc)])?;
    Ok(["quadrotor_path.png", "quadrotor_altitude.png", "quadrotor_attitude.png", "quadrotor_rotors.png"].map(String::from).to_vec())
}
