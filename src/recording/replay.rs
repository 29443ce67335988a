//! Replaying a recording bit for bit: each side rebuilt from the recorded settings and driven
//! by what it recorded it was given, every result compared with what it recorded it produced.
//! Written against a recorded world ([`RecordedWorld`]) and its controller ([`RecordedControl`]).

use super::msgs::{state_event, torque_event, FaultMsg};
use super::read::Recorded;
use super::world::{CommandRecord, StateRecord, StepRecord, WorldMessages};
use super::{Channel, Role};
use crate::processes::{RecordedControl, RecordedWorld, StateOf};
use crate::settings::SettingsError;
use attitude_closed_loop::{Delivery, PlantSide};
use attitude_wire::fault_control::{FaultRequest, FAULT_CONTROL_VERSION};
use attitude_wire::header::{CommandWire, StateWire};
use serde::Serialize;
use std::collections::BTreeMap;

/// How one side's replay compared with its recording.
#[derive(Debug, Clone, PartialEq)]
pub struct SideReplay {
    /// `plant` or `controller`.
    pub side: &'static str,
    /// Results compared.
    pub compared: u64,
    /// Of them, identical to the recording bit for bit.
    pub identical: u64,
    /// The first difference: seq, field and both values.
    pub difference: Option<String>,
}

impl SideReplay {
    pub(super) fn new(side: &'static str) -> SideReplay {
        SideReplay { side, compared: 0, identical: 0, difference: None }
    }

    /// Whether every result was identical, and there was at least one.
    pub fn identical(&self) -> bool {
        self.difference.is_none() && self.compared > 0 && self.identical == self.compared
    }

    /// One line: "plant: N of N identical", or the first difference.
    pub fn line(&self) -> String {
        match &self.difference {
            None => format!("{}: {} of {} identical", self.side, self.identical, self.compared),
            Some(d) => format!("{}: {} of {} identical before the first difference: {d}", self.side, self.identical, self.compared),
        }
    }

    /// Counts `recorded` against `replayed` of sample `seq`; the first difference is kept,
    /// named by its field.
    pub(super) fn compare<T: bytemuck::Pod + Serialize>(&mut self, what: &str, seq: u64, recorded: &T, replayed: &T) {
        if self.difference.is_some() {
            return;
        }
        self.compared += 1;
        if bytemuck::bytes_of(recorded) == bytemuck::bytes_of(replayed) {
            self.identical += 1;
        } else {
            self.difference = Some(format!("{what} seq {seq}: {}", first_field_difference(recorded, replayed)));
        }
    }

    fn differ(&mut self, text: String) {
        if self.difference.is_none() {
            self.difference = Some(text);
        }
    }
}

/// The first field in which two samples differ, with both values.
fn first_field_difference<T: Serialize>(recorded: &T, replayed: &T) -> String {
    let (a, b) = (serde_json::to_value(recorded).unwrap_or_default(), serde_json::to_value(replayed).unwrap_or_default());
    if let (Some(a), Some(b)) = (a.as_object(), b.as_object()) {
        for (field, value) in a {
            if b.get(field) != Some(value) {
                return format!("{field} recorded {value}, replayed {}", b.get(field).cloned().unwrap_or_default());
            }
        }
    }
    "the bits differ (a NaN's payload)".into()
}

/// Which of the file's roles holds `side`'s channels: the process's own, or sim's.
fn role_of(recorded: &Recorded, side: Role) -> Option<Role> {
    let roles = recorded.roles();
    roles.contains(&side).then_some(side).or(roles.contains(&Role::Sim).then_some(Role::Sim))
}

/// Refuses a side whose recording is not whole.
fn whole(recorded: &Recorded, role: Role) -> Result<(), String> {
    let dropped: u64 = recorded.dropped(role).values().sum();
    if dropped > 0 {
        return Err(format!("the {} dropped {dropped} records (its ring was full): it cannot be replayed bit for bit", role.name()));
    }
    Ok(())
}

