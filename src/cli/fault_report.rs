//! `report --faults`: the three laws through a fault matrix on the paper's chirp (b) scenario,
//! in-process (`sim`): a table of what the plant judged of each fault (Markdown and JSON) and
//! one figure of roll tracking per fault, a panel per law beside its run without the fault. A comparison the paper
//! does not make (docs/faults.md).

use super::args::ReportArgs;
use super::figures::{curve_within, draw, Panel, LAW_COLORS};
use super::paper_report::simulated;
use super::Failure;
use attitude_closed_loop::fault_judge::FaultJudgement;
use attitude_closed_loop::metrics::Sample;
use attitude_closed_loop::sim_config::{parse_fault, Scenario, SimConfig};
use attitude_closed_loop::RunReport;
use attitude_controller::Law;
use plotters::style::RGBColor;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// The fault matrix: a name, what it is in words, and its `--fault` spec (none for the baseline).
/// Every window starts at 3 s, when chirp (b) has settled into its sweep.
pub const MATRIX: [(&str, &str, Option<&str>); 8] = [
    ("none", "no fault", None),
    ("roll_rate_bias", "roll-rate bias of 0.05 rad/s, 3–5 s", Some("target=rate,type=bias,value=0.05,axes=roll,start=3,duration=2")),
    ("rate_noise", "rate noise σ = 0.01 rad/s on every axis, 3–5 s", Some("target=rate,type=noise,value=0.01,start=3,duration=2,seed=1")),
    ("stuck_roll_angle", "roll angle stuck for 200 ms from 3 s", Some("target=angle,type=stuck,axes=roll,start=3,duration=0.2")),
    (
        "roll_effectiveness",
        "roll actuator at 50 % effectiveness, 3–5 s",
        Some("target=actuator,type=effectiveness,value=0.5,axes=roll,start=3,duration=2"),
    ),
    ("state_drop", "10 % of the states dropped, 3–5 s", Some("target=state_link,type=drop,value=0.1,start=3,duration=2,seed=1")),
    ("torque_delay", "every torque two periods late, 3–5 s", Some("target=torque_link,type=delay,value=2,start=3,duration=2")),
    ("state_delay", "every state two periods old, 3–5 s", Some("target=state_link,type=delay,value=2,start=3,duration=2")),
];

/// One law under one fault, as the JSON holds it.
#[derive(Serialize)]
struct Case {
    fault: &'static str,
    description: &'static str,
    spec: Option<&'static str>,
    law: &'static str,
    diverged_at: Option<f64>,
    /// The plant's judgement of the fault (`null` for the baseline).
    judgement: Option<FaultJudgement>,
    /// The run's per-axis metrics.
    run: RunReport,
    #[serde(skip)]
    samples: Vec<Sample>,
}

