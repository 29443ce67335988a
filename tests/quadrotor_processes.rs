//! The quadrotor through the two process loops: its own wire samples over iceoryx2, the flight
//! stack in the controller process, the plant judging. Lockstep equals `sim` bit for bit for
//! every law in every scenario, through the library and through `run`; a lockstep run's
//! recording has `sim`'s states, and recorded runs replay identical.

mod common;

use attitude_closed_loop::quadrotor::FlightSettings;
use attitude_closed_loop::quadrotor::{simulate_quadrotor, FlightControl, Maneuver, QuadrotorWorld};
use attitude_closed_loop::sim_config::parse_fault;
use attitude_controller::Law;
use attitude_rt::exit::ExitCause;
use attitude_rt::processes::{run_controller, run_plant, ControllerReport, Outputs, PlantReport, PlantWorld};
use attitude_rt::quadrotor_codec::FlightRun;
use attitude_rt::recording::msgs::{state_event, torque_event};
use attitude_rt::recording::quadrotor_msgs::{QuadrotorStateMsg, RotorsMsg};
use attitude_rt::recording::read::Recorded;
use attitude_rt::recording::Channel;
use attitude_rt::settings::{Mode, PlantProcessSettings, RtChoice, Settings, TransportSettings};
use attitude_wire::quadrotor::QuadrotorStateSample;
use common::recording::{read_with_python, replay_identical, stepped_on};
use common::{
    assert_controller_counters, assert_plant_counters, attitude_rt, csv_column, one_pair_at_a_time, read_json, stderr, unique_prefix, Scratch,
};
use std::path::Path;

fn settings(prefix: &str, maneuver: Maneuver, law: Law) -> Settings {
    let mut settings = Settings {
        transport: TransportSettings { prefix: Some(prefix.to_string()), rt: RtChoice::Off, ..TransportSettings::default() },
        plant_process: PlantProcessSettings { mode: Mode::Lockstep, ..PlantProcessSettings::default() },
        ..Settings::default()
    };
    settings.flight = Some(FlightSettings { scenario: maneuver, ..FlightSettings::default() });
    settings.config.controller.law = law;
    settings
}

/// The plant's and the controller's reports of one run of `settings` over iceoryx2, the
/// controller in a thread of its own.
fn fly_in_lockstep(settings: &Settings) -> (PlantReport<FlightRun>, ControllerReport) {
    let outputs = Outputs::default();
    let controller = {
        let (settings, outputs) = (settings.clone(), outputs.clone());
        std::thread::spawn(move || run_controller::<FlightControl>(&settings, &outputs).unwrap())
    };
    let plant = run_plant::<QuadrotorWorld>(settings, &outputs).unwrap();
    (plant, controller.join().unwrap())
}

#[test]
fn every_law_flies_every_scenario_in_lockstep_exactly_as_in_sim() {
    let _pair = one_pair_at_a_time();
    for maneuver in Maneuver::ALL {
        for law in Law::ALL {
            let settings = settings(&unique_prefix(&format!("quad-{}-{}", maneuver.name(), law.name())), maneuver, law);
            let run = QuadrotorWorld::config(&settings).unwrap();
            let sim = simulate_quadrotor(&run, |_| Ok(())).unwrap();
            let (plant, controller) = fly_in_lockstep(&settings);
            let at = format!("{} {}", maneuver.name(), law.name());
            assert_eq!((plant.run.exit_cause, controller.exit_cause), (ExitCause::Completed, ExitCause::Completed), "{at}");
            assert_eq!(plant.transport.published, run.intervals() + 1, "{at}");
            // Every judged number, the controller's reported λ1 and mixer counts included.
            assert_eq!(plant.run.summary, sim.summary, "{at}");
            assert_eq!((plant.run.judged_law.as_str(), plant.run.summary.reported), (law.name(), run.intervals() + 1), "{at}");
            assert!(plant.run.summary.tracking_pass, "{at}: {}", plant.run.summary.tracking_verdict);
        }
    }
}

