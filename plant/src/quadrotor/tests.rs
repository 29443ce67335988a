//! The quadrotor against what its physics must do: exact hover, conserved angular momentum
//! without thrust and drag, the closed form of a linear-drag decay, and instantaneous motors.

use super::*;

fn run(config: &QuadrotorConfig, rate_hz: f64, intervals: u64, command: impl Fn(u64) -> [f64; 4]) -> Quadrotor {
    let mut quad = Quadrotor::new(config, rate_hz).unwrap();
    for k in 0..intervals {
        quad.step(&command(k));
    }
    quad
}

#[test]
fn hover_holds_the_airframe_where_it_is() {
    let config = QuadrotorConfig::default();
    let w = config.hover_speed();
    assert_eq!(w, 620.6107621696593, "ω_h as §2 computes it");
    let quad = run(&config, 1000.0, 2000, |_| [w; 4]);
    let x = quad.state();
    // Rotor speeds at their command stay there (ω̇ = 0 exactly), the torques cancel to zero,
    // and the thrust differs from m·g by its rounding alone.
    assert_eq!(&x[ROTOR..ROTOR + 4], &[w; 4]);
    assert_eq!(&x[QUAT..QUAT + 4], &[1.0, 0.0, 0.0, 0.0]);
    assert_eq!(&x[RATE..RATE + 3], &[0.0; 3]);
    assert_eq!(&x[POS..POS + 2], &[0.0; 2]);
    let (thrust, _, _) = forces(quad.airframe(), &[w; 4], &[0.0; 4]);
    let vz_rate = thrust / config.m - config.g;
    assert!(vz_rate.abs() < 4.0 * f64::EPSILON * config.g, "{vz_rate}");
    assert!(x[POS + 2].abs() <= vz_rate.abs() * 2.0, "z {} after 2 s at {vz_rate} m/s²", x[POS + 2]);
}

#[test]
fn without_thrust_and_reaction_angular_momentum_is_conserved() {
    // k = b = 0: no thrust, no reaction torque; the rotors' spin-up and gyroscopic terms only
    // move momentum between rotors and body, so R(Iν + h_r z_B) stays constant.
    let config = QuadrotorConfig {
        k: 0.0,
        b: 0.0,
        rates: [0.4, -0.3, 0.2],
        attitude: [0.2, -0.1, 0.5],
        rotor_speeds: Some([600.0; 4]),
        ..QuadrotorConfig::default()
    };
    let momentum = |quad: &Quadrotor| {
        let x = quad.state();
        let a = quad.airframe();
        let (_, _, h_r) = forces(a, &x[ROTOR..ROTOR + 4], &[0.0; 4]);
        let body = [a.inertia[0] * x[RATE], a.inertia[1] * x[RATE + 1], a.inertia[2] * x[RATE + 2] + h_r];
        let r = rotation(&[x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]]);
        core::array::from_fn::<f64, 3, _>(|i| r[i][0] * body[0] + r[i][1] * body[1] + r[i][2] * body[2])
    };
    let before = momentum(&Quadrotor::new(&config, 1000.0).unwrap());
    let profile = |k: u64| if k < 500 { [700.0, 500.0, 650.0, 550.0] } else { [400.0, 800.0, 300.0, 900.0] };
    let after = momentum(&run(&config, 1000.0, 2000, profile));
    for i in 0..3 {
        assert!((after[i] - before[i]).abs() < 1e-12, "axis {i}: {before:?} -> {after:?}");
    }
    // The spin-up term is what conserves it: without it the same profile changes it.
    let off = QuadrotorConfig { spinup: false, ..config };
    let changed = momentum(&run(&off, 1000.0, 2000, profile));
    assert!((changed[2] - before[2]).abs() > 1e-6, "{before:?} -> {changed:?}");
}

#[test]
fn linear_drag_decays_as_its_closed_form() {
    // No thrust, no gravity: m v̇ = −A v, so v = v0·e^(−A t/m), ξ = v0·(m/A)(1 − e^(−A t/m)).
    let config = QuadrotorConfig { k: 0.0, g: 0.0, velocity: [1.0, -0.5, 0.3], rotor_speeds: Some([0.0; 4]), ..QuadrotorConfig::default() };
    let quad = run(&config, 1000.0, 3000, |_| [0.0; 4]);
    let (x, m, a, t) = (quad.state(), config.m, config.ax, 3.0);
    let decay = (-a * t / m).exp();
    for i in 0..3 {
        let v0 = config.velocity[i];
        assert!((x[VEL + i] - v0 * decay).abs() < 1e-12, "v{i} {} vs {}", x[VEL + i], v0 * decay);
        assert!((x[POS + i] - v0 * m / a * (1.0 - decay)).abs() < 1e-12, "x{i}");
    }
}

