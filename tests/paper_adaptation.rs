//! The paper's adaptive-law signs (Eq. 43/47) destabilise the loop: the run is stopped early
//! and reported as diverged, without a panic (formulation D1).

use attitude_closed_loop::sim_config::{Scenario, SimConfig};
use attitude_closed_loop::simulate;
use attitude_controller::Adaptation;

fn paper_signs(scenario: Scenario, projection: bool) -> SimConfig {
    let mut config = SimConfig::default();
    config.set_scenario(scenario);
    config.controller.adapt = Adaptation::Paper;
    config.controller.projection = projection;
    config
}

#[test]
fn paper_signs_without_projection_diverge_in_every_paper_scenario() {
    for scenario in [Scenario::Nominal, Scenario::ChirpA, Scenario::ChirpB] {
        let config = paper_signs(scenario, false);
        let report = simulate(&config, |_| Ok(())).unwrap();
        assert!(report.diverged, "{scenario:?} did not diverge");
        let t = report.diverged_at.unwrap();
        assert!(t < config.duration, "{scenario:?}: diverged_at {t}");
        assert!(report.samples < config.intervals() + 1);
        let json = serde_json::to_value(report).unwrap();
        assert_eq!(json["diverged"], serde_json::Value::Bool(true));
    }
}

#[test]
fn paper_signs_with_projection_stay_bounded_but_track_far_worse() {
    let lyapunov = simulate(&SimConfig::default(), |_| Ok(())).unwrap();
    let paper = simulate(&paper_signs(Scenario::ChirpB, true), |_| Ok(())).unwrap();
    assert!(!paper.diverged);
    assert!(paper.axes.roll.projection_hits.unwrap() > 0);
    let ratio = paper.axes.roll.rmse_lambda1 / lyapunov.axes.roll.rmse_lambda1;
    assert!(ratio > 10.0, "paper/lyapunov roll RMSE ratio {ratio}");
}