#[test]
fn on_the_imu_every_law_flies_hover_and_position_step_in_lockstep_exactly_as_in_sim() {
    use attitude_controller::flight::estimator::AttitudeSource;
    let _pair = one_pair_at_a_time();
    for maneuver in [Maneuver::Hover, Maneuver::PositionStep] {
        for law in Law::ALL {
            let mut settings = settings(&unique_prefix(&format!("quad-imu-{}-{}", maneuver.name(), law.name())), maneuver, law);
            settings.config.duration = 4.0;
            settings.flight.as_mut().unwrap().attitude_source = AttitudeSource::Imu;
            settings.quadrotor = Some(attitude_plant::quadrotor::QuadrotorConfig { imu: true, ..Default::default() });
            let sim = simulate_quadrotor(&QuadrotorWorld::config(&settings).unwrap(), |_| Ok(())).unwrap();
            let (plant, controller) = fly_in_lockstep(&settings);
            let at = format!("{} {}", maneuver.name(), law.name());
            assert_eq!((plant.run.exit_cause, controller.exit_cause), (ExitCause::Completed, ExitCause::Completed), "{at}");
            // Every judged number, the reported estimate's error included, is sim's.
            assert_eq!(plant.run.summary, sim.summary, "{at}");
            assert_eq!(plant.run.summary.attitude_source, AttitudeSource::Imu, "{at}");
            assert!(plant.run.summary.reported_estimate_error.rmse[0] > 0.0, "{at}");
        }
    }
}

/// Every fault type the quadrotor takes, on the pose's sensors and the links, each in its own
/// window of a 8 s `position_step`.
const EVERY_FAULT: [&str; 11] = [
    "target=angle,type=bias,value=0.05,axes=roll,start=1,duration=0.5",
    "target=rate,type=noise,value=0.02,start=2,duration=1",
    "target=angle,type=garbage,axes=pitch,start=3,duration=0.005",
    "target=rate,type=off,start=3.5,duration=0.003",
    "target=state_link,type=delay,value=3,start=4,duration=0.5",
    "target=torque_link,type=delay,value=2,start=4.6,duration=0.3",
    "target=torque_link,type=drop,value=0.3,start=5,duration=0.5",
    "target=angle,type=stuck,start=5.6,duration=0.2",
    "target=rate,type=delay,value=4,start=6,duration=0.3",
    "target=state_link,type=drop,value=0.2,start=6.5,duration=0.3",
    "target=rate,type=scale,value=1.2,start=7,duration=0.5",
];

#[test]
fn every_fault_on_the_pose_and_the_links_at_once_flies_in_lockstep_exactly_as_in_sim() {
    let _pair = one_pair_at_a_time();
    let mut settings = settings(&unique_prefix("quad-faults"), Maneuver::PositionStep, Law::Pbntsmc);
    settings.config.duration = 8.0;
    let clean = simulate_quadrotor(&QuadrotorWorld::config(&settings).unwrap(), |_| Ok(())).unwrap();
    for spec in EVERY_FAULT {
        settings.config.faults.push(parse_fault(spec).unwrap()).unwrap();
    }
    let run = QuadrotorWorld::config(&settings).unwrap();
    let sim = simulate_quadrotor(&run, |_| Ok(())).unwrap();
    let (plant, _) = fly_in_lockstep(&settings);
    assert_eq!(plant.run.exit_cause, ExitCause::Completed);
    // Every judged number, every fault's judgement included, is sim's.
    assert_eq!(plant.run.summary, sim.summary);
    let judged = &sim.summary.faults;
    assert_eq!(judged.len(), EVERY_FAULT.len());
    // The faults did something: the flight is not the clean one.
    assert_ne!(sim.summary.position, clean.summary.position);
    // Five garbage states refused by the controller (each answer replaced by the miss policy's
    // command); three states withheld by `off` (replaced, not refused).
    let counts = |i: usize| (judged[i].during.torques_replaced, judged[i].during.answers_rejected);
    assert_eq!((counts(2), counts(3)), ((5, 5), (3, 0)));
    assert_eq!(judged[0].during.samples, 500);
}

