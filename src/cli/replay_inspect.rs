//! `replay` and `inspect`: a recording reproduced bit for bit, and what a recording holds.

use super::args::WorldChoice;
use super::args::{InspectArgs, ReplayArgs};
use super::figures::{draw_latency, draw_misses, MissPoint};
use super::table::format_report;
use super::Failure;
use attitude_bridge::latency::LatencyHistogram;
use attitude_closed_loop::quadrotor::{FlightControl, QuadrotorWorld};
use attitude_closed_loop::{ControllerSide, PaperWorld};
use attitude_rt::recording::msgs::MissMsg;
use attitude_rt::recording::msgs::{state_event, torque_event};
use attitude_rt::recording::read::Recorded;
use attitude_rt::recording::replay::{published_states, replay_controller, replay_plant, replay_plant_judged};
use attitude_rt::recording::resim::{plant_recording, recorded_config, resimulate, Pattern};
use attitude_rt::recording::world::{CommandRecord, PaperMessages, QuadrotorMessages, StateRecord, WorldMessages};
use attitude_rt::recording::Channel;
use attitude_rt::settings::Settings;
use attitude_wire::header::{CommandWire, StateWire};
use clap::ValueEnum;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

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
        let sides = match world_of(&recorded).map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))? {
            WorldChoice::Paper => [replay_plant::<PaperWorld>(&recorded), replay_controller::<ControllerSide>(&recorded)],
            WorldChoice::Quadrotor => [replay_plant::<QuadrotorWorld>(&recorded), replay_controller::<FlightControl>(&recorded)],
        };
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

/// The world a recording's runs flew.
fn world_of(recorded: &Recorded) -> Result<WorldChoice, String> {
    let world = recorded.world()?;
    WorldChoice::from_str(&world, false).map_err(|_| format!("a recording of the world {world}, which this build does not know"))
}

/// `replay --resim`: the run re-simulated under its recorded pattern, with the recorded law
/// or the one asked for, beside the recorded run judged again from its torques. The paper
/// world's only.
fn resim(args: &ReplayArgs) -> Result<(), Failure> {
    let files: Vec<Recorded> = args.files.iter().map(|p| Recorded::open(p)).collect::<Result<_, _>>().map_err(Failure::Usage)?;
    for (file, path) in files.iter().zip(&args.files) {
        if world_of(file).map_err(Failure::Usage)? != WorldChoice::Paper {
            return Err(Failure::Usage(format!(
                "{}: replay --resim re-simulates the paper world's runs; a quadrotor recording replays (without --resim) but does not re-simulate yet",
                path.display()
            )));
        }
    }
    let pattern = Pattern::of(&files).map_err(Failure::Usage)?;
    let recorded_config = recorded_config(&files).map_err(Failure::Usage)?;
    let plant = plant_recording(&files).map_err(Failure::Usage)?;
    let (_, recorded) =
        replay_plant_judged::<PaperWorld>(plant).map_err(Failure::Run)?.ok_or_else(|| Failure::Usage("no plant side to judge again".into()))?;
    let judged = judged_controller(&files).map_err(Failure::Run)?;
    let substitute = !judged.ours && args.controller.is_none() && args.config.is_none();
    if substitute {
        return Err(Failure::Usage(format!(
            "the recording judged {}, not our controller: its law cannot be re-simulated. Give --controller LAW (or --config FILE) to run one \
             of ours under the recorded pattern, as a substitute",
            judged.line
        )));
    }
    let mut config = recorded_config;
    if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path).map_err(|e| Failure::Usage(format!("cannot read {}: {e}", path.display())))?;
        config.controller = Settings::from_toml(&text).map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))?.config.controller;
    }
    if let Some(law) = args.controller {
        config.controller.law = law;
    }
    // With the recorded law and gains, the re-simulated trajectory is compared with the
    // recorded one, state by state.
    let published = published_states::<PaperMessages>(plant).map_err(Failure::Run)?;
    let same_law = config.controller == recorded_config.controller;
    let (resimulated, trajectory) = resimulate(&config, &pattern, same_law.then_some(&published)).map_err(Failure::Usage)?;
    println!("recorded pattern: {}", pattern.line());
    println!("judged in the recorded run: {}", judged.line);
    if !judged.ours {
        println!("re-simulated with our {} as a substitute for it", config.controller.law.name());
    }
    if let Some(trajectory) = &trajectory {
        println!("{} (the recorded law: states against the recorded ones)", trajectory.line());
    }
    println!("\nthe recorded run, judged again from its recorded torques:");
    let mut recorded = recorded;
    recorded.controller = judged.law;
    recorded.law_settings = recorded.law_settings.filter(|_| judged.ours);
    print!("{}", format_report(&recorded));
    println!("\nre-simulated under the recorded pattern:");
    print!("{}", format_report(&resimulated));
    Ok(())
}

