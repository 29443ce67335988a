//! What the processes report: transport counts, outages, the budget verdict, the reports
//! themselves, and why a process stopped with an error.

use super::world::ProcessRun;
use crate::exit::{ExitCause, ReportedRun};
use crate::settings::{Budgets, Mode};
use attitude_bridge::attribution::{ClassCounts, MissClass};
use attitude_bridge::clock::SpinCalibration;
use attitude_bridge::deadline::{DeadlineMonitor, MissReport};
use attitude_bridge::latency::LatencySummary;
use attitude_bridge::rt::RtReport;
use attitude_closed_loop::metrics::REPORTED_KEYS;
use attitude_wire::validate::{StateRejections, TorqueRejections};
use serde::de::Error as _;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// Sample counts and throughput of the plant's side of the transport.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantTransportReport {
    /// Pacing mode.
    pub mode: Mode,
    /// Service prefix.
    pub prefix: String,
    /// State samples published.
    pub published: u64,
    /// Torque samples received (any seq).
    pub received: u64,
    /// States answered within the budget (real-time) or at all (lockstep).
    pub answered: u64,
    /// Real time: of `answered`, the answers the plant found only after the budget (its wait
    /// overshot the deadline): applied, and each a `torque_late` miss.
    pub answered_past_budget: u64,
    /// Real-time: states whose torque missed the budget; the miss policy chose the torque.
    pub late: u64,
    /// Real time: answers to `late` states that arrived after the budget and were discarded
    /// (each late state's first; exact for answers up to
    /// [`super::ANSWER_WINDOW`] states late).
    pub late_answers_discarded: u64,
    /// Real time: further answers to an earlier state that already had one, in time, late or
    /// refused (a network or a controller that sends twice), discarded.
    pub duplicate_answers: u64,
    /// Lockstep: publications of a state again after a silence (not counted in `published`).
    pub republished: u64,
    /// Real time: the spin margin in force [µs] (0 in lockstep).
    pub spin_margin_us: f64,
    /// Real time without `--spin-margin-us`: the start-up measurement the margin was chosen from.
    pub spin_calibration: Option<SpinCalibration>,
    /// Late states whose torque had not arrived by the end of the run
    /// (`late − late_answers_discarded`).
    pub lost: u64,
    /// Real-time: cycles that held the previous torque.
    pub held: u64,
    /// Real-time: cycles that applied zero torque.
    pub zeroed: u64,
    /// Longest run of consecutive states without a fresh torque (late, refused, withheld or
    /// dropped).
    pub worst_consecutive_misses: u32,
    /// Torque samples rejected, by cause; never counted as late.
    pub rejected: TorqueRejections,
    /// Diagnostics samples received from the controller (any seq).
    pub diagnostics_received: u64,
    /// Diagnostics samples refused: another version, a non-finite value, or a seq that is not
    /// waiting for its diagnostics.
    pub diagnostics_rejected: u64,
    /// Identity samples received (`<prefix>/identity`), and of those refused as another wire
    /// version.
    pub identities_received: u64,
    /// See `identities_received`.
    pub identities_rejected: u64,
    /// States a fault withheld from the controller (sensor `off`, `state_link` drop): not
    /// published, counted in no other counter but `held` or `zeroed`.
    pub states_withheld: u64,
    /// Torques received that a `torque_link` fault then dropped (as if lost on the way).
    pub torques_dropped: u64,
    /// Requests of the live fault service (`attitude-rt fault`) answered, and of those refused.
    pub fault_requests: u64,
    /// See `fault_requests`.
    pub fault_requests_refused: u64,
    /// Times the controller went silent or died, and what happened until it answered again:
    /// the first [`super::MAX_LISTED_OUTAGES`].
    pub outages: Vec<Outage>,
    /// Every outage, listed in `outages` or not.
    pub outage_count: u64,
    /// The run was stopped by SIGINT or SIGTERM before its end.
    pub stopped_by_signal: bool,
    /// Wall time of the loop [s].
    pub wall_time_s: f64,
    /// Closed-loop steps per wall-clock second.
    pub steps_per_s: f64,
    /// CPU used by the process over the loop, in % of one core.
    pub cpu_percent: f64,
}

