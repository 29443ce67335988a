//! `bench --recording-cost N`: what recording costs the real-time loop. N pairs of the README's
//! real-time run, recording off and on back to back, the order alternating pair by pair (off
//! then on, on then off, …) so that a drift of the machine falls on both sides alike; the round
//! trips of each side pooled into one histogram, and the writer's CPU and the file's size.

use super::bench::{realtime_run, RealtimeRun};
use super::bench_args::BenchArgs;
use super::pairs::{classes, median};
use super::Failure;
use attitude_bridge::attribution::ClassCounts;
use attitude_bridge::latency::LatencyHistogram;
use attitude_rt::recording::Compression;
use attitude_wire::statistics::LatencyStats;
use std::fmt::Write;

/// Cycles of a 10-minute run at 1 kHz.
const TEN_MINUTES_AT_1KHZ: f64 = 600_000.0;

/// One compression's pairs, pooled.
struct Cost {
    compression: Compression,
    off: LatencyHistogram,
    on: LatencyHistogram,
    /// Per pair: on / off at p50 and at p99.
    ratios: Vec<[f64; 2]>,
    /// The writer threads' CPU (both processes) over the recorded runs' wall time [%].
    writer_cpu_percent: f64,
    /// The merged files' bytes over the recorded runs' cycles.
    bytes_per_cycle: f64,
    /// Records dropped, all recorded runs.
    dropped: u64,
    /// Deadline misses by class, both processes: off and on, the plant's and the controller's.
    misses: [[ClassCounts; 2]; 2],
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
}

fn ratio(on: u64, off: u64) -> f64 {
    on as f64 / off.max(1) as f64
}

/// Adds the run's misses by class, the plant's and the controller's.
fn add_misses(to: &mut [ClassCounts; 2], run: &RealtimeRun) {
    to[0].add_all(&run.plant.verdict.classes);
    to[1].add_all(&run.controller.verdict.classes);
}

/// `pairs` pairs at `duration` seconds a run, recording with `compression`.
fn measure(pairs: usize, duration: f64, compression: Compression) -> Result<Cost, Failure> {
    let mut cost = Cost {
        compression,
        off: LatencyHistogram::new("round_trip"),
        on: LatencyHistogram::new("round_trip"),
        ratios: Vec::with_capacity(pairs),
        writer_cpu_percent: 0.0,
        bytes_per_cycle: 0.0,
        dropped: 0,
        misses: Default::default(),
    };
    let (mut writer_cpu_s, mut wall_s, mut bytes, mut cycles) = (0.0, 0.0, 0u64, 0u64);
    for pair in 0..pairs {
        eprintln!("bench: recording's cost, {}, pair {} of {pairs}", compression.name(), pair + 1);
        let on_first = pair % 2 == 1;
        let first = realtime_run(duration, on_first.then_some(compression))?;
        let second = realtime_run(duration, (!on_first).then_some(compression))?;
        let (off, on) = if on_first { (second, first) } else { (first, second) };
        let (a, b) = (off.round_trip.stats(), on.round_trip.stats());
        cost.ratios.push([ratio(b.p50_ns, a.p50_ns), ratio(b.p99_ns, a.p99_ns)]);
        cost.off.add(&off.round_trip);
        cost.on.add(&on.round_trip);
        writer_cpu_s += on.recordings().map(|r| r.writer_cpu_s).sum::<f64>();
        cost.dropped += on.recordings().map(|r| r.dropped).sum::<u64>();
        wall_s += on.plant.transport.wall_time_s;
        bytes += on.file_bytes;
        cycles += on.plant.transport.published;
        add_misses(&mut cost.misses[0], &off);
        add_misses(&mut cost.misses[1], &on);
    }
    cost.writer_cpu_percent = 100.0 * writer_cpu_s / wall_s.max(1e-9);
    cost.bytes_per_cycle = bytes as f64 / cycles.max(1) as f64;
    Ok(cost)
}

fn row(label: &str, s: &LatencyStats) -> String {
    let [p50, p90, p99, p99_9, p99_99, max] = s.percentiles_us();
    format!("| {label} | {} | {p50:.2} | {p90:.2} | {p99:.2} | {p99_9:.2} | {p99_99:.2} | {max:.2} |\n", s.count)
}

/// The table of every compression in `args.cost_compressions`.
pub fn recording_cost(args: &BenchArgs) -> Result<String, Failure> {
    let duration = args.realtime_duration;
    if duration.is_nan() || duration <= 0.0 {
        return Err(Failure::Usage("--recording-cost needs a positive --realtime-duration".into()));
    }
    let pairs = args.recording_cost;
    let mut s = format!(
        "Recording's cost: {pairs} pairs of the README's real-time run (`run --mode realtime --rate 1000`, {duration} s each), \
         recording off and on back to back, the order alternating pair by pair; the plant's round trips pooled per side.\n"
    );
    let mut costs = Vec::new();
    for &compression in &args.cost_compressions {
        let cost = measure(pairs, duration, compression)?;
        let (off, on) = (cost.off.stats(), cost.on.stats());
        let _ = write!(
            s,
            "\n**{}**\n\n| round trip | values | p50 µs | p90 µs | p99 µs | p99.9 µs | p99.99 µs | max µs |\n|---|---|---|---|---|---|---|---|\n",
            cost.compression.name()
        );
        s.push_str(&row("off", &off));
        s.push_str(&row("on", &on));
        let pooled = on.percentiles_ns().iter().zip(off.percentiles_ns()).map(|(&b, a)| format!("{:.3}×", ratio(b, a))).collect::<Vec<_>>();
        let _ = writeln!(s, "| on / off | | {} |", pooled.join(" | "));
        let (p50s, p99s): (Vec<f64>, Vec<f64>) = cost.ratios.iter().map(|r| (r[0], r[1])).unzip();
        let ((p50_lo, p50_hi), (p99_lo, p99_hi)) = (range(p50s.iter().copied()), range(p99s.iter().copied()));
        let _ = writeln!(
            s,
            "\nPair by pair, on / off: p50 median {:.3}× ({p50_lo:.3}–{p50_hi:.3}), p99 median {:.3}× ({p99_lo:.3}–{p99_hi:.3}).\n\n\
             | misses (own / preempted / machine stall / peer late) | plant | controller |\n|---|---|---|\n\
             | off | {} | {} |\n| on | {} | {} |",
            median(p50s),
            median(p99s),
            classes(&cost.misses[0][0]),
            classes(&cost.misses[0][1]),
            classes(&cost.misses[1][0]),
            classes(&cost.misses[1][1]),
        );
        costs.push(cost);
    }
    s.push_str("\n| compression | writer CPU, both processes (% of a core) | merged file, bytes per cycle | 10 min at 1 kHz (bytes per cycle × 600 000) | records dropped |\n|---|---|---|---|---|\n");
    for c in &costs {
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.0} | {:.0} MB | {} |",
            c.compression.name(),
            c.writer_cpu_percent,
            c.bytes_per_cycle,
            c.bytes_per_cycle * TEN_MINUTES_AT_1KHZ / 1e6,
            c.dropped
        );
    }
    Ok(s)
}
