//! Property tests: the sample checks and the control step never panic on arbitrary f64 input
//! (NaN, ±Inf, subnormals, huge values), and what they let through is always finite.

use attitude_bridge::validate::{check_state, check_torque};
use attitude_bridge::wire::{StateSample, TorqueSample};
use attitude_controller::{AttitudeController, ControlOutput, ControllerConfig, Law};
use attitude_plant::AttitudeState;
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
        dt in prop_oneof![Just(1e-3), any_f64()],
    ) {
        let mut controller = AttitudeController::new(ControllerConfig { law, ..ControllerConfig::default() }).unwrap();
        for w in &warm_up {
            let _ = controller.step(1e-3, w);
        }
        let before = controller.clone();
        match controller.step(dt, &x) {
            Ok(out) => prop_assert!(out.torque.iter().all(|u| u.is_finite())),
            Err(_) => {
                // A refused step changes nothing: the next good step answers as if it never came.
                let good = AttitudeState::default();
                let mut untouched = before;
                prop_assert_eq!(controller.step(1e-3, &good), untouched.step(1e-3, &good));
            }
        }
    }

    #[test]
    fn accepted_states_are_finite_and_inside_the_model_domain(x in any_state(), t_pub in any::<u64>(), now in any::<u64>()) {
        let sample = StateSample::new(1, 0, t_pub, &x, None, 0);
        if let Ok(state) = check_state(&sample, now, Some(500_000)) {
            prop_assert!(state.is_bounded_by(f64::MAX));
            prop_assert!(state.angle[0].abs() < core::f64::consts::FRAC_PI_2);
            prop_assert!(state.angle[1].abs() < core::f64::consts::FRAC_PI_2);
        }
    }

    #[test]
    fn accepted_torques_are_finite_and_within_the_limit(
        torque in prop::array::uniform3(any_f64()),
        h1 in any_f64(),
        d_hat in any_f64(),
        limit in 0.0..10.0f64,
        t_pub in any::<u64>(),
    ) {
        let state = StateSample::new(3, 0, 1_000, &AttitudeState::default(), None, 0);
        let mut output = ControlOutput { torque, ..ControlOutput::default() };
        output.axes[1].h1 = h1;
        output.axes[2].disturbance_estimate = d_hat;
        let sample = TorqueSample::answer(&state, t_pub, &output);
        if let Ok(accepted) = check_torque(&sample, &state, 2_000, limit) {
            prop_assert!(accepted.torque.iter().all(|u| u.is_finite() && u.abs() <= limit));
            prop_assert!(accepted.axes[1].h1.is_finite() && accepted.axes[2].disturbance_estimate.is_finite());
        }
    }
}
