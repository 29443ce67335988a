//! What each subcommand does, from resolved options to printed report.

use super::args::{ControllerArgs, PlantArgs, RunArgs, SimArgs, WaitArg};
use super::Failure;
use attitude_bridge::transport::{Role, DEFAULT_PREFIX};
use attitude_rt::closed_loop::{simulate, CsvWriter};
use attitude_rt::processes::{run_controller, run_plant, Mode, Verdict};
use attitude_rt::table::{format_controller, format_plant, format_report, format_verdict};
use serde::Serialize;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

fn create(path: &Path) -> Result<BufWriter<File>, Failure> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| Failure::Usage(format!("cannot create {}: {e}", path.display())))
}

fn write_json(path: Option<&PathBuf>, value: &impl Serialize) -> Result<(), Failure> {
    let Some(path) = path else { return Ok(()) };
    let mut w = create(path)?;
    serde_json::to_writer_pretty(&mut w, value)
        .map_err(io::Error::from)
        .and_then(|_| writeln!(w))
        .and_then(|_| w.flush())
        .map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))
}

/// `sim`: the closed loop in this process.
pub fn sim(args: &SimArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    let mut csv = match &args.csv {
        Some(path) => Some(
            CsvWriter::new(create(path)?).map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))?,
        ),
        None => None,
    };
    let report = simulate(&config, |sample| csv.as_mut().map_or(Ok(()), |w| w.write(sample)))
        .map_err(|e| Failure::Run(e.to_string()))?;
    if let Some(w) = csv {
        w.finish().map_err(|e| Failure::Run(format!("writing CSV: {e}")))?;
    }
    write_json(args.json.as_ref(), &report)?;
    print!("{}", format_report(&report));
    Ok(())
}

/// `plant`: the plant process.
pub fn plant(args: &PlantArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    // In real-time mode the plant polls only within each cycle's budget, then sleeps.
    let busy = args.transport.wait == WaitArg::Poll && args.pacing.mode == Mode::Lockstep;
    let options = args
        .transport
        .loop_options(&config, DEFAULT_PREFIX, Role::Plant, busy, args.hdr_log.clone())?;
    let report = run_plant(&config, &options, &args.pacing.plant_options(args.csv.clone()))
        .map_err(|e| Failure::Run(format!("plant: {e}")))?;
    write_json(args.json.as_ref(), &report)?;
    if !args.quiet {
        print!("{}{}", format_report(&report.run), format_plant(&report));
        println!("plant budget: {}", report.verdict.line);
    }
    if args.transport.fail_on_miss && !report.verdict.pass {
        return Err(Failure::BudgetMissed);
    }
    Ok(())
}

/// `controller`: the controller process.
pub fn controller(args: &ControllerArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    let busy = args.transport.wait == WaitArg::Poll;
    let options = args
        .transport
        .loop_options(&config, DEFAULT_PREFIX, Role::Controller, busy, args.hdr_log.clone())?;
    let report = run_controller(&config, &options, &args.controller_options()).map_err(|e| Failure::Run(format!("controller: {e}")))?;
    write_json(args.json.as_ref(), &report)?;
    if !args.quiet {
        print!("{}", format_controller(&report));
        println!("controller budget: {}", report.verdict.line);
    }
    if args.transport.fail_on_miss && !report.verdict.pass {
        return Err(Failure::BudgetMissed);
    }
    Ok(())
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

fn read_verdict(path: &Path, who: &str) -> Result<Verdict, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| Failure::Run(format!("{who} wrote no report: {e}")))?;
    let mut report: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Failure::Run(format!("{who} report unreadable: {e}")))?;
    serde_json::from_value(report["verdict"].take())
        .map_err(|e| Failure::Run(format!("{who} report has no verdict: {e}")))
}

/// `run`: plant and controller as two child processes on a private prefix, one report.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    let prefix = args
        .transport
        .prefix
        .clone()
        .unwrap_or_else(|| format!("{DEFAULT_PREFIX}/run-{}", std::process::id()));
    args.transport.loop_options(&config, &prefix, Role::Plant, false, None)?;
    let dir = RunDir::new()?;
    let config_path = dir.0.join("config.toml");
    std::fs::write(&config_path, config.to_toml()).map_err(|e| Failure::Run(format!("writing the run config: {e}")))?;
    let plant_json = args.json.clone().unwrap_or_else(|| dir.0.join("plant.json"));
    let controller_json = args.controller_json.clone().unwrap_or_else(|| dir.0.join("controller.json"));
    let exe = std::env::current_exe().map_err(|e| Failure::Run(format!("cannot find own executable: {e}")))?;
    let child = |role: &str, json: &Path| {
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg(role)
            .arg("--config")
            .arg(&config_path)
            .args(args.transport.to_args(&prefix))
            .arg("--json")
            .arg(json)
            .stdout(std::process::Stdio::piped());
        if let Some(dir) = &args.hdr_dir {
            cmd.arg("--hdr-log").arg(dir.join(format!("{role}.hlog")));
        }
        cmd
    };
    let mut controller_cmd = child("controller", &controller_json);
    let controller = controller_cmd
        .spawn()
        .map_err(|e| Failure::Run(format!("cannot start the controller process: {e}")))?;
    let mut plant_cmd = child("plant", &plant_json);
    plant_cmd.args(args.pacing.to_args());
    if let Some(csv) = &args.csv {
        plant_cmd.arg("--csv").arg(csv);
    }
    let plant = plant_cmd.output();
    let controller = controller.wait_with_output();
    for output in [&plant, &controller].into_iter().flatten() {
        print!("{}", String::from_utf8_lossy(&output.stdout));
    }
    let status = |o: &io::Result<std::process::Output>| o.as_ref().map(|o| o.status).map_err(|e| e.to_string());
    let (plant_status, controller_status) = (status(&plant), status(&controller));
    if !(plant_status.as_ref().is_ok_and(|s| s.success()) && controller_status.as_ref().is_ok_and(|s| s.success())) {
        return Err(Failure::Run(format!(
            "plant process {}, controller process {}",
            describe(&plant_status),
            describe(&controller_status)
        )));
    }
    let plant_verdict = read_verdict(&plant_json, "plant")?;
    let controller_verdict = read_verdict(&controller_json, "controller")?;
    print!("{}", format_verdict(&plant_verdict, &controller_verdict));
    if args.transport.fail_on_miss && !(plant_verdict.pass && controller_verdict.pass) {
        return Err(Failure::BudgetMissed);
    }
    Ok(())
}
