//! Plant and controller as two real OS processes over iceoryx2.

mod common;

use attitude_bridge::transport::PlantEndpoint;
use attitude_wire::samples::{StateSample, STATE_FLAG_LAST, TORQUE_STATUS_OK, TORQUE_STATUS_STATE_REJECTED};
use common::{
    all_axes, assert_controller_counters, assert_plant_counters, assert_same_samples, assert_tracking_verdict, attitude_rt, command,
    controller_and_hand_plant, one_pair_at_a_time, read_json, stderr, stdout, unique_prefix, Scratch,
};
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

#[test]
fn lockstep_run_equals_sim_bit_for_bit_for_every_controller() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("lockstep_equals_sim");
    for law in ["pbntsmc", "bntsmc", "bsmc"] {
        let prefix = unique_prefix(&format!("lockstep-{law}"));
        let run = attitude_rt(&[
            "run",
            "--controller",
            law,
            "--mode",
            "lockstep",
            "--prefix",
            &prefix,
            "--rt",
            "off",
            "--json",
            &scratch.arg("run.json"),
            "--csv",
            &scratch.arg("run.csv"),
        ]);
        assert!(run.status.success(), "{law}: {}", stderr(&run));
        let sim = attitude_rt(&["sim", "--controller", law, "--json", &scratch.arg("sim.json"), "--csv", &scratch.arg("sim.csv")]);
        assert!(sim.status.success(), "{}", stderr(&sim));

        let run_json = read_json(&scratch.file("run.json"));
        assert_plant_counters(&run_json);
        let sim_json = read_json(&scratch.file("sim.json"));
        assert_eq!(all_axes(&run_json), sim_json["axes"], "{law}: metrics differ");
        assert_eq!(run_json["samples"], sim_json["samples"]);
        assert_eq!(run_json["samples"], 10_001);
        assert_same_samples(&scratch.file("run.csv"), &scratch.file("sim.csv"));

        let transport = &run_json["transport"];
        assert_eq!(transport["published"], 10_001);
        assert_eq!(transport["answered"], 10_001);
        assert_eq!(transport["late"], 0);
        let report = stdout(&run);
        assert!(report.contains("RMSE") && report.contains("answered 10001"), "{report}");
        assert_tracking_verdict(&run_json, &report, false);
        assert_tracking_verdict(&sim_json, &stdout(&sim), true);
        assert_eq!(run_json["tracking_verdict"], sim_json["tracking_verdict"], "{law}");
    }
}

#[test]
fn a_diverging_lockstep_run_equals_sim_bit_for_bit() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("diverging_equals_sim");
    // The paper's adaptation signs without projection diverge within 0.1 s. On the way the law
    // asks for more than the plant's 5 N·m: a controller allowed 1000 N·m has those torques
    // replaced by the miss policy; ours by default saturates at 5 N·m instead.
    let unsaturated = scratch.file("unsaturated.toml");
    std::fs::write(&unsaturated, "[controller]\ntorque_limit = 1000.0\n").unwrap();
    let unsaturated = ["--config", unsaturated.to_str().unwrap()];
    for (on_miss, config) in [("hold", &unsaturated[..]), ("safe", &unsaturated[..]), ("hold", &[][..])] {
        let diverging = [&["--adapt", "paper", "--projection", "off", "--on-miss", on_miss][..], config].concat();
        let run = attitude_rt(
            &[
                &["run", "--rt", "off", "--prefix", &unique_prefix(&format!("diverging-{on_miss}"))][..],
                &diverging,
                &["--json", &scratch.arg("run.json"), "--csv", &scratch.arg("run.csv")],
            ]
            .concat(),
        );
        assert!(run.status.success(), "{on_miss}: {}", stderr(&run));
        let sim = attitude_rt(&[&["sim"][..], &diverging, &["--json", &scratch.arg("sim.json"), "--csv", &scratch.arg("sim.csv")]].concat());
        assert!(sim.status.success(), "{on_miss}: {}", stderr(&sim));
        let (run_json, sim_json) = (read_json(&scratch.file("run.json")), read_json(&scratch.file("sim.json")));
        assert_plant_counters(&run_json);
        assert_eq!(run_json["diverged"], true, "{on_miss}");
        for key in ["diverged_at", "diverged_by", "samples", "torques_replaced"] {
            assert_eq!(run_json[key], sim_json[key], "{on_miss}: {key} differs");
        }
        assert_eq!(all_axes(&run_json), sim_json["axes"], "{on_miss}: metrics differ");
        assert_tracking_verdict(&run_json, &stdout(&run), false);
        assert_tracking_verdict(&sim_json, &stdout(&sim), true);
        assert_eq!(run_json["tracking_verdict"], sim_json["tracking_verdict"], "{on_miss}");
        let replaced = sim_json["torques_replaced"].as_u64().unwrap();
        assert_eq!(replaced > 0, !config.is_empty(), "{on_miss} {config:?}: {replaced} torques replaced");
        assert_same_samples(&scratch.file("run.csv"), &scratch.file("sim.csv"));
    }
}

