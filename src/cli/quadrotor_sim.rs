//! `sim --world quadrotor`: the full quadrotor flown closed loop by the flight stack through a
//! scenario and judged; or, with `--motors CMDS.csv`, open loop on recorded rotor speed
//! commands, its log written as `docs/quadrotor.md` gives it, for system identification and for
//! checking against other simulators.

use super::args::SimArgs;
use super::commands::write_json;
use super::Failure;
use attitude_closed_loop::quadrotor::{simulate_quadrotor, simulate_quadrotor_observed, QuadSample, QuadrotorSummary, QuadrotorWorld};
use attitude_plant::quadrotor::{Layout, Quadrotor, POS, ROTOR};
use attitude_rt::exit::ExitCause;
use attitude_rt::recording::sim_tape::SimTape;
use attitude_rt::sample_csv::FlightCsv;
use attitude_rt::sample_csv::QuadrotorCsv;
use attitude_rt::settings::Settings;
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// The header a command file starts with.
pub const MOTORS_HEADER: &str = "t,w1,w2,w3,w4";

/// The commands of intervals 0..`intervals` from the file at `path`: its header, then one row
/// per interval whose t is within half a period of the interval's start k·dt.
pub fn read_motors(path: &Path, intervals: u64, dt: f64) -> Result<Vec<[f64; 4]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, header)) if header.split(',').map(str::trim).eq(MOTORS_HEADER.split(',')) => {}
        _ => return Err(format!("{}: the first line must be the header {MOTORS_HEADER}", path.display())),
    }
    let mut commands = Vec::new();
    for (index, line) in lines.take(intervals as usize) {
        let at = |what: String| format!("{} line {}: {what}", path.display(), index + 1);
        let values: Vec<f64> = line.split(',').map(|v| v.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|e| at(e.to_string()))?;
        let [t, w1, w2, w3, w4] = values[..] else { return Err(at(format!("{} values; a row holds t,w1,w2,w3,w4", values.len()))) };
        if values.iter().any(|v| !v.is_finite()) {
            return Err(at("every value must be finite".into()));
        }
        let k = commands.len() as f64;
        if (t - k * dt).abs() > 0.5 * dt {
            return Err(at(format!("t = {t} s is not interval {k}'s start k·dt = {} s: one row per interval, in order", k * dt)));
        }
        commands.push([w1, w2, w3, w4]);
    }
    if (commands.len() as u64) < intervals {
        return Err(format!("{}: {} rows for {intervals} intervals (--duration times --rate)", path.display(), commands.len()));
    }
    Ok(commands)
}

/// `sim --world quadrotor`: open loop over `--motors`, or closed loop through the flight stack.
pub fn quadrotor_sim(args: &SimArgs, settings: &Settings) -> Result<(), Failure> {
    match &args.motors {
        Some(motors) => open_loop(args, settings, motors),
        None => closed_loop(args, settings),
    }
}

/// What `sim --world quadrotor --json` writes: the judged run and how it ended.
#[derive(Serialize)]
struct FlightReport<'a> {
    world: &'static str,
    exit_cause: ExitCause,
    exit_reason: String,
    #[serde(flatten)]
    summary: &'a QuadrotorSummary,
}

/// The quadrotor flown by the flight stack through its scenario, in this process.
fn closed_loop(args: &SimArgs, settings: &Settings) -> Result<(), Failure> {
    let o = &args.output;
    let run = settings.quadrotor_run();
    let mut tape = match o.record_target() {
        Some(target) => {
            Some(SimTape::<QuadrotorWorld>::start(&target, settings.period_ns(), &settings.to_toml()).map_err(|e| Failure::Usage(e.to_string()))?)
        }
        None => None,
    };
    let mut csv = match &o.csv {
        Some(path) => {
            let file = File::create(path).map_err(|e| Failure::Usage(format!("cannot create {}: {e}", path.display())))?;
            Some(FlightCsv::new(BufWriter::new(file)).map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))?)
        }
        None => None,
    };
    let on_sample = |sample: &QuadSample| csv.as_mut().map_or(Ok(()), |w| w.write(sample));
    let simulated = match tape.as_mut() {
        Some(tape) => simulate_quadrotor_observed(&run, on_sample, tape),
        None => simulate_quadrotor(&run, on_sample),
    }
    .map_err(|e| Failure::Usage(e.to_string()))?;
    if let Some(csv) = csv {
        csv.finish().map_err(|e| Failure::Run(format!("writing CSV: {e}")))?;
    }
    let (exit_cause, exit_reason) = match (&simulated.aborted, &simulated.summary.crashed) {
        (Some(reason), _) => (ExitCause::Aborted, reason.clone()),
        (None, Some(crash)) => (ExitCause::Crashed, crash.reason()),
        (None, None) => (ExitCause::Completed, "completed".to_owned()),
    };
    if let Some(tape) = tape {
        tape.finish(&exit_reason).map_err(|e| Failure::Run(e.to_string()))?;
    }
    let summary = &simulated.summary;
    write_json(o.json.as_ref(), &FlightReport { world: "quadrotor", exit_cause, exit_reason: exit_reason.clone(), summary })?;
    if !o.quiet {
        print!("{}", format_flight(summary));
    }
    match exit_cause {
        ExitCause::Completed => Ok(()),
        cause => Err(Failure::Ended(cause, format!("sim: {exit_reason}"))),
    }
}

