//! What each subcommand does, from resolved options to printed report.

use super::args::{ControllerArgs, PlantArgs, RunArgs, ScenarioArgs, ScenarioName, SimArgs, WorldChoice};
use super::quadrotor_sim::format_flight;
use super::quadrotor_sim::quadrotor_sim;
use super::table::{format_controller, format_judged, format_plant, format_report, format_verdict};
use super::Failure;
use attitude_bridge::transport::DEFAULT_PREFIX;
use attitude_closed_loop::paper::check_paper_fault;
use attitude_closed_loop::quadrotor::{check_fault, FlightControl, QuadrotorWorld};
use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::{simulate, simulate_observed, PaperWorld};
use attitude_controller::ControllerConfig;
use attitude_rt::exit::ExitCause;
use attitude_rt::processes::{
    run_controller, run_plant, ControllerReport, Outputs, PlantReport, PlantWorld, ProcessRun, RoundTripBreakdown, JOURNAL_HEADER,
};
use attitude_rt::recording::read::merge;
use attitude_rt::recording::sim_tape::SimTape;
use attitude_rt::recording::world::{PaperMessages, QuadrotorMessages};
use attitude_rt::recording::{Compression, RecordTarget};
use attitude_rt::sample_csv::CsvWriter;
use attitude_rt::settings::Settings;
use clap::ValueEnum;
use serde::Serialize;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

fn create(path: &Path) -> Result<BufWriter<File>, Failure> {
    File::create(path).map(BufWriter::new).map_err(|e| Failure::Usage(format!("cannot create {}: {e}", path.display())))
}

pub(super) fn write_json(path: Option<&PathBuf>, value: &impl Serialize) -> Result<(), Failure> {
    let Some(path) = path else { return Ok(()) };
    let mut w = create(path)?;
    serde_json::to_writer_pretty(&mut w, value)
        .map_err(io::Error::from)
        .and_then(|_| writeln!(w))
        .and_then(|_| w.flush())
        .map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))
}

/// The config file with the scenario options and `apply`'s applied, validated, for the world
/// `--world` names: a scenario of the other world is refused.
fn settings(scenario: &ScenarioArgs, apply: impl FnOnce(&mut Settings)) -> Result<Settings, Failure> {
    match (scenario.world, scenario.scenario_name()) {
        (WorldChoice::Paper, Some(ScenarioName::Flight(m))) => {
            return Err(Failure::Usage(format!("{} is a quadrotor scenario: add --world quadrotor", m.name())));
        }
        (WorldChoice::Quadrotor, Some(ScenarioName::Paper(s))) => {
            return Err(Failure::Usage(format!(
                "{} is the paper world's scenario; the quadrotor's are hover, attitude, position_step, circle, gust",
                s.name()
            )));
        }
        (WorldChoice::Paper, _) if !scenario.quadrotor_options().is_empty() => {
            let given = scenario.quadrotor_options().join(", ");
            return Err(Failure::Usage(format!("{given}: the quadrotor's options; add --world quadrotor")));
        }
        (WorldChoice::Quadrotor, _) if !scenario.paper_options().is_empty() => {
            let given = scenario.paper_options().join(", ");
            return Err(Failure::Usage(format!("{given}: the paper world's options; the quadrotor's scenario and flight stack set their own")));
        }
        _ => {}
    }
    let mut settings = scenario.resolve().map_err(Failure::Usage)?;
    apply(&mut settings);
    settings.validate().map_err(|e| Failure::Usage(e.to_string()))?;
    if scenario.world == WorldChoice::Paper {
        for (index, spec) in settings.config.faults.iter().enumerate() {
            check_paper_fault(spec).map_err(|e| Failure::Usage(format!("faults[{index}].{} {}", e.field, e.requirement)))?;
        }
    }
    if scenario.world == WorldChoice::Quadrotor {
        let unread = paper_settings_given(&settings.config);
        if !unread.is_empty() {
            return Err(Failure::Usage(format!(
                "the config sets {}: the paper world's settings, which --world quadrotor does not read (its scenario, airframe and flight stack are [flight] and [quadrotor])",
                unread.join(", ")
            )));
        }
        for (index, spec) in settings.config.faults.iter().enumerate() {
            check_fault(spec, settings.quadrotor.unwrap_or_default().imu)
                .map_err(|e| Failure::Usage(format!("faults[{index}].{} {}", e.field, e.requirement)))?;
        }
    }
    Ok(settings)
}