/// Who a run's recordings say was judged.
struct Judged {
    /// Our controller: a file of its own process is among them, or the plant took its identity.
    ours: bool,
    /// The law it named (`unknown` without an identity).
    law: String,
    /// Who it was, in words.
    line: String,
}

/// Who the plant judged in the recordings `files`.
fn judged_controller(files: &[Recorded]) -> Result<Judged, String> {
    let mut identity = None;
    for file in files {
        identity = file.judged()?.or(identity);
    }
    let recorded_ours = files.iter().any(|f| f.roles().contains(&attitude_rt::recording::Role::Controller));
    Ok(match identity {
        Some(id) => Judged { ours: id.is_ours() || recorded_ours, law: id.law.clone(), line: format!("controller {}", id.line()) },
        None if recorded_ours => Judged { ours: true, law: "unknown".into(), line: "our controller (its own recording; no identity)".into() },
        None => Judged { ours: false, law: "unknown".into(), line: "an unknown controller (no identity recorded)".into() },
    })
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
        let _ = writeln!(
            s,
            "{}: attitude-rt {}, wire v{}, host {}, {ended}; {dropped} records dropped",
            role.name(),
            get("program_version"),
            get("wire_version"),
            get("host")
        );
        for (topic, n) in recorded.dropped(*role).into_iter().filter(|(_, n)| *n > 0) {
            let _ = writeln!(s, "  dropped on {topic}: {n}");
        }
    }
    let judged = recorded.judged()?;
    if roles.contains(&attitude_rt::recording::Role::Plant) {
        let who = judged.as_ref().map_or_else(|| "unknown (no identity recorded)".to_string(), |id| id.line());
        let _ = writeln!(s, "judged controller: {who}");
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
        if *role == attitude_rt::recording::Role::Plant && !judged.as_ref().is_some_and(|id| id.is_ours()) {
            let _ = writeln!(s, "  (its [controller] table is the plant's own: the reference model and the barrier; the judged controller's settings are its identity's)");
        }
        for line in settings.lines().filter(|l| !l.trim().is_empty()) {
            let _ = writeln!(s, "  {line}");
        }
    }
    if roles.is_empty() {
        return Err("the file has no attitude-rt metadata: not one of our recordings".into());
    }
    Ok(s)
}