impl PlantTransportReport {
    /// No sample yet, in `mode` on `prefix`, with the spin margin in force and its calibration.
    pub(super) fn new(mode: Mode, prefix: &str, spin_margin_ns: u64, spin_calibration: Option<SpinCalibration>) -> Self {
        PlantTransportReport {
            mode,
            prefix: prefix.to_string(),
            published: 0,
            received: 0,
            answered: 0,
            answered_past_budget: 0,
            late: 0,
            late_answers_discarded: 0,
            duplicate_answers: 0,
            republished: 0,
            spin_margin_us: spin_margin_ns as f64 / 1000.0,
            spin_calibration,
            lost: 0,
            held: 0,
            zeroed: 0,
            worst_consecutive_misses: 0,
            rejected: TorqueRejections::default(),
            diagnostics_received: 0,
            diagnostics_rejected: 0,
            identities_received: 0,
            identities_rejected: 0,
            states_withheld: 0,
            torques_dropped: 0,
            fault_requests: 0,
            fault_requests_refused: 0,
            outages: Vec::new(),
            outage_count: 0,
            stopped_by_signal: false,
            wall_time_s: 0.0,
            steps_per_s: 0.0,
            cpu_percent: 0.0,
        }
    }
}

/// One stretch of cycles without a fresh torque from the controller, detected after
/// `miss_limit` consecutive misses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outage {
    /// Simulation time of the first cycle without an answer [s].
    pub from_t: f64,
    /// Simulation time the outage was detected [s].
    pub detected_t: f64,
    /// Whether the controller's node was found dead, at detection or while it stayed silent
    /// (else it was alive but silent throughout).
    pub peer_dead: bool,
    /// Cycles without a fresh torque, held or zeroed by the miss policy.
    pub cycles: u64,
    /// Simulation time of the first fresh torque again; `None` if it never came.
    pub resumed_t: Option<f64>,
    /// Wall-clock time of the first cycle without an answer, since the loop's first state [s]
    /// (in lockstep, simulation time stands still while the plant waits).
    pub from_wall_s: f64,
    /// Wall-clock time from `from_wall_s` to the first fresh torque again [s]; `None` if it
    /// never came.
    pub wall_s: Option<f64>,
}

/// Whether every cycle of a process met its budgets, and whose the misses were.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// No miss of any kind.
    pub pass: bool,
    /// No miss of the software's own: its on-CPU time never overran a budget.
    pub software_pass: bool,
    /// Whether the cycles had a wall-clock deadline (false: a lockstep plant, whose round trip
    /// is measured but judged against nothing).
    pub deadline: bool,
    /// Cycles measured.
    pub cycles: u64,
    /// Misses of every kind.
    pub misses: u64,
    /// The misses by whom they are charged to; they add up to `misses`.
    pub classes: ClassCounts,
    /// The budgets measured against.
    pub budgets: Budgets,
    /// One line: the verdict with its reason.
    pub line: String,
}

/// Who the controller said it is ([`attitude_wire::samples::IdentitySample`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerIdentity {
    /// Its name.
    pub name: String,
    /// Its control law.
    pub law: String,
    /// Its software version.
    pub software: String,
    /// Its gains or settings in one line.
    pub summary: String,
}

/// The plant process's report: the run's metrics plus its transport counts and timing; `R` is
/// its world's run summary (the paper's by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound(serialize = "R: ProcessRun", deserialize = "R: ProcessRun"))]
pub struct PlantReport<R = ReportedRun> {
    /// Metrics of the run, as `sim` reports them; `controller` is the law the controller named
    /// in its identity, or `unknown` when it sent none. In the JSON, `axes` holds what the
    /// plant judged from its own truth and `reported_by_controller` per axis what comes from
    /// the controller's diagnostics ([`grouped`]).
    #[serde(flatten, with = "grouped")]
    pub run: R,
    /// The identity the controller published (the last one, if it restarted), `null` when it
    /// sent none.
    pub controller_identity: Option<ControllerIdentity>,
    /// Counts of the plant's side of the transport.
    pub transport: PlantTransportReport,
    /// Real-time settings of the plant's loop thread.
    pub realtime: RtReport,
    /// Latency histograms of the plant's side.
    pub latency: Vec<LatencySummary>,
    /// Deadline misses by kind.
    pub misses: MissReport,
    /// Misses counted but left out of the miss journal, which keeps the first
    /// [`super::misses::JOURNAL_CAPACITY`].
    pub misses_not_journaled: u64,
    /// The plant's budget verdict.
    pub verdict: Verdict,
    /// The recording (`--record`), when one was asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<RecordingReport>,
}

