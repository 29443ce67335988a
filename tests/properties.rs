//! Property tests: the sample checks and the control step never panic on arbitrary f64 input
//! (NaN, ±Inf, subnormals, huge values), and what they let through is always finite.
//!
//! The checks of the wire run on a fixed seed and count the samples they accepted: a property
//! of accepted samples holds of none if none is accepted, so each test also asserts that its
//! strategy reaches the accepting path (and the refusing one) often enough to mean something.

use attitude_closed_loop::actuation::Actuation;
use attitude_controller::{AttitudeController, ControlInput, ControllerConfig, Law};
use attitude_model::AttitudeState;
use attitude_wire::header::CommandWire;
use attitude_wire::samples::{StateSample, TorqueSample, WIRE_VERSION};
use attitude_wire::validate::FUTURE_TOLERANCE_NS;
use attitude_wire::validate::{check_state, check_torque, PeerClock};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::Cell;

/// Any f64, with the special values over-represented.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MIN_POSITIVE / 2.0),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN),
        -1e300..1e300f64,
        -10.0..10.0f64,
        any::<f64>(),
    ]
}

fn any_state() -> impl Strategy<Value = AttitudeState> {
    (prop::array::uniform3(any_f64()), prop::array::uniform3(any_f64())).prop_map(|(angle, rate)| AttitudeState { angle, rate })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn the_control_step_answers_finite_or_refuses(
        law in prop::sample::select(Law::ALL.to_vec()),
        warm_up in prop::collection::vec(any_state(), 0..5),
        x in any_state(),
        setpoint in prop::array::uniform3(prop_oneof![Just(0.3), any_f64()]),
        applied in prop::option::of(prop::array::uniform3(any_f64())),
        sample in prop_oneof![Just(5u64), any::<u64>()],
        dt in prop_oneof![Just(1e-3), any_f64()],
    ) {
        let mut controller = AttitudeController::new(ControllerConfig { law, ..ControllerConfig::default() }).unwrap();
        let setpoints = [0.3, 0.25, 0.2];
        for (k, w) in warm_up.iter().enumerate() {
            let _ = controller.step(1e-3, &ControlInput::new(k as u64, *w, setpoints));
        }
        let before = controller.clone();
        let input = ControlInput { applied_torque: applied, ..ControlInput::new(sample, x, setpoint) };
        match controller.step(dt, &input) {
            Ok(out) => prop_assert!(out.torque.iter().all(|u| u.is_finite())),
            Err(_) => {
                // A refused step changes nothing: the next good step answers as if it never came.
                let good = ControlInput::new(u64::MAX, AttitudeState::default(), setpoints);
                let mut untouched = before;
                prop_assert_eq!(controller.step(1e-3, &good), untouched.step(1e-3, &good));
            }
        }
    }
}

/// Cases each wire property draws, on a fixed seed so that the counts below are the same in
/// every run.
const CASES: u32 = 2000;

fn runner() -> TestRunner {
    TestRunner::new_with_rng(Config::with_cases(CASES), TestRng::deterministic_rng(RngAlgorithm::ChaCha))
}

/// An f64 that is usually an attitude angle and otherwise anything.
fn mostly_in(range: f64) -> impl Strategy<Value = f64> {
    prop_oneof![3 => -range..range, 1 => any_f64()]
}

/// Draws `valid` three times in four, anything the other time.
fn mostly<T: core::fmt::Debug + Clone + 'static>(valid: T, any: impl Strategy<Value = T> + 'static) -> impl Strategy<Value = T> {
    prop_oneof![3 => Just(valid), 1 => any]
}

