//! `bench`: runs every transport in both placements, side by side, and prints one table.

use super::bench_args::{BenchArgs, BenchEchoArgs, PlacementArg};
use super::commands::read_report;
use super::Failure;
use attitude_bridge::clock::monotonic_ns;
use attitude_bridge::latency::{LatencyHistogram, LatencySummary};
use attitude_bridge::rt::{self, available_cpus, RtRequest};
use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::simulate;
use attitude_closed_loop::{Answer, ControllerSide, Delivery, PaperWorld, PlantSide, Progress};
use attitude_rt::exit::ReportedRun;
use attitude_rt::processes::{ControllerReport, PlantReport, ProcessRun, RecordingReport, RoundTripBreakdown};
use attitude_rt::quadrotor_codec::FlightRun;
use attitude_rt::recording::Compression;
use attitude_rt::transport_bench::{self, Measured, Transport, TRANSPORTS};
use serde::Serialize;
use std::fmt::Write;
use std::io::BufRead;
use std::process::{Command, Stdio};

/// One measured row.
#[derive(Serialize)]
struct Row {
    transport: Transport,
    pinned: bool,
    paced: bool,
    measured: Measured,
    echo_cpu_percent: f64,
}

/// The lockstep closed-loop comparison: rounds of the in-process loop and the two processes
/// one after the other, and their medians.
#[derive(Serialize)]
struct Lockstep {
    in_process_steps_per_s: f64,
    iceoryx2_steps_per_s: f64,
    /// The median of the rounds' ratios (two processes / in-process).
    ratio: f64,
    rounds: Vec<LockstepRound>,
}

/// One round of the lockstep comparison, its two loops run back to back.
#[derive(Serialize)]
struct LockstepRound {
    in_process_steps_per_s: f64,
    iceoryx2_steps_per_s: f64,
}

impl LockstepRound {
    fn ratio(&self) -> f64 {
        self.iceoryx2_steps_per_s / self.in_process_steps_per_s.max(1e-9)
    }
}

impl Lockstep {
    /// The smallest and the largest of the rounds' ratios.
    fn ratio_range(&self) -> (f64, f64) {
        let ratios = self.rounds.iter().map(LockstepRound::ratio);
        (ratios.clone().fold(f64::INFINITY, f64::min), ratios.fold(0.0, f64::max))
    }
}

/// Our full real-time loop, measured in the same run as the floors, and the control step
/// timed in this process beside it.
#[derive(Serialize)]
struct FullLoop {
    duration_s: f64,
    round_trip: LatencySummary,
    compute: LatencySummary,
    breakdown: RoundTripBreakdown,
    in_process_step: LatencySummary,
    recorded: RecordedLoop,
    quadrotor: QuadrotorLoop,
}

/// The quadrotor's real-time loop (`run --world quadrotor --scenario hover`), run after the
/// paper's with the same pacing: its round trip and its flight-stack step.
#[derive(Serialize)]
struct QuadrotorLoop {
    round_trip: LatencySummary,
    compute: LatencySummary,
}

/// The same real-time run again with `--record`: what recording costs the loop.
#[derive(Serialize)]
struct RecordedLoop {
    round_trip: LatencySummary,
    compute: LatencySummary,
    /// Records dropped because the writer's ring was full, both processes.
    dropped: u64,
    /// The merged file's size [bytes].
    file_bytes: u64,
}

#[derive(Serialize)]
struct Report {
    machine: String,
    round_trips: u64,
    rows: Vec<Row>,
    lockstep: Option<Lockstep>,
    full_loop: Option<FullLoop>,
}

/// `bench-echo`: answers the round trips of one transport, then prints its CPU use.
pub fn echo(args: &BenchEchoArgs) -> Result<(), Failure> {
    let transport = args.transport;
    // Sleeping waits wake on time only with a fine timer slack; both sides set it.
    rt::apply(&RtRequest { cpu: args.cpu, timer_slack_ns: Some(1), ..RtRequest::default() });
    let (cpu_ns, wall_ns) =
        transport_bench::echo(transport, &args.domain, &args.endpoint, args.round_trips).map_err(|e| Failure::Run(format!("bench echo: {e}")))?;
    println!("cpu_ns {cpu_ns} wall_ns {wall_ns}");
    Ok(())
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| t.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into());
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    format!("{} CPUs ({cpu}), Linux {}", available_cpus().len(), kernel.trim())
}

