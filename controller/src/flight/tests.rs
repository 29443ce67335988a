//! The mixer inverts the allocation and gives way in its documented order; the outer loop
//! leans the way its acceleration needs and holds altitude through a tilt.

use super::mixer::{Mixer, MixerConfig, MixerError};
use super::outer::{outer_step, OuterConfig, Setpoint};
use attitude_model::{Layout, Rotors};

fn wrench_of(config: &MixerConfig, omega: &[f64; 4]) -> [f64; 4] {
    Rotors::new(config.layout, config.l, config.spin).wrench(config.k, config.b, &omega.map(|w| w * w))
}

#[test]
fn within_the_limits_the_mixer_inverts_the_allocation_in_both_layouts() {
    for layout in [Layout::Plus, Layout::X] {
        let config = MixerConfig { layout, ..MixerConfig::default() };
        let mixer = Mixer::new(&config).unwrap();
        let wrench = [4.6, 0.02, -0.015, 0.004];
        let (omega, saturation) = mixer.mix(&wrench);
        assert!(!saturation.any(), "{layout:?}: {saturation:?}");
        let back = wrench_of(&config, &omega);
        for i in 0..4 {
            assert!((back[i] - wrench[i]).abs() < 1e-12, "{layout:?} {i}: {back:?} vs {wrench:?}");
        }
    }
}

#[test]
fn yaw_gives_way_before_roll_and_pitch_and_the_collective_before_yaw() {
    let config = MixerConfig::default();
    let mixer = Mixer::new(&config).unwrap();
    // Hover thrust with a roll torque that fits and a yaw torque that does not: roll is kept
    // exactly, yaw is scaled down, and the collective may move.
    let wrench = [4.59, 0.3, 0.0, 0.5];
    let (omega, s) = mixer.mix(&wrench);
    let got = wrench_of(&config, &omega);
    assert!(s.yaw && !s.roll_pitch, "{s:?}");
    assert!((got[1] - 0.3).abs() < 1e-12 && got[2].abs() < 1e-12, "{got:?}");
    assert!(got[3] > 0.0 && got[3] < 0.5, "{got:?}");
    assert!(omega.iter().all(|w| (0.0..=1000.0).contains(w)));
    // A collective above what four rotors give is lowered; roll and yaw stay whole.
    let (omega, s) = mixer.mix(&[12.0, 0.1, 0.0, 0.01]);
    let got = wrench_of(&config, &omega);
    assert!(s.collective && !s.yaw && !s.roll_pitch, "{s:?}");
    assert!((got[1] - 0.1).abs() < 1e-12 && (got[3] - 0.01).abs() < 1e-12 && got[0] < 12.0, "{got:?}");
    assert!(s.rotors.iter().any(|&r| r));
    // Roll and pitch that no collective can fit are scaled down together, yaw dropped.
    let (omega, s) = mixer.mix(&[4.59, 3.0, 3.0, 0.1]);
    let got = wrench_of(&config, &omega);
    assert!(s.roll_pitch, "{s:?}");
    assert!((got[1] - got[2]).abs() < 1e-9 && got[1] < 3.0 && got[3].abs() < 1e-12, "{got:?}");
}

#[test]
fn a_mixer_refuses_what_it_cannot_invert() {
    assert_eq!(Mixer::new(&MixerConfig { b: 0.0, ..MixerConfig::default() }), Err(MixerError::Parameters));
    assert_eq!(Mixer::new(&MixerConfig { omega_min: 1000.0, ..MixerConfig::default() }), Err(MixerError::Parameters));
    assert_eq!(Mixer::new(&MixerConfig { spin: [1.0, 1.0, 1.0, 1.0], ..MixerConfig::default() }), Err(MixerError::Allocation));
}

#[test]
fn the_outer_loop_leans_towards_its_target_and_holds_altitude_through_a_tilt() {
    let c = OuterConfig::default();
    let hover = outer_step(&c, &Setpoint::default(), &[0.0; 3], &[0.0; 3], &[0.0; 3], &[0.0; 3]);
    assert_eq!(hover.attitude, [0.0, 0.0, 0.0]);
    assert!((hover.thrust - c.m * c.g).abs() < 1e-12 && !hover.limited);
    // A target ahead (+x) with yaw 0: pitch > 0 lowers the nose towards it (§1).
    let ahead = Setpoint { position: [0.5, 0.0, 0.0], ..Setpoint::default() };
    assert!(outer_step(&c, &ahead, &[0.0; 3], &[0.0; 3], &[0.0; 3], &[0.0; 3]).attitude[1] > 0.0);
    // A target to the left (+y): roll < 0 raises the right side, thrust tilts to +y.
    let left = Setpoint { position: [0.0, 0.5, 0.0], ..Setpoint::default() };
    assert!(outer_step(&c, &left, &[0.0; 3], &[0.0; 3], &[0.0; 3], &[0.0; 3]).attitude[0] < 0.0);
    // Facing +y (yaw π/2), the target ahead in the world's +y needs pitch, not roll.
    let facing = Setpoint { position: [0.0, 0.5, 0.0], yaw: core::f64::consts::FRAC_PI_2, ..Setpoint::default() };
    let turned = outer_step(&c, &facing, &[0.0; 3], &[0.0; 3], &[0.0, 0.0, core::f64::consts::FRAC_PI_2], &[0.0; 3]);
    assert!(turned.attitude[1] > 0.0 && turned.attitude[0].abs() < 1e-12, "{turned:?}");
    // Tilted by 0.3 rad in roll, the collective grows by 1/cos φ to keep the height.
    let tilted = outer_step(&c, &Setpoint::default(), &[0.0; 3], &[0.0; 3], &[0.3, 0.0, 0.0], &[0.0; 3]);
    assert!((tilted.thrust - c.m * c.g / 0.3f64.cos()).abs() < 1e-12);
    // Far away: the acceleration and the tilt are clipped, and it says so.
    let far = Setpoint { position: [50.0, 0.0, 0.0], ..Setpoint::default() };
    let clipped = outer_step(&c, &far, &[0.0; 3], &[0.0; 3], &[0.0; 3], &[0.0; 3]);
    assert!(clipped.limited && clipped.acceleration[0] == c.max_accel && clipped.attitude[1] <= c.max_tilt);
}