/// The settings of `config` that only the paper's world reads and that differ from their
/// defaults: a quadrotor run would ignore them. The law, rate, duration, miss policy and
/// faults are both worlds'.
fn paper_settings_given(config: &SimConfig) -> Vec<&'static str> {
    let d = SimConfig::default();
    let gains = ControllerConfig { law: d.controller.law, ..config.controller };
    let given = [
        ("scenario", config.scenario != d.scenario),
        ("setpoint", config.setpoint != d.setpoint),
        ("angle_limit", config.angle_limit != d.angle_limit),
        ("actuation.torque_limit", config.actuation.torque_limit != d.actuation.torque_limit),
        ("[controller] beyond its law", gains != d.controller),
        ("[plant]", config.plant != d.plant),
    ];
    given.iter().filter(|(_, set)| *set).map(|(name, _)| *name).collect()
}

/// `sim`: the closed loop in this process.
pub fn sim(args: &SimArgs) -> Result<(), Failure> {
    if args.output.hdr_log.is_some() || args.output.miss_log.is_some() {
        return Err(Failure::Usage("sim has no deadlines: --hdr-log and --miss-log are for run, plant and controller".into()));
    }
    let settings = settings(&args.scenario, |_| {})?;
    match (args.scenario.world, &args.motors) {
        (WorldChoice::Quadrotor, _) => return quadrotor_sim(args, &settings),
        (WorldChoice::Paper, Some(_)) => return Err(Failure::Usage("--motors drives the quadrotor open loop: add --world quadrotor".into())),
        (WorldChoice::Paper, None) => {}
    }
    let config = settings.config;
    let mut tape = match args.output.record_target() {
        Some(target) => Some(SimTape::start(&target, config.period_ns(), &settings.to_toml()).map_err(|e| Failure::Usage(e.to_string()))?),
        None => None,
    };
    let mut csv = match &args.output.csv {
        Some(path) => Some(CsvWriter::new(create(path)?).map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))?),
        None => None,
    };
    let on_sample = |sample: &attitude_closed_loop::metrics::Sample| csv.as_mut().map_or(Ok(()), |w| w.write(sample));
    let report = match tape.as_mut() {
        Some(tape) => simulate_observed(&config, on_sample, tape),
        None => simulate(&config, on_sample),
    }
    .map_err(|e| Failure::Run(e.to_string()))?;
    if let Some(tape) = tape {
        tape.finish(&report.exit_reason).map_err(|e| Failure::Run(e.to_string()))?;
    }
    if let Some(w) = csv {
        w.finish().map_err(|e| Failure::Run(format!("writing CSV: {e}")))?;
    }
    write_json(args.output.json.as_ref(), &report)?;
    if !args.output.quiet {
        print!("{}", format_report(&report));
    }
    ended("sim", report.exit_cause.into(), &report.exit_reason)
}

/// The command-line name of a compression.
fn compression_name(c: Compression) -> String {
    c.to_possible_value().map(|v| v.get_name().to_string()).unwrap_or_default()
}

/// The failure of a run that ended for `cause`, after its report was written.
fn ended(who: &str, cause: ExitCause, reason: &str) -> Result<(), Failure> {
    if cause == ExitCause::Completed {
        Ok(())
    } else {
        Err(Failure::Ended(cause, format!("{who}: {reason}")))
    }
}

/// `plant`: the plant process.
pub fn plant(args: &PlantArgs) -> Result<(), Failure> {
    let settings = settings(&args.scenario, |s| {
        args.transport.apply(s);
        args.pacing.apply(s);
        if args.cpu.is_some() {
            s.plant_process.cpu = args.cpu;
        }
    })?;
    match args.scenario.world {
        WorldChoice::Paper => plant_of::<PaperWorld>(args, &settings, format_judged),
        WorldChoice::Quadrotor => plant_of::<QuadrotorWorld>(args, &settings, |r| format_flight(&r.run.summary)),
    }
}

