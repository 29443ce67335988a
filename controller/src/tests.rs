use super::*;

const SETPOINT: [f64; 3] = [0.3, 0.25, 0.2];

/// The input of the sample after the controller's last one.
fn next(c: &AttitudeController, state: &AttitudeState) -> ControlInput {
    ControlInput::new(c.last_sample.map_or(0, |k| k + 1), *state, SETPOINT)
}

/// One step on the sample after the last one, at 1 kHz.
fn step(c: &mut AttitudeController, state: &AttitudeState) -> Result<ControlOutput, StepError> {
    let input = next(c, state);
    c.step(1e-3, &input)
}

fn refused(config: ControllerConfig) -> ConfigError {
    AttitudeController::new(config).expect_err("config should be refused")
}

#[test]
fn first_step_matches_the_formulation_sanity_values() {
    let mut c = AttitudeController::new(ControllerConfig::default()).unwrap();
    let out = step(&mut c, &AttitudeState::default()).unwrap();
    let expected = [0.1035946667, 0.0863288889, 0.1251697778];
    for i in 0..3 {
        assert!((out.torque[i] - expected[i]).abs() < 1e-10, "axis {i}: {}", out.torque[i]);
        assert_eq!(out.axes[i].robust_input, 0.0);
        assert_eq!(out.axes[i].mrac_input, 2.0 * ReferenceModel::default().command(SETPOINT[i]));
    }
}

#[test]
fn refused_input_leaves_the_state_untouched() {
    let mut c = AttitudeController::new(ControllerConfig::default()).unwrap();
    let reference = step(&mut c.clone(), &AttitudeState::default()).unwrap();
    let mut bad = AttitudeState::default();
    bad.rate[1] = f64::NAN;
    assert_eq!(step(&mut c, &bad), Err(StepError::NonFiniteState));
    bad.rate[1] = f64::NEG_INFINITY;
    assert_eq!(step(&mut c, &bad), Err(StepError::NonFiniteState));
    assert_eq!(c.step(0.0, &next(&c, &AttitudeState::default())), Err(StepError::InvalidPeriod));
    assert_eq!(c.step(f64::NAN, &next(&c, &AttitudeState::default())), Err(StepError::InvalidPeriod));
    let mut wild = next(&c, &AttitudeState::default());
    wild.setpoint[1] = 1.6;
    assert_eq!(c.step(1e-3, &wild), Err(StepError::InvalidSetpoint));
    assert_eq!(step(&mut c, &AttitudeState::default()).unwrap(), reference);
}

#[test]
fn adaptation_off_keeps_the_ideal_gains() {
    let config = ControllerConfig { adapt: Adaptation::Off, ..ControllerConfig::default() };
    let mut c = AttitudeController::new(config).unwrap();
    let x = AttitudeState { angle: [0.01, -0.02, 0.03], rate: [0.1, 0.2, -0.1] };
    for _ in 0..100 {
        step(&mut c, &x).unwrap();
    }
    let d = step(&mut c, &x).unwrap().axes[0];
    assert_eq!((d.h, d.h1, d.h2, d.xi_hat), ([-15.0, -1.0], 2.0, -1.0, [0.0, 0.0]));
}

#[test]
fn paper_signs_move_the_gains_the_opposite_way() {
    let x = AttitudeState { angle: [0.01, 0.0, 0.0], rate: [0.05, 0.0, 0.0] };
    let gains_after = |adapt| {
        let mut c = AttitudeController::new(ControllerConfig { adapt, projection: false, ..ControllerConfig::default() }).unwrap();
        step(&mut c, &x).unwrap();
        step(&mut c, &x).unwrap().axes[0]
    };
    let lyapunov = gains_after(Adaptation::Lyapunov);
    let paper = gains_after(Adaptation::Paper);
    assert!(lyapunov.h1 < 2.0 && paper.h1 > 2.0, "{} {}", lyapunov.h1, paper.h1);
    assert!((lyapunov.h1 - 2.0 + (paper.h1 - 2.0)).abs() < 1e-12);
    assert!(lyapunov.h[0] < -15.0 && paper.h[0] > -15.0);
}