/// Accepted and refused cases of a run: each must be at least `CASES / 40` (50). The
/// strategies draw each of a sample's conditions valid about three times in four: about 8 % of
/// states (five angles and set-points in the domain, four finite values more, version, period,
/// stamp) and 0.75⁴ ≈ 32 % of torques (version, status, echo, stamp) pass. A floor of 2.5 %
/// fails only when a strategy or the check stops reaching one of the paths.
fn assert_both_paths(accepted: u32, what: &str) {
    let floor = CASES / 40;
    assert!(accepted >= floor, "{what}: only {accepted} of {CASES} accepted: the property was barely checked");
    assert!(CASES - accepted >= floor, "{what}: only {} of {CASES} refused", CASES - accepted);
}

#[test]
fn accepted_states_are_finite_and_inside_the_model_domain() {
    let half_pi = core::f64::consts::FRAC_PI_2;
    let state = (prop::array::uniform3(mostly_in(1.6)), prop::array::uniform3(mostly_in(100.0)));
    let stamps = (1u64 << 40..1u64 << 60, mostly(0i64, -2_000_000..2_000_000i64), mostly(-400_000i64, any::<i64>()));
    let strategy = (state, prop::array::uniform3(mostly_in(1.6)), stamps, mostly(1_000_000u64, any::<u64>()), mostly(WIRE_VERSION, any::<u32>()));
    let accepted = Cell::new(0);
    runner()
        .run(&strategy, |((angle, rate), setpoint, (now, jitter, age), period_ns, version)| {
            let t_pub = now.wrapping_add_signed(jitter).wrapping_add_signed(age);
            let sample = StateSample { version, t_pub_ns: t_pub, period_ns, angle, rate, setpoint, ..StateSample::blank() };
            if check_state(&sample, now, 1_000_000, Some(500_000), PeerClock::Same).is_ok() {
                accepted.set(accepted.get() + 1);
                prop_assert!(angle.iter().chain(&rate).chain(&setpoint).all(|v| v.is_finite()));
                prop_assert!(setpoint.iter().chain(&angle[..2]).all(|v| v.abs() < half_pi));
                prop_assert!(period_ns.abs_diff(1_000_000) <= 1 && version == WIRE_VERSION);
                prop_assert!(now.saturating_sub(t_pub) <= 500_000 && t_pub <= now + FUTURE_TOLERANCE_NS, "published at {t_pub}, now {now}");
            }
            Ok(())
        })
        .unwrap();
    assert_both_paths(accepted.get(), "states");
}

#[test]
fn accepted_torques_are_finite_and_within_the_limit() {
    let strategy = (
        prop::array::uniform3(any_f64()),
        mostly(0u32, any::<u32>()),
        0.0..10.0f64,
        mostly(1_500u64, any::<u64>()),
        mostly(1_000u64, any::<u64>()),
        mostly(WIRE_VERSION, any::<u32>()),
    );
    let (accepted, applied) = (Cell::new(0), Cell::new(0));
    runner()
        .run(&strategy, |(torque, status, torque_limit, t_pub, echo, version)| {
            let state = StateSample { seq: 3, t_pub_ns: 1_000, period_ns: 1_000_000, ..StateSample::blank() };
            let sample = TorqueSample { version, state_t_pub_ns: echo, ..TorqueSample::answer(&state, t_pub, status, torque) };
            let actuation = Actuation { torque_limit, ..Actuation::default() };
            if let Ok(torque) = check_torque(&sample, state.t_pub_ns, 2_000, PeerClock::Same) {
                accepted.set(accepted.get() + 1);
                prop_assert_eq!((status, echo, version), (0, 1_000, WIRE_VERSION));
                prop_assert!((1_000..=2_000 + FUTURE_TOLERANCE_NS).contains(&t_pub), "published at {t_pub}");
                if let Ok(accepted) = actuation.check(&torque) {
                    applied.set(applied.get() + 1);
                    prop_assert!(accepted.iter().all(|u| u.is_finite() && u.abs() <= torque_limit));
                }
            }
            Ok(())
        })
        .unwrap();
    assert_both_paths(accepted.get(), "torques");
    // A tenth of the draws are in ±10 and the limit is below 10: some pass the limit too.
    assert!(applied.get() > 0, "no accepted torque was within the limit");
}
