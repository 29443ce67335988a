//! The plant and controller processes: thin loops that move samples between the iceoryx2
//! services and the pure libraries, measure every cycle against its budget, and report.

use crate::closed_loop::{PlantSide, Progress, RunReport};
use crate::config::{SimConfig, SimConfigError};
use crate::metrics::Sample;
use attitude_bridge::clock::{monotonic_ns, process_cpu_ns, sleep_until, PeriodicClock, NANOS_PER_SEC};
use attitude_bridge::deadline::{DeadlineMonitor, MissAction, MissHandler, MissKind, MissPolicy, MissReport};
use attitude_bridge::latency::{write_interval_log, LatencyHistogram, LatencySummary};
use attitude_bridge::rt::{self, RtReport, RtRequest};
use attitude_bridge::signal::stop_requested;
use attitude_bridge::transport::{ControllerEndpoint, Endpoint, Payload, PlantEndpoint, TransportError};
use attitude_bridge::wait::{Received, WaitStrategy};
use attitude_bridge::wire::{SampleError, StateSample, TorqueSample, STATE_FLAG_LAST, TORQUE_STATUS_OK};
use attitude_controller::{AttitudeController, ControlOutput};
use iceoryx2::prelude::ipc;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::PathBuf;
use std::time::SystemTime;

/// How the plant paces the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Publish state k, wait for the torque answering k, integrate, repeat, as fast as the
    /// controller answers.
    Lockstep,
    /// Publish state k at its wall-clock deadline, wait for its torque until the round-trip
    /// budget, then integrate with it (or with what the miss policy says).
    Realtime,
}

/// The time budgets every cycle is measured against [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Budgets {
    /// State publish → torque receive at the plant.
    pub round_trip_ns: u64,
    /// One control step.
    pub compute_ns: u64,
    /// Plant deadline → state publish.
    pub wake_ns: u64,
}

impl Budgets {
    /// Defaults for a period: round trip half the period, compute and wake-up a tenth.
    pub fn for_period(period_ns: u64) -> Budgets {
        Budgets {
            round_trip_ns: period_ns / 2,
            compute_ns: period_ns / 10,
            wake_ns: period_ns / 10,
        }
    }
}

/// Options of the transport and the loop, shared by both processes.
#[derive(Debug, Clone)]
pub struct LoopOptions {
    /// Service prefix.
    pub prefix: String,
    /// How the waiting side waits for the peer's sample.
    pub wait: WaitStrategy,
    /// How long to wait for the peer to connect at start-up [ns].
    pub connect_timeout_ns: u64,
    /// How long the peer may stay silent before the run fails [ns].
    pub peer_timeout_ns: u64,
    /// Real-time settings of the loop thread.
    pub rt: RtRequest,
    /// Budgets of every cycle.
    pub budgets: Budgets,
    /// Write the latency histograms as an HdrHistogram interval log here.
    pub hdr_log: Option<PathBuf>,
}

/// Options of the plant process only.
#[derive(Debug, Clone, Copy)]
pub struct PlantOptions {
    /// Lockstep or real-time pacing.
    pub mode: Mode,
    /// Real-time mode: sleep to each deadline minus this, then spin [ns].
    pub spin_margin_ns: u64,
    /// What to apply when a torque misses its budget (real-time mode).
    pub miss_policy: MissPolicy,
    /// Consecutive misses the policy tolerates (see [`MissPolicy`]).
    pub miss_limit: u32,
    /// Keep every logged sample for the CSV (memory reserved before the loop).
    pub keep_samples: bool,
}