#[test]
fn a_rotor_off_in_lockstep_ends_as_a_crash_with_everything_written_and_replays_identical() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("quadrotor_crash");
    let common = ["--world", "quadrotor", "--scenario", "hover", "--duration", "5", "--fault", "target=rotor,type=off,rotors=1,start=1,duration=10"];
    let sim = attitude_rt(&[&["sim"][..], &common, &["--json", &scratch.arg("sim.json"), "--quiet"]].concat());
    assert_eq!(sim.status.code(), Some(11), "{}", stderr(&sim));
    let (json, csv, file) = (scratch.arg("run.json"), scratch.arg("run.csv"), scratch.arg("run.mcap"));
    let run = attitude_rt(
        &[
            &["run", "--mode", "lockstep", "--rt", "off", "--prefix", &unique_prefix("quadrotor-crash")][..],
            &common,
            &["--json", &json, "--csv", &csv, "--record", &file, "--quiet"],
        ]
        .concat(),
    );
    // The crash's own exit code, from the plant (docs: README "Exit codes").
    assert_eq!(run.status.code(), Some(11), "{}", stderr(&run));
    let (run, sim) = (read_json(Path::new(&json)), read_json(&scratch.file("sim.json")));
    assert_eq!((run["exit_cause"].as_str(), &run["crashed"]), (Some("crashed"), &sim["crashed"]));
    assert!(run["exit_reason"].as_str().unwrap().starts_with("crashed at ") && run["tracking_pass"] == false, "{run}");
    assert_plant_counters(&run);
    // The crash is found in the truth at t_s, after the step of the sample before: the CSV
    // holds every sample stepped, 0 to the one before; the recording replays identical.
    let crashed_at = (run["crashed"]["t_s"].as_f64().unwrap() * 1000.0).round() as usize;
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() - 1;
    assert_eq!(rows, crashed_at, "rows 0..{crashed_at}");
    let sides = replay_identical(&[&file]);
    assert!(sides.len() == 2 && sides.iter().all(|(_, n)| *n > 1000), "{sides:?}");
}

/// Every rotor, IMU and pose-fix fault type, as `[[faults]]` tables' bodies: sixteen, as many
/// as a run holds.
const ROTOR_AND_IMU_FAULTS: [&str; 16] = [
    "target = \"rotor\"\ntype = \"effectiveness\"\nvalue = 0.8\nrotors = [2]\nstart = 0.2\nduration = 0.2",
    "target = \"rotor\"\ntype = \"stuck\"\nrotors = [3]\nstart = 0.5\nduration = 0.1",
    "target = \"rotor\"\ntype = \"limit\"\nvalue = 700.0\nrotors = [1, 3]\nstart = 0.7\nduration = 0.2",
    "target = \"rotor\"\ntype = \"off\"\nrotors = [4]\nstart = 1.0\nduration = 0.01",
    "target = \"gyro\"\ntype = \"bias\"\nvalue = 0.05\naxes = [\"roll\"]\nstart = 1.1\nduration = 0.2",
    "target = \"gyro\"\ntype = \"scale\"\nvalue = 1.1\nstart = 1.2\nduration = 0.2",
    "target = \"gyro\"\ntype = \"noise\"\nvalue = 0.01\nstart = 1.4\nduration = 0.2",
    "target = \"gyro\"\ntype = \"stuck\"\nstart = 1.6\nduration = 0.1",
    "target = \"gyro\"\ntype = \"delay\"\nvalue = 3.0\nstart = 1.8\nduration = 0.1",
    "target = \"accel\"\ntype = \"bias\"\nvalue = 0.2\nstart = 1.1\nduration = 0.2",
    "target = \"accel\"\ntype = \"scale\"\nvalue = 0.9\nstart = 1.3\nduration = 0.2",
    "target = \"accel\"\ntype = \"noise\"\nvalue = 0.1\nstart = 1.5\nduration = 0.2",
    "target = \"accel\"\ntype = \"stuck\"\naxes = [\"yaw\"]\nstart = 1.7\nduration = 0.1",
    "target = \"accel\"\ntype = \"delay\"\nvalue = 2.0\nstart = 1.9\nduration = 0.1",
    "target = \"pose_fix\"\ntype = \"off\"\nstart = 2.1\nduration = 0.2",
    "target = \"pose_fix\"\ntype = \"delay\"\nvalue = 30.0\nstart = 2.4\nduration = 0.2",
];

