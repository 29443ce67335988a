//! `bench`: runs every transport in both placements, side by side, and prints one table.

use super::args::{BenchArgs, BenchEchoArgs, PlacementArg};
use super::commands::read_report;
use super::Failure;
use attitude_bridge::rt::{self, available_cpus, RtRequest};
use attitude_rt::transport_bench::{self, Measured, Transport, TRANSPORTS};
use attitude_closed_loop::simulate;
use attitude_closed_loop::sim_config::SimConfig;
use attitude_rt::processes::PlantReport;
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

/// The lockstep closed-loop comparison.
#[derive(Serialize)]
struct Lockstep {
    in_process_steps_per_s: f64,
    iceoryx2_steps_per_s: f64,
}

#[derive(Serialize)]
struct Report {
    machine: String,
    round_trips: u64,
    rows: Vec<Row>,
    lockstep: Option<Lockstep>,
}

/// `bench-echo`: answers the round trips of one transport, then prints its CPU use.
pub fn echo(args: &BenchEchoArgs) -> Result<(), Failure> {
    let transport = args.transport;
    // Sleeping waits wake on time only with a fine timer slack; both sides set it.
    rt::apply(&RtRequest {
        cpu: args.cpu,
        timer_slack_ns: Some(1),
        ..RtRequest::default()
    });
    let (cpu_ns, wall_ns) = transport_bench::echo(transport, &args.domain, &args.endpoint, args.round_trips).map_err(|e| Failure::Run(format!("bench echo: {e}")))?;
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
    let endpoint = if transport.iceoryx2() {
        format!("attitude-rt-bench/{}/{tag}", std::process::id())
    } else {
        dir.to_string_lossy().into_owned()
    };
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
    Ok(Row {
        transport,
        pinned,
        paced: transport.paced(),
        measured,
        echo_cpu_percent,
    })
}

fn lockstep(duration: f64) -> Result<Lockstep, Failure> {
    let config = SimConfig {
        duration,
        ..SimConfig::default()
    };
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
    Ok(Lockstep {
        in_process_steps_per_s,
        iceoryx2_steps_per_s: report?.transport.steps_per_s,
    })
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
        let base = report
            .rows
            .iter()
            .find(|r| r.transport == Transport::Iceoryx2Poll && r.pinned == row.pinned)
            .map(|r| &r.measured.round_trip);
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
        let _ = writeln!(
            s,
            "\nLockstep closed loop (plant + PBNTSMC, chirp_b, 1 kHz): in-process {:.0} steps/s, two processes over iceoryx2 (poll, auto placement) {:.0} steps/s ({:.2}× in-process).",
            l.in_process_steps_per_s,
            l.iceoryx2_steps_per_s,
            l.iceoryx2_steps_per_s / l.in_process_steps_per_s.max(1e-9)
        );
    }
    s
}

/// `bench`: every requested transport and placement, then the lockstep comparison.
pub fn bench(args: &BenchArgs) -> Result<(), Failure> {
    let transports: Vec<Transport> = if args.transports.is_empty() {
        TRANSPORTS.to_vec()
    } else {
        args.transports.clone()
    };
    if !args.pairs.is_empty() {
        let text = super::pairs::pairs(args)?;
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
    rt::apply(&RtRequest {
        timer_slack_ns: Some(1),
        ..RtRequest::default()
    });
    let placements: Vec<bool> = match args.placement {
        PlacementArg::Unpinned => vec![false],
        PlacementArg::Pinned => vec![true],
        PlacementArg::Both => vec![false, true],
    };
    let mut report = Report {
        machine: machine(),
        round_trips: args.round_trips,
        rows: Vec::new(),
        lockstep: None,
    };
    // Before any pinning: the two processes of `run` inherit this process's CPU mask.
    if args.lockstep_duration > 0.0 {
        report.lockstep = Some(lockstep(args.lockstep_duration)?);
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
