//! `sim --world quadrotor --motors CMDS.csv`: the full quadrotor flown open loop on recorded
//! rotor speed commands, its log written as `docs/quadrotor.md` gives it, for system
//! identification and for checking against other simulators.

use super::args::SimArgs;
use super::Failure;
use attitude_plant::quadrotor::{Layout, Quadrotor, POS, ROTOR};
use attitude_rt::sample_csv::QuadrotorCsv;
use attitude_rt::settings::Settings;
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

/// `sim --world quadrotor`: open loop over the command file.
pub fn quadrotor_sim(args: &SimArgs, settings: &Settings) -> Result<(), Failure> {
    let Some(motors) = &args.motors else {
        return Err(Failure::Usage("the quadrotor world flies open loop until its flight stack lands: give --motors CMDS.csv".into()));
    };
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
