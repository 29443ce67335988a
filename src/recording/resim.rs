//! Re-simulation with a recorded run's timing (`replay --resim`): the closed loop in this
//! process, with the recorded pattern of what went wrong (the samples whose state the
//! controller never stepped on, those whose answer never reached the plant in time, the
//! controller's restarts) and the live faults the plant took, with the recorded law or
//! another; the judge's metrics of both runs side by side.

use super::msgs::{state_event, FaultMsg, StateMsg, StepMsg};
use super::read::Recorded;
use super::replay::{fault_request, fault_requests, published_states, SideReplay};
use super::world::PaperMessages;
use super::{Channel, Role};
use crate::codec::{answer_fault_request, state_sample};
use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::{Answer, ControllerSide, Delivery, PaperWorld, PlantSide, Progress, RunReport};
use attitude_wire::samples::StateSample;
use std::collections::{BTreeMap, BTreeSet};

/// What went wrong in a recorded run, sample by sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pattern {
    /// Samples whose state the controller stepped on.
    pub seen: BTreeSet<u64>,
    /// Samples at which the controller's law started over (a restart, or a new process).
    pub restarts: BTreeSet<u64>,
    /// Samples at which the plant had a fresh torque, in time and through the wire's checks.
    pub fresh: BTreeSet<u64>,
    /// Samples whose answer the plant refused (and samples withheld, which the plant side tells
    /// apart).
    pub refused: BTreeSet<u64>,
    /// The plant's samples.
    pub samples: u64,
    /// The live faults the plant took, with the sample before which it took them.
    pub faults: Vec<FaultMsg>,
}

impl Pattern {
    /// The pattern of the recordings `files` (the plant's and every controller process's of
    /// one run, or one file with both). Without a controller's channels, the controller is
    /// taken to have stepped on every state the plant published.
    pub fn of(files: &[Recorded]) -> Result<Pattern, String> {
        let plant = plant_recording(files)?;
        let steps: Vec<StepMsg> = plant.decode(Channel::PlantStep)?;
        let mut pattern = Pattern {
            fresh: steps.iter().filter(|s| s.has_fresh).map(|s| s.k).collect(),
            refused: steps.iter().filter(|s| s.answer_refused()).map(|s| s.k).collect(),
            samples: steps.len() as u64,
            faults: fault_requests(plant)?,
            ..Pattern::default()
        };
        let mut any_controller = false;
        for file in files {
            let states: Vec<StateMsg> = file.decode(Channel::ControllerState)?;
            let stepped: Vec<&StateMsg> = states.iter().filter(|s| s.stepped()).collect();
            // A controller process starts with a fresh law: its first state is a start over.
            if let Some(first) = stepped.first() {
                any_controller = true;
                pattern.restarts.insert(first.sample.seq);
            }
            pattern.seen.extend(stepped.iter().map(|s| s.sample.seq));
            pattern.restarts.extend(stepped.iter().filter(|s| s.event == state_event::RESTARTED).map(|s| s.sample.seq));
        }
        if !any_controller {
            pattern.seen = published_states::<PaperMessages>(plant)?.into_keys().collect();
        }
        // A fresh torque answers a state the controller stepped on, even where a killed
        // controller's file lost the record of it.
        pattern.seen.extend(pattern.fresh.iter().copied());
        // The law is fresh at sample 0 anyway.
        pattern.restarts.remove(&0);
        Ok(pattern)
    }

    /// One line: how many samples went without what.
    pub fn line(&self) -> String {
        format!(
            "{} samples: {} without a fresh torque at the plant, {} whose state the controller never stepped on, {} restarts of the law, {} live fault requests",
            self.samples,
            self.samples - self.fresh.len() as u64,
            self.samples - self.seen.len() as u64,
            self.restarts.len(),
            self.faults.len()
        )
    }
}

/// The one of `files` that holds the plant's steps.
pub fn plant_recording(files: &[Recorded]) -> Result<&Recorded, String> {
    files.iter().find(|r| r.count(Channel::PlantStep) > 0).ok_or_else(|| "re-simulation needs the plant's recording (/plant/step)".to_string())
}

/// The recorded run's settings, from the plant's recording.
pub fn recorded_config(files: &[Recorded]) -> Result<SimConfig, String> {
    let plant = plant_recording(files)?;
    let role = [Role::Plant, Role::Sim].into_iter().find(|r| plant.started(*r).is_some()).ok_or("the plant's recording has no settings")?;
    Ok(plant.settings(role)?.config)
}

/// The closed loop of `config` under `pattern`: at every sample the controller steps only if
/// it stepped on that sample's state in the recorded run (starting over where it did), and the
/// plant gets its answer only where it got a fresh torque in the recorded run; the live faults
/// are taken where the plant took them. Deterministic: the same pattern and configuration give
/// the same report. With `against`, the recorded published states, every state the loop
/// computes is compared with the recorded one bit for bit (its publish stamp and flags taken
/// from the recording).
pub fn resimulate(
    config: &SimConfig,
    pattern: &Pattern,
    against: Option<&BTreeMap<u64, StateSample>>,
) -> Result<(RunReport, Option<SideReplay>), String> {
    let refused = |e: attitude_closed_loop::sim_config::SimConfigError| format!("the configuration is refused: {e}");
    let mut plant = PlantSide::<PaperWorld>::new(config).map_err(refused)?;
    let mut controller = ControllerSide::new(&config.controller_config(), plant.period()).map_err(refused)?;
    let mut faults = pattern.faults.iter().peekable();
    let (judge, period_ns) = (plant.judge(), plant.period_ns());
    let mut trajectory = against.map(|_| SideReplay::new("trajectory"));
    loop {
        let k = plant.index();
        while let Some(fault) = faults.next_if(|f| f.at_sample <= k) {
            answer_fault_request(&mut plant, &fault_request(fault));
        }
        if pattern.restarts.contains(&k) {
            controller.restart();
        }
        let measurement = plant.measurement();
        if let (Some(result), Some(recorded)) = (trajectory.as_mut(), against.and_then(|states| states.get(&k))) {
            result.compare("state", k, recorded, &state_sample(&measurement, &judge, period_ns, recorded.t_pub_ns, recorded.flags));
        }
        let answer = pattern.seen.contains(&k).then(|| controller.answer(&measurement.input()));
        let refused = matches!(answer, Some(Answer::Refused(_))) || pattern.refused.contains(&k);
        let fresh = match answer {
            Some(Answer::Command(output)) => pattern.fresh.contains(&k).then_some(output.torque),
            Some(Answer::Refused(_)) | None => None,
            Some(Answer::Diverged) => {
                plant.end_diverged();
                break;
            }
        };
        let delivery = match fresh {
            Some(torque) => Delivery::Command(torque),
            None if refused => Delivery::Refused,
            None => Delivery::Missing,
        };
        // Judged from the truth alone, as the recorded run is judged again from its torques:
        // no diagnostics on either side.
        match plant.step(delivery, &[], |_| {}) {
            Ok(stepped) if stepped.progress == Progress::Continue => {}
            _ => break,
        }
    }
    plant.drain_all(|_| {});
    Ok((plant.report(config), trajectory))
}