#[test]
fn instantaneous_motors_take_the_clipped_command_at_the_interval_start() {
    let config = QuadrotorConfig { tau_m: 0.0, omega_max: 800.0, ..QuadrotorConfig::default() };
    let mut quad = Quadrotor::new(&config, 500.0).unwrap();
    let row = quad.row(Some(&[900.0, -5.0, 600.0, 610.0]));
    assert_eq!(row.command, [800.0, 0.0, 600.0, 610.0]);
    assert_eq!(&row.state[ROTOR..ROTOR + 4], &[config.hover_speed(); 4], "the left limit is logged");
    quad.step(&[900.0, -5.0, 600.0, 610.0]);
    assert_eq!(&quad.state()[ROTOR..ROTOR + 4], &[800.0, 0.0, 600.0, 610.0]);
    assert!(quad.row(None).command.iter().all(|c| c.is_nan()), "no command at the last sample");
}

#[test]
fn motor_lag_is_first_order() {
    // From ω_h towards a step: ω(t) = ω_c + (ω_h − ω_c)·e^(−t/τ_m), RK4 to well within 1e-9.
    let config = QuadrotorConfig::default();
    let quad = run(&config, 1000.0, 40, |_| [800.0; 4]);
    let expected = 800.0 + (config.hover_speed() - 800.0) * (-0.04f64 / config.tau_m).exp();
    assert!((quad.state()[ROTOR] - expected).abs() < 1e-9, "{} vs {expected}", quad.state()[ROTOR]);
}

#[test]
fn a_level_imu_at_hover_reads_gravity_up_and_draws_twelve_normals_a_sample() {
    let config = QuadrotorConfig { imu: true, n_g: 0.0, n_a: 0.0, k_g: 0.0, k_a: 0.0, ..QuadrotorConfig::default() };
    let mut quad = Quadrotor::new(&config, 1000.0).unwrap();
    let imu = quad.row(Some(&[config.hover_speed(); 4])).imu.unwrap();
    assert_eq!(imu.gyro, [0.0; 3]);
    assert!(imu.accel[0] == 0.0 && imu.accel[1] == 0.0 && (imu.accel[2] - config.g).abs() < 1e-12, "{imu:?}");
    let noisy = QuadrotorConfig { imu: true, ..QuadrotorConfig::default() };
    let mut quad = Quadrotor::new(&noisy, 1000.0).unwrap();
    quad.row(None);
    let second = quad.row(None).imu.unwrap();
    let mut rng = Xoshiro256::seeded(1);
    let normals: Vec<f64> = (0..15).map(|_| rng.normal()).collect();
    // Sample 1's gyro x noise is the 13th normal: sample 0 drew 12, whatever their densities.
    let bias_x = noisy.k_g * (1e-3f64).sqrt() * normals[6];
    assert_eq!(second.gyro[0], 0.0 + bias_x + noisy.n_g * 1000f64.sqrt() * normals[12]);
}

#[test]
fn a_bad_table_names_its_key() {
    let refused = |c: QuadrotorConfig| Quadrotor::new(&c, 1000.0).unwrap_err().field;
    assert_eq!(refused(QuadrotorConfig { m: 0.0, ..QuadrotorConfig::default() }), "m");
    assert_eq!(refused(QuadrotorConfig { tau_m: -1.0, ..QuadrotorConfig::default() }), "tau_m");
    assert_eq!(refused(QuadrotorConfig { omega_max: -1.0, ..QuadrotorConfig::default() }), "omega_max");
    assert_eq!(refused(QuadrotorConfig { spin: [1.0, 1.0, 0.5, -1.0], ..QuadrotorConfig::default() }), "spin");
    assert_eq!(refused(QuadrotorConfig { k: 0.0, ..QuadrotorConfig::default() }), "rotor_speeds");
    assert_eq!(refused(QuadrotorConfig { substeps: 0, ..QuadrotorConfig::default() }), "substeps");
    assert_eq!(refused(QuadrotorConfig { n_a: f64::NAN, ..QuadrotorConfig::default() }), "n_a");
    assert_eq!(refused(QuadrotorConfig { rotor_speeds: Some([1.0, 2.0, f64::INFINITY, 0.0]), ..QuadrotorConfig::default() }), "rotor_speeds");
}