fn run_case(fault: (&'static str, &'static str, Option<&'static str>), law: Law, duration: f64) -> Result<Case, Failure> {
    let mut config = SimConfig { duration, ..SimConfig::default() };
    config.set_scenario(Scenario::ChirpB);
    config.controller.law = law;
    if let Some(spec) = fault.2 {
        config.faults.push(parse_fault(spec).map_err(Failure::Run)?).map_err(|e| Failure::Run(e.to_string()))?;
    }
    let (run, samples) = simulated(&config)?;
    Ok(Case {
        fault: fault.0,
        description: fault.1,
        spec: fault.2,
        law: law.name(),
        diverged_at: run.diverged_at,
        judgement: run.faults.first().cloned(),
        run,
        samples,
    })
}

fn sci(v: f64) -> String {
    format!("{v:.3e}")
}

fn table(cases: &[Case], duration: f64) -> String {
    let mut s = format!(
        "# Riding out faults: PBNTSMC, BNTSMC and BSMC\n\n\
         Ours: `attitude-rt report --faults --duration {duration}` (in-process, chirp (b) on roll, 1 kHz, every \
         other option at its default; the fault semantics are docs/faults.md). The paper makes no such \
         comparison. Judged by the plant from its own truth, roll axis (barrier j9 = 0.05 rad, angle \
         limit kc = 0.5 rad): max |λ1| during the fault's window and after it, the time from the \
         window's end until |λ1| < j9 for good, the barrier crossings of all three axes during and \
         after the window, the samples whose torque the miss policy replaced in the window, and the \
         whole run's roll RMSE of λ1.\n\n\
         | fault | law | max\\|λ1\\| during | max\\|λ1\\| after | back within j9 | crossings | max\\|x1\\| | replaced | run RMSE(λ1) | diverged |\n\
         |---|---|---|---|---|---|---|---|---|---|\n"
    );
    for c in cases {
        let roll = &c.run.axes.roll;
        let (during, after, back, crossings, replaced) = match &c.judgement {
            Some(j) => (
                sci(j.during.max_abs_lambda1[0]),
                if j.after.samples > 0 { sci(j.after.max_abs_lambda1[0]) } else { "—".into() },
                j.back_within_barrier_s[0].map_or("never".to_string(), |t| format!("{t:.3} s")),
                (j.during.barrier_crossings.iter().chain(&j.after.barrier_crossings).sum::<u64>()).to_string(),
                j.during.torques_replaced.to_string(),
            ),
            None => ("—".into(), "—".into(), "—".into(), "—".into(), "—".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {during} | {after} | {back} | {crossings} | {:.4}{} | {replaced} | {} | {} |",
            c.description,
            c.law,
            roll.max_abs_angle,
            if roll.angle_within_limit { "" } else { " (over kc)" },
            sci(roll.rmse_lambda1),
            c.diverged_at.map_or("no".to_string(), |t| format!("at {t:.3} s")),
        );
    }
    s
}

/// One figure per fault: per law, roll λ1 under the fault beside the same law's run without it,
/// zoomed from half a second before the fault's window to 1.5 s after it, the window shaded.
/// Each law has its own panel and scale: on the barrier's, the faults' effects do not show.
fn figures(cases: &[Case], out: &Path) -> Result<Vec<String>, Failure> {
    let mut written = Vec::new();
    let j9 = cases.first().map_or(0.05, |c| c.run.axes.roll.barrier);
    let baseline = |law: &str| cases.iter().find(|c| c.fault == "none" && c.law == law);
    for (name, description, _) in MATRIX.iter().filter(|(_, _, spec)| spec.is_some()) {
        let of_fault: Vec<&Case> = cases.iter().filter(|c| c.fault == *name).collect();
        let Some(spec) = of_fault.first().and_then(|c| c.judgement.as_ref()).map(|j| j.fault) else { continue };
        let window = (spec.start, spec.start + spec.duration);
        let span = ((window.0 - 0.5).max(0.0), window.1 + 1.5);
        let panels: Vec<Panel> = of_fault
            .iter()
            .zip(LAW_COLORS)
            .map(|(c, color)| {
                let mut curves = vec![curve_within("λ1 under the fault", color, &c.samples, span, |s| s.axes[0].tracking_error)];
                if let Some(base) = baseline(c.law) {
                    curves.push(curve_within("λ1 without it", NO_FAULT_COLOR, &base.samples, span, |s| s.axes[0].tracking_error));
                }
                let peak = c.judgement.as_ref().map_or(0.0, |j| j.during.max_abs_lambda1[0].max(j.after.max_abs_lambda1[0]));
                Panel {
                    title: format!("{}: roll λ1, {description}; max|λ1| {peak:.2e} rad, the barrier j9 = {j9} rad", c.law),
                    y_label: "λ1 [rad]",
                    curves,
                    levels: vec![],
                    shaded: Some((window.0, window.1, "fault window")),
                }
            })
            .collect();
        let file = format!("fault_{name}.png");
        draw(&out.join(&file), "time [s]", &panels).map_err(|e| Failure::Run(format!("drawing {file}: {e}")))?;
        written.push(file);
    }
    Ok(written)
}

/// The colour of a law's run without the fault.
const NO_FAULT_COLOR: RGBColor = RGBColor(120, 120, 120);

/// `report --faults`: every law under every fault of [`MATRIX`].
pub fn report(args: &ReportArgs) -> Result<(), Failure> {
    let mut cases = Vec::new();
    for fault in MATRIX {
        for law in Law::ALL {
            cases.push(run_case(fault, law, args.duration)?);
        }
    }
    let fail = |e: std::io::Error| Failure::Run(e.to_string());
    std::fs::write(args.out.join("faults.md"), table(&cases, args.duration)).map_err(fail)?;
    let json = serde_json::to_string_pretty(&cases).map_err(|e| Failure::Run(e.to_string()))?;
    std::fs::write(args.out.join("faults.json"), json + "\n").map_err(fail)?;
    let mut written = vec!["faults.md".to_string(), "faults.json".to_string()];
    written.extend(figures(&cases, &args.out)?);
    println!("wrote into {}: {}", args.out.display(), written.join(", "));
    Ok(())
}
