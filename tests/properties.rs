//! Property tests: the sample checks and the control step never panic on arbitrary f64 input
//! (NaN, ±Inf, subnormals, huge values), and what they let through is always finite.

use attitude_wire::validate::{check_state, check_torque, PeerClock};
use attitude_closed_loop::actuation::Actuation;
use attitude_wire::samples::{StateSample, TorqueSample};
use attitude_controller::{AttitudeController, ControlInput, ControllerConfig, Law};
use attitude_model::AttitudeState;
use proptest::prelude::*;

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

    #[test]
    fn accepted_states_are_finite_and_inside_the_model_domain(
        x in any_state(),
        setpoint in prop::array::uniform3(any_f64()),
        t_pub in any::<u64>(),
        now in any::<u64>(),
        period_ns in prop_oneof![Just(1_000_000u64), any::<u64>()],
        version in prop_oneof![Just(2u32), any::<u32>()],
    ) {
        let sample = StateSample { version, t_pub_ns: t_pub, period_ns, angle: x.angle, rate: x.rate, setpoint, ..StateSample::blank() };
        if check_state(&sample, now, 1_000_000, Some(500_000), PeerClock::Same).is_ok() {
            prop_assert!(x.is_bounded_by(f64::MAX) && setpoint.iter().all(|v| v.abs() < core::f64::consts::FRAC_PI_2));
            prop_assert!(x.angle[0].abs() < core::f64::consts::FRAC_PI_2);
            prop_assert!(x.angle[1].abs() < core::f64::consts::FRAC_PI_2);
            prop_assert!(period_ns.abs_diff(1_000_000) <= 1 && version == 2);
        }
    }

    #[test]
    fn accepted_torques_are_finite_and_within_the_limit(
        torque in prop::array::uniform3(any_f64()),
        status in prop_oneof![Just(0u32), any::<u32>()],
        torque_limit in 0.0..10.0f64,
        t_pub in any::<u64>(),
        echo in prop_oneof![Just(1_000u64), any::<u64>()],
    ) {
        let state = StateSample { seq: 3, t_pub_ns: 1_000, period_ns: 1_000_000, ..StateSample::blank() };
        let sample = TorqueSample { state_t_pub_ns: echo, ..TorqueSample::answer(&state, t_pub, status, torque) };
        let actuation = Actuation { torque_limit, ..Actuation::default() };
        if let Ok(torque) = check_torque(&sample, state.t_pub_ns, 2_000, PeerClock::Same) {
            prop_assert_eq!((status, echo), (0, 1_000));
            if let Ok(accepted) = actuation.check(&torque) {
                prop_assert!(accepted.iter().all(|u| u.is_finite() && u.abs() <= torque_limit));
            }
        }
    }
}