/// Sample counts and throughput of the plant's side of the transport.
#[derive(Debug, Clone, PartialEq, Serialize)]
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
    /// Real-time: states whose torque missed the budget; the miss policy chose the torque.
    pub late: u64,
    /// Torque samples that arrived after their state's budget and were discarded.
    pub late_answers_discarded: u64,
    /// Late states whose torque had not arrived by the end of the run.
    pub lost: u64,
    /// Real-time: cycles that held the previous torque.
    pub held: u64,
    /// Real-time: cycles that applied zero torque.
    pub zeroed: u64,
    /// Longest run of consecutive late torques.
    pub worst_consecutive_late: u32,
    /// Wall time of the loop [s].
    pub wall_time_s: f64,
    /// Closed-loop steps per wall-clock second.
    pub steps_per_s: f64,
    /// CPU used by the process over the loop, in % of one core.
    pub cpu_percent: f64,
}

/// Whether every cycle of a process met its budgets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// No miss of any kind.
    pub pass: bool,
    /// Cycles measured.
    pub cycles: u64,
    /// Misses of every kind.
    pub misses: u64,
    /// The budgets measured against.
    pub budgets: Budgets,
    /// One line: the verdict with its reason.
    pub line: String,
}

/// The plant process's report: the run's metrics plus its transport counts and timing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantReport {
    /// Metrics of the run, as `sim` reports them.
    #[serde(flatten)]
    pub run: RunReport,
    /// Counts of the plant's side of the transport.
    pub transport: PlantTransportReport,
    /// Real-time settings of the plant's loop thread.
    pub realtime: RtReport,
    /// Latency histograms of the plant's side.
    pub latency: Vec<LatencySummary>,
    /// Deadline misses by kind.
    pub misses: MissReport,
    /// The plant's budget verdict.
    pub verdict: Verdict,
}

/// The controller process's report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerReport {
    /// Service prefix.
    pub prefix: String,
    /// State samples received.
    pub received: u64,
    /// Torque samples published.
    pub published: u64,
    /// States refused by the control step (non-finite); answered with zero torque.
    pub rejected: u64,
    /// States whose seq was not newer than the last one; ignored.
    pub out_of_order: u64,
    /// States skipped because a newer one was already buffered.
    pub superseded: u64,
    /// Wall time from the first state to the last [s].
    pub wall_time_s: f64,
    /// CPU used by the process over the loop, in % of one core.
    pub cpu_percent: f64,
    /// Real-time settings of the controller's loop thread.
    pub realtime: RtReport,
    /// Latency histograms of the controller's side.
    pub latency: Vec<LatencySummary>,
    /// Deadline misses by kind.
    pub misses: MissReport,
    /// The controller's budget verdict.
    pub verdict: Verdict,
}

/// Why a process stopped with an error.
#[derive(Debug)]
pub enum ProcessError {
    /// The configuration was refused.
    Config(SimConfigError),
    /// The transport failed.
    Transport(TransportError),
    /// A sample of another wire version arrived.
    Sample(SampleError),
    /// The peer did not connect in time.
    NoPeer {
        /// Which peer.
        peer: &'static str,
        /// The prefix waited on.
        prefix: String,
        /// How long we waited [s].
        waited_s: f64,
    },
    /// The peer stopped answering.
    PeerSilent {
        /// Which peer.
        peer: &'static str,
        /// The last seq exchanged.
        last_seq: u64,
        /// How long it was silent [s].
        silent_s: f64,
    },
    /// The miss policy `abort` stopped the run.
    Aborted {
        /// Consecutive late torques that triggered it.
        consecutive: u32,
        /// The state seq at which it stopped.
        seq: u64,
    },
    /// SIGINT or SIGTERM arrived.
    Stopped,
    /// Writing an output file failed.
    Io(io::Error),
}

impl core::fmt::Display for ProcessError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ProcessError::Config(e) => e.fmt(f),
            ProcessError::Transport(e) => e.fmt(f),
            ProcessError::Sample(e) => e.fmt(f),
            ProcessError::NoPeer { peer, prefix, waited_s } => {
                write!(f, "no {peer} connected on prefix '{prefix}' within {waited_s} s")
            }
            ProcessError::PeerSilent { peer, last_seq, silent_s } => {
                write!(f, "the {peer} stopped answering after seq {last_seq} (silent for {silent_s} s)")
            }
            ProcessError::Aborted { consecutive, seq } => {
                write!(f, "aborted by the miss policy: {consecutive} consecutive late torques at seq {seq}")
            }
            ProcessError::Stopped => f.write_str("stopped by signal"),
            ProcessError::Io(e) => write!(f, "writing output failed: {e}"),
        }
    }
}

