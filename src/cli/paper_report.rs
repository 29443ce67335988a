//! `report`: the paper's scenarios for the three controllers, Table 3 side by side with the
//! paper's, the figures of the paper, and the latency of a real-time run.

use super::args::{ReportArgs, WorldChoice};
use super::commands::read_report;
use super::figures::{curve, draw, draw_latency, draw_misses, Level, MissPoint, Panel, BARRIER_COLOR, LAW_COLORS};
use super::Failure;
use attitude_bridge::attribution::MISS_CLASSES;
use attitude_bridge::latency::LatencySummary;
use attitude_closed_loop::metrics::Sample;
use attitude_closed_loop::sim_config::{Scenario, SimConfig};
use attitude_closed_loop::{simulate, RunReport};
use attitude_controller::Law;
use attitude_rt::processes::{ControllerReport, PlantReport};
use attitude_wire::tally::Cause;
use std::fmt::Write;
use std::io::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};

/// The paper's Table 3: RMSE of roll, pitch, yaw for PBNTSMC, BNTSMC, BSMC (the paper's numbers).
const PAPER_TABLE_3: [(Law, [f64; 3], &str); 3] = [
    (Law::Pbntsmc, [4.725e-05, 6.712e-05, 5.27e-05], "Excellent"),
    (Law::Bntsmc, [5.719e-05, 8.754e-05, 6.926e-05], "V.Good"),
    (Law::Bsmc, [6.957e-05, 7.31e-04, 8.771e-05], "Good"),
];

const SCENARIOS: [Scenario; 3] = [Scenario::Nominal, Scenario::ChirpA, Scenario::ChirpB];

/// One simulated case.
struct Case {
    law: Law,
    scenario: Scenario,
    report: RunReport,
    samples: Vec<Sample>,
}

fn progress(done: usize, total: usize, what: &str) {
    let width = 30;
    let filled = done * width / total.max(1);
    eprint!("\r[{}{}] {done}/{total} {what:<40}", "=".repeat(filled), " ".repeat(width - filled));
    let _ = std::io::stderr().flush();
    if done == total {
        eprintln!();
    }
}

/// `config` simulated in this process: its report and every sample.
pub fn simulated(config: &SimConfig) -> Result<(RunReport, Vec<Sample>), Failure> {
    let mut samples = Vec::with_capacity(config.intervals() as usize + 1);
    let report = simulate(config, |s| {
        samples.push(*s);
        Ok(())
    })
    .map_err(|e| Failure::Run(e.to_string()))?;
    Ok((report, samples))
}

fn run_case(law: Law, scenario: Scenario, duration: f64) -> Result<Case, Failure> {
    let mut config = SimConfig { duration, ..SimConfig::default() };
    config.controller.law = law;
    config.set_scenario(scenario);
    let (report, samples) = simulated(&config)?;
    Ok(Case { law, scenario, report, samples })
}

/// The Markdown number format of the table (and of the test that compares it with `sim`).
pub fn number(v: f64) -> String {
    format!("{v:.4e}")
}