/// The plant process of world `W`; `judged` formats what its judge found.
fn plant_of<W: PlantWorld>(args: &PlantArgs, settings: &Settings, judged: impl Fn(&PlantReport<W::Run>) -> String) -> Result<(), Failure> {
    let outputs = Outputs {
        hdr_log: args.output.hdr_log.clone(),
        miss_log: args.output.miss_log.clone(),
        csv: args.output.csv.clone(),
        record: args.output.record_target(),
    };
    let report = run_plant::<W>(settings, &outputs).map_err(|e| Failure::Ended(e.cause(), format!("plant: {e}")));
    attitude_bridge::transport::release_domain(settings.domain());
    let report = report?;
    write_json(args.output.json.as_ref(), &report)?;
    if !args.output.quiet {
        print!("{}{}", judged(&report), format_plant(&report));
        println!("plant budget: {}", report.verdict.line);
    }
    ended("plant", report.run.exit_cause(), report.run.exit_reason())?;
    if settings.transport.fail_on_miss && !report.verdict.pass {
        return Err(Failure::BudgetMissed);
    }
    Ok(())
}

/// `controller`: the controller process.
pub fn controller(args: &ControllerArgs) -> Result<(), Failure> {
    if args.output.csv.is_some() {
        return Err(Failure::Usage("the controller writes no time series: --csv is the plant's".into()));
    }
    let settings = settings(&args.scenario, |s| {
        args.transport.apply(s);
        args.apply(s);
    })?;
    let outputs =
        Outputs { hdr_log: args.output.hdr_log.clone(), miss_log: args.output.miss_log.clone(), csv: None, record: args.output.record_target() };
    let report = match args.scenario.world {
        WorldChoice::Paper => run_controller::<attitude_closed_loop::ControllerSide>(&settings, &outputs),
        WorldChoice::Quadrotor => run_controller::<FlightControl>(&settings, &outputs),
    }
    .map_err(|e| Failure::Ended(e.cause(), format!("controller: {e}")));
    attitude_bridge::transport::release_domain(settings.domain());
    let report = report?;
    write_json(args.output.json.as_ref(), &report)?;
    if !args.output.quiet {
        print!("{}", format_controller(&report));
        println!("controller budget: {}", report.verdict.line);
    }
    ended("controller", report.exit_cause, &report.exit_reason)?;
    if settings.transport.fail_on_miss && !report.verdict.pass {
        return Err(Failure::BudgetMissed);
    }
    Ok(())
}

/// Merges the children's miss journals into one at `to`, ordered by time; a child that wrote
/// none (it ended before its first cycle) adds nothing.
fn merge_journals(parts: &[PathBuf], to: &Path) -> io::Result<()> {
    let mut lines: Vec<(u64, String)> = Vec::new();
    for part in parts {
        let Ok(text) = std::fs::read_to_string(part) else { continue };
        for line in text.lines().skip(1) {
            let t_ns = line.split(',').next().and_then(|t| t.parse().ok()).unwrap_or(0);
            lines.push((t_ns, line.to_string()));
        }
    }
    lines.sort_by_key(|(t, _)| *t);
    let mut out = format!("{JOURNAL_HEADER}\n");
    for (_, line) in lines {
        out.push_str(&line);
        out.push('\n');
    }
    std::fs::write(to, out)
}

/// Merges the children's recordings `parts` into the one file of `target`; if that fails,
/// each part is kept beside it (`FILE.plant.mcap`, `FILE.controller.mcap`).
fn merge_recordings(world: WorldChoice, target: &RecordTarget, parts: &[PathBuf]) -> Result<(), Failure> {
    let parts: Vec<PathBuf> = parts.iter().filter(|p| p.exists()).cloned().collect();
    let merged = match world {
        WorldChoice::Paper => merge::<PaperMessages>(&parts, target),
        WorldChoice::Quadrotor => merge::<QuadrotorMessages>(&parts, target),
    };
    let Err(e) = merged else { return Ok(()) };
    let mut kept = Vec::new();
    for part in &parts {
        let name = part.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let to = target.path.with_extension(name);
        if std::fs::copy(part, &to).is_ok() {
            kept.push(to.display().to_string());
        }
    }
    Err(Failure::Run(format!("{e}; each process's recording is kept: {}", kept.join(", "))))
}

