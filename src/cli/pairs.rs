//! `bench --pairs`: N plant/controller pairs at once on this host, each a real-time `run` at
//! 1 kHz on its own prefix, and what each costs as N grows.

use super::bench_args::BenchArgs;
use super::commands::read_report;
use super::Failure;
use attitude_bridge::attribution::{ClassCounts, MissClass};
use attitude_rt::processes::{ControllerReport, PlantReport};
use std::fmt::Write;
use std::process::{Command, Stdio};

/// What N pairs measured together.
struct PairsRow {
    pairs: usize,
    cycles: u64,
    cpu_per_pair: f64,
    round_trip_p50_us: f64,
    round_trip_tail_us: [f64; 3],
    wake_p50_us: f64,
    wake_p9999_us: f64,
    misses: u64,
    classes: ClassCounts,
}

/// The middle value (the upper one of an even count; 0 for none).
pub(super) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// Runs `n` pairs for `seconds` at once and reads back their reports.
fn run_pairs(n: usize, seconds: f64) -> Result<PairsRow, Failure> {
    let exe = std::env::current_exe().map_err(|e| Failure::Run(e.to_string()))?;
    let dir = std::env::temp_dir().join(format!("attitude-rt-pairs-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Failure::Run(e.to_string()))?;
    let files = |i: usize| (dir.join(format!("plant-{i}.json")), dir.join(format!("controller-{i}.json")));
    // Event waits and no spin margin: N loops that sleep between samples, never N spinning FIFO
    // threads on one CPU.
    let children: Vec<_> = (0..n)
        .map(|i| {
            let (plant, controller) = files(i);
            Command::new(&exe)
                .args(["run", "--mode", "realtime", "--rate", "1000", "--duration", &seconds.to_string()])
                .args(["--wait", "event", "--spin-margin-us", "0", "--quiet"])
                .args(["--prefix", &format!("attitude-rt-pairs/{}/{n}-{i}", std::process::id())])
                .arg("--json")
                .arg(&plant)
                .arg("--controller-json")
                .arg(&controller)
                .stdout(Stdio::null())
                .spawn()
                .map_err(|e| Failure::Run(format!("cannot start pair {i}: {e}")))
        })
        .collect::<Result<_, _>>()?;
    for mut child in children {
        child.wait().map_err(|e| Failure::Run(e.to_string()))?;
    }
    let mut row = PairsRow {
        pairs: n,
        cycles: 0,
        cpu_per_pair: 0.0,
        round_trip_p50_us: 0.0,
        round_trip_tail_us: [0.0; 3],
        wake_p50_us: 0.0,
        wake_p9999_us: 0.0,
        misses: 0,
        classes: ClassCounts::default(),
    };
    let (mut rt_p50, mut wake_p50) = (Vec::new(), Vec::new());
    for i in 0..n {
        let (plant_json, controller_json) = files(i);
        let plant: PlantReport = read_report(&plant_json, &format!("pair {i}'s plant"))?;
        let controller: ControllerReport = read_report(&controller_json, &format!("pair {i}'s controller"))?;
        let us = |ns: u64| ns as f64 / 1000.0;
        let find = |name: &str| plant.latency.iter().find(|l| l.name == name).cloned();
        if let Some(rt) = find("round_trip") {
            rt_p50.push(us(rt.stats.p50_ns));
            for (tail, ns) in row.round_trip_tail_us.iter_mut().zip([rt.stats.p99_ns, rt.stats.p99_9_ns, rt.stats.p99_99_ns]) {
                *tail = tail.max(us(ns));
            }
        }
        if let Some(wake) = find("wake_up_error") {
            wake_p50.push(us(wake.stats.p50_ns));
            row.wake_p9999_us = row.wake_p9999_us.max(us(wake.stats.p99_99_ns));
        }
        row.cycles += plant.transport.published;
        row.cpu_per_pair += (plant.transport.cpu_percent + controller.counts.cpu_percent) / n as f64;
        row.misses += plant.verdict.misses + controller.verdict.misses;
        row.classes.add_all(&plant.verdict.classes);
        row.classes.add_all(&controller.verdict.classes);
    }
    row.round_trip_p50_us = median(rt_p50);
    row.wake_p50_us = median(wake_p50);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(row)
}

/// Misses by class as `own / preempted / machine stall / peer late`.
pub(super) fn classes(c: &ClassCounts) -> String {
    format!("{} / {} / {} / {}", c[MissClass::OwnOverrun], c[MissClass::Preempted], c[MissClass::MachineStall], c[MissClass::PeerLate])
}

/// The scaling table for each count in `args.pairs`.
pub fn pairs(args: &BenchArgs) -> Result<String, Failure> {
    if args.pairs.contains(&0) || args.pairs_seconds.is_nan() || args.pairs_seconds <= 0.0 {
        return Err(Failure::Usage("--pairs counts and --pairs-seconds must be positive".into()));
    }
    let mut s = format!(
        "N plant/controller pairs at once, each `run --mode realtime --rate 1000 --wait event --spin-margin-us 0` for {} s on its own prefix \
         (auto placement: every plant on one CPU, every controller on the other, SCHED_FIFO 80).\n\n\
         | pairs | cycles | CPU per pair % | round trip p50 µs (median pair) | p99 / p99.9 / p99.99 µs (worst pair) | wake-up p50 / p99.99 µs | misses | own / preempted / machine stall / peer late |\n\
         |---|---|---|---|---|---|---|---|\n",
        args.pairs_seconds
    );
    for &n in &args.pairs {
        eprintln!("bench: {n} pairs");
        let r = run_pairs(n, args.pairs_seconds)?;
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.2} | {:.1} / {:.1} / {:.1} | {:.2} / {:.1} | {} | {} |",
            r.pairs,
            r.cycles,
            r.cpu_per_pair,
            r.round_trip_p50_us,
            r.round_trip_tail_us[0],
            r.round_trip_tail_us[1],
            r.round_trip_tail_us[2],
            r.wake_p50_us,
            r.wake_p9999_us,
            r.misses,
            classes(&r.classes)
        );
    }
    Ok(s)
}