/// `report --recording`: the latency and miss figures of a recorded real-time run, drawn from
/// the recording alone, into `out`; returns the files written.
///
/// The latencies are the recorded stamps' differences, per answered sample: `round_trip` (the
/// state's publish to its torque's arrival at the plant), `torque_one_way` (the torque's send
/// to its arrival), `state_one_way` (the state's publish to its arrival at the controller) and
/// `arrival_to_send` (the state's arrival at the controller to its torque's send: the check,
/// the step and what surrounds it). The misses are the recorded journals'.
pub fn figures(file: &Path, out: &Path) -> Result<String, Failure> {
    let recorded = Recorded::open(file).map_err(Failure::Usage)?;
    let run = |e: String| Failure::Run(format!("{}: {e}", file.display()));
    let latencies = match world_of(&recorded).map_err(Failure::Usage)? {
        WorldChoice::Paper => recorded_latencies::<PaperMessages>(&recorded),
        WorldChoice::Quadrotor => recorded_latencies::<QuadrotorMessages>(&recorded),
    }
    .map_err(run)?;
    let summaries: Vec<_> = latencies.iter().filter(|h| h.summary().stats.count > 0).map(|h| h.summary()).collect();
    if summaries.is_empty() {
        return Err(Failure::Usage(format!("{} holds no answered sample to draw", file.display())));
    }
    std::fs::create_dir_all(out).map_err(|e| Failure::Usage(format!("cannot create {}: {e}", out.display())))?;
    let name = file.file_name().map_or_else(|| "the recording".into(), |n| n.to_string_lossy().to_string());
    draw_latency(&out.join("recording_latency.png"), &format!("latency percentiles from {name}"), &summaries)
        .map_err(|e| Failure::Run(format!("drawing the latency plot: {e}")))?;
    let settings = recorded
        .roles()
        .into_iter()
        .find_map(|r| recorded.settings(r).ok())
        .ok_or_else(|| Failure::Usage(format!("{} has no settings", file.display())))?;
    let (rate_hz, duration) = (settings.config.rate_hz, settings.config.duration);
    let mut points = Vec::new();
    let mut md = format!("# Misses recorded in {name}\n\n| process | miss kind | charged to | count |\n|---|---|---|---|\n");
    for (channel, who) in [(Channel::PlantMiss, "plant"), (Channel::ControllerMiss, "controller")] {
        let mut counts: BTreeMap<(String, String), u64> = BTreeMap::new();
        for miss in recorded.decode::<MissMsg>(channel).map_err(run)? {
            points.push(MissPoint {
                t_s: miss.seq as f64 / rate_hz,
                excess_us: miss.excess_ns as f64 / 1000.0,
                class: miss.class.clone(),
                plant: who == "plant",
            });
            *counts.entry((miss.kind, miss.class)).or_default() += miss.count;
        }
        for ((kind, class), count) in counts {
            let _ = writeln!(md, "| {who} | {kind} | {class} | {count} |");
        }
    }
    draw_misses(&out.join("recording_misses.png"), &format!("misses over time by class, from {name}"), &points, duration)
        .map_err(|e| Failure::Run(format!("drawing the miss plot: {e}")))?;
    let _ = writeln!(md, "\nThe latencies of recording_latency.png are the recorded stamps' differences (docs/recording.md).");
    std::fs::write(out.join("recording_misses.md"), md).map_err(|e| Failure::Run(e.to_string()))?;
    Ok("recording_latency.png, recording_misses.png, recording_misses.md".into())
}

/// The latencies of `figures` from a recording of a world that records `M`: round trip, torque
/// one way, state one way, arrival to send.
fn recorded_latencies<M: WorldMessages>(recorded: &Recorded) -> Result<[LatencyHistogram; 4], String> {
    let published = published_states::<M>(recorded)?;
    let mut round_trip = LatencyHistogram::new("round_trip");
    let mut torque_one_way = LatencyHistogram::new("torque_one_way");
    for torque in recorded.decode::<M::Torque>(Channel::PlantTorque)?.iter().filter(|t| t.event() == torque_event::TAKEN) {
        if let Some(state) = published.get(&torque.sample().seq()) {
            round_trip.record(torque.seen_ns().saturating_sub(state.t_pub_ns()));
        }
        torque_one_way.record(torque.seen_ns().saturating_sub(torque.sample().t_pub_ns()));
    }
    let mut state_one_way = LatencyHistogram::new("state_one_way");
    let mut arrival_to_send = LatencyHistogram::new("arrival_to_send");
    let mut arrived = BTreeMap::new();
    for s in
        recorded.decode::<M::State>(Channel::ControllerState)?.iter().filter(|s| matches!(s.event(), state_event::STEPPED | state_event::RESTARTED))
    {
        state_one_way.record(s.seen_ns().saturating_sub(s.sample().t_pub_ns()));
        arrived.insert(s.sample().seq(), s.seen_ns());
    }
    for torque in recorded.decode::<M::Torque>(Channel::ControllerTorque)?.iter().filter(|t| t.event() == torque_event::SENT) {
        if let Some(at) = arrived.get(&torque.sample().seq()) {
            arrival_to_send.record(torque.sample().t_pub_ns().saturating_sub(*at));
        }
    }
    Ok([round_trip, torque_one_way, state_one_way, arrival_to_send])
}