#[test]
fn run_world_quadrotor_in_lockstep_writes_the_csv_and_judgement_of_sim() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("quadrotor_run_lockstep");
    // The IMU on, and every rotor, IMU and pose-fix fault type at once, flown on the IMU's
    // estimate: the published states (IMU and fix included) and commands must be sim's.
    std::fs::write(
        scratch.file("faults.toml"),
        format!("[quadrotor]\nimu = true\n{}", ROTOR_AND_IMU_FAULTS.map(|f| format!("[[faults]]\n{f}\n")).concat()),
    )
    .unwrap();
    let config = scratch.arg("faults.toml");
    let common =
        ["--world", "quadrotor", "--scenario", "gust", "--controller", "bsmc", "--duration", "3", "--config", &config, "--attitude-source", "imu"];
    let (run_file, sim_file) = (scratch.arg("run.mcap"), scratch.arg("sim.mcap"));
    let sim = attitude_rt(
        &[&["sim"][..], &common, &["--csv", &scratch.arg("sim.csv"), "--json", &scratch.arg("sim.json"), "--record", &sim_file, "--quiet"]].concat(),
    );
    assert_eq!(sim.status.code(), Some(0), "{}", stderr(&sim));
    let prefix = unique_prefix("quadrotor-run");
    let run = attitude_rt(
        &[
            &["run", "--mode", "lockstep", "--rt", "off", "--prefix", &prefix][..],
            &common,
            &["--csv", &scratch.arg("run.csv"), "--json", &scratch.arg("run.json"), "--record", &run_file],
        ]
        .concat(),
    );
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    assert_eq!(std::fs::read_to_string(scratch.file("run.csv")).unwrap(), std::fs::read_to_string(scratch.file("sim.csv")).unwrap());
    let (run, sim) = (read_json(&scratch.file("run.json")), read_json(&scratch.file("sim.json")));
    assert_plant_counters(&run);
    for key in [
        "position",
        "max_tilt",
        "effort",
        "command_spread",
        "saturation",
        "reported_max_lambda1",
        "final_position",
        "tracking_pass",
        "tracking_verdict",
    ] {
        assert_eq!(run[key], sim[key], "{key}");
    }
    assert_eq!((run["world"].as_str(), run["judged_law"].as_str()), (Some("quadrotor"), Some("bsmc")));
    assert_eq!((run["attitude_source"].as_str(), &run["reported_estimate_error"]), (Some("imu"), &sim["reported_estimate_error"]));
    assert_recorded_as_sim(&run_file, &sim_file);
    assert_decoded_as_the_csv(&run_file, &run, &scratch.file("run.csv"), 0..0);
}

/// The lockstep run's recording has sim's published states and sent rotor commands (its stamps
/// aside), and both replay identical on both sides.
fn assert_recorded_as_sim(run_file: &str, sim_file: &str) {
    let published = |file: &str| -> Vec<QuadrotorStateMsg> {
        let states: Vec<QuadrotorStateMsg> = Recorded::open(Path::new(file)).unwrap().decode(Channel::PlantState).unwrap();
        states
            .into_iter()
            .filter(|s| s.event == state_event::PUBLISHED)
            .map(|s| QuadrotorStateMsg { seen_ns: 0, sample: QuadrotorStateSample { t_pub_ns: 0, ..s.sample }, ..s })
            .collect()
    };
    let (run, sim) = (published(run_file), published(sim_file));
    assert_eq!(run.len(), 3001);
    assert!(run == sim, "the lockstep plant published other states than sim");
    let commands = |file: &str| -> Vec<[u64; 4]> {
        let sent: Vec<RotorsMsg> = Recorded::open(Path::new(file)).unwrap().decode(Channel::ControllerTorque).unwrap();
        sent.into_iter().filter(|t| t.event == torque_event::SENT).map(|t| t.sample.omega.map(f64::to_bits)).collect()
    };
    assert_eq!(commands(run_file), commands(sim_file));
    let sides = replay_identical(&[run_file, sim_file]);
    assert_eq!(sides.iter().map(|(_, n)| *n).collect::<Vec<_>>(), [3001; 4], "{sides:?}");
}

