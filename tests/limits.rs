//! The barrier is never crossed and the angles stay within their limits for every controller,
//! paper scenario and rate.

use attitude_closed_loop::sim_config::{Scenario, SimConfig};
use attitude_closed_loop::simulate;
use attitude_controller::Law;

#[test]
fn barrier_and_angle_limits_hold_for_3_laws_3_scenarios_3_rates() {
    for law in Law::ALL {
        for scenario in [Scenario::Nominal, Scenario::ChirpA, Scenario::ChirpB] {
            for rate_hz in [1000.0, 4000.0, 10_000.0] {
                let mut config = SimConfig { rate_hz, ..SimConfig::default() };
                config.controller.law = law;
                config.set_scenario(scenario);
                let report = simulate(&config, |_| Ok(())).unwrap();
                let case = format!("{law:?} {scenario:?} {rate_hz} Hz");
                assert!(!report.diverged, "{case} diverged");
                assert_eq!(report.samples, config.intervals() + 1, "{case}");
                for (axis, m) in report.axes.iter() {
                    assert!(!m.barrier_violated, "{case} {axis}: max|λ1| {} ≥ j9 {}", m.max_abs_lambda1, m.barrier);
                    assert!(m.angle_within_limit, "{case} {axis}: max|x1| {} ≥ kc {}", m.max_abs_angle, m.angle_limit);
                    assert_eq!(m.projection_hits, Some(0), "{case} {axis}");
                }
            }
        }
    }
}

#[test]
fn barrier_term_keeps_lambda1_inside_j9_under_a_stress_step() {
    // Formulation D3 stress case: roll step of 10 rad/s² at 2 s; the cross term keeps |λ1| < j9.
    for law in Law::ALL {
        let mut config = SimConfig::default();
        config.controller.law = law;
        config.set_scenario(Scenario::Step);
        let report = simulate(&config, |_| Ok(())).unwrap();
        for (axis, m) in report.axes.iter() {
            assert!(!m.barrier_violated, "{law:?} {axis}: {}", m.max_abs_lambda1);
        }
    }
}
