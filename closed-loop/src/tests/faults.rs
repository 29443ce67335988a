//! The fault windows of the paper's world as the plant side applies them: sensor faults change
//! only the measurement, actuator faults only what the airframe gets, link faults drop and
//! delay states and torques.

use crate::actuation::MissAction;
use crate::paper::{Measurement, PaperWorld};
use crate::sim_config::{parse_fault, FaultSchedule, SimConfig};
use crate::world::Delivery;
use crate::{PlantSide, Progress};
use attitude_model::AttitudeState;
use attitude_plant::faults::normal;

/// The torque every sample gets, so that the truth moves.
const U: [f64; 3] = [0.01, -0.02, 0.03];

fn config(specs: &[&str]) -> SimConfig {
    let mut faults = FaultSchedule::default();
    for spec in specs {
        faults.push(parse_fault(spec).unwrap()).unwrap();
    }
    SimConfig { duration: 0.02, faults, ..SimConfig::default() }
}

/// (truth, measurement, withheld) of samples 0..=20 under `specs`, each stepped with `U`.
fn observed(specs: &[&str]) -> Vec<(AttitudeState, AttitudeState, bool)> {
    let mut plant = PlantSide::<PaperWorld>::new(&config(specs)).unwrap();
    let mut seen = Vec::new();
    loop {
        seen.push((plant.truth(), plant.measurement().state, plant.withheld()));
        if plant.step(Delivery::Command(U), &[], |_| {}).unwrap().progress != Progress::Continue {
            return seen;
        }
    }
}

/// Samples 3 and 4: a window from 2.5 ms lasting 2 ms at 1 kHz (3 ms, 4 ms are in it).
const WINDOW: &str = "start=0.0025,duration=0.002";

fn in_window(k: usize) -> bool {
    k == 3 || k == 4
}

#[test]
fn a_window_covers_the_samples_whose_time_is_in_it_in_whole_nanoseconds() {
    let spec = parse_fault(&format!("target=rate,type=bias,value=1,{WINDOW}")).unwrap();
    let covered: Vec<u64> = (0..10).filter(|&k| spec.covers(k, 1_000_000)).collect();
    assert_eq!(covered, [3, 4]);
    // [2 ms, 3 ms) holds sample 2 only: the end is open.
    let exact = parse_fault("target=rate,type=bias,value=1,start=0.002,duration=0.001").unwrap();
    assert_eq!((0..10).filter(|&k| exact.covers(k, 1_000_000)).collect::<Vec<u64>>(), [2]);
}

#[test]
fn sensor_faults_change_only_the_measurement_by_their_formula() {
    let clean = observed(&[]);
    type Expect = fn(&[(AttitudeState, AttitudeState, bool)], usize) -> f64;
    let cases: [(&str, bool, usize, Expect); 6] = [
        ("target=rate,type=bias,value=0.5,axes=roll", true, 0, |s, k| s[k].0.rate[0] + 0.5),
        ("target=angle,type=scale,value=2,axes=pitch", false, 1, |s, k| 2.0 * s[k].0.angle[1]),
        ("target=angle,type=stuck,axes=yaw", false, 2, |s, _| s[2].0.angle[2]),
        ("target=rate,type=delay,value=2,axes=pitch", true, 1, |s, k| s[k - 2].0.rate[1]),
        ("target=rate,type=noise,value=0.1,axes=yaw,seed=9", true, 2, |s, k| s[k].0.rate[2] + 0.1 * normal(9, k as u64, 2)),
        ("target=angle,type=garbage,axes=roll", false, 0, |_, _| f64::NAN),
    ];
    for (spec, rate, axis, expect) in cases {
        let seen = observed(&[&format!("{spec},{WINDOW}")]);
        for (k, (truth, measured, withheld)) in seen.iter().enumerate() {
            // The truth is untouched: the controller's answers are the same torque U.
            assert_eq!(*truth, clean[k].0, "{spec}: the truth at {k}");
            assert!(!withheld);
            for (a, (&m, &t)) in measured.angle.iter().chain(&measured.rate).zip(truth.angle.iter().chain(&truth.rate)).enumerate() {
                let faulted = in_window(k) && a == axis + if rate { 3 } else { 0 };
                let want = if faulted { expect(&seen, k) } else { t };
                assert!(m.to_bits() == want.to_bits() || (m.is_nan() && want.is_nan()), "{spec}: sample {k} value {a}: {m} vs {want}");
            }
        }
    }
    let off = observed(&[&format!("target=angle,type=off,{WINDOW}")]);
    assert_eq!(off.iter().map(|s| s.2).collect::<Vec<_>>(), (0..=20).map(in_window).collect::<Vec<_>>());
}

