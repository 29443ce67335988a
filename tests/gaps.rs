//! The closed loop across gaps in the controller's samples, in one process: a controller that
//! misses states (stalled, descheduled, behind a cut link) while the plant holds and then zeroes
//! the torque regains control when the states come back, at every gap length.

use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::{Answer, ControllerSide, PaperWorld, PlantSide, Progress};

/// What one run with a gap came to.
#[derive(Debug)]
struct GapRun {
    /// Torques the plant rejected after the gap.
    rejected: u64,
    /// Answers with an axis at the controller's torque limit.
    saturated: u64,
    /// Answers after which the controller had joined again.
    rejoined: u64,
    /// Whether the loop diverged.
    diverged: bool,
    /// Largest |x1 − θd| over the last second, per axis [rad].
    final_error: [f64; 3],
}

/// Runs the default scenario for `duration` s; the controller sees no state in `gap` (sample
/// indices), as if it had been stopped.
fn run_with_gap(config: &SimConfig, gap: std::ops::Range<u64>) -> GapRun {
    let mut plant = PlantSide::<PaperWorld>::new(config).unwrap();
    let mut controller = ControllerSide::new(&config.controller_config(), plant.period()).unwrap();
    let mut run = GapRun { rejected: 0, saturated: 0, rejoined: 0, diverged: false, final_error: [0.0; 3] };
    let last_second = config.intervals() - config.rate_hz as u64;
    loop {
        let m = plant.measurement();
        if m.k >= last_second {
            for i in 0..3 {
                run.final_error[i] = run.final_error[i].max((m.state.angle[i] - config.setpoint[i]).abs());
            }
        }
        let fresh = match gap.contains(&m.k) {
            true => None,
            false => match controller.answer(&m.input()) {
                Answer::Command(out) => {
                    run.saturated += u64::from(out.saturated.contains(&true));
                    run.rejoined += u64::from(out.rejoined);
                    Some(out.torque)
                }
                Answer::Refused(e) => panic!("refused at {}: {e}", m.k),
                Answer::Diverged => {
                    run.diverged = true;
                    return run;
                }
            },
        };
        let stepped = plant.step(fresh.into(), &[], |_| {}).expect("the default miss policy never aborts");
        run.rejected += u64::from(stepped.refused.is_some());
        match stepped.progress {
            Progress::Continue => {}
            Progress::Finished => return run,
            Progress::Diverged | Progress::Crashed => {
                run.diverged = true;
                return run;
            }
        }
    }
}

fn config() -> SimConfig {
    SimConfig { duration: 10.0, ..SimConfig::default() }
}

#[test]
fn control_comes_back_after_gaps_of_every_length() {
    // 0.67 s is near the reference's overshoot peak, where a gap hurts most (measured).
    for (start, len) in [(670, 2), (670, 20), (670, 100), (600, 100), (670, 300), (1300, 300), (670, 1500), (2500, 3000)] {
        let run = run_with_gap(&config(), start..start + len);
        assert!(!run.diverged && run.rejected == 0, "gap of {len} at {start}: {run:?}");
        assert!(run.final_error.iter().all(|&e| e < 1e-2), "gap of {len} at {start}: {run:?}");
        // Short gaps are bridged; only gaps that leave the state outside the barrier join again.
        assert_eq!(run.rejoined > 0, len >= 300, "gap of {len} at {start}: {run:?}");
    }
}

#[test]
fn without_saturation_a_100_ms_gap_loses_control_for_good() {
    // The reason for the controller's torque limit: its first answers after the gap exceed the
    // plant's 5 N·m, the plant rejects them and applies zero, and the law never sees its torque.
    let mut config = config();
    config.controller.torque_limit = Some(1e9);
    let run = run_with_gap(&config, 670..770);
    assert!(run.rejected > 1000 && run.saturated == 0, "{run:?}");
    assert!(run.diverged || run.final_error.iter().any(|&e| e > 0.1), "{run:?}");
}