impl std::error::Error for ProcessError {}

impl From<TransportError> for ProcessError {
    fn from(e: TransportError) -> Self {
        ProcessError::Transport(e)
    }
}

impl From<SampleError> for ProcessError {
    fn from(e: SampleError) -> Self {
        ProcessError::Sample(e)
    }
}

fn seconds(ns: u64) -> f64 {
    ns as f64 / NANOS_PER_SEC as f64
}

fn period_ns(config: &SimConfig) -> u64 {
    (config.period() * NANOS_PER_SEC as f64).round() as u64
}

/// Applies the requested real-time settings to this (the loop) thread, warning once on stderr
/// about those not in force.
fn enter_realtime(request: &RtRequest) -> RtReport {
    let report = rt::apply(request);
    if let Some(warning) = report.warning() {
        eprintln!("{warning}");
    }
    report
}

/// Polls until the endpoint's peer has connected, or fails after the connect timeout.
fn await_peer<Out: Payload, In: Payload>(
    endpoint: &Endpoint<ipc::Service, Out, In>,
    options: &LoopOptions,
    peer: &'static str,
) -> Result<(), ProcessError> {
    let start = monotonic_ns();
    while !endpoint.peer_connected() {
        if stop_requested() {
            return Err(ProcessError::Stopped);
        }
        if monotonic_ns() - start > options.connect_timeout_ns {
            return Err(ProcessError::NoPeer {
                peer,
                prefix: options.prefix.clone(),
                waited_s: seconds(options.connect_timeout_ns),
            });
        }
        sleep_until(monotonic_ns() + 1_000_000);
    }
    Ok(())
}

/// CPU use in % of one core between two readings of process CPU time and wall time.
fn cpu_percent(cpu_ns: u64, wall_ns: u64) -> f64 {
    100.0 * cpu_ns as f64 / wall_ns.max(1) as f64
}

fn write_hdr_log(path: &Option<PathBuf>, started: SystemTime, wall_ns: u64, hs: &[&LatencyHistogram]) -> Result<(), ProcessError> {
    let Some(path) = path else { return Ok(()) };
    let mut file = io::BufWriter::new(std::fs::File::create(path).map_err(ProcessError::Io)?);
    write_interval_log(&mut file, started, std::time::Duration::from_nanos(wall_ns), hs).map_err(ProcessError::Io)?;
    io::Write::flush(&mut file).map_err(ProcessError::Io)
}

/// The verdict of one process over its cycles, with the headline latency in the line.
fn verdict(budgets: Budgets, cycles: u64, monitor: &DeadlineMonitor, headline: &LatencySummary) -> Verdict {
    let misses = monitor.total();
    let detail: Vec<String> = monitor
        .report()
        .kinds
        .into_iter()
        .filter(|(_, c)| c.count > 0)
        .map(|(name, c)| format!("{name} {}", c.count))
        .collect();
    let pass = misses == 0;
    let line = format!(
        "{} ({} p99.99 {:.1} µs, max {:.1} µs, {misses} misses in {cycles} cycles{})",
        if pass { "PASS" } else { "FAIL" },
        headline.name,
        headline.p99_99_ns as f64 / 1000.0,
        headline.max_ns as f64 / 1000.0,
        if detail.is_empty() { String::new() } else { format!(": {}", detail.join(", ")) }
    );
    Verdict {
        pass,
        cycles,
        misses,
        budgets,
        line,
    }
}

/// Simulation time of the current sample in whole nanoseconds.
fn sim_time_ns(plant: &PlantSide) -> u64 {
    (plant.time() * NANOS_PER_SEC as f64).round() as u64
}

/// What a loop does after one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Run another cycle.
    Continue,
    /// The run is complete.
    Done,
}