/// A scratch directory for the files `run` exchanges with its children, removed on drop.
struct RunDir(PathBuf);

impl RunDir {
    fn new() -> Result<RunDir, Failure> {
        let dir = std::env::temp_dir().join(format!("attitude-rt-run-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| Failure::Run(format!("cannot create {}: {e}", dir.display())))?;
        Ok(RunDir(dir))
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn describe(status: &Result<std::process::ExitStatus, String>) -> String {
    match status {
        Ok(s) if s.success() => "succeeded".into(),
        Ok(s) => format!("failed ({s})"),
        Err(e) => format!("could not run ({e})"),
    }
}

/// A child's report; a child that wrote none failed before its first cycle, for the cause its
/// exit code names.
fn child_report<T: serde::de::DeserializeOwned>(path: &Path, who: &str, status: &Result<std::process::ExitStatus, String>) -> Result<T, Failure> {
    read_report(path, who)
        .map_err(|_| Failure::Ended(child_cause(status), format!("{who} process {} before its first cycle (no report)", describe(status))))
}

/// The cause a child without a report exited for, from its exit code.
fn child_cause(status: &Result<std::process::ExitStatus, String>) -> ExitCause {
    status.as_ref().ok().and_then(|s| s.code()).and_then(ExitCause::of_code).unwrap_or(ExitCause::Failed)
}

/// A child's JSON report read back as its typed struct.
pub fn read_report<T: serde::de::DeserializeOwned>(path: &Path, who: &str) -> Result<T, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| Failure::Run(format!("{who} wrote no report: {e}")))?;
    serde_json::from_str(&text).map_err(|e| Failure::Run(format!("{who} report unreadable: {e}")))
}

/// `run`: plant and controller as two child processes on a private prefix, one report. Both
/// children read the resolved settings from one TOML file; only their output paths are given
/// on their command lines.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let settings = settings(&args.scenario, |s| {
        args.transport.apply(s);
        args.pacing.apply(s);
        if let Some(cpu) = args.cpu {
            s.plant_process.cpu = Some(cpu.plant);
            s.controller_process.cpu = Some(cpu.controller);
        }
        if args.busy_step.is_some() {
            s.controller_process.busy_step = args.busy_step;
        }
        if s.transport.prefix.is_none() {
            s.transport.prefix = Some(format!("{DEFAULT_PREFIX}/run-{}", std::process::id()));
        }
    })?;
    let dir = RunDir::new()?;
    let config_path = dir.0.join("config.toml");
    std::fs::write(&config_path, settings.to_toml()).map_err(|e| Failure::Run(format!("writing the run config: {e}")))?;
    let plant_json = args.output.json.clone().unwrap_or_else(|| dir.0.join("plant.json"));
    let controller_json = args.controller_json.clone().unwrap_or_else(|| dir.0.join("controller.json"));
    for json in [&plant_json, &controller_json] {
        // A report left from an earlier run must not pass for this one's.
        let _ = std::fs::remove_file(json);
    }
    let exe = std::env::current_exe().map_err(|e| Failure::Run(format!("cannot find own executable: {e}")))?;
    // Each child journals its own misses; `run` merges them into the one file asked for.
    let miss_log = |role: &str| args.output.miss_log.as_ref().map(|_| dir.0.join(format!("{role}.misses.csv")));
    // Each child records its own channels; `run` merges them into the one file asked for.
    let record = |role: &str| dir.0.join(format!("{role}.mcap"));
    let child = |role: &str, json: &Path, hdr_log: &Option<PathBuf>| {
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg(role)
            .arg("--world")
            .arg(args.scenario.world.to_possible_value().expect("every world has a name").get_name())
            .arg("--config")
            .arg(&config_path)
            .arg("--json")
            .arg(json)
            .stdout(std::process::Stdio::piped())
            // Warnings and errors of both children reach the user as they happen.
            .stderr(std::process::Stdio::inherit());
        if let Some(path) = hdr_log {
            cmd.arg("--hdr-log").arg(path);
        }
        if let Some(path) = miss_log(role) {
            cmd.arg("--miss-log").arg(path);
        }
        if args.output.quiet {
            cmd.arg("--quiet");
        }
        if args.output.record.is_some() {
            cmd.arg("--record").arg(record(role)).arg("--record-compression").arg(compression_name(args.output.record_compression));
            if let Some(ring) = args.output.record_ring {
                cmd.arg("--record-ring").arg(ring.to_string());
            }
        }
        cmd
    };
    let controller = child("controller", &controller_json, &args.controller_hdr_log)
        .spawn()
        .map_err(|e| Failure::Run(format!("cannot start the controller process: {e}")))?;
    let mut plant_cmd = child("plant", &plant_json, &args.output.hdr_log);
    if let Some(csv) = &args.output.csv {
        plant_cmd.arg("--csv").arg(csv);
    }
    let plant = plant_cmd.output();
    let controller = controller.wait_with_output();
    for output in [&plant, &controller].into_iter().flatten() {
        print!("{}", String::from_utf8_lossy(&output.stdout));
    }
    let status = |o: &io::Result<std::process::Output>| o.as_ref().map(|o| o.status).map_err(|e| e.to_string());
    let children = Children { plant_json, controller_json, plant: status(&plant), controller: status(&controller), dir: dir.0.clone() };
    match args.scenario.world {
        WorldChoice::Paper => run_reports::<attitude_rt::exit::ReportedRun>(args, &settings, &children),
        WorldChoice::Quadrotor => run_reports::<attitude_rt::quadrotor_codec::FlightRun>(args, &settings, &children),
    }
}

