//! The plant side and `simulate` in the paper's world: what the judge takes from the
//! controller, the diagnostics window, the torque limit and the miss policy.

use crate::actuation::{Actuation, ActuationRejection, MissAction, MissPolicy};
use crate::exit::RunEnd;
use crate::metrics;
use crate::paper::{ControllerSide, PaperWorld};
use crate::sim_config::SimConfig;
use crate::world::{Answer, Delivery};
use crate::{simulate, PlantSide, Progress, DIAGNOSTICS_WINDOW};
use attitude_controller::{AxisDiagnostics, ControlOutput};

mod faults;
mod judge_order;
mod quadrotor;
mod second_world;

#[test]
fn the_judge_ignores_what_the_controller_reports() {
    let config = SimConfig { duration: 0.5, ..SimConfig::default() };
    let run = |report: &dyn Fn(&[AxisDiagnostics; 3]) -> Option<[AxisDiagnostics; 3]>| {
        let mut plant = PlantSide::<PaperWorld>::new(&config).unwrap();
        let mut controller = ControllerSide::new(&config.controller_config(), plant.period()).unwrap();
        loop {
            let m = plant.measurement();
            let Answer::Command(ControlOutput { torque, axes, .. }) = controller.answer(&m.input()) else { panic!("no torque") };
            let reported = report(&axes).map(|diagnostics| (m.k, diagnostics));
            let stepped = plant.step(Delivery::Command(torque), reported.as_slice(), |_| {}).unwrap();
            if stepped.progress != Progress::Continue {
                plant.drain_all(|_| {});
                return plant.report(&config);
            }
        }
    };
    let honest = run(&|axes| Some(*axes));
    let silent = run(&|_| None);
    let garbage = run(&|_| Some([AxisDiagnostics { lambda1: 0.0, h1: 99.0, ..AxisDiagnostics::default() }; 3]));
    for other in [&silent, &garbage] {
        for ((_, a), (_, b)) in honest.axes.iter().zip(other.axes.iter()) {
            assert_eq!(
                (a.rmse_lambda1, a.max_abs_lambda1, a.barrier_violated, a.max_abs_angle, a.angle_within_limit, a.effort, a.tv),
                (b.rmse_lambda1, b.max_abs_lambda1, b.barrier_violated, b.max_abs_angle, b.angle_within_limit, b.effort, b.tv)
            );
        }
    }
    assert_eq!((honest.reported_samples, silent.reported_samples), (501, 0));
    assert_eq!(honest.axes.roll.reported_lambda1_max_difference, Some(0.0));
    assert_eq!(honest.axes.roll.reported_lambda1_disagreements, Some(0));
    assert_eq!((silent.axes.roll.do_rmse, silent.axes.roll.gains_final), (None, None));
    let difference = garbage.axes.roll.reported_lambda1_max_difference.unwrap();
    assert_eq!(difference, honest.axes.roll.max_abs_lambda1);
    // Reported λ1 = 0: wrong wherever the plant's own |λ1| exceeds the tolerance.
    let off = garbage.axes.roll.reported_lambda1_disagreements.unwrap();
    assert!(off > 400 && off <= 501, "{off}");
    // Every key that is null without diagnostics is one of the reported keys, and the
    // other way round (the time window of a shorter run aside).
    let json = serde_json::to_value(silent.axes.roll).unwrap();
    let nulls: Vec<&str> =
        json.as_object().unwrap().iter().filter(|(k, v)| v.is_null() && *k != "rmse_lambda1_after_4_5s").map(|(k, _)| k.as_str()).collect();
    assert_eq!(nulls.len(), metrics::REPORTED_KEYS.len(), "{nulls:?}");
    assert!(nulls.iter().all(|k| metrics::REPORTED_KEYS.contains(k)), "{nulls:?}");
}

#[test]
fn diagnostics_that_never_come_leave_the_window_unreported() {
    let mut plant = PlantSide::<PaperWorld>::new(&SimConfig::default()).unwrap();
    let mut logged = Vec::new();
    for _ in 0..DIAGNOSTICS_WINDOW + 10 {
        plant.step(Delivery::Command([0.0; 3]), &[], |s| logged.push(s.k)).unwrap();
    }
    assert_eq!(logged, (0..10).collect::<Vec<u64>>());
    // A late report for a sample already logged is refused; one in the window is taken,
    // and settles every sample before it; a second one for it is refused.
    let report = |k: u64| (k, [AxisDiagnostics::default(); 3]);
    assert_eq!(plant.take_reports(&[report(3), report(20), report(20)], |s| logged.push(s.k)), 2);
    assert_eq!(logged.len(), 21);
}