/// The plant process's loop: set up by [`PlantLoop::new`], run by [`PlantLoop::cycle`] until
/// [`Flow::Done`], reported by [`PlantLoop::finish`]. Only `cycle` runs in steady state.
pub struct PlantLoop<'a> {
    config: &'a SimConfig,
    options: &'a LoopOptions,
    plant_options: PlantOptions,
    plant: PlantSide,
    endpoint: PlantEndpoint<ipc::Service>,
    samples: Vec<Sample>,
    realtime_settings: RtReport,
    period: u64,
    round_trip: LatencyHistogram,
    torque_one_way: LatencyHistogram,
    wake_up_error: LatencyHistogram,
    period_jitter: LatencyHistogram,
    monitor: DeadlineMonitor,
    misses: MissHandler,
    counts: PlantTransportReport,
    clock: PeriodicClock,
    last_output: ControlOutput,
    last_publish_ns: Option<u64>,
    started_at: SystemTime,
    started: u64,
    cpu_started: u64,
}

impl<'a> PlantLoop<'a> {
    /// Opens the services, waits for the controller, applies the real-time settings and
    /// allocates everything the loop needs.
    pub fn new(config: &'a SimConfig, options: &'a LoopOptions, plant_options: &PlantOptions) -> Result<Self, ProcessError> {
        let plant = PlantSide::new(config).map_err(ProcessError::Config)?;
        let capacity = if plant_options.keep_samples { config.intervals() as usize + 1 } else { 0 };
        let endpoint = PlantEndpoint::<ipc::Service>::open(&options.prefix, options.wait.wake_ups())?;
        await_peer(&endpoint, options, "controller")?;
        let realtime_settings = enter_realtime(&options.rt);
        let period = period_ns(config);
        Ok(PlantLoop {
            config,
            options,
            plant_options: *plant_options,
            plant,
            endpoint,
            samples: Vec::with_capacity(capacity),
            realtime_settings,
            period,
            round_trip: LatencyHistogram::new("round_trip"),
            torque_one_way: LatencyHistogram::new("torque_one_way"),
            wake_up_error: LatencyHistogram::new("wake_up_error"),
            period_jitter: LatencyHistogram::new("period_jitter"),
            monitor: DeadlineMonitor::default(),
            misses: MissHandler::new(plant_options.miss_policy, plant_options.miss_limit),
            counts: PlantTransportReport {
                mode: plant_options.mode,
                prefix: options.prefix.clone(),
                published: 0,
                received: 0,
                answered: 0,
                late: 0,
                late_answers_discarded: 0,
                lost: 0,
                held: 0,
                zeroed: 0,
                worst_consecutive_late: 0,
                wall_time_s: 0.0,
                steps_per_s: 0.0,
                cpu_percent: 0.0,
            },
            clock: PeriodicClock::new(monotonic_ns() + period, period, plant_options.spin_margin_ns),
            last_output: ControlOutput::default(),
            last_publish_ns: None,
            started_at: SystemTime::now(),
            started: monotonic_ns(),
            cpu_started: process_cpu_ns(),
        })
    }

    /// State samples published so far.
    pub fn published(&self) -> u64 {
        self.counts.published
    }