/// What `run`'s two children left: their reports' paths, how each exited, and the run's
/// directory of their journals and recordings.
struct Children {
    plant_json: PathBuf,
    controller_json: PathBuf,
    plant: Result<std::process::ExitStatus, String>,
    controller: Result<std::process::ExitStatus, String>,
    dir: PathBuf,
}

/// `run`'s one report from its children's, for a world whose plant reports an `R`.
fn run_reports<R: ProcessRun>(args: &RunArgs, settings: &Settings, children: &Children) -> Result<(), Failure> {
    let mut plant_report: PlantReport<R> = child_report(&children.plant_json, "plant", &children.plant)?;
    let mut controller_report: ControllerReport = child_report(&children.controller_json, "controller", &children.controller)?;
    if let Some(path) = &args.output.miss_log {
        let parts = ["plant", "controller"].map(|role| children.dir.join(format!("{role}.misses.csv")));
        merge_journals(&parts, path).map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))?;
    }
    if let Some(target) = args.output.record_target() {
        merge_recordings(args.scenario.world, &target, &["plant", "controller"].map(|role| children.dir.join(format!("{role}.mcap"))))?;
        let path = target.path.display().to_string();
        for recording in [plant_report.recording.as_mut(), controller_report.recording.as_mut()].into_iter().flatten() {
            recording.path.clone_from(&path);
        }
        write_json(args.output.json.as_ref(), &plant_report)?;
        write_json(args.controller_json.as_ref(), &controller_report)?;
    }
    if !args.output.quiet {
        if let Some(breakdown) = RoundTripBreakdown::of(&plant_report, &controller_report) {
            println!("{}", breakdown.line());
        }
        print!("{}", format_verdict(&plant_report.verdict, &controller_report.verdict));
    }
    ended("plant", plant_report.run.exit_cause(), plant_report.run.exit_reason())?;
    ended("controller", controller_report.exit_cause, &controller_report.exit_reason)?;
    let (plant_verdict, controller_verdict) = (plant_report.verdict, controller_report.verdict);
    if settings.transport.fail_on_miss && !(plant_verdict.pass && controller_verdict.pass) {
        return Err(Failure::BudgetMissed);
    }
    Ok(())
}