/// The plant side of world `W`: a plant from the recorded settings, given at every recorded
/// step the fresh command it recorded, and the live faults it took before the samples it took
/// them; every state it computes must equal the state recorded as published, bit for bit (its
/// publish stamp and pacing flags taken from the recording).
pub fn replay_plant<W: RecordedWorld>(recorded: &Recorded) -> Result<Option<SideReplay>, String> {
    Ok(replay_plant_judged::<W>(recorded)?.map(|(side, _)| side))
}

/// [`replay_plant`], with the judge's summary of the replayed run: the recorded run's metrics,
/// judged again from its recorded commands.
pub fn replay_plant_judged<W: RecordedWorld>(recorded: &Recorded) -> Result<Option<(SideReplay, W::Summary)>, String> {
    let Some(role) = role_of(recorded, Role::Plant) else { return Ok(None) };
    whole(recorded, role)?;
    let settings = recorded.settings(role)?;
    let refused = |e: String| format!("the recorded settings are refused: {e}");
    let config = W::config(&settings).map_err(|e| refused(e.to_string()))?;
    let mut plant = PlantSide::<W>::new(&config).map_err(|e| refused(Into::<SettingsError>::into(e).to_string()))?;
    let mut published = published_states::<W::Messages>(recorded)?;
    let faults = fault_requests(recorded)?;
    let mut faults = faults.iter().peekable();
    let mut result = SideReplay::new("plant");
    let compare_state = |plant: &PlantSide<W>, published: &mut BTreeMap<u64, StateOf<W::Wire>>, result: &mut SideReplay| {
        if let Some(rec) = published.remove(&plant.index()) {
            let replayed = W::state_sample(plant, &plant.measurement(), rec.t_pub_ns(), rec.flags());
            result.compare("state", rec.seq(), &rec, &replayed);
        }
    };
    for step in recorded.decode::<<W::Messages as WorldMessages>::Step>(Channel::PlantStep)? {
        let k = plant.index();
        while let Some(fault) = faults.next_if(|f| f.at_sample <= k) {
            let response = W::answer_fault(&mut plant, &fault_request(fault));
            if response.status != fault.status {
                result.differ(format!("fault request before sample {k}: status recorded {}, replayed {}", fault.status, response.status));
            }
        }
        if step.k() != k {
            result.differ(format!("step: recorded sample {}, the replay is at {k}", step.k()));
            break;
        }
        compare_state(&plant, &mut published, &mut result);
        let delivery = match step.fresh() {
            Some(fresh) => Delivery::Command(fresh),
            None if step.answer_refused() => Delivery::Refused,
            None => Delivery::Missing,
        };
        match plant.advance(delivery) {
            Ok(stepped) if !step.applied_bits_equal(&stepped.actuated.command) => {
                result.differ(format!("step seq {k}: applied command recorded {:?}, replayed {:?}", step.applied(), stepped.actuated.command));
            }
            Ok(_) => {}
            Err(aborted) => {
                result.differ(format!("step seq {k}: the replay aborted ({} consecutive misses) where the recording went on", aborted.consecutive));
                break;
            }
        }
    }
    // The state after the last step (the run's last one), unless the run ended early.
    compare_state(&plant, &mut published, &mut result);
    plant.drain_all(|_| {});
    Ok(Some((result, plant.report(&config))))
}

/// The states the plant recorded as published in a world that records `M`, by seq (the first
/// publish of each).
pub fn published_states<M: WorldMessages>(recorded: &Recorded) -> Result<BTreeMap<u64, StateOf<M::Wire>>, String> {
    let mut published = BTreeMap::new();
    for state in recorded.decode::<M::State>(Channel::PlantState)?.into_iter().filter(|s| s.event() == state_event::PUBLISHED) {
        published.entry(state.sample().seq()).or_insert(*state.sample());
    }
    Ok(published)
}

/// The live fault requests the plant recorded, in the order it took them (not the windows' edges).
pub fn fault_requests(recorded: &Recorded) -> Result<Vec<FaultMsg>, String> {
    Ok(recorded.decode::<FaultMsg>(Channel::PlantFault)?.into_iter().filter(FaultMsg::is_request).collect())
}

