//! The quadrotor through the two process loops: its own wire samples over iceoryx2, the flight
//! stack in the controller process, the plant judging. Lockstep equals `sim` bit for bit for
//! every law in every scenario, through the library and through `run`.

mod common;

use attitude_closed_loop::quadrotor::FlightSettings;
use attitude_closed_loop::quadrotor::{simulate_quadrotor, FlightControl, Maneuver, QuadrotorWorld};
use attitude_controller::Law;
use attitude_rt::exit::ExitCause;
use attitude_rt::processes::{run_controller, run_plant, Outputs, PlantWorld};
use attitude_rt::settings::{Mode, PlantProcessSettings, RtChoice, Settings, TransportSettings};
use common::{assert_controller_counters, assert_plant_counters, attitude_rt, one_pair_at_a_time, read_json, stderr, unique_prefix, Scratch};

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

#[test]
fn every_law_flies_every_scenario_in_lockstep_exactly_as_in_sim() {
    let _pair = one_pair_at_a_time();
    for maneuver in Maneuver::ALL {
        for law in Law::ALL {
            let settings = settings(&unique_prefix(&format!("quad-{}-{}", maneuver.name(), law.name())), maneuver, law);
            let run = QuadrotorWorld::config(&settings).unwrap();
            let sim = simulate_quadrotor(&run, |_| Ok(())).unwrap();
            let outputs = Outputs::default();
            let controller = {
                let (settings, outputs) = (settings.clone(), outputs.clone());
                std::thread::spawn(move || run_controller::<FlightControl>(&settings, &outputs).unwrap())
            };
            let plant = run_plant::<QuadrotorWorld>(&settings, &outputs).unwrap();
            let controller = controller.join().unwrap();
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
fn run_world_quadrotor_in_lockstep_writes_the_csv_and_judgement_of_sim() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("quadrotor_run_lockstep");
    let common = ["--world", "quadrotor", "--scenario", "gust", "--controller", "bsmc", "--duration", "3"];
    let sim = attitude_rt(&[&["sim"][..], &common, &["--csv", &scratch.arg("sim.csv"), "--json", &scratch.arg("sim.json"), "--quiet"]].concat());
    assert_eq!(sim.status.code(), Some(0), "{}", stderr(&sim));
    let prefix = unique_prefix("quadrotor-run");
    let run = attitude_rt(
        &[
            &["run", "--mode", "lockstep", "--rt", "off", "--prefix", &prefix][..],
            &common,
            &["--csv", &scratch.arg("run.csv"), "--json", &scratch.arg("run.json")],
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
    // Not recorded yet: refused before either process starts.
    let recorded = attitude_rt(&["run", "--mode", "lockstep", "--rt", "off", "--world", "quadrotor", "--record", &scratch.arg("r.mcap")]);
    assert!(recorded.status.code() == Some(2) && stderr(&recorded).contains("not recorded yet"), "{}", stderr(&recorded));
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
    for side in [&report, &controller] {
        let v = &side["verdict"];
        // The software verdict is the own overruns' (attribution.rs): a cycle the machine
        // stalled or the peer delayed does not fail it.
        assert_eq!(v["software_pass"], v["classes"]["own_overrun"] == 0, "{v}");
    }
}