/// What a recording (`--record FILE.mcap`) holds: records written and dropped per channel.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RecordingReport {
    /// The file.
    pub path: String,
    /// Records written, by channel topic.
    pub written: std::collections::BTreeMap<String, u64>,
    /// Records dropped because the writer's ring was full, in all.
    pub dropped: u64,
    /// Records dropped, by channel topic.
    pub dropped_by_channel: std::collections::BTreeMap<String, u64>,
    /// CPU time of the writer thread (encoding, compression, I/O) [s].
    pub writer_cpu_s: f64,
    /// This process's file once finished [bytes] (under `run`, its part before the merge).
    pub bytes: u64,
    /// Why the file could not be written to its end, if it could not.
    pub error: Option<String>,
}

/// The paced round trip of a real-time run taken apart, median by median [ns]: the stretches
/// follow one another on one clock (the state's publish, its arrival at the controller, the
/// step's start and end, the torque's publish stamp, its arrival at the plant), so that in
/// every cycle they add up to the round trip; medians need not add up, and `rest` is what the
/// median round trip has beyond the sum of the medians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RoundTripBreakdown {
    /// State publish → the controller's wait returns it.
    pub state_one_way_ns: u64,
    /// → the step starts: looking for newer states (which supersede it), validation.
    pub before_step_ns: u64,
    /// The control step.
    pub step_ns: u64,
    /// → the torque is stamped for its send.
    pub after_step_ns: u64,
    /// Torque stamp → the plant's wait returns it (the send itself included).
    pub torque_one_way_ns: u64,
    /// The plant's round trip, state publish → torque received.
    pub round_trip_ns: u64,
    /// The median round trip minus the sum of the medians above (negative when they add up
    /// to more).
    pub rest_ns: i64,
}

impl RoundTripBreakdown {
    /// The breakdown of a paced run from both processes' reports; `None` in lockstep or when a
    /// histogram is missing or empty.
    pub fn of<R>(plant: &PlantReport<R>, controller: &ControllerReport) -> Option<RoundTripBreakdown> {
        if plant.transport.mode != Mode::Realtime {
            return None;
        }
        let p50 = |latency: &[LatencySummary], name: &str| latency.iter().find(|l| l.name == name && l.stats.count > 0).map(|l| l.stats.p50_ns);
        let b = RoundTripBreakdown {
            state_one_way_ns: p50(&controller.latency, "state_one_way")?,
            before_step_ns: p50(&controller.latency, "before_step")?,
            step_ns: p50(&controller.latency, "compute")?,
            after_step_ns: p50(&controller.latency, "after_step")?,
            torque_one_way_ns: p50(&plant.latency, "torque_one_way")?,
            round_trip_ns: p50(&plant.latency, "round_trip")?,
            rest_ns: 0,
        };
        let sum = b.state_one_way_ns + b.before_step_ns + b.step_ns + b.after_step_ns + b.torque_one_way_ns;
        Some(RoundTripBreakdown { rest_ns: b.round_trip_ns as i64 - sum as i64, ..b })
    }

    /// Each stretch's median in µs, in order, the rest last: `state one way … + rest …`.
    pub fn stretches(&self) -> String {
        let us = |ns: u64| ns as f64 / 1000.0;
        format!(
            "state one way {:.2} µs + before the step {:.2} + step {:.2} + after the step {:.2} + torque one way {:.2} + rest {:.2}",
            us(self.state_one_way_ns),
            us(self.before_step_ns),
            us(self.step_ns),
            us(self.after_step_ns),
            us(self.torque_one_way_ns),
            self.rest_ns as f64 / 1000.0
        )
    }

    /// The torque's one way over the state's (medians): the two directions of one transport.
    pub fn torque_over_state(&self) -> f64 {
        self.torque_one_way_ns as f64 / self.state_one_way_ns.max(1) as f64
    }

    /// One line: the median round trip, its stretches and the torque leg over the state leg.
    pub fn line(&self) -> String {
        format!(
            "round trip p50 {:.2} µs = {} (medians of each stretch); torque one way / state one way {:.2}×",
            self.round_trip_ns as f64 / 1000.0,
            self.stretches(),
            self.torque_over_state()
        )
    }
}

/// The plant's JSON of its run: the object the world's [`ProcessRun`] writes, flattened into
/// the report.
pub mod grouped {
    use super::ProcessRun;
    use serde::de::Error as _;
    use serde::ser::Error as _;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use serde_json::Value;