/// The truth of samples 0..=20 under `specs` when the plant applies `torque(k)`.
fn truths(specs: &[&str], torque: impl Fn(usize) -> [f64; 3]) -> Vec<AttitudeState> {
    let mut plant = PlantSide::<PaperWorld>::new(&config(specs)).unwrap();
    let mut seen = Vec::new();
    loop {
        seen.push(plant.truth());
        if plant.step(Delivery::Command(torque(seen.len() - 1)), &[], |_| {}).unwrap().progress != Progress::Continue {
            return seen;
        }
    }
}

#[test]
fn actuator_faults_change_only_what_the_airframe_gets_by_their_formula() {
    let u = |_: usize| U;
    type Torque = fn(usize) -> [f64; 3];
    let cases: [(&str, Torque); 3] = [
        ("type=effectiveness,value=0.5,axes=roll", |k| if in_window(k) { [0.5 * U[0], U[1], U[2]] } else { U }),
        ("type=offset,value=0.25,axes=pitch", |k| if in_window(k) { [U[0], U[1] + 0.25, U[2]] } else { U }),
        ("type=limit,value=0.015,axes=roll+yaw", |k| if in_window(k) { [0.01, U[1], 0.015] } else { U }),
    ];
    for (spec, equivalent) in cases {
        let faulted = truths(&[&format!("target=actuator,{spec},{WINDOW}")], u);
        assert_eq!(faulted, truths(&[], equivalent), "{spec}");
    }
    // Stuck holds the torque of the sample before the window, not the one commanded.
    let stuck = truths(&["target=actuator,type=stuck,axes=roll,start=0.0025,duration=0.002"], |k| [k as f64 * 1e-3, 0.0, 0.0]);
    let held = truths(&[], |k| [if in_window(k) { 2e-3 } else { k as f64 * 1e-3 }, 0.0, 0.0]);
    assert_eq!(stuck, held);
}

#[test]
fn link_faults_drop_states_and_torques_as_the_miss_policy_sees_them() {
    let mut plant = PlantSide::<PaperWorld>::new(&config(&[
        &format!("target=torque_link,type=drop,value=1,{WINDOW}"),
        "target=state_link,type=drop,value=1,start=0.010,duration=0.001",
    ]))
    .unwrap();
    let mut dropped = Vec::new();
    let mut withheld = Vec::new();
    loop {
        withheld.push(plant.withheld());
        let stepped = plant.step(Delivery::Command(U), &[], |_| {}).unwrap();
        if stepped.torque_dropped {
            assert_ne!(stepped.actuated.action, MissAction::Fresh, "a dropped torque is a miss");
            dropped.push(stepped.k);
        }
        if stepped.progress != Progress::Continue {
            break;
        }
    }
    assert_eq!(dropped, [3, 4]);
    // A delay of two periods: samples 3 and 4 get the answers to 1 and 2.
    let ramp = |k: usize| [k as f64 * 1e-3, 0.0, 0.0];
    let delayed = truths(&[&format!("target=torque_link,type=delay,value=2,{WINDOW}")], ramp);
    assert_eq!(delayed, truths(&[], |k| ramp(if in_window(k) { k - 2 } else { k })));
    assert_eq!(withheld.iter().enumerate().filter(|(_, w)| **w).map(|(k, _)| k).collect::<Vec<_>>(), [10]);
    // A state delay of two: samples 3 and 4 carry what 1 and 2 measured (state,
    // set-point, applied torque, reference) under their own number and time.
    let measurements = |specs: &[&str]| {
        let mut plant = PlantSide::<PaperWorld>::new(&config(specs)).unwrap();
        let mut seen = vec![plant.measurement()];
        while !plant.withheld() && plant.step(Delivery::Command(ramp(seen.len() - 1)), &[], |_| {}).unwrap().progress == Progress::Continue {
            seen.push(plant.measurement());
        }
        assert!(!plant.withheld(), "a delayed state is published");
        seen
    };
    let clean = measurements(&[]);
    let late = measurements(&[&format!("target=state_link,type=delay,value=2,{WINDOW}")]);
    for (k, m) in late.iter().enumerate() {
        let want = if in_window(k) { Measurement { k: k as u64, t: clean[k].t, ..clean[k - 2] } } else { clean[k] };
        assert_eq!(*m, want, "sample {k}");
    }
    assert_ne!(late[3].state, clean[3].state);
    // From sample 0 it does not reach before sample 0.
    let early = measurements(&["target=state_link,type=delay,value=5,start=0,duration=0.003"]);
    assert_eq!(early[..3].iter().map(|m| (m.k, m.state)).collect::<Vec<_>>(), [0, 1, 2].map(|k| (k, clean[0].state)));
    // With p = 0.3 the drops are the generator's, the same in every run.
    let spec = parse_fault("target=state_link,type=drop,value=0.3,start=0,duration=1,seed=5").unwrap();
    let drops = (0..1000).filter(|&k| attitude_plant::faults::dropped(spec.seed, k, spec.value)).count();
    assert!((230..370).contains(&drops), "{drops} of 1000 at p = 0.3");
}
