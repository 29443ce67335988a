//! Projection of ĥ1, ĥ2 (formulation D2) is what keeps a long chirp_b run bounded.

use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::simulate;

#[test]
fn long_chirp_b_diverges_without_projection_and_stays_bounded_with_it() {
    let long = SimConfig { duration: 40.0, ..SimConfig::default() };
    let mut unprojected = long;
    unprojected.controller.projection = false;
    let report = simulate(&unprojected, |_| Ok(())).unwrap();
    let t = report.diverged_at.expect("40 s of chirp_b without projection should diverge");
    // The formulation observed the divergence at t ≈ 21.2 s, when the chirp passes 20 Hz.
    assert!((20.0..23.0).contains(&t), "diverged at {t}");

    let projected = simulate(&long, |_| Ok(())).unwrap();
    assert!(!projected.diverged);
    assert!(projected.axes.roll.projection_hits.unwrap() > 0);
    assert!(!projected.axes.roll.barrier_violated);
}