#[test]
fn projection_clamps_and_reports() {
    let config = ControllerConfig { g1: 1e6, ..ControllerConfig::default() };
    let mut c = AttitudeController::new(config).unwrap();
    let x = AttitudeState { angle: [0.1, 0.0, 0.0], rate: [0.0; 3] };
    step(&mut c, &x).unwrap();
    let first = step(&mut c, &x).unwrap().axes[0];
    assert_eq!(first.h1, 1.0);
    let mut unclamped = AttitudeController::new(ControllerConfig { projection: false, ..config }).unwrap();
    let out = step(&mut unclamped, &x).unwrap().axes[0];
    assert!(!out.projection_hit);
    assert!(step(&mut unclamped, &x).unwrap().axes[0].h1 < 1.0);
}

#[test]
fn the_three_laws_differ_only_in_the_surface() {
    let x = AttitudeState { angle: [0.01, 0.02, -0.01], rate: [0.1, -0.1, 0.05] };
    let sliding = |law| {
        let mut c = AttitudeController::new(ControllerConfig { law, ..ControllerConfig::default() }).unwrap();
        for _ in 0..10 {
            step(&mut c, &x).unwrap();
        }
        step(&mut c, &x).unwrap().axes[0]
    };
    let p = sliding(Law::Pbntsmc);
    let b = sliding(Law::Bntsmc);
    let s = sliding(Law::Bsmc);
    assert!(p.sliding != b.sliding && b.sliding != s.sliding);
    // BSMC: Y = j2·λ1 + 2·λ2 exactly.
    assert!((s.sliding - (s.lambda1 + 2.0 * s.lambda2)).abs() < 1e-15);
    // BNTSMC: Y = λ1 + λ2 + 0.1·sig^1.4(λ2).
    let l2 = b.lambda2;
    assert!((b.sliding - (b.lambda1 + l2 + 0.1 * l2.abs().powf(1.4) * l2.signum())).abs() < 1e-15);
}

#[test]
fn invalid_fields_are_named() {
    let d = ControllerConfig::default();
    let cases: Vec<(ControllerConfig, &str)> = vec![
        (ControllerConfig { theta: 0.0, ..d }, "controller.theta"),
        (ControllerConfig { theta: -1e-3, ..d }, "controller.theta"),
        (ControllerConfig { epsilon: 0.0, ..d }, "controller.epsilon"),
        (ControllerConfig { epsilon: f64::NAN, ..d }, "controller.epsilon"),
        (ControllerConfig { j9: [0.05, 0.0, 0.01], ..d }, "controller.j9[1]"),
        (ControllerConfig { j9: [0.05, 0.035, -0.01], ..d }, "controller.j9[2]"),
        (ControllerConfig { j5: 5.0, j6: 5.0, ..d }, "controller.j5"),
        (ControllerConfig { j5: 11.0, j6: 5.0, ..d }, "controller.j5"),
        (ControllerConfig { j6: 0.0, ..d }, "controller.j6"),
        (ControllerConfig { zeta: 0.0, ..d }, "controller.zeta"),
        (ControllerConfig { j1: f64::INFINITY, ..d }, "controller.j1"),
        (ControllerConfig { j2: 0.0, ..d }, "controller.j2"),
        (ControllerConfig { j3: -10.0, ..d }, "controller.j3"),
        (ControllerConfig { j8: -1.0, ..d }, "controller.j8"),
        (ControllerConfig { j12: f64::NAN, ..d }, "controller.j12"),
        (ControllerConfig { j13: -100.0, ..d }, "controller.j13"),
        (ControllerConfig { kb: 0.0, ..d }, "controller.kb"),
        (ControllerConfig { g1: -50.0, ..d }, "controller.g1"),
        (ControllerConfig { g2: f64::INFINITY, ..d }, "controller.g2"),
        (ControllerConfig { gx: [[1.0, f64::NAN], [0.0, 1.0]], ..d }, "controller.gx[0][1]"),
        (ControllerConfig { gxi: [[1.0, 0.0], [f64::INFINITY, 1.0]], ..d }, "controller.gxi[1][0]"),
        (ControllerConfig { h1_bounds: [4.0, 1.0], ..d }, "controller.h1_bounds"),
        (ControllerConfig { h2_bounds: [-0.9, -0.25], ..d }, "controller.h2_bounds"),
        (ControllerConfig { q: [[1600.0, 0.0], [0.0, 0.0]], ..d }, "controller.q"),
        (ControllerConfig { omega_r: f64::NAN, ..d }, "controller.omega_r"),
        (ControllerConfig { reference: ReferenceModel { natural_frequency: 0.0, ..d.reference }, ..d }, "controller.reference.natural_frequency"),
        (ControllerConfig { reference: ReferenceModel { damping: -0.25, ..d.reference }, ..d }, "controller.reference.damping"),
        (ControllerConfig { reference: ReferenceModel { input_gain: 0.0, ..d.reference }, ..d }, "controller.reference.input_gain"),
        (ControllerConfig { model: attitude_model::Airframe { iz: 0.0, ..d.model }, ..d }, "controller.model.iz"),
    ];
    for (config, field) in cases {
        let err = refused(config);
        assert_eq!(err.field, field, "{err}");
        let message = err.to_string();
        assert!(message.starts_with(field) && message.contains("must"), "{message}");
    }
}