    /// One cycle: publish state k (on its deadline in real-time mode), wait for its torque,
    /// apply it or the miss policy's choice, integrate one period.
    pub fn cycle(&mut self) -> Result<Flow, ProcessError> {
        let budgets = self.options.budgets;
        let realtime = self.plant_options.mode == Mode::Realtime;
        let k = self.plant.index();
        let deadline = if realtime {
            let tick = self.clock.tick();
            if tick.skipped > 0 {
                self.monitor.record(MissKind::DeadlineSkipped, tick.skipped, tick.skipped);
            }
            Some(tick.deadline_ns)
        } else {
            None
        };
        let flags = if k == self.config.intervals() { STATE_FLAG_LAST } else { 0 };
        let state = StateSample::new(k, sim_time_ns(&self.plant), monotonic_ns(), &self.plant.measurement(), flags);
        self.endpoint.send(&state)?;
        self.counts.published += 1;
        if let Some(deadline) = deadline {
            let wake_error = state.t_pub_ns.saturating_sub(deadline);
            self.wake_up_error.record(wake_error);
            if wake_error > budgets.wake_ns {
                self.monitor.record(MissKind::LateWakeup, 1, wake_error);
            }
            if let Some(previous) = self.last_publish_ns {
                self.period_jitter.record((state.t_pub_ns - previous).abs_diff(self.period));
            }
        }
        self.last_publish_ns = Some(state.t_pub_ns);

        // The round-trip budget runs from the publish: a late wake-up is the plant's own miss.
        let wait_ns = if realtime { budgets.round_trip_ns } else { self.options.peer_timeout_ns };
        let answer = loop {
            match self.options.wait.receive(&self.endpoint, state.t_pub_ns, state.t_pub_ns + wait_ns)? {
                Received::Sample(torque) => {
                    let now = monotonic_ns();
                    self.counts.received += 1;
                    if torque.seq == k {
                        self.round_trip.record(now - state.t_pub_ns);
                        self.torque_one_way.record(now.saturating_sub(torque.t_pub_ns));
                        if now - state.t_pub_ns > budgets.round_trip_ns {
                            self.monitor.record(MissKind::TorqueLate, 1, now - state.t_pub_ns);
                        }
                        break Some(torque);
                    }
                    self.counts.late_answers_discarded += 1;
                }
                Received::TimedOut if realtime => {
                    self.counts.late += 1;
                    self.monitor.record(MissKind::TorqueLate, 1, budgets.round_trip_ns);
                    break None;
                }
                Received::TimedOut => {
                    return Err(ProcessError::PeerSilent {
                        peer: "controller",
                        last_seq: k,
                        silent_s: seconds(self.options.peer_timeout_ns),
                    })
                }
                Received::Stopped => return Err(ProcessError::Stopped),
            }
        };
        let output = match (self.misses.next(answer.is_some()), answer) {
            (MissAction::Fresh, Some(torque)) => {
                self.counts.answered += 1;
                answer_output(&torque)?.unwrap_or(self.last_output)
            }
            (MissAction::Abort, _) => {
                return Err(ProcessError::Aborted {
                    consecutive: self.misses.worst_consecutive(),
                    seq: k,
                })
            }
            (MissAction::Zero, _) => {
                self.counts.zeroed += 1;
                ControlOutput {
                    torque: [0.0; 3],
                    ..self.last_output
                }
            }
            (MissAction::HoldLast | MissAction::Fresh, _) => {
                self.counts.held += 1;
                self.last_output
            }
        };
        self.last_output = output;
        let progress = self.plant.apply(&output);
        if self.plant_options.keep_samples {
            self.samples.push(*self.plant.last_sample());
        }
        match progress {
            Progress::Continue => Ok(Flow::Continue),
            Progress::Finished => Ok(Flow::Done),
            Progress::Diverged => {
                // Tell the controller the run is over; it answers into the void and stops.
                let end = StateSample::new(k + 1, sim_time_ns(&self.plant), monotonic_ns(), &self.plant.measurement(), STATE_FLAG_LAST);
                self.endpoint.send(&end)?;
                self.counts.published += 1;
                Ok(Flow::Done)
            }
        }
    }