/// The terminal summary of a judged quadrotor run.
pub fn format_flight(s: &QuadrotorSummary) -> String {
    let p = &s.position;
    let mut out = format!(
        "quadrotor {} with {} at {} Hz, {} samples\n  position error [m]: rmse {:.4}, max {:.4}, settled max {:.4}, max |z error| {:.4}\n",
        s.maneuver.name(),
        s.law.name(),
        s.rate_hz,
        s.samples,
        p.rmse,
        p.max,
        p.settled_max,
        p.max_altitude
    );
    out += &format!(
        "  max |roll| {:.4} rad, max |pitch| {:.4} rad; effort {:.4e} N²·m²·s; rotor commands' spread when settled {:.1?} rad/s\n",
        s.max_tilt[0], s.max_tilt[1], s.effort, s.command_spread
    );
    if let Some(a) = &s.attitude {
        out += &format!("  λ1 against j9: max |λ1| {:.4?} rad, samples outside {:?}\n", a.max_lambda1, a.outside_j9);
    }
    out += &format!(
        "  rotors at a limit {:?} samples; replaced {}, rejected {}\n  reported: max |λ1| {:.4?} rad, mixer gave way {:?} (roll/pitch, yaw, collective)\n",
        s.saturation.samples, s.replaced, s.rejected, s.reported_max_lambda1, s.reported_mixer
    );
    let e = &s.reported_estimate_error;
    let list = |v: &[f64; 3]| v.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>().join(", ");
    out += &format!(
        "  reported: flew on the {} attitude; its error against the truth, rmse [{}] rad, max [{}] rad (roll, pitch, yaw)\n",
        s.attitude_source.name(),
        list(&e.rmse),
        list(&e.max)
    );
    out += &format!(
        "  final position ({:.4}, {:.4}, {:.4}) m\n  verdict: {} ({})\n",
        s.final_position[0],
        s.final_position[1],
        s.final_position[2],
        if s.tracking_pass { "PASS" } else { "FAIL" },
        s.tracking_verdict
    );
    out + &flight_fault_lines(s)
}

/// One line per scheduled fault: the position error and attitude during its window and after.
fn flight_fault_lines(s: &QuadrotorSummary) -> String {
    let list = |v: &[f64; 3]| v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(", ");
    let mut out = String::new();
    for (i, j) in s.faults.iter().enumerate() {
        let back: Vec<String> = j.back_within_tolerance_s.iter().map(|b| b.map_or("never".to_string(), |t| format!("{t:.3} s"))).collect();
        out += &format!(
            "  fault {i} ({}): during max position error [{}] m, max |angle| [{}] rad, {} torques replaced, {} answers rejected; after max position error [{}] m; back within the tolerance after [{}]{}{}\n",
            super::live_fault::spec_text(&j.fault),
            list(&j.during.max_position_error),
            list(&j.during.max_abs_angle),
            j.during.torques_replaced,
            j.during.answers_rejected,
            list(&j.after.max_position_error),
            back.join(", "),
            if j.diverged_in_window { "; DIVERGED in the window" } else { "" },
            if j.aborted_in_window { "; ABORTED in the window" } else { "" },
        );
    }
    out
}

/// The quadrotor flown open loop over the command file.
fn open_loop(args: &SimArgs, settings: &Settings, motors: &Path) -> Result<(), Failure> {
    let o = &args.output;
    if o.json.is_some() || o.record.is_some() || o.hdr_log.is_some() || o.miss_log.is_some() {
        return Err(Failure::Usage("an open-loop quadrotor run writes --csv only (no --json, --record, --hdr-log or --miss-log)".into()));
    }
    let config = settings.quadrotor.unwrap_or_default();
    let (rate_hz, intervals) = (settings.config.rate_hz, settings.config.intervals());
    let mut quad = Quadrotor::new(&config, rate_hz).map_err(|e| Failure::Usage(e.to_string()))?;
    let commands = read_motors(motors, intervals, 1.0 / rate_hz).map_err(Failure::Usage)?;
    let mut csv = match &o.csv {
        Some(path) => {
            let file = File::create(path).map_err(|e| Failure::Usage(format!("cannot create {}: {e}", path.display())))?;
            Some(QuadrotorCsv::new(BufWriter::new(file), config.imu).map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))?)
        }
        None => None,
    };
    let mut last = None;
    for k in 0..=intervals {
        let command = commands.get(k as usize);
        let row = quad.row(command);
        if let Some(csv) = csv.as_mut() {
            csv.write(&row).map_err(|e| Failure::Run(format!("writing CSV: {e}")))?;
        }
        if let Some(command) = command {
            quad.step(command);
        }
        last = Some(row);
    }
    if let Some(csv) = csv {
        csv.finish().map_err(|e| Failure::Run(format!("writing CSV: {e}")))?;
    }
    if let (Some(row), false) = (last, o.quiet) {
        let layout = if config.layout == Layout::Plus { "'+'" } else { "'x'" };
        let s = &row.state;
        let mut out = std::io::stdout().lock();
        let _ = writeln!(
            out,
            "quadrotor open loop ({layout} layout, τ_m {} s, {rate_hz} Hz, {intervals} intervals): at t = {} s position ({:.6}, {:.6}, {:.6}) m, \
             roll/pitch/yaw ({:.6}, {:.6}, {:.6}) rad, rotors ({:.3}, {:.3}, {:.3}, {:.3}) rad/s",
            config.tau_m,
            row.t,
            s[POS],
            s[POS + 1],
            s[POS + 2],
            row.euler[0],
            row.euler[1],
            row.euler[2],
            s[ROTOR],
            s[ROTOR + 1],
            s[ROTOR + 2],
            s[ROTOR + 3]
        );
    }
    Ok(())
}
