//! The in-process simulator reproduces the formulation's Section 9 reference numbers.

use attitude_closed_loop::sim_config::{Scenario, SimConfig};
use attitude_closed_loop::simulate;

/// Full-precision reference values (PBNTSMC, roll, 1 kHz, defaults) from formulation Section 9:
/// RMSE(λ1), RMSE t > 4.5 s, max |λ1|, ∫U² dt, TV(U), DO-error RMSE.
const REFERENCE: [(Scenario, [f64; 6]); 3] = [
    (
        Scenario::Nominal,
        [4.953591309986737e-07, 9.8786536513114e-09, 2.131374591929358e-06, 0.003745352400152436, 0.2746691944505362, 0.007402917235938069],
    ),
    (
        Scenario::ChirpA,
        [1.2575175969913088e-06, 1.496259575187285e-06, 2.8979682347718416e-06, 0.004080073452162696, 0.4815532782338603, 0.019643347561263753],
    ),
    (
        Scenario::ChirpB,
        [6.732172492431991e-05, 6.75765926282373e-05, 0.00010916837573582416, 0.06214949404277961, 24.493736081962236, 1.5593550599731227],
    ),
];

#[test]
fn roll_metrics_match_the_reference_to_1e_6() {
    for (scenario, expected) in REFERENCE {
        let mut config = SimConfig::default();
        config.set_scenario(scenario);
        let report = simulate(&config, |_| Ok(())).unwrap();
        assert!(!report.diverged);
        assert_eq!(report.samples, 10_001);
        let roll = report.axes.roll;
        let ours = [
            roll.rmse_lambda1,
            roll.rmse_lambda1_after_4_5s.expect("a 10 s run has samples after 4.5 s"),
            roll.max_abs_lambda1,
            roll.effort,
            roll.tv,
            roll.do_rmse.expect("our controller reports its diagnostics"),
        ];
        for (name, (o, e)) in ["rmse", "rmse_after_4_5", "max_abs", "effort", "tv", "do_rmse"].iter().zip(ours.iter().zip(expected)) {
            let relative = ((o - e) / e).abs();
            assert!(relative < 1e-6, "{scenario:?} {name}: ours {o:e}, reference {e:e}, relative {relative:e}");
        }
    }
}

#[test]
fn projection_never_activates_and_gains_stay_in_the_documented_ranges() {
    // Formulation D2: over 10 s of chirp_b, ĥ2 ∈ [−1.64, −0.36] and ĥ1 ∈ [1.33, 2.59].
    let report = simulate(&SimConfig::default(), |_| Ok(())).unwrap();
    let roll = report.axes.roll;
    assert_eq!(roll.projection_hits, Some(0));
    let (h1_range, h2_range) = (roll.h1_range.unwrap(), roll.h2_range.unwrap());
    assert!((h2_range[0] - -1.64).abs() < 0.01 && (h2_range[1] - -0.36).abs() < 0.01, "{h2_range:?}");
    assert!((h1_range[0] - 1.33).abs() < 0.01 && (h1_range[1] - 2.59).abs() < 0.01, "{h1_range:?}");
}

#[test]
fn adaptive_mismatch_rms_matches_d13() {
    // Formulation D13: the MRAC gain mismatch has an RMS of 1.03 rad/s² on roll under chirp_b,
    // against a DO error of 1.56.
    let mismatch = simulate(&SimConfig::default(), |_| Ok(())).unwrap().axes.roll.adaptive_mismatch_rms.unwrap();
    assert!((mismatch - 1.03).abs() < 0.01, "{mismatch}");
}
