//! The settings document: defaults, round trips, refusals.

use super::*;
use attitude_plant::quadrotor::Layout;

#[test]
fn a_document_without_process_tables_is_the_defaults() {
    let s = Settings::from_toml("rate_hz = 2000\n").unwrap();
    assert_eq!(s.config.rate_hz, 2000.0);
    assert_eq!((s.transport, s.plant_process, s.controller_process), Default::default());
}

#[test]
fn round_trip_is_exact_with_every_table_set() {
    let s = Settings {
        config: SimConfig { rate_hz: 500.0, ..SimConfig::default() },
        transport: TransportSettings {
            prefix: Some("p/q".into()),
            wait: Wait::Hybrid,
            hybrid_margin: Some(Duration::from_micros(7)),
            warm_path: false,
            connect_timeout: Duration::from_millis(300),
            fifo_priority: Some(0),
            budget: Some(Duration::from_micros(300)),
            fail_on_miss: true,
            ..TransportSettings::default()
        },
        plant_process: PlantProcessSettings { cpu: Some(1), mode: Mode::Realtime, spin_margin: Some(Duration::from_micros(40)) },
        controller_process: ControllerProcessSettings {
            cpu: Some(0),
            on_plant_loss: PlantLoss::Wait,
            max_state_age: Some(Duration::from_micros(900)),
            busy_step: Some(BusyStep { busy: Duration::from_micros(300), every: 50 }),
        },
        quadrotor: Some(QuadrotorConfig {
            layout: Layout::X,
            tau_m: 0.0,
            rotor_speeds: Some([1.0, 2.0, 3.0, 0.5]),
            imu: true,
            ..QuadrotorConfig::default()
        }),
        flight: Some(FlightSettings {
            scenario: attitude_closed_loop::quadrotor::Maneuver::Circle,
            judge: attitude_closed_loop::quadrotor::JudgeLimits { angle_limit: 0.4, j9: [0.1, 0.2, 0.3], ..Default::default() },
            attitude_source: attitude_controller::flight::estimator::AttitudeSource::Imu,
            pose_fix: attitude_closed_loop::quadrotor::PoseFixSettings { rate_hz: 100.0, latency: 3 },
        }),
    };
    assert_eq!(Settings::from_toml(&s.to_toml()).unwrap(), s);
}

#[test]
fn unknown_keys_and_bad_values_name_their_table() {
    let err = Settings::from_toml("[transport]\nwiat = \"poll\"\n").unwrap_err().to_string();
    assert!(err.contains("[transport]") && err.contains("wiat"), "{err}");
    let err = Settings::from_toml("[plant_process]\nmode = \"fast\"\n").unwrap_err().to_string();
    assert!(err.contains("[plant_process]") && err.contains("fast"), "{err}");
    for (text, what) in [("[transport]\nconnect_timeout = -1.0\n", "-1"), ("[transport]\npeer_timeout = nan\n", "NaN")] {
        let err = Settings::from_toml(text).unwrap_err().to_string();
        assert!(err.contains("[transport]") && err.contains(what) && err.contains("seconds"), "{text}: {err}");
    }
    for (text, field) in [
        ("[transport]\nconnect_timeout = 0.0\n", "transport.connect_timeout"),
        ("[transport]\npeer_timeout = 0\n", "transport.peer_timeout"),
        ("[transport]\nfifo_priority = 100\n", "transport.fifo_priority"),
        ("[transport]\nsilence_periods = 0\n", "transport.silence_periods"),
        ("[transport]\nlockstep_silence_ms = 0\n", "transport.lockstep_silence_ms"),
        ("[transport]\npeer_clock = \"other\"\n[controller_process]\nmax_state_age_us = 900\n", "controller_process.max_state_age_us"),
        ("[actuation]\nmiss_limit = 0\n", "actuation.miss_limit"),
        ("[actuation]\ntorque_limit = inf\n", "actuation.torque_limit"),
    ] {
        let err = Settings::from_toml(text).unwrap().validate().unwrap_err().to_string();
        assert!(err.starts_with(field), "{text}: {err}");
    }
}

#[test]
fn each_side_is_pinned_to_its_own_cpu() {
    let mut s = Settings::default();
    s.plant_process.cpu = Some(5);
    s.controller_process.cpu = Some(6);
    assert_eq!(s.rt_request(Role::Plant).cpu, Some(5));
    assert_eq!(s.rt_request(Role::Controller).cpu, Some(6));
    s.transport.rt = RtChoice::Off;
    s.transport.fifo_priority = Some(0);
    let off = s.rt_request(Role::Plant);
    assert_eq!((off.cpu, off.fifo_priority, off.lock_memory), (Some(5), None, false));
}

#[test]
fn fifo_is_chosen_only_for_a_side_that_does_not_poll_without_end() {
    let mut s = Settings::default();
    s.transport.fifo_priority = None;
    assert_eq!((s.busy_polls(Role::Plant), s.busy_polls(Role::Controller)), (true, true));
    s.plant_process.mode = Mode::Realtime;
    assert_eq!((s.busy_polls(Role::Plant), s.busy_polls(Role::Controller)), (false, true));
    s.transport.wait = Wait::Hybrid;
    assert_eq!((s.busy_polls(Role::Plant), s.busy_polls(Role::Controller)), (false, false));
}

#[test]
fn budgets_are_the_given_durations_else_the_periods_share() {
    let mut s = Settings::default();
    s.config.rate_hz = 1000.0;
    assert_eq!(s.budgets(), Budgets { round_trip_ns: 500_000, compute_ns: 100_000, wake_ns: 100_000 });
    s.transport.compute_budget = Some(Duration::from_micros(30));
    assert_eq!(s.budgets().compute_ns, 30_000);
    let text = s.to_toml();
    assert!(text.contains("compute_budget_us = 30"), "{text}");
}

fn same_names<T: clap::ValueEnum + Serialize>() {
    for v in T::value_variants() {
        let cli = v.to_possible_value().unwrap().get_name().to_string();
        assert_eq!(serde_json::to_value(v).unwrap(), serde_json::Value::String(cli));
    }
}

#[test]
fn command_line_names_are_the_config_names() {
    same_names::<attitude_controller::Law>();
    same_names::<attitude_controller::Adaptation>();
    same_names::<attitude_controller::BarrierForm>();
    same_names::<attitude_plant::DisturbanceAxes>();
    same_names::<attitude_closed_loop::sim_config::Scenario>();
    same_names::<attitude_closed_loop::actuation::MissPolicy>();
    same_names::<Mode>();
    same_names::<PlantLoss>();
    same_names::<Wait>();
    same_names::<RtChoice>();
}
