//! `report --faults --world quadrotor`: the three laws in the flight stack, flying on the IMU's
//! estimate, through a fault matrix on `hover` (and the `gust` scenario beside it), in-process
//! (`sim`): a table of what the plant judged of each fault, its position error, attitude and
//! crash (Markdown and JSON). A comparison the paper, which stops at three axes, does not make.

use super::args::ReportArgs;
use super::Failure;
use attitude_closed_loop::quadrotor::{simulate_quadrotor, FlightFaultJudgement, Maneuver, QuadrotorRun, QuadrotorSummary};
use attitude_closed_loop::sim_config::{parse_fault, FaultSchedule};
use attitude_controller::flight::estimator::AttitudeSource;
use attitude_controller::Law;
use serde::Serialize;
use std::fmt::Write;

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
    let mut s = format!(
        "# Riding out faults in 6-DOF: PBNTSMC, BNTSMC and BSMC in the flight stack\n\n\
         Ours: `attitude-rt report --faults --world quadrotor --duration {duration}` (in-process, `hover` \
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
        let crashed = r.crashed.as_ref().map_or("no".to_string(), |k| format!("at {:.3} s, {}", k.t_s, k.cause.replace('|', "\\|")));
        let _ = writeln!(
            s,
            "| {} | {} | {during} | {after} | {back} | {tilt} | {replaced} | {:.4} | {:.1e}, {:.1e}, {:.1e} | {crashed} | {} |",
            c.description,
            c.law,
            r.position.rmse,
            e[0],
            e[1],
            e[2],
            if r.tracking_pass { "PASS" } else { "FAIL" },
        );
    }
    s + "\nThe stack is not told of a rotor fault and nothing in it adapts the mixer: with four \
         fixed rotors, one rotor off or at half effectiveness turns the airframe over within a \
         second, whatever the law. A yaw-spinning strategy that could hold a rotor out is not built. \
         Two periods of command delay are enough to bring the flight stack down: its laws' \
         disturbance observers are told the torque of the commands they mixed, which the rotors \
         get two periods later, and the rotor commands swing between their limits until the \
         airframe sinks to the ground plane (its tilt stays small: it is the collective that gives \
         way). The Python cascaded PID (examples/python/flight_controller.py) is not in this \
         table: it runs as a process of its own, and the table runs in-process.\n"
}

/// `report --faults --world quadrotor`: every law under every row of [`MATRIX`].
pub fn report(args: &ReportArgs) -> Result<(), Failure> {
    let mut cases = Vec::new();
    for row in MATRIX {
        for law in Law::ALL {
            cases.push(run_case(row, law, args.duration)?);
        }
    }
    let fail = |e: std::io::Error| Failure::Run(e.to_string());
    std::fs::write(args.out.join("fault-robustness-quadrotor.md"), table(&cases, args.duration)).map_err(fail)?;
    let json = serde_json::to_string_pretty(&cases).map_err(|e| Failure::Run(e.to_string()))?;
    std::fs::write(args.out.join("fault-robustness-quadrotor.json"), json + "\n").map_err(fail)?;
    println!("wrote into {}: fault-robustness-quadrotor.md, fault-robustness-quadrotor.json", args.out.display());
    Ok(())
}