#[test]
fn run_hands_both_children_the_resolved_settings_and_their_cpus() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("resolved_settings");
    let config = scratch.file("run.toml");
    std::fs::write(&config, "duration = 0.3\n[transport]\nbudget_us = 400\nwait = \"event\"\n[plant_process]\nmode = \"realtime\"\n").unwrap();
    // The automatic choice pins the plant to the first CPU and the controller to the last: ask
    // for the opposite.
    let run = attitude_rt(&[
        "run",
        "--config",
        config.to_str().unwrap(),
        "--cpu",
        "1,0",
        "--compute-budget-us",
        "700",
        "--prefix",
        &unique_prefix("resolved"),
        "--json",
        &scratch.arg("plant.json"),
        "--controller-json",
        &scratch.arg("controller.json"),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let plant = read_json(&scratch.file("plant.json"));
    let controller = read_json(&scratch.file("controller.json"));
    assert_plant_counters(&plant);
    assert_controller_counters(&controller);
    assert_eq!(plant["transport"]["mode"], "realtime");
    assert_eq!(plant["samples"], 301);
    for (who, report, cpu) in [("plant", &plant, 1), ("controller", &controller, 0)] {
        let budgets = &report["verdict"]["budgets"];
        assert_eq!((budgets["round_trip_ns"].as_u64(), budgets["compute_ns"].as_u64()), (Some(400_000), Some(700_000)), "{who}");
        let pin = report["realtime"]["settings"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["setting"].as_str().unwrap().starts_with("pin to cpu"))
            .unwrap_or_else(|| panic!("{who}: no pinning requested"));
        assert_eq!(pin["setting"], format!("pin to cpu {cpu}"), "{who}");
        assert_eq!(pin["in_force"], true, "{who}: {pin}");
    }
}

#[test]
fn realtime_run_accounts_for_every_state() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("realtime_accounts");
    let prefix = unique_prefix("realtime");
    let run = attitude_rt(&[
        "run",
        "--mode",
        "realtime",
        "--duration",
        "1",
        "--wait",
        "event",
        "--rt",
        "off",
        "--prefix",
        &prefix,
        "--json",
        &scratch.arg("rt.json"),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let report = read_json(&scratch.file("rt.json"));
    assert_plant_counters(&report);
    assert_tracking_verdict(&report, &stdout(&run), false);
    assert_eq!(report["diverged"], false);
    assert_eq!(report["samples"], 1001);
    let t = &report["transport"];
    let count = |key: &str| t[key].as_u64().unwrap();
    // Every state is either answered in time or counted late (its torque held), and every
    // torque received either answered its state in time or was discarded as late.
    assert_eq!(count("published"), 1001);
    assert_eq!(count("answered") + count("late"), count("published"));
    assert_eq!(count("answered") + count("late_answers_discarded"), count("received"));
    assert_eq!(t["mode"], "realtime");
    // Without --spin-margin-us the plant measured its sleeps and chose its margin from them.
    let calibration = &t["spin_calibration"];
    assert_eq!(calibration["sleeps"], 200, "{t}");
    // The report gives the margin in µs as the chosen nanoseconds divided by 1000 in f64, so the
    // nanoseconds come back by rounding (128550 ns reads 128.55 µs, times 1000 is 128550.00000000001).
    let margin_ns = (t["spin_margin_us"].as_f64().unwrap() * 1000.0).round() as u64;
    assert_eq!(Some(margin_ns), calibration["margin_ns"].as_u64(), "{t}");
    assert!(t["spin_margin_us"].as_f64().unwrap() > 0.0 && t["spin_margin_us"].as_f64().unwrap() <= 250.0, "{t}");
}

#[test]
fn runs_on_different_prefixes_do_not_see_each_other() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("prefix_isolation");
    // Blocking waits, so that two pairs at once do not busy-poll both cores.
    let start = |name: &str, scenario: &str| {
        command(&[
            "run",
            "--scenario",
            scenario,
            "--duration",
            "2",
            "--wait",
            "event",
            "--rt",
            "off",
            "--prefix",
            &unique_prefix(name),
            "--json",
            &scratch.arg(&format!("{name}.json")),
        ])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap()
    };
    let mut a = start("isolation-a", "nominal");
    let mut b = start("isolation-b", "chirp_b");
    assert!(a.wait().unwrap().success());
    assert!(b.wait().unwrap().success());
    for (name, scenario) in [("isolation-a", "nominal"), ("isolation-b", "chirp_b")] {
        let sim = attitude_rt(&["sim", "--scenario", scenario, "--duration", "2", "--json", &scratch.arg("sim.json")]);
        assert!(sim.status.success());
        let run = read_json(&scratch.file(&format!("{name}.json")));
        assert_eq!(all_axes(&run), read_json(&scratch.file("sim.json"))["axes"], "{name} saw foreign samples");
        assert_plant_counters(&run);
        // Every torque beyond one per state is its own controller's answer to a state the plant
        // republished after a silence (two pairs share two cores), taken twice: nothing foreign.
        let t = &run["transport"];
        let extra = t["received"].as_u64().unwrap() - 2001;
        assert_eq!(t["rejected"]["seq_past"].as_u64(), Some(extra), "{name}: {t}");
        assert_eq!(t["answered"], 2001, "{name}");
    }
}

#[test]
fn a_state_of_another_wire_version_is_rejected_counted_and_answered() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("version");
    let prefix = unique_prefix("version");
    let (controller, mut plant) = controller_and_hand_plant(&prefix, &scratch.arg("controller.json"));
    let answer = |plant: &mut PlantEndpoint<ipc::Service>, sample: StateSample| {
        plant.send(&sample).unwrap();
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            if let Some(torque) = plant.try_receive().unwrap() {
                return torque;
            }
            assert!(Instant::now() < deadline, "no answer to seq {}", sample.seq);
            std::thread::sleep(Duration::from_micros(100));
        }
    };
    let valid = StateSample { period_ns: 1_000_000, t_pub_ns: attitude_bridge::clock::monotonic_ns(), ..StateSample::blank() };
    let foreign = answer(&mut plant, StateSample { version: 1, ..valid });
    assert_eq!((foreign.seq, foreign.status, foreign.torque), (0, TORQUE_STATUS_STATE_REJECTED, [0.0; 3]));
    let last = StateSample { seq: 1, flags: STATE_FLAG_LAST, t_pub_ns: attitude_bridge::clock::monotonic_ns(), ..valid };
    assert_eq!(answer(&mut plant, last).status, TORQUE_STATUS_OK);
    drop(plant);
    let out = controller.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("controller.json"));
    assert_controller_counters(&report);
    assert_eq!(report["rejected"]["wrong_version"], 1);
    assert_eq!(report["published"], 2);
}

