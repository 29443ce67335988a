//! `report --faults --world quadrotor`: the three laws in the flight stack, flying on the IMU's
//! estimate, through a fault matrix on `hover` (and the `gust` scenario beside it), in-process
//! (`sim`), and with `--python` the Python cascaded PID of examples/python through the same
//! plant loop in lockstep: a table of what the plant judged of each fault, its position error,
//! attitude and crash (Markdown and JSON). A comparison the paper, which stops at three axes,
//! does not make.

use super::args::ReportArgs;
use super::Failure;
use attitude_closed_loop::quadrotor::{simulate_quadrotor, FlightFaultJudgement, Maneuver, QuadrotorRun, QuadrotorSummary};
use attitude_closed_loop::sim_config::{parse_fault, FaultSchedule};
use attitude_controller::flight::estimator::AttitudeSource;
use attitude_controller::Law;
use attitude_rt::processes::{run_plant, Outputs};
use attitude_rt::settings::{Mode, Settings};
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// One row of the matrix: a name, what it is in words, the scenario, and its `--fault` spec
/// (none for a baseline).
type Row = (&'static str, &'static str, Maneuver, Option<&'static str>);

/// The fault matrix. Every window starts at 3 s, when `hover` has settled under its chirp;
/// the accelerometer's noise ×10 adds σ = 0.629 m/s² to the IMU's own σ_a = N_a √f_c =
/// 0.0632 m/s² (quadrotor-model.md §6), so that the sum's σ is ten times the IMU's.
pub const MATRIX: [Row; 9] = [
    ("none", "no fault (hover)", Maneuver::Hover, None),
    (
        "rotor_half",
        "rotor 2 at 50 % effectiveness, 3–5 s",
        Maneuver::Hover,
        Some("target=rotor,type=effectiveness,value=0.5,rotors=2,start=3,duration=2"),
    ),
    ("rotor_off", "rotor 1 off, 3–5 s", Maneuver::Hover, Some("target=rotor,type=off,rotors=1,start=3,duration=2")),
    ("gyro_bias", "roll gyro bias 0.05 rad/s, 3–5 s", Maneuver::Hover, Some("target=gyro,type=bias,value=0.05,axes=roll,start=3,duration=2")),
    ("accel_noise", "accelerometer noise ×10, 3–5 s", Maneuver::Hover, Some("target=accel,type=noise,value=0.629,start=3,duration=2,seed=1")),
    ("fix_dropout", "pose-fix dropout, 3–3.5 s", Maneuver::Hover, Some("target=pose_fix,type=off,start=3,duration=0.5")),
    ("fix_delay", "pose fix 64 samples (64 ms) late, 3–5 s", Maneuver::Hover, Some("target=pose_fix,type=delay,value=64,start=3,duration=2")),
    (
        "torque_delay",
        "every rotor command two periods late, 3–5 s",
        Maneuver::Hover,
        Some("target=torque_link,type=delay,value=2,start=3,duration=2"),
    ),
    ("gust", "wind gust (the gust scenario: steps of horizontal wind force)", Maneuver::Gust, None),
];

/// One law under one row, as the JSON holds it.
#[derive(Serialize)]
struct Case {
    fault: &'static str,
    description: &'static str,
    spec: Option<&'static str>,
    law: &'static str,
    /// The plant's judgement of the fault (`null` for a baseline).
    judgement: Option<FlightFaultJudgement>,
    /// The run's judgement.
    run: QuadrotorSummary,
}

fn run_case(row: Row, law: Law, duration: f64) -> Result<Case, Failure> {
    let mut faults = FaultSchedule::default();
    if let Some(spec) = row.3 {
        faults.push(parse_fault(spec).map_err(Failure::Run)?).map_err(|e| Failure::Run(e.to_string()))?;
    }
    let mut run = QuadrotorRun { maneuver: row.2, law, duration, faults, attitude_source: AttitudeSource::Imu, ..QuadrotorRun::default() };
    run.airframe.imu = true;
    let summary = simulate_quadrotor(&run, |_| Ok(())).map_err(|e| Failure::Run(e.to_string()))?.summary;
    Ok(Case { fault: row.0, description: row.1, spec: row.3, law: law.name(), judgement: summary.faults.first().cloned(), run: summary })
}

/// The Python cascaded PID (examples/python/flight_controller.py under `python`) under `row`:
/// the plant loop of `attitude-rt plant` in this process, in lockstep, the controller a process
/// of its own on a prefix of this report's.
fn python_case(row: Row, duration: f64, python: &Path) -> Result<Case, Failure> {
    let mut settings = Settings::default();
    let prefix = format!("attitude-rt-report-{}-{}", std::process::id(), row.0);
    settings.transport.prefix = Some(prefix.clone());
    settings.transport.rt = attitude_rt::settings::RtChoice::Off;
    settings.plant_process.mode = Mode::Lockstep;
    settings.config.duration = duration;
    if let Some(spec) = row.3 {
        settings.config.faults.push(parse_fault(spec).map_err(Failure::Run)?).map_err(|e| Failure::Run(e.to_string()))?;
    }
    settings.flight.get_or_insert_with(Default::default).scenario = row.2;
    settings.quadrotor.get_or_insert_with(Default::default).imu = true;
    let mut controller = std::process::Command::new(python)
        .args(["examples/python/flight_controller.py", "--prefix", &prefix, "--timeout", "5"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .map_err(|e| Failure::Run(format!("cannot start {} examples/python/flight_controller.py: {e}", python.display())))?;
    let plant = run_plant::<attitude_closed_loop::quadrotor::QuadrotorWorld>(&settings, &Outputs::default());
    let _ = controller.kill();
    let _ = controller.wait();
    let run = plant.map_err(|e| Failure::Run(format!("the Python flight controller under {}: {e}", row.0)))?.run.summary;
    Ok(Case { fault: row.0, description: row.1, spec: row.3, law: "python_pid", judgement: run.faults.first().cloned(), run })
}

fn sci(v: f64) -> String {
    format!("{v:.3e}")
}

fn largest(v: &[f64; 3]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

/// The fault's columns: max position error during and after, back within the tolerance, max
/// tilt during, commands replaced.
fn fault_columns(j: Option<&FlightFaultJudgement>) -> [String; 5] {
    let Some(j) = j else { return ["—".into(), "—".into(), "—".into(), "—".into(), "—".into()] };
    let back = j.back_within_tolerance_s.iter().map(|b| b.map_or(f64::INFINITY, |t| t)).fold(0.0, f64::max);
    [
        sci(largest(&j.during.max_position_error)),
        if j.after.samples > 0 { sci(largest(&j.after.max_position_error)) } else { "—".into() },
        if back.is_finite() { format!("{back:.3} s") } else { "never".into() },
        format!("{:.4}", j.during.max_abs_angle[0].max(j.during.max_abs_angle[1])),
        j.during.torques_replaced.to_string(),
    ]
}

fn table(cases: &[Case], duration: f64) -> String {
    let python = if cases.iter().any(|c| c.law == "python_pid") { " --python PYTHON" } else { "" };
    let mut s = format!(
        "# Riding out faults in 6-DOF: PBNTSMC, BNTSMC and BSMC in the flight stack\n\n\
         Ours: `attitude-rt report --faults --world quadrotor --duration {duration}{python}` (in-process, `hover` \
         (chirp (b) as a roll torque) or `gust`, 1 kHz, the flight stack on the IMU's estimate \
         (`--attitude-source imu`, the IMU's §6 noise, a 50 Hz pose fix), every other option at its \
         default; the fault semantics are docs/faults.md). The paper stops at three axes and makes no \
         such comparison. Judged by the plant from its own truth: the largest position error on any \
         world axis during the fault's window and after it, the time from the window's end until \
         every axis's error stayed within the tolerance (0.1 m) for good, the largest \\|roll\\| or \
         \\|pitch\\| in the window, the samples whose command the miss policy replaced in it, and of the \
         whole run the position RMSE, the estimate's error (RMSE of roll, pitch, yaw, as the controller \
         reported it), the crash and the verdict. A crash ends the run: no sample follows it.\n\n\
         | fault | law | max pos. error during [m] | after [m] | back within 0.1 m | max tilt during [rad] | replaced | run pos. RMSE [m] | estimate RMSE [rad] | crashed | verdict |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for c in cases {
        let [during, after, back, tilt, replaced] = fault_columns(c.judgement.as_ref());
        let r = &c.run;
        let e = r.reported_estimate_error.rmse;
        let estimate = match r.reported {
            0 => "— (no diagnostics)".to_string(),
            _ => format!("{:.1e}, {:.1e}, {:.1e}", e[0], e[1], e[2]),
        };
        let crashed = r.crashed.as_ref().map_or("no".to_string(), |k| format!("at {:.3} s, {}", k.t_s, k.cause.replace('|', "\\|")));
        let _ = writeln!(
            s,
            "| {} | {} | {during} | {after} | {back} | {tilt} | {replaced} | {:.4} | {estimate} | {crashed} | {} |",
            c.description,
            c.law,
            r.position.rmse,
            if r.tracking_pass { "PASS" } else { "FAIL" },
        );
    }
    s + "\n`python_pid` is examples/python/flight_controller.py, an outside cascaded PID (position, \
         attitude, rates, mixer) flying on the pose, not the IMU, so the IMU's and the fix's faults \
         do not reach it; it runs through the same plant loop in lockstep, which for our laws equals \
         `sim` bit for bit (rows with `--python PYTHON` only).\n\n\
         The flight stack is not told of a rotor fault and nothing in it adapts the mixer: one \
         rotor off or at half effectiveness turns its airframe over within a second, whatever its \
         law (with four fixed rotors, a rotor off turns over any controller of the table). A yaw-spinning strategy that could hold a rotor out is not built. \
         Two periods of command delay are enough to bring the flight stack down: its laws' \
         disturbance observers are told the torque of the commands they mixed, which the rotors \
         get two periods later, and the rotor commands swing between their limits until the \
         airframe sinks to the ground plane (its tilt stays small: it is the collective that gives \
         way).\n"
}

/// `report --faults --world quadrotor`: every law under every row of [`MATRIX`].
pub fn report(args: &ReportArgs) -> Result<(), Failure> {
    let mut cases = Vec::new();
    for row in MATRIX {
        for law in Law::ALL {
            cases.push(run_case(row, law, args.duration)?);
        }
        if let Some(python) = &args.python {
            cases.push(python_case(row, args.duration, python)?);
        }
    }
    let fail = |e: std::io::Error| Failure::Run(e.to_string());
    std::fs::write(args.out.join("fault-robustness-quadrotor.md"), table(&cases, args.duration)).map_err(fail)?;
    let json = serde_json::to_string_pretty(&cases).map_err(|e| Failure::Run(e.to_string()))?;
    std::fs::write(args.out.join("fault-robustness-quadrotor.json"), json + "\n").map_err(fail)?;
    println!("wrote into {}: fault-robustness-quadrotor.md, fault-robustness-quadrotor.json", args.out.display());
    Ok(())
}