    /// The key of the reported numbers.
    pub const REPORTED: &str = "reported_by_controller";

    /// Writes `run` as its world gives it.
    pub fn serialize<R: ProcessRun, S: Serializer>(run: &R, serializer: S) -> Result<S::Ok, S::Error> {
        run.to_json().map_err(S::Error::custom)?.serialize(serializer)
    }

    /// Reads a run written by [`serialize`].
    pub fn deserialize<'de, R: ProcessRun, D: Deserializer<'de>>(deserializer: D) -> Result<R, D::Error> {
        R::from_json(Value::deserialize(deserializer)?).map_err(D::Error::custom)
    }
}

/// The paper world's run: the keys of every axis that come from the controller's diagnostics
/// ([`REPORTED_KEYS`]) are moved out of `axes` into `reported_by_controller`, so that what the
/// plant judged and what it was told stand apart.
impl ProcessRun for ReportedRun {
    fn to_json(&self) -> serde_json::Result<Value> {
        let mut value = serde_json::to_value(self)?;
        let Some(root) = value.as_object_mut() else { return Err(serde_json::Error::custom("a run report is an object")) };
        let mut reported = Map::new();
        if let Some(axes) = root.get_mut("axes").and_then(Value::as_object_mut) {
            for (name, axis) in axes.iter_mut() {
                let Some(axis) = axis.as_object_mut() else { continue };
                let moved: Map<String, Value> = REPORTED_KEYS.iter().filter_map(|&k| axis.remove(k).map(|v| (k.to_string(), v))).collect();
                reported.insert(name.clone(), Value::Object(moved));
            }
        }
        root.insert(grouped::REPORTED.to_string(), Value::Object(reported));
        Ok(value)
    }

    fn from_json(mut value: Value) -> serde_json::Result<ReportedRun> {
        if let Some(root) = value.as_object_mut() {
            if let Some(Value::Object(reported)) = root.remove(grouped::REPORTED) {
                if let Some(axes) = root.get_mut("axes").and_then(Value::as_object_mut) {
                    for (name, moved) in reported {
                        if let (Some(Value::Object(axis)), Value::Object(moved)) = (axes.get_mut(&name), moved) {
                            axis.extend(moved);
                        }
                    }
                }
            }
        }
        serde_json::from_value(value)
    }

    fn set_exit(&mut self, cause: ExitCause, reason: String) {
        (self.exit_cause, self.exit_reason) = (cause, reason);
    }

    fn exit_reason(&self) -> &str {
        &self.exit_reason
    }

    fn exit_cause(&self) -> ExitCause {
        self.exit_cause
    }

    fn judged_law(&mut self, law: String) {
        self.controller = law;
        self.law_settings = None;
    }
}

/// The controller process's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerReport {
    /// Why the process ended.
    pub exit_cause: ExitCause,
    /// Why the process ended, in words.
    pub exit_reason: String,
    /// Service prefix.
    pub prefix: String,
    /// With a hybrid wait: the margin in force [µs].
    pub hybrid_margin_us: Option<f64>,
    /// With a hybrid wait and no `--hybrid-margin-us`: the start-up measurement the margin was
    /// chosen from.
    pub hybrid_calibration: Option<SpinCalibration>,
    /// What the loop counted and measured of its cycles.
    #[serde(flatten)]
    pub counts: ControllerCounts,
    /// Misses counted but left out of the miss journal.
    pub misses_not_journaled: u64,
    /// Torque limit the law saturates at [N·m].
    pub torque_limit: Option<f64>,
    /// Real-time settings of the controller's loop thread.
    pub realtime: RtReport,
    /// Latency histograms of the controller's side.
    pub latency: Vec<LatencySummary>,
    /// Deadline misses by kind.
    pub misses: MissReport,
    /// The controller's budget verdict.
    pub verdict: Verdict,
    /// The recording (`--record`), when one was asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<RecordingReport>,
}