/// The controller's message when `prefix/state` was created with the payload `T`: exit code 8
/// and the message on stderr.
fn refused_state_payload<T: ZeroCopySend + core::fmt::Debug + Copy + 'static>(prefix: &str) -> String {
    let node = NodeBuilder::new().config(&Config::default()).create::<ipc::Service>().unwrap();
    let name: ServiceName = format!("{prefix}/state").as_str().try_into().unwrap();
    let _service = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .max_publishers(1)
        .max_subscribers(8)
        .subscriber_max_buffer_size(4)
        .history_size(0)
        .create()
        .unwrap();
    let out = attitude_rt(&["controller", "--prefix", prefix, "--rt", "off", "--connect-timeout", "1"]);
    assert_eq!(out.status.code(), Some(8), "the code of an incompatible peer");
    let message = stderr(&out);
    assert!(message.contains("incompatible payload") && message.contains(&format!("{prefix}/state")), "{message}");
    message
}

#[test]
fn a_service_with_a_foreign_layout_is_refused() {
    let _pair = one_pair_at_a_time();

    /// A peer of wire version 2: the state without the reference and the judge (136 bytes).
    #[repr(C)]
    #[derive(Debug, Clone, Copy, ZeroCopySend)]
    #[type_name("attitude_rt::StateSample.v2")]
    struct OlderVersion {
        head: [u64; 5],
        values: [f64; 12],
    }

    /// Our type name over another layout.
    #[repr(C)]
    #[derive(Debug, Clone, Copy, ZeroCopySend)]
    #[type_name("attitude_rt::StateSample.v3")]
    struct Imposter {
        version: u32,
        angle: f32,
    }

    // A v2 peer: the message names its type (wire version 2, 136 bytes) and ours.
    let message = refused_state_payload::<OlderVersion>(&unique_prefix("layout-v2"));
    assert!(message.contains("'attitude_rt::StateSample.v2' (136 bytes)") && message.contains("wire version 3"), "{message}");
    // Our own type name with 8 bytes: not another version, another size.
    let message = refused_state_payload::<Imposter>(&unique_prefix("layout-size"));
    assert!(message.contains("size is 8 bytes") && message.contains("foreign layout under our type name"), "{message}");
    assert!(!message.contains("another wire version"), "{message}");
}