fn table3(cases: &[Case]) -> String {
    let mut s = String::from(
        "# Table 3: ours next to the paper's\n\n\
         Ours: `attitude-rt report` (in-process simulation of docs/formulation.md, 1 kHz, defaults; the \
         disturbance acts on roll only). Margins are j9 − max|λ1| (barrier) and kc − max|x1| (angle \
         limit), the smallest over the three axes. Effort, TV and TV2 are of the roll torque; DO error \
         is the roll observer's RMSE.\n\n\
         | controller | scenario | RMSE roll [rad] | RMSE pitch [rad] | RMSE yaw [rad] | ∫U²dt roll | TV roll | TV2 roll | barrier margin [rad] | limit margin [rad] | DO error RMSE |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in cases {
        let a = &c.report.axes;
        let barrier = a.iter().map(|(_, m)| m.barrier - m.max_abs_lambda1).fold(f64::INFINITY, f64::min);
        let limit = a.iter().map(|(_, m)| m.angle_limit - m.max_abs_angle).fold(f64::INFINITY, f64::min);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            c.law.name(),
            c.scenario.name(),
            number(a.roll.rmse_lambda1),
            number(a.pitch.rmse_lambda1),
            number(a.yaw.rmse_lambda1),
            number(a.roll.effort),
            number(a.roll.tv),
            number(a.roll.tv2),
            number(barrier),
            number(limit),
            number(a.roll.do_rmse.unwrap_or(f64::NAN)),
        );
    }
    s.push_str(
        "\nThe paper's Table 3 (the paper's numbers; its scenario is not stated):\n\n\
         | controller | RMSE(α) | RMSE(β) | RMSE(γ) | control effort |\n|---|---|---|---|---|\n",
    );
    for (law, rmse, effort) in PAPER_TABLE_3 {
        let _ = writeln!(s, "| {} | {:.4e} | {:.4e} | {:.4e} | {effort} |", law.name(), rmse[0], rmse[1], rmse[2]);
    }
    let roll = |law: Law, scenario: Scenario| {
        cases.iter().find(|c| c.law == law && c.scenario == scenario).map_or(f64::NAN, |c| c.report.axes.roll.rmse_lambda1)
    };
    let ranking_holds = SCENARIOS.iter().all(|&sc| roll(Law::Pbntsmc, sc) < roll(Law::Bntsmc, sc) && roll(Law::Bntsmc, sc) < roll(Law::Bsmc, sc));
    let spread = SCENARIOS
        .iter()
        .map(|&sc| {
            let v = Law::ALL.map(|l| roll(l, sc));
            let (lo, hi) = v.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
            hi / lo - 1.0
        })
        .fold(0.0, f64::max);
    let violated: Vec<String> = cases
        .iter()
        .filter(|c| c.report.axes.iter().any(|(_, m)| m.barrier_violated || !m.angle_within_limit))
        .map(|c| format!("{} {}", c.law.name(), c.scenario.name()))
        .collect();
    let _ = writeln!(
        s,
        "\nReading: the paper's ranking PBNTSMC < BNTSMC < BSMC {} in every scenario on roll; the three \
         controllers differ by at most {:.1} % in roll RMSE here, and pitch and yaw (undisturbed) sit \
         orders of magnitude below the paper's values. {}",
        if ranking_holds { "holds" } else { "does not hold" },
        100.0 * spread,
        if violated.is_empty() {
            "Barrier and angle limits hold in every case (all margins positive).".to_string()
        } else {
            format!("Barrier or angle limit violated in: {}.", violated.join(", "))
        }
    );
    s
}