/// The Python `mcap` packages decode every message of `file` from its own definitions: the
/// counts are the report's, the positions (but those of the samples a state-link delay sent
/// late, `delayed`) and the rotor commands the CSV's, exact f64.
fn assert_decoded_as_the_csv(file: &str, report: &serde_json::Value, csv: &Path, delayed: std::ops::Range<usize>) {
    let decoded = read_with_python(file);
    for (topic, written) in report["recording"]["written"].as_object().unwrap() {
        assert_eq!(decoded["counts"][topic].as_u64().unwrap_or(0), written.as_u64().unwrap(), "{topic}");
    }
    let exact = |v: &serde_json::Value| v.as_str().unwrap().parse::<f64>().unwrap().to_bits();
    let states = decoded["states"].as_array().unwrap();
    assert_eq!(states.len(), 3001);
    for (axis, name) in ["x", "y", "z"].into_iter().enumerate() {
        let column = csv_column(csv, name);
        for state in states {
            let k = state["seq"].as_u64().unwrap() as usize;
            if !delayed.contains(&k) {
                assert_eq!(exact(&state["position"][axis]), column[k].1.to_bits(), "{name} at {k}");
            }
        }
    }
    // c1..c4 are the commands applied over the interval that starts at the row's sample.
    for (rotor, name) in ["c1", "c2", "c3", "c4"].into_iter().enumerate() {
        let column = csv_column(csv, name);
        for step in decoded["steps"].as_array().unwrap() {
            let k = step["k"].as_u64().unwrap() as usize;
            assert_eq!(exact(&step["rotors"][rotor]), column[k].1.to_bits(), "{name} at {k}");
        }
    }
}

#[test]
fn a_real_time_quadrotor_run_accounts_for_every_state_and_attributes_its_misses() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("quadrotor_realtime");
    let prefix = unique_prefix("quadrotor-realtime");
    let run = attitude_rt(&[
        "run",
        "--mode",
        "realtime",
        "--world",
        "quadrotor",
        "--scenario",
        "hover",
        "--duration",
        "2",
        "--wait",
        "event",
        "--rt",
        "off",
        "--prefix",
        &prefix,
        "--record",
        &scratch.arg("rt.mcap"),
        "--json",
        &scratch.arg("rt.json"),
        "--controller-json",
        &scratch.arg("controller.json"),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let report = read_json(&scratch.file("rt.json"));
    assert_eq!(
        (report["world"].as_str(), report["samples"].as_u64(), report["exit_cause"].as_str()),
        (Some("quadrotor"), Some(2001), Some("completed"))
    );
    let t = &report["transport"];
    let count = |key: &str| t[key].as_u64().unwrap();
    // Every state is answered in time or counted late; every rotor command received answered
    // its state in time or was discarded as late.
    assert_eq!(count("published"), 2001);
    assert_eq!(count("answered") + count("late"), count("published"));
    assert_eq!(count("answered") + count("late_answers_discarded"), count("received"));
    // Every state and rotor command is accounted for, every miss charged to one class, on both
    // sides: the identities every world's counters keep (tests/common).
    assert_plant_counters(&report);
    let controller = read_json(&scratch.file("controller.json"));
    assert_controller_counters(&controller);
    // Recorded whole (the ring holds 2 s of records), it replays identical on both sides.
    let file = scratch.arg("rt.mcap");
    for side in [&report, &controller] {
        assert_eq!(side["recording"]["dropped"], 0, "{}", side["recording"]);
    }
    assert_eq!(
        replay_identical(&[&file]),
        vec![(format!("{file}: plant"), count("published")), (format!("{file}: controller"), stepped_on(&controller))]
    );
    for side in [&report, &controller] {
        let v = &side["verdict"];
        // The software verdict is the own overruns' (attribution.rs): a cycle the machine
        // stalled or the peer delayed does not fail it.
        assert_eq!(v["software_pass"], v["classes"]["own_overrun"] == 0, "{v}");
    }
}