#[test]
fn lockstep_run_equals_sim_bit_for_bit_with_every_fault_type() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("faults_lockstep");
    // Every type at once, in one schedule (and the sensor types alone, whose faulted
    // measurements the other faults would hide). Noise and drops are seeded: as deterministic
    // as the rest. Mild enough that the run does not diverge (a 200 ms stuck yaw angle makes
    // PBNTSMC diverge: the equality would then cover only the first second).
    let sensors = [
        "target=angle,type=bias,value=0.02,axes=roll,start=0.5,duration=0.3",
        "target=rate,type=scale,value=1.1,axes=pitch,start=0.6,duration=0.3",
        "target=angle,type=stuck,axes=yaw,start=0.7,duration=0.02",
        "target=rate,type=delay,value=3,axes=roll,start=0.9,duration=0.2",
        "target=rate,type=noise,value=0.001,start=1.0,duration=0.3,seed=7",
        "target=angle,type=garbage,axes=pitch,start=1.2,duration=0.005",
        "target=rate,type=off,start=1.4,duration=0.01",
    ];
    let others = [
        "target=actuator,type=effectiveness,value=0.5,axes=roll,start=0.5,duration=0.5",
        "target=actuator,type=stuck,axes=pitch,start=0.6,duration=0.1",
        "target=actuator,type=offset,value=0.01,axes=yaw,start=0.8,duration=0.2",
        "target=actuator,type=limit,value=0.02,start=1.0,duration=0.2",
        "target=state_link,type=drop,value=0.2,start=1.2,duration=0.2,seed=3",
        "target=torque_link,type=drop,value=0.2,start=1.3,duration=0.2,seed=4",
        "target=torque_link,type=delay,value=2,start=1.6,duration=0.2",
        "target=state_link,type=delay,value=3,start=1.7,duration=0.1",
    ];
    let all: Vec<&str> = sensors.iter().chain(&others).copied().collect();
    let schedules: [&[&str]; 2] = [&sensors, &all];
    for (i, schedule) in schedules.iter().enumerate() {
        let faults: Vec<&str> = schedule.iter().flat_map(|f| ["--fault", f]).collect();
        let common = [&["--duration", "2", "--scenario", "chirp_b"][..], &faults].concat();
        let run = attitude_rt(
            &[
                &["run", "--rt", "off", "--prefix", &unique_prefix(&format!("faults-{i}"))][..],
                &common,
                &["--json", &scratch.arg(&format!("run{i}.json")), "--csv", &scratch.arg(&format!("run{i}.csv"))],
            ]
            .concat(),
        );
        assert!(run.status.success(), "schedule {i}: {}", stderr(&run));
        let sim = attitude_rt(
            &[&["sim"][..], &common, &["--json", &scratch.arg(&format!("sim{i}.json")), "--csv", &scratch.arg(&format!("sim{i}.csv"))]].concat(),
        );
        assert!(sim.status.success(), "schedule {i}: {}", stderr(&sim));
        let (run_json, sim_json) = (read_json(&scratch.file(&format!("run{i}.json"))), read_json(&scratch.file(&format!("sim{i}.json"))));
        assert_plant_counters(&run_json);
        assert_eq!(all_axes(&run_json), sim_json["axes"], "schedule {i}: metrics differ");
        assert_eq!(run_json["torques_replaced"], sim_json["torques_replaced"], "schedule {i}");
        // The judgement of every fault too, one per scheduled fault.
        assert_eq!(run_json["faults"], sim_json["faults"], "schedule {i}");
        assert_eq!(run_json["faults"].as_array().map(Vec::len), Some(schedule.len()), "schedule {i}");
        assert_same_samples(&scratch.file(&format!("run{i}.csv")), &scratch.file(&format!("sim{i}.csv")));
        assert_eq!(run_json["diverged"], false, "schedule {i}");
        let t = &run_json["transport"];
        if i == 0 {
            // 10 samples of `off`; the garbage states were refused by the controller, answered
            // with status 1, and replaced by the miss policy.
            assert_eq!(t["states_withheld"], 10, "{t}");
            assert_eq!(t["rejected"]["controller_refused"], 5, "{t}");
            // The windows that hold the garbage samples count them: the garbage fault's and the
            // noise's around it.
            let rejected: Vec<u64> =
                run_json["faults"].as_array().unwrap().iter().map(|f| f["during"]["answers_rejected"].as_u64().unwrap()).collect();
            assert_eq!(rejected, [0, 0, 0, 0, 5, 5, 0], "{rejected:?}");
        } else {
            assert!(t["states_withheld"].as_u64().unwrap() > 10 && t["torques_dropped"].as_u64().unwrap() > 0, "{t}");
        }
    }
}