fn run_one(transport: Transport, pinned: bool, cpus: &[usize], args: &BenchArgs, tag: &str) -> Result<Row, Failure> {
    let dir = std::env::temp_dir().join(format!("attitude-rt-bench-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Failure::Run(e.to_string()))?;
    let endpoint = if transport.iceoryx2() { format!("attitude-rt-bench/{}/{tag}", std::process::id()) } else { dir.to_string_lossy().into_owned() };
    let round_trips = if transport.paced() { (args.round_trips / 10).max(1) } else { args.round_trips };
    let warm_up = if transport.paced() { (args.warm_up / 10).max(1) } else { args.warm_up };
    let exe = std::env::current_exe().map_err(|e| Failure::Run(e.to_string()))?;
    let mut command = Command::new(exe);
    command
        .args(["bench-echo", "--transport", transport.name(), "--endpoint", &endpoint])
        .args(["--round-trips", &(round_trips + warm_up).to_string()])
        .stdout(Stdio::piped());
    if pinned {
        command.args(["--cpu", &cpus[cpus.len() - 1].to_string()]);
    }
    let mut child = None;
    let measured = transport_bench::measure(transport, "", &endpoint, round_trips, warm_up, || {
        child = Some(command.spawn()?);
        Ok(())
    });
    let child = child.ok_or_else(|| Failure::Run(format!("{}: echo process not started", transport.name())))?;
    let output = child.wait_with_output().map_err(|e| Failure::Run(e.to_string()))?;
    let _ = std::fs::remove_dir_all(&dir);
    let measured = measured.map_err(|e| Failure::Run(format!("{}: {e}", transport.name())))?;
    let echo_cpu_percent = output
        .stdout
        .lines()
        .map_while(Result::ok)
        .find_map(|l| {
            let v: Vec<u64> = l.split_whitespace().filter_map(|w| w.parse().ok()).collect();
            (v.len() == 2).then(|| 100.0 * v[0] as f64 / v[1].max(1) as f64)
        })
        .ok_or_else(|| Failure::Run(format!("{}: echo process failed ({})", transport.name(), output.status)))?;
    Ok(Row { transport, pinned, paced: transport.paced(), measured, echo_cpu_percent })
}

/// `rounds` rounds of the lockstep closed loop over `duration` simulated seconds, each the
/// loop in this process and then `run` in two processes: this host's cross-core cost changes
/// from minute to minute (docs/benchmarks.md), so one pair of runs can land in either mode.
fn lockstep(duration: f64, rounds: usize) -> Result<Lockstep, Failure> {
    let rounds = (0..rounds.max(1)).map(|_| lockstep_round(duration)).collect::<Result<Vec<_>, _>>()?;
    let of = |f: fn(&LockstepRound) -> f64| super::pairs::median(rounds.iter().map(f).collect());
    Ok(Lockstep {
        in_process_steps_per_s: of(|r| r.in_process_steps_per_s),
        iceoryx2_steps_per_s: of(|r| r.iceoryx2_steps_per_s),
        ratio: of(LockstepRound::ratio),
        rounds,
    })
}

/// One round of [`lockstep`].
fn lockstep_round(duration: f64) -> Result<LockstepRound, Failure> {
    let config = SimConfig { duration, ..SimConfig::default() };
    let started = std::time::Instant::now();
    simulate(&config, |_| Ok(())).map_err(|e| Failure::Run(e.to_string()))?;
    let in_process_steps_per_s = config.intervals() as f64 / started.elapsed().as_secs_f64();
    let json = std::env::temp_dir().join(format!("attitude-rt-bench-lockstep-{}.json", std::process::id()));
    let exe = std::env::current_exe().map_err(|e| Failure::Run(e.to_string()))?;
    let status = Command::new(exe)
        .args(["run", "--duration", &duration.to_string(), "--json"])
        .arg(&json)
        .stdout(Stdio::null())
        .status()
        .map_err(|e| Failure::Run(e.to_string()))?;
    let report: Result<PlantReport, Failure> = read_report(&json, &format!("the lockstep run ({status})"));
    let _ = std::fs::remove_file(&json);
    Ok(LockstepRound { in_process_steps_per_s, iceoryx2_steps_per_s: report?.transport.steps_per_s })
}

/// `run --mode realtime` at 1 kHz with its defaults (the README's real-time run) for
/// `duration` seconds, then the same closed loop in this process with each control step timed
/// as the controller process times it (two clock readings around `answer`).
fn full_loop(duration: f64) -> Result<FullLoop, Failure> {
    let RealtimeRun { plant, controller, .. } = realtime_run(duration, None)?;
    let summary = |latency: &[LatencySummary], name: &str| {
        latency.iter().find(|l| l.name == name).cloned().ok_or_else(|| Failure::Run(format!("the real-time run: no {name} histogram")))
    };
    let breakdown = RoundTripBreakdown::of(&plant, &controller).ok_or_else(|| Failure::Run("the real-time run: no round-trip breakdown".into()))?;
    let recorded = realtime_run(duration, Some(Compression::default()))?;
    let quadrotor: RealtimeRun<FlightRun> = realtime_run_of(&["--world", "quadrotor", "--scenario", "hover"], duration, None)?;
    Ok(FullLoop {
        duration_s: duration,
        round_trip: summary(&plant.latency, "round_trip")?,
        compute: summary(&controller.latency, "compute")?,
        breakdown,
        in_process_step: in_process_step(duration)?,
        recorded: RecordedLoop {
            round_trip: summary(&recorded.plant.latency, "round_trip")?,
            compute: summary(&recorded.controller.latency, "compute")?,
            dropped: recorded.recordings().map(|r| r.dropped).sum(),
            file_bytes: recorded.file_bytes,
        },
        quadrotor: QuadrotorLoop {
            round_trip: summary(&quadrotor.plant.latency, "round_trip")?,
            compute: summary(&quadrotor.controller.latency, "compute")?,
        },
    })
}

/// What one real-time run of the README left, in a world whose plant reports an `R`.
pub(super) struct RealtimeRun<R = ReportedRun> {
    /// The plant's report.
    pub plant: PlantReport<R>,
    /// The controller's report.
    pub controller: ControllerReport,
    /// The merged recording's size (0 without one) [bytes].
    pub file_bytes: u64,
    /// The plant's round-trip histogram, read back from its interval log.
    pub round_trip: LatencyHistogram,
}

impl<R> RealtimeRun<R> {
    /// The two processes' recording reports (none without `--record`).
    pub fn recordings(&self) -> impl Iterator<Item = &RecordingReport> {
        [self.plant.recording.as_ref(), self.controller.recording.as_ref()].into_iter().flatten()
    }
}

/// The README's real-time run for `duration` seconds, recorded with `record`'s compression or
/// not.
pub(super) fn realtime_run(duration: f64, record: Option<Compression>) -> Result<RealtimeRun, Failure> {
    realtime_run_of(&[], duration, record)
}

/// [`realtime_run`] with the `world` options (none: the paper's world).
fn realtime_run_of<R: ProcessRun>(world: &[&str], duration: f64, record: Option<Compression>) -> Result<RealtimeRun<R>, Failure> {
    let dir = std::env::temp_dir().join(format!("attitude-rt-bench-full-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Failure::Run(e.to_string()))?;
    let (plant_json, controller_json, file, hdr) =
        (dir.join("plant.json"), dir.join("controller.json"), dir.join("run.mcap"), dir.join("plant.hlog"));
    let exe = std::env::current_exe().map_err(|e| Failure::Run(e.to_string()))?;
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--mode", "realtime", "--rate", "1000", "--duration", &duration.to_string(), "--quiet"])
        .args(world)
        .arg("--json")
        .arg(&plant_json)
        .arg("--controller-json")
        .arg(&controller_json)
        .arg("--hdr-log")
        .arg(&hdr)
        .stdout(Stdio::null());
    if let Some(compression) = record {
        cmd.arg("--record").arg(&file).args(["--record-compression", compression.name()]);
    }
    let status = cmd.status().map_err(|e| Failure::Run(e.to_string()))?;
    let who = format!("the real-time run ({status})");
    let plant: Result<PlantReport<R>, Failure> = read_report(&plant_json, &who);
    let controller: Result<ControllerReport, Failure> = read_report(&controller_json, &who);
    let round_trip = std::fs::read(&hdr).and_then(|log| LatencyHistogram::from_interval_log(&log, "round_trip"));
    let file_bytes = std::fs::metadata(&file).map_or(0, |m| m.len());
    let _ = std::fs::remove_dir_all(&dir);
    let round_trip = round_trip.map_err(|e| Failure::Run(format!("{who}: its histogram log: {e}")))?;
    Ok(RealtimeRun { plant: plant?, controller: controller?, file_bytes, round_trip })
}

/// The control step of the default closed loop timed in this process, step by step.
fn in_process_step(duration: f64) -> Result<LatencySummary, Failure> {
    let config = SimConfig { duration, ..SimConfig::default() };
    let mut plant = PlantSide::<PaperWorld>::new(&config).map_err(|e| Failure::Run(e.to_string()))?;
    let mut controller = ControllerSide::new(&config.controller_config(), plant.period()).map_err(|e| Failure::Run(e.to_string()))?;
    let mut histogram = LatencyHistogram::new("in_process_step");
    loop {
        let measurement = plant.measurement();
        let start = monotonic_ns();
        let answer = controller.answer(&measurement.input());
        histogram.record(monotonic_ns() - start);
        let Answer::Command(output) = answer else { break };
        match plant.step(Delivery::Command(output.torque), &[(measurement.k, output.axes)], |_| {}) {
            Ok(stepped) if stepped.progress == Progress::Continue => {}
            _ => break,
        }
    }
    Ok(histogram.summary())
}

fn table(report: &Report) -> String {
    let mut s = format!(
        "Round trip, state sample ({} B) out and torque sample ({} B) back, {} timed round trips \
         (paced ones: a tenth, at 1 kHz); {}.\n\n\
         | transport | placement | p50 µs | p90 µs | p99 µs | p99.9 µs | p99.99 µs | max µs | round trips/s | CPU measuring % | CPU echo % | p50 / iceoryx2-poll | p99.9 / iceoryx2-poll |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        size_of::<attitude_wire::samples::StateSample>(),
        size_of::<attitude_wire::samples::TorqueSample>(),
        report.round_trips,
        report.machine
    );
    for row in &report.rows {
        let base = report.rows.iter().find(|r| r.transport == Transport::Iceoryx2Poll && r.pinned == row.pinned).map(|r| &r.measured.round_trip);
        let l = &row.measured.round_trip;
        let ratio = |a: u64, b: Option<u64>| b.map_or("–".to_string(), |b| format!("{:.1}×", a as f64 / b.max(1) as f64));
        let _ = writeln!(
            s,
            "| {}{} | {} | {} | {:.0} | {:.0} | {:.0} | {} | {} |",
            row.transport.name(),
            if row.paced { " (paced)" } else { "" },
            if row.pinned { "pinned" } else { "unpinned" },
            l.stats.percentiles_us().map(|v| format!("{v:.2}")).join(" | "),
            row.measured.round_trips_per_s,
            row.measured.cpu_percent,
            row.echo_cpu_percent,
            ratio(l.stats.p50_ns, base.map(|b| b.stats.p50_ns)),
            ratio(l.stats.p99_9_ns, base.map(|b| b.stats.p99_9_ns)),
        );
    }
    for pinned in [false, true] {
        let find = |t: Transport| report.rows.iter().find(|r| r.transport == t && r.pinned == pinned);
        if let (Some(ours), Some(bare)) = (find(Transport::Iceoryx2Poll), find(Transport::Iceoryx2Bare)) {
            let (o, b) = (&ours.measured.round_trip, &bare.measured.round_trip);
            let ratio = |a: u64, b: u64| a as f64 / b.max(1) as f64;
            let _ = writeln!(
                s,
                "\nOur endpoint (iceoryx2-poll) over bare iceoryx2, {}: p50 {:.2}×, p99 {:.2}×, p99.9 {:.2}×, p99.99 {:.2}×.",
                if pinned { "pinned" } else { "unpinned" },
                ratio(o.stats.p50_ns, b.stats.p50_ns),
                ratio(o.stats.p99_ns, b.stats.p99_ns),
                ratio(o.stats.p99_9_ns, b.stats.p99_9_ns),
                ratio(o.stats.p99_99_ns, b.stats.p99_99_ns),
            );
        }
    }
    if let Some(l) = &report.lockstep {
        let (lowest, highest) = l.ratio_range();
        let _ = writeln!(
            s,
            "\nLockstep closed loop (plant + PBNTSMC, chirp_b, 1 kHz), medians of {} rounds: in-process {:.0} steps/s, two processes over iceoryx2 (poll, auto placement) {:.0} steps/s ({:.2}× in-process; rounds {:.2}–{:.2}×).",
            l.rounds.len(),
            l.in_process_steps_per_s,
            l.iceoryx2_steps_per_s,
            l.ratio,
            lowest,
            highest
        );
        if let Some(bare) = report.rows.iter().find(|r| r.transport == Transport::Iceoryx2Bare && r.pinned) {
            // A lockstep step over two processes holds one round trip at least: with no work at
            // all it could not run faster than one bare round trip per step.
            let p50_ns = bare.measured.round_trip.stats.p50_ns.max(1);
            let _ = writeln!(
                s,
                "The bare pinned round trip of this run (p50 {:.2} µs) alone caps two processes at {:.2}× in-process.",
                p50_ns as f64 / 1000.0,
                1e9 / p50_ns as f64 / l.in_process_steps_per_s.max(1e-9)
            );
        }
    }
    if let Some(full) = &report.full_loop {
        s.push_str(&full_loop_table(report, full));
    }
    s
}

/// What a row of the full-loop table is set against: a p50 of the loop's, with its label.
enum Ratio {
    /// Nothing: the row is the loop's own.
    None,
    /// This row's p50 over the given one.
    Over(u64, &'static str),
    /// The given p50 over this row's.
    Under(u64, &'static str),
}

/// The paced round trip of our full loop against the paced and the back-to-back floors of the
/// same run, its breakdown, and its step against the step alone.
fn full_loop_table(report: &Report, full: &FullLoop) -> String {
    let placed = |t: Transport, pinned: bool| report.rows.iter().find(|r| r.transport == t && r.pinned == pinned).map(|r| &r.measured.round_trip);
    let find = |t: Transport| placed(t, false);
    let mut s = format!(
        "\nFull real-time loop (`run --mode realtime --rate 1000`, its defaults, {} s), beside the floors of this run (unpinned rows, and the pinned paced floor when measured):\n\n\
         | measure | p50 µs | p90 µs | p99 µs | p99.9 µs | p99.99 µs | max µs | p50 / this |\n|---|---|---|---|---|---|---|---|\n",
        full.duration_s
    );
    let (round_trip, step) = (full.round_trip.stats.p50_ns, full.compute.stats.p50_ns);
    let rows: [(&str, Option<&LatencySummary>, Ratio); 11] = [
        ("full loop round trip", Some(&full.round_trip), Ratio::None),
        ("full loop round trip, recorded (`--record`)", Some(&full.recorded.round_trip), Ratio::Over(round_trip, "recorded / not")),
        ("iceoryx2-bare-paced round trip", find(Transport::Iceoryx2BarePaced), Ratio::Under(round_trip, "loop / this")),
        (
            "iceoryx2-bare-paced round trip, pinned (the loop is pinned by its defaults)",
            placed(Transport::Iceoryx2BarePaced, true),
            Ratio::Under(round_trip, "loop / this"),
        ),
        ("iceoryx2-hybrid (paced) round trip", find(Transport::Iceoryx2Hybrid), Ratio::Under(round_trip, "loop / this")),
        ("iceoryx2-poll round trip (back to back)", find(Transport::Iceoryx2Poll), Ratio::Under(round_trip, "loop / this")),
        ("control step in the loop", Some(&full.compute), Ratio::None),
        ("control step in-process", Some(&full.in_process_step), Ratio::Under(step, "loop / in-process")),
        ("control step in the loop, recorded", Some(&full.recorded.compute), Ratio::Over(step, "recorded / not")),
        (
            "quadrotor loop round trip (`--world quadrotor --scenario hover`)",
            Some(&full.quadrotor.round_trip),
            Ratio::Over(round_trip, "quadrotor / paper loop"),
        ),
        ("quadrotor flight-stack step in the loop", Some(&full.quadrotor.compute), Ratio::Over(step, "flight stack / paper law")),
    ];
    for (name, summary, ratio) in rows {
        let Some(l) = summary else { continue };
        let ratio = match ratio {
            Ratio::None => "–".to_string(),
            Ratio::Over(of, label) => format!("{:.2}× ({label})", l.stats.p50_ns as f64 / of.max(1) as f64),
            Ratio::Under(of, label) => format!("{:.2}× ({label})", of as f64 / l.stats.p50_ns.max(1) as f64),
        };
        let _ = writeln!(s, "| {name} | {} | {ratio} |", l.stats.percentiles_us().map(|v| format!("{v:.2}")).join(" | "));
    }
    let _ = writeln!(
        s,
        "\nThe recorded run ran after the other, alone: it wrote {:.1} MB and dropped {} records.",
        full.recorded.file_bytes as f64 / 1e6,
        full.recorded.dropped
    );
    let _ = writeln!(
        s,
        "\nWhere the loop's median round trip goes: {} (of {:.2} µs). The torque's one way over the state's: {:.2}×.",
        full.breakdown.stretches(),
        full.breakdown.round_trip_ns as f64 / 1000.0,
        full.breakdown.torque_over_state()
    );
    s
}

/// `bench`: every requested transport and placement, then the lockstep comparison.
pub fn bench(args: &BenchArgs) -> Result<(), Failure> {
    let transports: Vec<Transport> = if args.transports.is_empty() { TRANSPORTS.to_vec() } else { args.transports.clone() };
    if !args.pairs.is_empty() || args.recording_cost > 0 {
        let text = if args.recording_cost > 0 { super::recording_cost::recording_cost(args)? } else { super::pairs::pairs(args)? };
        print!("{text}");
        if let Some(path) = &args.markdown {
            std::fs::write(path, &text).map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))?;
        }
        return Ok(());
    }
    if args.round_trips == 0 {
        return Err(Failure::Usage("--round-trips must be at least 1".into()));
    }
    let cpus = available_cpus();
    rt::apply(&RtRequest { timer_slack_ns: Some(1), ..RtRequest::default() });
    let placements: Vec<bool> = match args.placement {
        PlacementArg::Unpinned => vec![false],
        PlacementArg::Pinned => vec![true],
        PlacementArg::Both => vec![false, true],
    };
    let mut report = Report { machine: machine(), round_trips: args.round_trips, rows: Vec::new(), lockstep: None, full_loop: None };
    // Before any pinning: the two processes of `run` inherit this process's CPU mask.
    if args.lockstep_duration > 0.0 {
        report.lockstep = Some(lockstep(args.lockstep_duration, args.lockstep_rounds)?);
    }
    if args.realtime_duration > 0.0 {
        eprintln!("bench: the full real-time loop, {} s, then again recorded, then the quadrotor's", args.realtime_duration);
        report.full_loop = Some(full_loop(args.realtime_duration)?);
    }
    for pinned in placements {
        if pinned {
            if cpus.len() < 2 {
                eprintln!("warning: fewer than 2 CPUs: skipping the pinned placement");
                continue;
            }
            let pin = rt::apply(&RtRequest { cpu: Some(cpus[0]), ..RtRequest::default() });
            if let Some(warning) = pin.warning() {
                eprintln!("{warning}");
            }
        }
        for &transport in &transports {
            eprintln!("bench: {} {}", transport.name(), if pinned { "pinned" } else { "unpinned" });
            let tag = format!("{}-{}", transport.name(), if pinned { "pinned" } else { "unpinned" });
            report.rows.push(run_one(transport, pinned, &cpus, args, &tag)?);
        }
    }
    let text = table(&report);
    print!("{text}");
    if let Some(path) = &args.markdown {
        std::fs::write(path, &text).map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))?;
    }
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&report).map_err(|e| Failure::Run(e.to_string()))?;
        std::fs::write(path, json + "\n").map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))?;
    }
    Ok(())
}