    /// The report, the logged samples (with `keep_samples`), and the interval log if asked for.
    pub fn finish(mut self) -> Result<(PlantReport, Vec<Sample>), ProcessError> {
        let wall = monotonic_ns() - self.started;
        let counts = &mut self.counts;
        counts.cpu_percent = cpu_percent(process_cpu_ns() - self.cpu_started, wall);
        counts.lost = counts.late.saturating_sub(counts.late_answers_discarded);
        counts.worst_consecutive_late = self.misses.worst_consecutive();
        counts.wall_time_s = seconds(wall);
        counts.steps_per_s = self.plant.index() as f64 / counts.wall_time_s.max(1e-12);
        let mut recorded: Vec<&LatencyHistogram> = vec![&self.round_trip, &self.torque_one_way];
        if self.plant_options.mode == Mode::Realtime {
            recorded.extend([&self.wake_up_error, &self.period_jitter]);
        }
        write_hdr_log(&self.options.hdr_log, self.started_at, wall, &recorded)?;
        let latency: Vec<LatencySummary> = recorded.iter().map(|h| h.summary()).collect();
        let verdict = verdict(self.options.budgets, self.counts.published, &self.monitor, &latency[0]);
        Ok((
            PlantReport {
                run: self.plant.report(self.config),
                transport: self.counts,
                realtime: self.realtime_settings,
                latency,
                misses: self.monitor.report(),
                verdict,
            },
            self.samples,
        ))
    }
}

/// Runs the plant process to the end of the run.
pub fn run_plant(
    config: &SimConfig,
    options: &LoopOptions,
    plant_options: &PlantOptions,
) -> Result<(PlantReport, Vec<Sample>), ProcessError> {
    let mut plant = PlantLoop::new(config, options, plant_options)?;
    while plant.cycle()? == Flow::Continue {}
    plant.finish()
}

/// The output a torque sample carries; `None` when the controller refused the state (the plant
/// then holds its previous torque).
fn answer_output(torque: &TorqueSample) -> Result<Option<ControlOutput>, SampleError> {
    let output = torque.output()?;
    Ok((torque.status == TORQUE_STATUS_OK).then_some(output))
}

/// The controller process's loop: set up by [`ControllerLoop::new`], run by
/// [`ControllerLoop::cycle`] until [`Flow::Done`], reported by [`ControllerLoop::finish`].
pub struct ControllerLoop<'a> {
    options: &'a LoopOptions,
    controller: AttitudeController,
    endpoint: ControllerEndpoint<ipc::Service>,
    dt: f64,
    period: u64,
    compute: LatencyHistogram,
    state_one_way: LatencyHistogram,
    monitor: DeadlineMonitor,
    report: ControllerReport,
    last_seq: Option<u64>,
    expected_ns: u64,
    started_at: SystemTime,
    first_ns: Option<u64>,
    cpu_started: u64,
}

impl<'a> ControllerLoop<'a> {
    /// Opens the services, waits for the plant, applies the real-time settings and allocates
    /// everything the loop needs.
    pub fn new(config: &SimConfig, options: &'a LoopOptions) -> Result<Self, ProcessError> {
        let controller = AttitudeController::new(config.controller)
            .map_err(|e| ProcessError::Config(SimConfigError::Controller(e)))?;
        let endpoint = ControllerEndpoint::<ipc::Service>::open(&options.prefix, options.wait.wake_ups())?;
        await_peer(&endpoint, options, "plant")?;
        let realtime = enter_realtime(&options.rt);
        let compute = LatencyHistogram::new("compute");
        let monitor = DeadlineMonitor::default();
        let report = ControllerReport {
            prefix: options.prefix.clone(),
            received: 0,
            published: 0,
            rejected: 0,
            out_of_order: 0,
            superseded: 0,
            wall_time_s: 0.0,
            cpu_percent: 0.0,
            realtime,
            latency: Vec::new(),
            misses: monitor.report(),
            verdict: verdict(options.budgets, 0, &monitor, &compute.summary()),
        };
        Ok(ControllerLoop {
            options,
            controller,
            endpoint,
            dt: config.period(),
            period: period_ns(config),
            compute,
            state_one_way: LatencyHistogram::new("state_one_way"),
            monitor,
            report,
            last_seq: None,
            expected_ns: monotonic_ns(),
            started_at: SystemTime::now(),
            first_ns: None,
            cpu_started: process_cpu_ns(),
        })
    }

    /// Torque samples published so far.
    pub fn published(&self) -> u64 {
        self.report.published
    }