#[test]
fn the_outer_integral_grows_only_near_the_reference_and_within_its_bound() {
    use super::outer::OuterLoop;
    let c = OuterConfig::default();
    let near = Setpoint { position: [0.1, 0.0, 0.0], ..Setpoint::default() };
    let far = Setpoint { position: [1.0, 0.0, 0.0], ..Setpoint::default() };
    let (mut held, mut growing) = (OuterLoop::new(c), OuterLoop::new(c));
    for _ in 0..1000 {
        held.step(1e-3, &far, &[0.0; 3], &[0.0; 3], &[0.0; 3]);
        growing.step(1e-3, &near, &[0.0; 3], &[0.0; 3], &[0.0; 3]);
    }
    let fresh = outer_step(&c, &near, &[0.0; 3], &[0.0; 3], &[0.0; 3], &[0.0; 3]).acceleration[0];
    // 1 s at 0.1 m of error: K_i·0.1·1 = 0.2 m/s² more; 1 m away (outside the zone): none.
    let grown = growing.step(1e-3, &near, &[0.0; 3], &[0.0; 3], &[0.0; 3]).acceleration[0];
    assert!((grown - fresh - c.ki[0] * 0.1).abs() < 1e-9, "{grown} vs {fresh}");
    assert_eq!(
        held.step(1e-3, &far, &[0.0; 3], &[0.0; 3], &[0.0; 3]).acceleration[0],
        outer_step(&c, &far, &[0.0; 3], &[0.0; 3], &[0.0; 3], &[0.0; 3]).acceleration[0]
    );
    for _ in 0..100_000 {
        growing.step(1e-3, &near, &[0.0; 3], &[0.0; 3], &[0.0; 3]);
    }
    let capped = growing.step(1e-3, &near, &[0.0; 3], &[0.0; 3], &[0.0; 3]).acceleration[0];
    assert!((capped - fresh - c.max_integral).abs() < 1e-9, "{capped}");
}

#[test]
fn the_stack_tracks_a_commanded_attitude_and_reports_the_wrench_its_rotors_give() {
    use super::stack::{FlightConfig, FlightInput, FlightStack};
    use crate::Law;
    let config = FlightConfig::for_airframe(Law::Pbntsmc, MixerConfig::default(), 0.02, 0.468, 9.81);
    let mut stack = FlightStack::new(&config).unwrap();
    let input = FlightInput {
        sample: 0,
        position: [0.0; 3],
        velocity: [0.0; 3],
        euler: [0.0; 3],
        rates: [0.0; 3],
        setpoint: Setpoint::default(),
        attitude: Some([0.3, 0.25, 0.2]),
    };
    let out = stack.step(1e-3, &input).unwrap();
    assert_eq!(out.attitude, [0.3, 0.25, 0.2]);
    // Level and at rest the outer loop asks for m·g and nothing else; the inner law's first
    // U within its limit, scaled by l, is the torque.
    assert!((out.outer.thrust - 0.468 * 9.81).abs() < 1e-12 && out.outer.attitude == [0.0; 3]);
    assert!(out.inner.torque.iter().all(|u| u.abs() <= 1.0) && !out.saturation.any());
    let back = wrench_of(&config.mixer, &out.rotors);
    assert_eq!(back, out.wrench);
    for i in 0..3 {
        assert!((out.wrench[i + 1] - 0.225 * out.inner.torque[i]).abs() < 1e-12, "{i}: {:?} {:?}", out.wrench, out.inner.torque);
    }
    // Without set-points of its own, the inner loop tracks the outer loop's attitude.
    let mut plain = FlightStack::new(&config).unwrap();
    let ahead = FlightInput { attitude: None, setpoint: Setpoint { position: [0.5, 0.0, 0.0], ..Setpoint::default() }, ..input };
    let out = plain.step(1e-3, &ahead).unwrap();
    assert_eq!(out.attitude, out.outer.attitude);
    assert!(out.attitude[1] > 0.0);
}