#[test]
fn config_parses_from_toml_and_refuses_unknown_keys() {
    let config: ControllerConfig = toml::from_str("law = \"bsmc\"\nj9 = [0.04, 0.03, 0.02]\n").unwrap();
    assert_eq!(config.law, Law::Bsmc);
    assert_eq!(config.j9, [0.04, 0.03, 0.02]);
    assert_eq!(config.theta, 0.001);
    let err = toml::from_str::<ControllerConfig>("thetta = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("unknown field `thetta`"), "{err}");
    let err = toml::from_str::<ControllerConfig>("law = \"pid\"\n").unwrap_err();
    assert!(err.to_string().contains("pbntsmc"), "{err}");
}

#[test]
fn an_extreme_state_is_refused_whole() {
    let mut c = AttitudeController::new(ControllerConfig::default()).unwrap();
    let reference = step(&mut c.clone(), &AttitudeState::default()).unwrap();
    let extreme = AttitudeState { angle: [1e300, 0.0, 0.0], rate: [1e300, -1e300, 1e300] };
    assert_eq!(step(&mut c, &extreme), Err(StepError::NonFiniteOutput));
    assert_eq!(step(&mut c, &AttitudeState::default()).unwrap(), reference);
}

#[test]
fn a_controller_joining_a_running_loop_starts_the_reference_at_the_measured_state() {
    let x = AttitudeState { angle: [0.3, 0.25, 0.2], rate: [0.0; 3] };
    let mut joined = AttitudeController::new(ControllerConfig::default()).unwrap();
    let out = joined.step(1e-3, &ControlInput::new(500, x, SETPOINT)).unwrap();
    for axis in out.axes {
        assert_eq!(axis.lambda1, 0.0);
    }
    let mut cold = AttitudeController::new(ControllerConfig::default()).unwrap();
    assert_eq!(step(&mut cold, &x).unwrap().axes[0].lambda1, 0.3);
}

#[test]
fn the_observer_integrates_the_torque_actually_applied() {
    let x0 = AttitudeState::default();
    let x1 = AttitudeState { angle: [1e-4, 0.0, 0.0], rate: [0.05, 0.04, 0.06] };
    let mut c = AttitudeController::new(ControllerConfig::default()).unwrap();
    let out = step(&mut c, &x0).unwrap();
    let applied = |torque| ControlInput { applied_torque: Some(torque), ..ControlInput::new(1, x1, SETPOINT) };
    let plain = c.clone().step(1e-3, &ControlInput::new(1, x1, SETPOINT)).unwrap();
    // Applying exactly the command changes nothing, bit for bit.
    assert_eq!(c.clone().step(1e-3, &applied(out.torque)).unwrap(), plain);
    // Holding zero instead: the observer's estimate moves by ζ·dt·v_in·U, and only it.
    let zeroed = c.clone().step(1e-3, &applied([0.0; 3])).unwrap();
    let (a, b) = (plain.axes[0], zeroed.axes[0]);
    let v6 = attitude_model::Airframe::default().coefficients().v6;
    let expected = 70.0 * 1e-3 * v6 * out.torque[0];
    assert!(((b.disturbance_estimate - a.disturbance_estimate) - expected).abs() < 1e-12);
    assert_eq!((a.lambda1, a.h1), (b.lambda1, b.h1));
    // After a gap the applied torque belongs to a period the controller did not step: ignored.
    let after_gap = |input: ControlInput| c.clone().step(1e-3, &ControlInput { sample: 3, ..input }).unwrap();
    assert_eq!(after_gap(applied([0.0; 3])), after_gap(ControlInput::new(3, x1, SETPOINT)));
}

#[test]
fn a_gap_advances_the_reference_as_if_the_missed_samples_had_been_stepped() {
    let x = AttitudeState::default();
    let mut stepped = AttitudeController::new(ControllerConfig::default()).unwrap();
    let mut skipped = stepped.clone();
    for _ in 0..4 {
        step(&mut stepped, &x).unwrap();
    }
    step(&mut skipped, &x).unwrap();
    let a = step(&mut stepped, &x).unwrap();
    let b = skipped.step(1e-3, &ControlInput::new(4, x, SETPOINT)).unwrap();
    assert_eq!(a.axes[1].psi, b.axes[1].psi);
    assert_eq!((a.missed, b.missed), (0, 3));
}

#[test]
fn an_old_or_repeated_sample_is_refused_and_changes_nothing() {
    let x = AttitudeState::default();
    let mut c = AttitudeController::new(ControllerConfig::default()).unwrap();
    c.step(1e-3, &ControlInput::new(5, x, SETPOINT)).unwrap();
    let before = c.clone().step(1e-3, &ControlInput::new(6, x, SETPOINT)).unwrap();
    for old in [5, 4, 0] {
        assert_eq!(c.step(1e-3, &ControlInput::new(old, x, SETPOINT)), Err(StepError::OutOfOrder));
    }
    assert_eq!(c.step(1e-3, &ControlInput::new(6, x, SETPOINT)).unwrap(), before);
}

#[test]
fn the_observer_estimate_carries_across_a_gap_instead_of_jumping() {
    let mut c = AttitudeController::new(ControllerConfig::default()).unwrap();
    let x = AttitudeState::default();
    let mut last = step(&mut c, &x).unwrap();
    for _ in 0..4 {
        last = step(&mut c, &x).unwrap();
    }
    // Over the 5 missed periods the rates changed; the observer did not see it happen.
    let moved = AttitudeState { angle: [0.01, -0.01, 0.0], rate: [0.3, -0.2, 0.1] };
    let after = c.step(1e-3, &ControlInput::new(10, moved, SETPOINT)).unwrap();
    for i in 0..3 {
        let (before, now) = (last.axes[i].disturbance_estimate, after.axes[i].disturbance_estimate);
        assert!((now - before).abs() < 1e-12, "axis {i}: d̂ {before} → {now}");
    }
    // Without a gap the same change is the observer's to see: its estimate moves by ζ·Δx2.
    let mut unbroken = AttitudeController::new(ControllerConfig::default()).unwrap();
    for _ in 0..5 {
        step(&mut unbroken, &x).unwrap();
    }
    let seen = step(&mut unbroken, &moved).unwrap();
    assert!((seen.axes[0].disturbance_estimate - last.axes[0].disturbance_estimate).abs() > 1.0);
}

#[test]
fn a_torque_limit_saturates_the_command_and_the_observer_integrates_what_was_applied() {
    let x0 = AttitudeState::default();
    let x1 = AttitudeState { angle: [0.0, 0.0, 0.001], rate: [0.0, 0.0, 0.2] };
    let mut free = AttitudeController::new(ControllerConfig::default()).unwrap();
    let unlimited = free.clone().step(1e-3, &ControlInput::new(0, x0, SETPOINT)).unwrap();
    // A limit between the roll and the yaw command: only yaw saturates.
    let limit = 0.11;
    assert!(unlimited.torque[0].abs() < limit && unlimited.torque[1].abs() < limit && unlimited.torque[2] > limit);
    let mut limited = AttitudeController::new(ControllerConfig { torque_limit: Some(limit), ..ControllerConfig::default() }).unwrap();
    let out = limited.step(1e-3, &ControlInput::new(0, x0, SETPOINT)).unwrap();
    assert_eq!(out.torque, [unlimited.torque[0], unlimited.torque[1], limit]);
    assert_eq!(out.saturated, [false, false, true]);
    assert!(!unlimited.saturated.contains(&true));
    // The saturated law's next step is the free law's told that the plant applied the limit.
    free.step(1e-3, &ControlInput::new(0, x0, SETPOINT)).unwrap();
    let told = ControlInput { applied_torque: Some(out.torque), ..ControlInput::new(1, x1, SETPOINT) };
    let a = free.step(1e-3, &told).unwrap().axes[2];
    let b = limited.step(1e-3, &ControlInput::new(1, x1, SETPOINT)).unwrap().axes[2];
    assert!((a.disturbance_estimate - b.disturbance_estimate).abs() < 1e-12, "{a:?} vs {b:?}");
    assert!(refused(ControllerConfig { torque_limit: Some(0.0), ..ControllerConfig::default() }).to_string().contains("torque_limit"));
}

#[test]
fn a_gap_that_leaves_the_state_outside_the_barrier_joins_again_at_the_measured_state() {
    let x = AttitudeState::default();
    let mut c = AttitudeController::new(ControllerConfig::default()).unwrap();
    for _ in 0..20 {
        step(&mut c, &x).unwrap();
    }
    // Where the reference stands at sample 120: an unbroken loop's ψ there.
    let mut unbroken = c.clone();
    let psi = loop {
        let out = step(&mut unbroken, &x).unwrap();
        if unbroken.last_sample == Some(120) {
            break out.axes.map(|a| a.psi[0]);
        }
    };
    let off_by = |delta: [f64; 3]| AttitudeState { angle: [0, 1, 2].map(|i| psi[i] + delta[i]), rate: [0.1, 0.0, 0.0] };
    // Inside every barrier (j9 = 0.05, 0.035, 0.01 rad) after the gap: the law carries on.
    let inside = off_by([0.02, 0.01, 0.005]);
    let carried = c.clone().step(1e-3, &ControlInput::new(120, inside, SETPOINT)).unwrap();
    assert!(!carried.rejoined);
    assert_eq!(carried.axes.map(|a| a.psi[0]), psi);
    // Yaw 0.02 rad off its reference is outside its 0.01 rad barrier: start afresh there, exactly
    // as a controller joining at that sample would.
    let outside = off_by([0.02, 0.01, 0.02]);
    let rejoined = c.clone().step(1e-3, &ControlInput::new(120, outside, SETPOINT)).unwrap();
    let joined = AttitudeController::new(ControllerConfig::default()).unwrap().step(1e-3, &ControlInput::new(120, outside, SETPOINT)).unwrap();
    assert!(rejoined.rejoined && !joined.rejoined);
    assert_eq!(rejoined.torque, joined.torque);
    assert_eq!(rejoined.axes, joined.axes);
    // An unbroken loop never joins again, however far the state is from the reference.
    assert!(!step(&mut c.clone(), &outside).unwrap().rejoined);
}