    /// One cycle: wait for the newest state, step the controller, publish the answer.
    pub fn cycle(&mut self) -> Result<Flow, ProcessError> {
        let budgets = self.options.budgets;
        let now = monotonic_ns();
        let patience = if self.last_seq.is_none() { self.options.connect_timeout_ns } else { self.options.peer_timeout_ns };
        let mut state = match self.options.wait.receive(&self.endpoint, self.expected_ns, now + patience)? {
            Received::Sample(state) => state,
            Received::TimedOut => {
                return Err(ProcessError::PeerSilent {
                    peer: "plant",
                    last_seq: self.last_seq.unwrap_or(0),
                    silent_s: seconds(patience),
                })
            }
            Received::Stopped => return Err(ProcessError::Stopped),
        };
        self.report.received += 1;
        // Control acts on the newest state: older buffered ones are superseded, never answered
        // late one after the other.
        while let Some(newer) = self.endpoint.try_receive()? {
            self.report.received += 1;
            self.report.superseded += 1;
            state = newer;
        }
        let arrived = monotonic_ns();
        if self.first_ns.is_none() {
            self.first_ns = Some(arrived);
            self.cpu_started = process_cpu_ns();
        }
        let one_way = arrived.saturating_sub(state.t_pub_ns);
        self.state_one_way.record(one_way);
        if one_way > budgets.round_trip_ns / 2 {
            self.monitor.record(MissKind::StateLate, 1, one_way);
        }
        // Anchored on the plant's publish clock, not on our own (late) arrival, so that wake-up
        // errors do not accumulate.
        self.expected_ns = state.t_pub_ns + self.period;
        let measured = state.state()?;
        if self.last_seq.is_some_and(|last| state.seq <= last) {
            self.report.out_of_order += 1;
            return Ok(Flow::Continue);
        }
        let gap = self.last_seq.map_or(1, |last| state.seq - last);
        if gap > 1 {
            self.monitor.record(MissKind::StateMissing, gap - 1, gap - 1);
        }
        self.last_seq = Some(state.seq);
        // A superseded or lost state still took its period: the controller advances by the
        // simulated time since the last state it stepped on.
        let step_start = monotonic_ns();
        let stepped = self.controller.step(self.dt * gap as f64, &measured);
        let step_ns = monotonic_ns() - step_start;
        self.compute.record(step_ns);
        if step_ns > budgets.compute_ns {
            self.monitor.record(MissKind::ComputeOverrun, 1, step_ns);
        }
        let answer = match stepped {
            Ok(output) => TorqueSample::answer(&state, monotonic_ns(), &output),
            Err(_) => {
                self.report.rejected += 1;
                TorqueSample::rejection(&state, monotonic_ns())
            }
        };
        self.endpoint.send(&answer)?;
        self.report.published += 1;
        Ok(if state.is_last() { Flow::Done } else { Flow::Continue })
    }

    /// The report, and the interval log if asked for.
    pub fn finish(mut self) -> Result<ControllerReport, ProcessError> {
        let first = self.first_ns.unwrap_or_else(monotonic_ns);
        let wall = monotonic_ns() - first;
        self.report.wall_time_s = seconds(wall);
        self.report.cpu_percent = cpu_percent(process_cpu_ns() - self.cpu_started, wall);
        write_hdr_log(&self.options.hdr_log, self.started_at, wall, &[&self.compute, &self.state_one_way])?;
        self.report.latency = vec![self.compute.summary(), self.state_one_way.summary()];
        self.report.misses = self.monitor.report();
        self.report.verdict = verdict(self.options.budgets, self.report.received, &self.monitor, &self.report.latency[0]);
        Ok(self.report)
    }
}

/// Runs the controller process until the plant's last sample.
pub fn run_controller(config: &SimConfig, options: &LoopOptions) -> Result<ControllerReport, ProcessError> {
    let mut controller = ControllerLoop::new(config, options)?;
    while controller.cycle()? == Flow::Continue {}
    controller.finish()
}
