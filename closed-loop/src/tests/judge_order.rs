//! A sample's judgment is the same before its step and after it: a loop publishes the next
//! state first and judges the sample stepped after that ([`crate::PlantSide::judge_stepped`]),
//! which holds only while the judge reads the sample and the fault schedule, never the
//! world's state that the step moves on.

use crate::fault_judge::SampleTorque;
use crate::paper::{ControllerSide, PaperWorld};
use crate::quadrotor::QuadrotorWorld;
use crate::quadrotor::{FlightControl, QuadrotorRun};
use crate::sim_config::{parse_fault, FaultSchedule, SimConfig};
use crate::world::{Answer, Control, LoopEnd, World};
use core::fmt::Debug;

/// Runs world `W` on `config` under `controller`, each sample judged before its step
/// (`judge_first`) or after it, and returns the summary as text (NaN compares as itself).
fn judged<W: World<Error: Debug, Summary: Debug>, C: Control<W>>(config: &W::Config, mut controller: C, judge_first: bool) -> String {
    let mut world = W::new(config).unwrap();
    let timing = world.timing();
    let mut last = None;
    for k in 0..=timing.intervals {
        let t = k as f64 * timing.dt;
        let m = world.measure(k, t, last);
        let Answer::Command(output) = controller.control(&m) else { panic!("the controller refused sample {k}") };
        let (command, diagnostics) = C::command(&output);
        let mut sample = world.log(k, t, &command, None);
        crate::world::Logged::attach(&mut sample, diagnostics);
        let applied = k < timing.intervals;
        let fate = SampleTorque { replaced: false, rejected: false };
        if judge_first {
            world.judge(&sample, applied, fate);
        }
        if applied {
            assert!(world.step(k, t, &command), "sample {k} left bounds");
        }
        if !judge_first {
            world.judge(&sample, applied, fate);
        }
        world.judge_reported(&sample);
        last = Some(command);
    }
    world.ended(timing.intervals, false);
    let end = LoopEnd { k: timing.intervals, intervals: timing.intervals, replaced: 0, diverged: None, crashed: None };
    format!("{:?}", world.summary(config, &end))
}

fn schedule(specs: &[&str]) -> FaultSchedule {
    let mut faults = FaultSchedule::default();
    for spec in specs {
        faults.push(parse_fault(spec).unwrap()).unwrap();
    }
    faults
}

/// Asserts that world `W` on `config` is judged the same whichever comes first, each sample's
/// judgment or its step, under a controller made by `controller`; the run's faults include a
/// `stuck` one (held from the truth the step moves on), which the summary must show.
fn assert_judged_alike<W: World<Error: Debug, Summary: Debug>, C: Control<W>>(config: &W::Config, controller: impl Fn() -> C) {
    let before = judged::<W, C>(config, controller(), true);
    assert!(before.contains("Stuck"), "{before}");
    assert_eq!(before, judged::<W, C>(config, controller(), false));
}

#[test]
fn the_paper_world_judges_a_sample_the_same_after_its_step() {
    // Faults of every kind the judge keeps windows of, so that a judge reading the world's
    // state would differ.
    let faults = schedule(&[
        "target=actuator,type=stuck,axes=roll,start=0.1,duration=0.05",
        "target=rate,type=bias,value=0.2,start=0.2,duration=0.05",
        "target=angle,type=stuck,axes=pitch,start=0.3,duration=0.05",
    ]);
    let config = SimConfig { duration: 0.5, faults, ..SimConfig::default() };
    assert_judged_alike::<PaperWorld, _>(&config, || ControllerSide::new(&config.controller_config(), 1e-3).unwrap());
}

#[test]
fn the_quadrotor_world_judges_a_sample_the_same_after_its_step() {
    let faults = schedule(&[
        "target=rotor,type=effectiveness,value=0.5,rotors=1,start=0.1,duration=0.05",
        "target=rotor,type=stuck,rotors=3,start=0.2,duration=0.05",
        "target=rate,type=stuck,start=0.3,duration=0.05",
    ]);
    let run = QuadrotorRun { duration: 0.5, faults, ..QuadrotorRun::default() };
    assert_judged_alike::<QuadrotorWorld, _>(&run, || FlightControl::of(&run).unwrap());
}