/// What the controller's recorder counted and measured of the cycles that ran.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ControllerCounts {
    /// State samples received.
    pub received: u64,
    /// Torque samples published.
    pub published: u64,
    /// Diagnostics samples published (one per torque answering with a step).
    pub diagnostics_published: u64,
    /// States rejected by validation (answered with zero torque) or ignored as out of order.
    pub rejected: StateRejections,
    /// States the control step refused (too extreme to keep finite); answered with zero torque.
    pub step_refused: u64,
    /// Times no state came for 3 periods and the plant's node was found gone.
    pub plant_losses: u64,
    /// Times a new plant started over and the controller started afresh.
    pub restarts: u64,
    /// Lockstep: states republished by the plant after our answer was lost, answered again with
    /// the same torque (counted in `published`).
    pub reanswered: u64,
    /// Answers with the torque of at least one axis saturated at the limit.
    pub saturated: u64,
    /// Gaps that left the state outside the barrier, after which the law joined again at the
    /// measured state.
    pub rejoined: u64,
    /// Steps into which the compute fault (`busy_step`) injected its busy work.
    pub injected_busy_steps: u64,
    /// The run was stopped by SIGINT or SIGTERM before its end.
    pub stopped_by_signal: bool,
    /// States skipped because a newer one was already buffered.
    pub superseded: u64,
    /// Wall time from the first state to the last [s].
    pub wall_time_s: f64,
    /// CPU used by the process over the loop, in % of one core.
    pub cpu_percent: f64,
}

/// The verdict of one process's cycles against its budgets, in two parts: the software's
/// (PASS unless its own on-CPU time overran a budget) and the platform's (the misses the OS,
/// the machine or the peer caused), from the misses by kind and by class. A lockstep plant
/// (`deadline` false) is judged against no deadline: its `headline` is measured only.
pub fn verdict(budgets: Budgets, cycles: u64, monitor: &DeadlineMonitor, classes: ClassCounts, headline: &LatencySummary, deadline: bool) -> Verdict {
    let measured =
        format!("{} p99.99 {:.1} µs, max {:.1} µs", headline.name, headline.stats.p99_99_ns as f64 / 1000.0, headline.stats.max_ns as f64 / 1000.0);
    let misses = monitor.total();
    let software_pass = classes[MissClass::OwnOverrun] == 0;
    let line = if !deadline {
        format!("no deadline in lockstep ({measured} over {cycles} cycles, measured only)")
    } else {
        let software =
            format!("software {} ({measured}, {} own overruns)", if software_pass { "PASS" } else { "FAIL" }, classes[MissClass::OwnOverrun]);
        let kinds: Vec<String> =
            monitor.report().kinds.iter().filter(|(_, c)| c.count > 0).map(|(kind, c)| format!("{} {}", kind.name(), c.count)).collect();
        let platform = match misses {
            0 => format!("no miss in {cycles} cycles"),
            _ if classes[MissClass::MachineStall] == misses => {
                format!("{misses} misses in {cycles} cycles, every one a machine stall: {}", kinds.join(", "))
            }
            _ => format!(
                "{misses} misses in {cycles} cycles (preempted {}, machine stall {}, peer late {}): {}",
                classes[MissClass::Preempted],
                classes[MissClass::MachineStall],
                classes[MissClass::PeerLate],
                kinds.join(", ")
            ),
        };
        format!("{software}; platform: {platform}")
    };
    Verdict { pass: misses == 0, software_pass, deadline, cycles, misses, classes, budgets, line }
}

#[cfg(test)]
mod tests {
    use super::*;
    use attitude_closed_loop::sim_config::SimConfig;
    use attitude_closed_loop::{Delivery, PaperWorld, PlantSide};

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Grouped {
        #[serde(flatten, with = "grouped")]
        run: ReportedRun,
        other: u32,
    }

    #[test]
    fn the_plant_json_keeps_reported_numbers_apart_and_reads_back_whole() {
        let config = SimConfig { duration: 0.01, ..SimConfig::default() };
        let mut plant = PlantSide::<PaperWorld>::new(&config).unwrap();
        plant.step(Delivery::Command([0.0; 3]), &[], |_| {}).unwrap();
        let report = Grouped { run: crate::exit::reported(plant.report(&config)), other: 7 };
        let json = serde_json::to_value(&report).unwrap();
        let roll = &json["axes"]["roll"];
        assert!(roll["max_abs_lambda1"].is_number() && roll.get("do_rmse").is_none(), "{roll}");
        let reported = &json[grouped::REPORTED]["roll"];
        assert!(reported["do_rmse"].is_null() && reported["reported_lambda1_disagreements"].is_null(), "{reported}");
        assert_eq!(json["other"], 7);
        assert_eq!(serde_json::from_value::<Grouped>(json).unwrap(), report);
    }
}