fn figures(cases: &[Case], out: &Path) -> Result<Vec<String>, Failure> {
    let find = |law: Law, scenario: Scenario| cases.iter().find(|c| c.law == law && c.scenario == scenario).expect("every case ran");
    let fail = |e: String| Failure::Run(format!("drawing a figure: {e}"));
    let mut written = Vec::new();
    let names = ["roll", "pitch", "yaw"];
    for (i, axis) in names.iter().enumerate() {
        let base = find(Law::Pbntsmc, Scenario::ChirpB);
        let kc = base.report.axes.iter().nth(i).map(|(_, m)| m.angle_limit).unwrap_or(0.0);
        let j9 = base.report.axes.iter().nth(i).map(|(_, m)| m.barrier).unwrap_or(0.0);
        let mut angle_curves = vec![curve("reference ψ1", RGBColor(0, 0, 0), &base.samples, |s| s.axes[i].reference[0])];
        let mut error_curves = Vec::new();
        for (law, color) in Law::ALL.iter().zip(LAW_COLORS) {
            let case = find(*law, Scenario::ChirpB);
            angle_curves.push(curve(law.name(), color, &case.samples, |s| s.axes[i].angle));
            error_curves.push(curve(law.name(), color, &case.samples, |s| s.axes[i].tracking_error));
        }
        let file = format!("fig{}_{axis}_tracking.png", 3 + i);
        draw(
            &out.join(&file),
            "time [s]",
            &[
                Panel {
                    title: format!("{axis} angle tracking, chirp (b) on roll"),
                    y_label: "angle [rad]",
                    curves: angle_curves,
                    levels: vec![
                        Level { label: "limit +kc", y: kc, color: BARRIER_COLOR },
                        Level { label: "limit −kc", y: -kc, color: BARRIER_COLOR },
                    ],
                    shaded: None,
                },
                Panel {
                    title: format!(
                        "{axis} tracking error λ1; the barrier ±j9 = ±{j9} rad lies {:.0}× beyond this scale",
                        j9 / base.report.axes.iter().nth(i).map_or(1.0, |(_, m)| m.max_abs_lambda1.max(1e-300))
                    ),
                    y_label: "λ1 [rad]",
                    curves: error_curves,
                    levels: vec![],
                    shaded: None,
                },
            ],
        )
        .map_err(fail)?;
        written.push(file);
    }
    let mut panels = Vec::new();
    for scenario in [Scenario::ChirpA, Scenario::ChirpB] {
        let case = find(Law::Pbntsmc, scenario);
        panels.push(Panel {
            title: format!("roll disturbance and its observer estimate, {} (PBNTSMC)", scenario.name()),
            y_label: "[rad/s²]",
            curves: vec![
                curve("true d", RGBColor(0, 0, 0), &case.samples, |s| s.lumped_disturbance(0).unwrap_or(f64::NAN)),
                curve("estimate d_hat", LAW_COLORS[1], &case.samples, |s| s.reported.map_or(f64::NAN, |r| r[0].disturbance_estimate)),
            ],
            levels: vec![],
            shaded: None,
        });
    }
    draw(&out.join("fig6_disturbance_estimate.png"), "time [s]", &panels).map_err(fail)?;
    written.push("fig6_disturbance_estimate.png".into());
    let inputs = Law::ALL
        .iter()
        .zip(LAW_COLORS)
        .map(|(law, color)| curve(law.name(), color, &find(*law, Scenario::ChirpB).samples, |s| s.axes[0].torque))
        .collect();
    draw(
        &out.join("fig7_roll_input.png"),
        "time [s]",
        &[Panel { title: "roll control input U, chirp (b)".into(), y_label: "U [N·m]", curves: inputs, levels: vec![], shaded: None }],
    )
    .map_err(fail)?;
    written.push("fig7_roll_input.png".into());
    let base = find(Law::Pbntsmc, Scenario::ChirpB);
    let gain = |label, color, f: fn(&Sample) -> f64| curve(label, color, &base.samples, f);
    draw(
        &out.join("fig8_adaptive_gains.png"),
        "time [s]",
        &[
            Panel {
                title: "PBNTSMC roll adaptive feedback gains, chirp (b)".into(),
                y_label: "gain",
                curves: vec![
                    gain("Ĥ1", LAW_COLORS[0], |s| s.reported.map_or(f64::NAN, |r| r[0].h[0])),
                    gain("Ĥ2", LAW_COLORS[1], |s| s.reported.map_or(f64::NAN, |r| r[0].h[1])),
                ],
                levels: vec![],
                shaded: None,
            },
            Panel {
                title: "PBNTSMC roll adaptive gains ĥ1, ĥ2 with their projection bounds".into(),
                y_label: "gain",
                curves: vec![
                    gain("ĥ1", LAW_COLORS[0], |s| s.reported.map_or(f64::NAN, |r| r[0].h1)),
                    gain("ĥ2", LAW_COLORS[2], |s| s.reported.map_or(f64::NAN, |r| r[0].h2)),
                ],
                levels: vec![
                    Level { label: "ĥ1 bounds [1, 4]", y: 1.0, color: BARRIER_COLOR },
                    Level { label: "ĥ2 bound −2", y: -2.0, color: RGBColor(230, 140, 0) },
                    Level { label: "ĥ2 bound −0.25", y: -0.25, color: RGBColor(230, 140, 0) },
                ],
                shaded: None,
            },
        ],
    )
    .map_err(fail)?;
    written.push("fig8_adaptive_gains.png".into());
    Ok(written)
}

use plotters::style::RGBColor;

/// The name of the default wait, the one the real-time figure's run uses.
fn plant_wait() -> String {
    use clap::ValueEnum;
    attitude_rt::settings::Settings::default().transport.wait.to_possible_value().map_or_else(|| "?".into(), |v| v.get_name().to_string())
}