/// A live fault request as the plant took it.
pub fn fault_request(f: &FaultMsg) -> FaultRequest {
    FaultRequest { version: FAULT_CONTROL_VERSION, op: f.op, spec: f.spec }
}

/// The controller side of controller `C`: one from the recorded settings, stepped on every
/// state it recorded it stepped on, in order, started over where it recorded a restart; every
/// command it computes must equal the command recorded as sent for that state, bit for bit
/// (its send stamp taken from the recording).
pub fn replay_controller<C: RecordedControl>(recorded: &Recorded) -> Result<Option<SideReplay>, String> {
    let Some(role) = role_of(recorded, Role::Controller) else { return Ok(None) };
    whole(recorded, role)?;
    let settings = recorded.settings(role)?;
    let mut controller = C::new(&settings).map_err(|e| format!("the recorded settings are refused: {e}"))?;
    let stepped: Vec<<C::Messages as WorldMessages>::State> = recorded
        .decode::<<C::Messages as WorldMessages>::State>(Channel::ControllerState)?
        .into_iter()
        .filter(|s| matches!(s.event(), state_event::STEPPED | state_event::RESTARTED))
        .collect();
    let sent: Vec<<C::Messages as WorldMessages>::Torque> = recorded
        .decode::<<C::Messages as WorldMessages>::Torque>(Channel::ControllerTorque)?
        .into_iter()
        .filter(|t| t.event() == torque_event::SENT)
        .collect();
    let mut result = SideReplay::new("controller");
    if stepped.len() != sent.len() {
        result.differ(format!("{} states stepped on but {} answers sent", stepped.len(), sent.len()));
    }
    for (state, command) in stepped.iter().zip(&sent) {
        if state.event() == state_event::RESTARTED {
            controller.restart();
        }
        let sample = state.sample();
        let answer = controller.answer(&C::input(sample));
        let replayed = C::command_sample(sample, command.sample().t_pub_ns(), &answer);
        result.compare("torque", sample.seq(), command.sample(), &replayed);
    }
    Ok(Some(result))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::msgs::{StepMsg, TorqueMsg};
    use crate::recording::quadrotor_msgs::{RotorStepMsg, RotorsMsg};
    use crate::recording::sim_tape::SimTape;
    use crate::recording::{cdr_encode, Compression, RecordTarget};
    use crate::settings::Settings;
    use attitude_closed_loop::quadrotor::{simulate_quadrotor_observed, FlightControl, FlightSettings, Maneuver, QuadrotorWorld};
    use attitude_closed_loop::simulate_observed;
    use attitude_closed_loop::{ControllerSide, PaperWorld};

    /// A 0.2 s sim run recorded and read back.
    fn recorded_sim(name: &str) -> Recorded {
        recorded_sim_with(name, &[])
    }

    /// A 0.2 s sim run with `faults` scheduled, recorded and read back.
    fn recorded_sim_with(name: &str, faults: &[&str]) -> Recorded {
        let path = std::env::temp_dir().join(format!("attitude-rt-replay-{}-{name}.mcap", std::process::id()));
        let mut settings = Settings::default();
        settings.config.duration = 0.2;
        for spec in faults {
            settings.config.faults.push(attitude_closed_loop::sim_config::parse_fault(spec).unwrap()).unwrap();
        }
        let target = RecordTarget::new(path.clone(), Compression::None);
        let mut tape = SimTape::start(&target, settings.period_ns(), &settings.to_toml()).unwrap();
        let report = simulate_observed(&settings.config, |_| Ok(()), &mut tape).unwrap();
        tape.finish(&report.exit_reason).unwrap();
        let recorded = Recorded::open(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        recorded
    }

    /// A 0.3 s quadrotor sim run through a gust with a rate bias and a command delay, recorded
    /// and read back.
    fn recorded_quadrotor() -> Recorded {
        let path = std::env::temp_dir().join(format!("attitude-rt-replay-{}-quadrotor.mcap", std::process::id()));
        let mut settings = Settings { flight: Some(FlightSettings { scenario: Maneuver::Gust, ..FlightSettings::default() }), ..Settings::default() };
        settings.config.duration = 0.3;
        for spec in
            ["target=rate,type=bias,value=0.1,axes=roll,start=0.05,duration=0.05", "target=torque_link,type=delay,value=2,start=0.15,duration=1"]
        {
            settings.config.faults.push(attitude_closed_loop::sim_config::parse_fault(spec).unwrap()).unwrap();
        }
        let target = RecordTarget::new(path.clone(), Compression::None);
        let mut tape = SimTape::<QuadrotorWorld>::start(&target, settings.period_ns(), &settings.to_toml()).unwrap();
        simulate_quadrotor_observed(&settings.quadrotor_run(), |_| Ok(()), &mut tape).unwrap();
        tape.finish("completed").unwrap();
        let recorded = Recorded::open(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        recorded
    }

    /// Changes the `n`-th message of `channel` with `change`.
    fn tamper<M: crate::recording::msgs::RecordMessage>(recorded: &mut Recorded, channel: Channel, n: usize, change: impl Fn(&mut M)) {
        let message = recorded.messages.iter_mut().filter(|m| m.channel == channel).nth(n).unwrap();
        let mut decoded: M = cdr::deserialize(&message.data).unwrap();
        change(&mut decoded);
        message.data = cdr_encode(&decoded);
    }

    #[test]
    fn an_untouched_recording_replays_identical_on_both_sides() {
        let recorded = recorded_sim("untouched");
        let (plant, controller) =
            (replay_plant::<PaperWorld>(&recorded).unwrap().unwrap(), replay_controller::<ControllerSide>(&recorded).unwrap().unwrap());
        assert!(plant.identical() && plant.compared == 201, "{}", plant.line());
        assert!(controller.identical() && controller.compared == 201, "{}", controller.line());
    }

    #[test]
    fn every_fault_window_is_recorded_where_it_begins_and_ends_and_the_run_replays_identical() {
        let recorded = recorded_sim_with(
            "faults",
            &[
                "target=rate,type=bias,value=0.1,axes=roll,start=0.05,duration=0.05",
                "target=actuator,type=effectiveness,value=0.5,start=0.15,duration=1",
            ],
        );
        let edges: Vec<(u32, u64, u32)> =
            recorded.decode::<FaultMsg>(Channel::PlantFault).unwrap().iter().map(|f| (f.op, f.at_sample, f.slot)).collect();
        // At 1 kHz: the bias covers samples 50..100, the effectiveness 150 to the end (200).
        use crate::recording::msgs::fault_op::{ENDED, STARTED};
        assert_eq!(edges, vec![(STARTED, 50, 0), (ENDED, 100, 0), (STARTED, 150, 1)]);
        let (plant, controller) =
            (replay_plant::<PaperWorld>(&recorded).unwrap().unwrap(), replay_controller::<ControllerSide>(&recorded).unwrap().unwrap());
        assert!(plant.identical() && controller.identical(), "{} / {}", plant.line(), controller.line());
    }

    #[test]
    fn judged_again_and_re_simulated_the_run_counts_its_refused_answers_apart_from_withheld_states() {
        let faults = ["target=angle,type=garbage,axes=pitch,start=0.05,duration=0.005", "target=rate,type=off,start=0.1,duration=0.003"];
        let recorded = recorded_sim_with("refused", &faults);
        let (_, judged) = replay_plant_judged::<PaperWorld>(&recorded).unwrap().unwrap();
        let config = crate::recording::resim::recorded_config(std::slice::from_ref(&recorded)).unwrap();
        let pattern = crate::recording::resim::Pattern::of(std::slice::from_ref(&recorded)).unwrap();
        let (resimulated, _) = crate::recording::resim::resimulate(&config, &pattern, None).unwrap();
        // Five garbage states refused by the controller, three states withheld (replaced, not
        // refused), as the run itself counted them.
        let run = attitude_closed_loop::simulate(&config, |_| Ok(())).unwrap();
        for report in [&run, &judged, &resimulated] {
            let counts: Vec<(u64, u64)> = report.faults.iter().map(|f| (f.during.torques_replaced, f.during.answers_rejected)).collect();
            assert_eq!(counts, [(5, 5), (3, 0)]);
        }
    }

    #[test]
    fn a_torque_one_ulp_off_is_the_first_difference_named_by_seq_and_field() {
        let mut recorded = recorded_sim("torque");
        tamper::<TorqueMsg>(&mut recorded, Channel::ControllerTorque, 57, |t| t.sample.torque[1] = f64::from_bits(t.sample.torque[1].to_bits() + 1));
        let controller = replay_controller::<ControllerSide>(&recorded).unwrap().unwrap();
        assert!(!controller.identical());
        assert_eq!(controller.identical, 57);
        let difference = controller.difference.unwrap();
        assert!(difference.starts_with("torque seq 57: torque recorded"), "{difference}");
    }

    #[test]
    fn a_plant_given_another_torque_differs_at_the_next_state() {
        let mut recorded = recorded_sim("step");
        tamper::<StepMsg>(&mut recorded, Channel::PlantStep, 100, |s| s.fresh[0] += 1e-9);
        let plant = replay_plant::<PaperWorld>(&recorded).unwrap().unwrap();
        let difference = plant.difference.unwrap();
        // Step 100's own state is still the recorded one; the torque it applied is not.
        assert!(difference.starts_with("step seq 100: applied command"), "{difference}");
        assert_eq!(plant.identical, 101);
    }

    #[test]
    fn a_recording_with_dropped_records_is_refused() {
        let mut recorded = recorded_sim("dropped");
        recorded.metadata.insert("attitude_rt.sim.end".into(), [("dropped/plant/state".to_string(), "3".to_string())].into());
        let refused = replay_plant::<PaperWorld>(&recorded).unwrap_err();
        assert!(refused.contains("dropped 3 records"), "{refused}");
    }

    #[test]
    fn a_quadrotor_recording_names_its_world_and_its_fault_windows_replays_identical_and_shows_a_changed_command() {
        let recorded = recorded_quadrotor();
        assert_eq!((recorded.world().unwrap().as_str(), recorded_sim("world").world().unwrap().as_str()), ("quadrotor", "paper"));
        let edges: Vec<(u32, u64)> = recorded.decode::<FaultMsg>(Channel::PlantFault).unwrap().iter().map(|f| (f.op, f.at_sample)).collect();
        use crate::recording::msgs::fault_op::{ENDED, STARTED};
        assert_eq!(edges, vec![(STARTED, 50), (ENDED, 100), (STARTED, 150)]);
        let (plant, controller) =
            (replay_plant::<QuadrotorWorld>(&recorded).unwrap().unwrap(), replay_controller::<FlightControl>(&recorded).unwrap().unwrap());
        assert!(plant.identical() && plant.compared == 301, "{}", plant.line());
        assert!(controller.identical() && controller.compared == 301, "{}", controller.line());
        let mut sent = recorded.clone();
        tamper::<RotorsMsg>(&mut sent, Channel::ControllerTorque, 57, |t| t.sample.omega[2] = f64::from_bits(t.sample.omega[2].to_bits() + 1));
        let controller = replay_controller::<FlightControl>(&sent).unwrap().unwrap();
        let difference = controller.difference.unwrap();
        assert!(controller.identical == 57 && difference.starts_with("torque seq 57: omega recorded"), "{difference}");
        let mut stepped = recorded;
        tamper::<RotorStepMsg>(&mut stepped, Channel::PlantStep, 100, |s| s.fresh[0] += 1e-6);
        let plant = replay_plant::<QuadrotorWorld>(&stepped).unwrap().unwrap();
        let difference = plant.difference.unwrap();
        assert!(plant.identical == 101 && difference.starts_with("step seq 100: applied command"), "{difference}");
    }
}