#[test]
fn diagnostics_taken_before_their_samples_step_wait_for_it() {
    // As a plant loop that takes diagnostics while it waits for the torque: the answer to
    // sample k can come with its diagnostics before k is stepped. The log is the same as
    // when they are taken after the step (sim's order); one for a later sample is refused.
    let config = SimConfig { duration: 0.05, ..SimConfig::default() };
    let (mut early, mut after) = (PlantSide::<PaperWorld>::new(&config).unwrap(), PlantSide::<PaperWorld>::new(&config).unwrap());
    let mut controller = ControllerSide::new(&config.controller_config(), early.period()).unwrap();
    let (mut early_log, mut after_log) = (Vec::new(), Vec::new());
    loop {
        let m = after.measurement();
        let Answer::Command(ControlOutput { torque, axes, .. }) = controller.answer(&m.input()) else { panic!("the law refused") };
        let reports = [(m.k, axes)];
        assert_eq!(early.take_reports(&[(m.k + 1, axes)], |s| early_log.push(*s)), 1);
        assert_eq!(early.take_reports(&reports, |s| early_log.push(*s)), 0);
        let stepped = early.advance(Delivery::Command(torque)).unwrap();
        after.step(Delivery::Command(torque), &reports, |s| after_log.push(*s)).unwrap();
        if stepped.progress != Progress::Continue {
            break;
        }
    }
    early.drain_all(|s| early_log.push(*s));
    after.drain_all(|s| after_log.push(*s));
    assert_eq!(early_log.len(), 51);
    assert!(early_log.iter().all(|s| s.reported.is_some()));
    assert_eq!(early_log, after_log);
}

#[test]
fn a_torque_over_the_limit_is_replaced_by_the_miss_policy() {
    let config = SimConfig { actuation: Actuation { torque_limit: 1.0, on_miss: MissPolicy::Hold, miss_limit: 2 }, ..SimConfig::default() };
    let mut plant = PlantSide::<PaperWorld>::new(&config).unwrap();
    let mut applied = Vec::new();
    for fresh in [Some([0.5; 3]), None, Some([0.0, 1.5, 0.0]), Some([f64::NAN, 0.0, 0.0]), Some([0.25; 3])] {
        let s = plant.step(fresh.into(), &[], |_| {}).unwrap();
        applied.push((s.refused, s.actuated.action, s.actuated.command[0]));
    }
    use ActuationRejection::*;
    use MissAction::*;
    assert_eq!(
        applied,
        [(None, Fresh, 0.5), (None, HoldLast, 0.5), (Some(OverLimit), HoldLast, 0.5), (Some(NonFinite), Zero, 0.0), (None, Fresh, 0.25)]
    );
    assert_eq!((plant.worst_consecutive_misses(), plant.consecutive_misses()), (3, 0));
    assert_eq!(plant.report(&config).torques_replaced, 3);
}

#[test]
fn simulate_applies_the_same_rule_and_can_abort() {
    let mut config = SimConfig { duration: 0.5, ..SimConfig::default() };
    // The default torques peak near 0.13 N·m: a 0.1 N·m limit rejects some of them, from a
    // controller that saturates at 1 N·m.
    config.actuation.torque_limit = 0.1;
    config.controller.torque_limit = Some(1.0);
    let held = simulate(&config, |_| Ok(())).unwrap();
    assert!(held.torques_replaced > 0, "{held:?}");
    config.actuation.on_miss = MissPolicy::Abort;
    let aborted = simulate(&config, |_| Ok(())).unwrap();
    assert_eq!(aborted.exit_cause, RunEnd::Aborted);
    assert!(aborted.exit_reason.starts_with("aborted by the miss policy: 3 consecutive"), "{}", aborted.exit_reason);
    assert!(aborted.samples > 0 && aborted.samples < held.samples, "{aborted:?}");
}
