//! `replay` and `inspect`: a recording reproduced bit for bit, and what a recording holds.

use super::args::{InspectArgs, ReplayArgs};
use super::Failure;
use attitude_rt::recording::msgs::MissMsg;
use attitude_rt::recording::read::Recorded;
use attitude_rt::recording::replay::{replay_controller, replay_plant, replay_plant_judged};
use attitude_rt::recording::resim::{recorded_config, resimulate, Pattern};
use attitude_rt::settings::Settings;
use super::table::format_report;
use attitude_rt::recording::Channel;
use std::collections::BTreeMap;
use std::fmt::Write;

/// `replay`: every side of every file, each printing "N of N identical" or its first
/// difference; fails unless every side replayed identical.
pub fn replay(args: &ReplayArgs) -> Result<(), Failure> {
    if args.resim {
        return resim(args);
    }
    let mut failed = Vec::new();
    for path in &args.files {
        let recorded = Recorded::open(path).map_err(Failure::Usage)?;
        if recorded.truncated {
            println!("{}: ends before its summary (its process was killed): replaying up to its last whole chunk", path.display());
        }
        let sides = [replay_plant(&recorded), replay_controller(&recorded)];
        let mut any = false;
        for side in sides {
            let Some(side) = side.map_err(|e| Failure::Run(format!("{}: {e}", path.display())))? else { continue };
            any = true;
            println!("{}: {}", path.display(), side.line());
            if !side.identical() {
                failed.push(format!("{}: {}", path.display(), side.side));
            }
        }
        if !any {
            return Err(Failure::Usage(format!("{} holds no plant or controller recording", path.display())));
        }
    }
    match failed.is_empty() {
        true => Ok(()),
        false => Err(Failure::Run(format!("replay differs from the recording: {}", failed.join(", ")))),
    }
}

/// `replay --resim`: the run re-simulated under its recorded pattern, with the recorded law
/// or the one asked for, beside the recorded run judged again from its torques.
fn resim(args: &ReplayArgs) -> Result<(), Failure> {
    let files: Vec<Recorded> = args.files.iter().map(|p| Recorded::open(p)).collect::<Result<_, _>>().map_err(Failure::Usage)?;
    let pattern = Pattern::of(&files).map_err(Failure::Usage)?;
    let recorded_config = recorded_config(&files).map_err(Failure::Usage)?;
    let plant = files.iter().find(|r| r.count(Channel::PlantStep) > 0).expect("the pattern found the plant's recording");
    let (_, recorded) = replay_plant_judged(plant).map_err(Failure::Run)?.ok_or_else(|| Failure::Usage("no plant side to judge again".into()))?;
    let mut config = recorded_config;
    if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path).map_err(|e| Failure::Usage(format!("cannot read {}: {e}", path.display())))?;
        config.controller = Settings::from_toml(&text).map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))?.config.controller;
    }
    if let Some(law) = args.controller {
        config.controller.law = law;
    }
    let resimulated = resimulate(&config, &pattern).map_err(Failure::Usage)?;
    println!("recorded pattern: {}", pattern.line());
    println!("\nthe recorded run, judged again from its recorded torques:");
    print!("{}", format_report(&recorded));
    println!("\nre-simulated under the recorded pattern:");
    print!("{}", format_report(&resimulated));
    Ok(())
}

/// `inspect`: the roles with their versions, host and ending; every channel with its count
/// and time span; the dropped records; the misses by class; the settings in force.
pub fn inspect(args: &InspectArgs) -> Result<(), Failure> {
    let recorded = Recorded::open(&args.file).map_err(Failure::Usage)?;
    print!("{}", describe(&recorded).map_err(Failure::Run)?);
    Ok(())
}

fn describe(recorded: &Recorded) -> Result<String, String> {
    let mut s = String::new();
    let roles = recorded.roles();
    for role in &roles {
        let started = recorded.started(*role).cloned().unwrap_or_default();
        let get = |k: &str| started.get(k).cloned().unwrap_or_else(|| "?".into());
        let ended = match recorded.ended(*role) {
            Some(end) => format!("ended: {}", end.get("exit_reason").map_or("?", String::as_str)),
            None => "not ended (the process was killed before it closed the file)".into(),
        };
        let dropped: u64 = recorded.dropped(*role).values().sum();
        let _ = writeln!(s, "{}: attitude-rt {}, wire v{}, host {}, {ended}; {dropped} records dropped", role.name(), get("program_version"), get("wire_version"), get("host"));
        for (topic, n) in recorded.dropped(*role).into_iter().filter(|(_, n)| *n > 0) {
            let _ = writeln!(s, "  dropped on {topic}: {n}");
        }
    }
    let origin = recorded.messages.iter().map(|m| m.log_time).min().unwrap_or(0);
    let _ = writeln!(s, "{:<26} {:>9} {:>12} {:>12}", "channel", "messages", "from [s]", "to [s]");
    for channel in Channel::ALL {
        let times: Vec<u64> = recorded.messages.iter().filter(|m| m.channel == channel).map(|m| m.log_time).collect();
        if let (Some(from), Some(to)) = (times.iter().min(), times.iter().max()) {
            let sec = |t: u64| t.saturating_sub(origin) as f64 / 1e9;
            let _ = writeln!(s, "{:<26} {:>9} {:>12.6} {:>12.6}", channel.topic(), times.len(), sec(*from), sec(*to));
        }
    }
    if recorded.truncated {
        let _ = writeln!(s, "the file ends before its summary (its process was killed): read up to its last whole chunk");
    }
    if recorded.foreign > 0 {
        let _ = writeln!(s, "messages on channels that are not ours: {}", recorded.foreign);
    }
    for channel in [Channel::PlantMiss, Channel::ControllerMiss] {
        let mut classes: BTreeMap<String, u64> = BTreeMap::new();
        for miss in recorded.decode::<MissMsg>(channel)? {
            *classes.entry(format!("{} ({})", miss.class, miss.kind)).or_default() += miss.count;
        }
        if !classes.is_empty() {
            let list: Vec<String> = classes.iter().map(|(c, n)| format!("{c} {n}")).collect();
            let _ = writeln!(s, "misses on {}: {}", channel.topic(), list.join(", "));
        }
    }
    for role in &roles {
        if let Some(realtime) = recorded.ended(*role).and_then(|e| e.get("realtime")).filter(|r| !r.is_empty()) {
            let _ = writeln!(s, "real-time settings in force ({}): {realtime}", role.name());
        }
    }
    if let Some(role) = roles.first() {
        let settings = recorded.started(*role).and_then(|m| m.get("settings")).cloned().unwrap_or_default();
        let _ = writeln!(s, "settings ({}):", role.name());
        for line in settings.lines().filter(|l| !l.trim().is_empty()) {
            let _ = writeln!(s, "  {line}");
        }
    }
    if roles.is_empty() {
        return Err("the file has no attitude-rt metadata: not one of our recordings".into());
    }
    Ok(s)
}