/// A real-time run over two processes: its latency plot and its deadline misses.
fn realtime(duration: f64, out: &Path) -> Result<String, Failure> {
    let exe = std::env::current_exe().map_err(|e| Failure::Run(e.to_string()))?;
    let plant_json = out.join("realtime_plant.json");
    let controller_json = out.join("realtime_controller.json");
    let miss_log = out.join("realtime_misses.csv");
    let status = Command::new(exe)
        .args(["run", "--mode", "realtime", "--duration", &duration.to_string(), "--json"])
        .arg(&plant_json)
        .arg("--controller-json")
        .arg(&controller_json)
        .arg("--miss-log")
        .arg(&miss_log)
        .stdout(Stdio::null())
        .status()
        .map_err(|e| Failure::Run(e.to_string()))?;
    if !status.success() {
        return Err(Failure::Run(format!("the real-time run failed ({status})")));
    }
    let plant: PlantReport = read_report(&plant_json, "plant")?;
    let controller: ControllerReport = read_report(&controller_json, "controller")?;
    let summaries: Vec<LatencySummary> = plant.latency.iter().chain(&controller.latency).cloned().collect();
    draw_latency(
        &out.join("realtime_latency.png"),
        &format!("latency percentiles, real-time run at 1 kHz for {duration} s ({} wait, the default)", plant_wait()),
        &summaries,
    )
    .map_err(|e| Failure::Run(format!("drawing the latency plot: {e}")))?;
    let journal = std::fs::read_to_string(&miss_log).map_err(|e| Failure::Run(format!("reading {}: {e}", miss_log.display())))?;
    let points = miss_points(&journal, plant.run.rate_hz);
    draw_misses(&out.join("realtime_misses.png"), &format!("misses over time by class, real-time run at 1 kHz for {duration} s"), &points, duration)
        .map_err(|e| Failure::Run(format!("drawing the miss plot: {e}")))?;
    let mut md = format!(
        "# Real-time run, 1 kHz, {duration} s, `--wait {}` (the default)\n\n| process | miss kind | count | worst |\n|---|---|---|---|\n",
        plant_wait()
    );
    for (who, misses) in [("plant", &plant.misses), ("controller", &controller.misses)] {
        for (kind, count) in misses.kinds.iter() {
            let _ = writeln!(md, "| {who} | {} | {} | {} |", kind.name(), count.count, count.worst);
        }
    }
    md.push_str("\n| process | charged to | count |\n|---|---|---|\n");
    for (who, verdict) in [("plant", &plant.verdict), ("controller", &controller.verdict)] {
        for class in MISS_CLASSES {
            let _ = writeln!(md, "| {who} | {} | {} |", class.name(), verdict.classes.get(class));
        }
    }
    let _ = writeln!(
        md,
        "\nEach miss, with its evidence, is in realtime_misses.csv and on realtime_misses.png over time.\n\nWorst is in ns, or in periods/states at once for deadline_skipped and state_missing.\n\nPlant verdict: {}\n\nController verdict: {}",
        plant.verdict.line, controller.verdict.line
    );
    std::fs::write(out.join("realtime_misses.md"), md).map_err(|e| Failure::Run(e.to_string()))?;
    Ok("realtime_latency.png, realtime_misses.md, realtime_misses.csv, realtime_misses.png".into())
}

/// The misses of a miss journal (`--miss-log`) of a run at `rate_hz`, timed by their seq (in
/// real time, seq k is published k periods after the first).
fn miss_points(journal: &str, rate_hz: f64) -> Vec<MissPoint> {
    journal
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<&str>>())
        .filter(|f| f.len() >= 7)
        .filter_map(|f| {
            Some(MissPoint {
                t_s: f[1].parse::<u64>().ok()? as f64 / rate_hz,
                excess_us: f[6].parse().ok()?,
                class: f[4].to_string(),
                plant: f[2] == "plant",
            })
        })
        .collect()
}

/// `report`: every scenario, the table, the figures and a real-time run.
pub fn report(args: &ReportArgs) -> Result<(), Failure> {
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(Failure::Usage(format!("--duration must be > 0 s (got {})", args.duration)));
    }
    std::fs::create_dir_all(&args.out).map_err(|e| Failure::Usage(format!("cannot create {}: {e}", args.out.display())))?;
    if args.world == WorldChoice::Quadrotor {
        if args.recording.is_some() {
            return Err(Failure::Usage("report --world quadrotor writes the quadrotor's tables; --recording is the paper world's".into()));
        }
        if args.faults {
            return super::quadrotor_fault_report::report(args);
        }
        return super::quadrotor_report::report(args);
    }
    if args.faults {
        return super::fault_report::report(args);
    }
    if let Some(file) = &args.recording {
        let written = super::replay_inspect::figures(file, &args.out)?;
        println!("wrote into {}: {written}", args.out.display());
        return Ok(());
    }
    let total = Law::ALL.len() * SCENARIOS.len() + 2;
    let mut cases = Vec::new();
    for law in Law::ALL {
        for scenario in SCENARIOS {
            progress(cases.len(), total, &format!("simulating {} {}", law.name(), scenario.name()));
            cases.push(run_case(law, scenario, args.duration)?);
        }
    }
    progress(cases.len(), total, "drawing figures");
    std::fs::write(args.out.join("table3.md"), table3(&cases)).map_err(|e| Failure::Run(e.to_string()))?;
    let mut written = vec!["table3.md".to_string()];
    written.extend(figures(&cases, &args.out)?);
    progress(cases.len() + 1, total, "real-time run");
    if args.rt_duration > 0.0 {
        written.push(realtime(args.rt_duration, &args.out)?);
    }
    progress(total, total, "done");
    println!("wrote into {}: {}", args.out.display(), written.join(", "));
    Ok(())
}
