//! The plant and controller processes: thin loops that move samples between the iceoryx2
//! services and the pure libraries, measure every cycle against its budget, and report.

use crate::closed_loop::{CsvWriter, PlantSide, Progress, RunReport};
use crate::config::{SimConfig, SimConfigError};
use crate::metrics::Sample;
use attitude_bridge::clock::{monotonic_ns, process_cpu_ns, sleep_until, PeriodicClock, NANOS_PER_SEC};
use attitude_bridge::deadline::{DeadlineMonitor, MissAction, MissHandler, MissKind, MissPolicy, MissReport};
use attitude_bridge::latency::{write_interval_log, LatencyHistogram, LatencySummary};
use attitude_bridge::rt::{self, RtReport, RtRequest};
use attitude_bridge::signal::stop_requested;
use attitude_bridge::transport::{cleanup_dead_nodes, ControllerEndpoint, Endpoint, Payload, PlantEndpoint, TransportError};
use attitude_bridge::validate::{check_state, check_torque, StateRejections, TorqueRejections};
use attitude_bridge::wait::{Received, WaitStrategy};
use attitude_bridge::wire::{SampleError, StateSample, TorqueSample, STATE_FLAG_LAST};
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
    /// Periods without the awaited sample after which the waiting side checks whether its
    /// peer is gone (the check reads iceoryx2's node list, which allocates).
    pub silence_periods: u64,
}

/// Options of the plant process only.
#[derive(Debug, Clone)]
pub struct PlantOptions {
    /// Lockstep or real-time pacing.
    pub mode: Mode,
    /// Real-time mode: sleep to each deadline minus this, then spin [ns].
    pub spin_margin_ns: u64,
    /// What to apply when a torque misses its budget (real-time mode).
    pub miss_policy: MissPolicy,
    /// Consecutive misses the policy tolerates (see [`MissPolicy`]).
    pub miss_limit: u32,
    /// Write the time series to this CSV file: streamed in lockstep mode, kept in memory
    /// reserved before the loop and written after it in real-time mode.
    pub csv: Option<PathBuf>,
    /// Largest torque accepted from the controller [N·m]; larger ones are rejected.
    pub torque_limit: f64,
}

/// What the controller does when the plant is gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantLoss {
    /// Exit with an error.
    Exit,
    /// Wait for a plant to connect again; a plant that starts over (seq 0) gets a fresh
    /// controller, one that continues is picked up where it is.
    Wait,
}

/// Options of the controller process only.
#[derive(Debug, Clone, Copy)]
pub struct ControllerOptions {
    /// Reject states published longer ago than this [ns].
    pub max_state_age_ns: Option<u64>,
    /// What to do when the plant is gone.
    pub on_plant_loss: PlantLoss,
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
    /// Torque samples rejected by validation, by kind (each counted late as well).
    pub rejected: TorqueRejections,
    /// Times the controller went silent or died, and what happened until it answered again.
    pub outages: Vec<Outage>,
    /// The run was stopped by SIGINT or SIGTERM before its end.
    pub stopped_by_signal: bool,
    /// Wall time of the loop [s].
    pub wall_time_s: f64,
    /// Closed-loop steps per wall-clock second.
    pub steps_per_s: f64,
    /// CPU used by the process over the loop, in % of one core.
    pub cpu_percent: f64,
}

/// One stretch of cycles without a fresh torque from the controller, detected after
/// `miss_limit` consecutive misses.
#[derive(Debug, Clone, PartialEq, Serialize)]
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
    /// States rejected by validation (answered with zero torque) or ignored as out of order.
    pub rejected: StateRejections,
    /// States the control step refused (too extreme to keep finite); answered with zero torque.
    pub step_refused: u64,
    /// Times no state came for 3 periods and the plant's node was found gone.
    pub plant_losses: u64,
    /// Times a new plant started over and the controller started afresh.
    pub restarts: u64,
    /// The run was stopped by SIGINT or SIGTERM before its end.
    pub stopped_by_signal: bool,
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
    /// The peer's node died.
    PeerLost {
        /// Which peer.
        peer: &'static str,
        /// The last seq exchanged.
        last_seq: u64,
        /// How long it had been silent [s].
        silent_s: f64,
    },
    /// The miss policy `abort` stopped the run.
    Aborted {
        /// Consecutive late torques that triggered it.
        consecutive: u32,
        /// The state seq at which it stopped.
        seq: u64,
    },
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
            ProcessError::PeerLost { peer, last_seq, silent_s } => {
                write!(f, "the {peer} is gone (its process died after seq {last_seq}; noticed after {silent_s:.4} s of silence)")
            }
            ProcessError::Aborted { consecutive, seq } => {
                write!(f, "aborted by the miss policy: {consecutive} consecutive late torques at seq {seq}")
            }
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
            return Err(ProcessError::NoPeer {
                peer,
                prefix: options.prefix.clone(),
                waited_s: seconds(monotonic_ns() - start),
            });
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

/// Most samples a real-time run keeps in memory for its CSV (about 1 GB).
pub const MAX_KEPT_SAMPLES: u64 = 2_000_000;

/// Where the plant's logged samples go.
enum SampleLog {
    /// No CSV.
    Discard,
    /// Lockstep: straight to the file.
    Stream(CsvWriter<io::BufWriter<std::fs::File>>),
    /// Real time: into memory reserved up front, no I/O in the loop; written to the path after.
    Keep(Vec<Sample>, PathBuf),
}

impl SampleLog {
    fn open(options: &PlantOptions, samples: u64) -> Result<SampleLog, ProcessError> {
        let Some(path) = &options.csv else { return Ok(SampleLog::Discard) };
        match options.mode {
            Mode::Lockstep => {
                let file = std::fs::File::create(path).map_err(ProcessError::Io)?;
                Ok(SampleLog::Stream(CsvWriter::new(io::BufWriter::new(file)).map_err(ProcessError::Io)?))
            }
            Mode::Realtime if samples > MAX_KEPT_SAMPLES => Err(ProcessError::Config(SimConfigError::Run {
                field: "duration",
                requirement: "times rate_hz must stay below 2e6 samples for a real-time run with --csv (kept in memory)",
            })),
            Mode::Realtime => Ok(SampleLog::Keep(Vec::with_capacity(samples as usize), path.clone())),
        }
    }

    fn record(&mut self, sample: &Sample) -> io::Result<()> {
        match self {
            SampleLog::Discard => Ok(()),
            SampleLog::Stream(csv) => csv.write(sample),
            SampleLog::Keep(samples, _) => {
                samples.push(*sample);
                Ok(())
            }
        }
    }

    fn finish(self) -> io::Result<()> {
        match self {
            SampleLog::Discard => Ok(()),
            SampleLog::Stream(csv) => csv.finish().map(drop),
            SampleLog::Keep(samples, path) => {
                let mut csv = CsvWriter::new(io::BufWriter::new(std::fs::File::create(path)?))?;
                for sample in &samples {
                    csv.write(sample)?;
                }
                csv.finish().map(drop)
            }
        }
    }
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
    log: SampleLog,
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
    first_miss_t: f64,
    started_at: SystemTime,
    started: u64,
    cpu_started: u64,
}

/// Most outages a report lists; later ones are counted in the last.
const MAX_OUTAGES: usize = 64;

impl<'a> PlantLoop<'a> {
    /// Opens the services, waits for the controller, applies the real-time settings and
    /// allocates everything the loop needs.
    pub fn new(config: &'a SimConfig, options: &'a LoopOptions, plant_options: &PlantOptions) -> Result<Self, ProcessError> {
        let plant = PlantSide::new(config).map_err(ProcessError::Config)?;
        let log = SampleLog::open(plant_options, config.intervals() + 1)?;
        let endpoint = PlantEndpoint::<ipc::Service>::open(&options.prefix, options.wait.wake_ups())?;
        await_peer(&endpoint, options, "controller")?;
        let realtime_settings = enter_realtime(&options.rt);
        let period = period_ns(config);
        Ok(PlantLoop {
            config,
            options,
            plant_options: plant_options.clone(),
            plant,
            endpoint,
            log,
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
                rejected: TorqueRejections::default(),
                outages: Vec::with_capacity(MAX_OUTAGES),
                stopped_by_signal: false,
                wall_time_s: 0.0,
                steps_per_s: 0.0,
                cpu_percent: 0.0,
            },
            clock: PeriodicClock::new(monotonic_ns() + period, period, plant_options.spin_margin_ns),
            last_output: ControlOutput::default(),
            last_publish_ns: None,
            first_miss_t: 0.0,
            started_at: SystemTime::now(),
            started: monotonic_ns(),
            cpu_started: process_cpu_ns(),
        })
    }

    /// Whether the controller is still there: dead nodes are cleaned up first, so that a
    /// killed controller's ports disappear and a restarted one can take its place.
    fn controller_alive(&self) -> bool {
        cleanup_dead_nodes::<ipc::Service>();
        self.endpoint.peer_connected()
    }

    /// Lockstep: waits for a restarted controller after the previous one died.
    fn await_new_controller(&mut self, k: u64) -> Result<(), ProcessError> {
        let t = self.plant.time();
        self.open_outage(t, t, true);
        match await_peer(&self.endpoint, self.options, "controller") {
            Err(ProcessError::NoPeer { .. }) if stop_requested() => {
                self.counts.stopped_by_signal = true;
                Ok(())
            }
            Err(ProcessError::NoPeer { waited_s, .. }) => Err(ProcessError::PeerLost {
                peer: "controller",
                last_seq: k,
                silent_s: waited_s,
            }),
            other => other,
        }
    }

    fn open_outage(&mut self, from_t: f64, detected_t: f64, peer_dead: bool) {
        if self.counts.outages.len() < MAX_OUTAGES {
            self.counts.outages.push(Outage {
                from_t,
                detected_t,
                peer_dead,
                cycles: 0,
                resumed_t: None,
            });
        }
    }

    /// Waits for the torque answering `state`; `None` when the budget passed (real-time) or
    /// the answer was rejected.
    fn await_answer(&mut self, state: &mut StateSample) -> Result<Option<ControlOutput>, ProcessError> {
        let budgets = self.options.budgets;
        let realtime = self.plant_options.mode == Mode::Realtime;
        let k = state.seq;
        // Lockstep waits in slices of a few periods and checks on the controller in between.
        let slice = if realtime { budgets.round_trip_ns } else { self.options.silence_periods * self.period };
        let mut waited = 0;
        loop {
            let deadline = state.t_pub_ns + waited + slice;
            match self.options.wait.receive(&self.endpoint, state.t_pub_ns, deadline)? {
                Received::Sample(torque) => {
                    let now = monotonic_ns();
                    self.counts.received += 1;
                    if torque.seq != k {
                        self.counts.late_answers_discarded += 1;
                        continue;
                    }
                    torque.check_version()?;
                    let rtt = now - state.t_pub_ns;
                    self.round_trip.record(rtt);
                    self.torque_one_way.record(now.saturating_sub(torque.t_pub_ns));
                    if rtt > budgets.round_trip_ns {
                        self.monitor.record(MissKind::TorqueLate, 1, rtt);
                    }
                    return match check_torque(&torque, state, now, self.plant_options.torque_limit) {
                        Ok(output) => Ok(Some(output)),
                        Err(why) => {
                            self.counts.rejected.record(why);
                            Ok(None)
                        }
                    };
                }
                Received::TimedOut if realtime => {
                    self.counts.late += 1;
                    self.monitor.record(MissKind::TorqueLate, 1, budgets.round_trip_ns);
                    return Ok(None);
                }
                Received::TimedOut => {
                    waited += slice;
                    if !self.controller_alive() {
                        self.await_new_controller(k)?;
                        if self.counts.stopped_by_signal {
                            return Ok(None);
                        }
                        // The new controller has not seen this state: publish it again.
                        state.t_pub_ns = monotonic_ns();
                        self.endpoint.send(state)?;
                        self.counts.published += 1;
                        waited = 0;
                    } else if waited >= self.options.peer_timeout_ns {
                        return Err(ProcessError::PeerSilent {
                            peer: "controller",
                            last_seq: k,
                            silent_s: seconds(waited),
                        });
                    }
                }
                Received::Stopped => {
                    self.counts.stopped_by_signal = true;
                    return Ok(None);
                }
            }
        }
    }

    /// State samples published so far.
    pub fn published(&self) -> u64 {
        self.counts.published
    }

    /// Keeps the services up until the controller has left (it leaves once it has read the
    /// last state), at most one peer timeout: samples of a publisher that is gone can no
    /// longer be received.
    pub fn linger(&self) {
        let until = monotonic_ns() + self.options.peer_timeout_ns;
        while self.endpoint.peer_connected() && monotonic_ns() < until && !stop_requested() {
            sleep_until(monotonic_ns() + 200_000);
        }
    }

    /// Tells the controller the run ends early: a last state it answers into the void.
    fn send_end(&mut self) -> Result<(), ProcessError> {
        let end = StateSample::new(
            self.plant.index() + 1,
            sim_time_ns(&self.plant),
            monotonic_ns(),
            &self.plant.measurement(),
            None,
            STATE_FLAG_LAST,
        );
        self.endpoint.send(&end)?;
        self.counts.published += 1;
        Ok(())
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
        // The torque held over the period that just ended, so that the controller's observer
        // knows what really acted.
        let applied = (k > 0).then_some(self.last_output.torque);
        let state = StateSample::new(k, sim_time_ns(&self.plant), monotonic_ns(), &self.plant.measurement(), applied, flags);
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
        let mut state = state;
        let answer = self.await_answer(&mut state)?;
        if self.counts.stopped_by_signal {
            self.send_end()?;
            return Ok(Flow::Done);
        }
        let t = self.plant.time();
        let action = self.misses.next(answer.is_some());
        match action {
            MissAction::Fresh => {
                if let Some(outage) = self.counts.outages.last_mut().filter(|o| o.resumed_t.is_none()) {
                    outage.resumed_t = Some(t);
                }
            }
            _ if self.misses.consecutive() == 1 => self.first_miss_t = t,
            _ => {}
        }
        if action != MissAction::Fresh {
            let limit = self.plant_options.miss_limit;
            let consecutive = self.misses.consecutive();
            if consecutive == limit {
                let dead = !self.controller_alive();
                self.open_outage(self.first_miss_t, t, dead);
                if let Some(outage) = self.counts.outages.last_mut() {
                    outage.cycles = u64::from(limit) - 1;
                }
            } else if consecutive % limit == 0 && self.counts.outages.last().is_some_and(|o| o.resumed_t.is_none() && !o.peer_dead) {
                // A silent controller may die during its silence: look again every `limit` misses.
                let dead = !self.controller_alive();
                if let Some(outage) = self.counts.outages.last_mut() {
                    outage.peer_dead = dead;
                }
            }
            if let Some(outage) = self.counts.outages.last_mut().filter(|o| o.resumed_t.is_none()) {
                outage.cycles += 1;
            }
        }
        let output = match (action, answer) {
            (MissAction::Fresh, Some(output)) => {
                self.counts.answered += 1;
                output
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
        self.log.record(self.plant.last_sample()).map_err(ProcessError::Io)?;
        match progress {
            Progress::Continue => Ok(Flow::Continue),
            Progress::Finished => Ok(Flow::Done),
            Progress::Diverged => {
                self.send_end()?;
                Ok(Flow::Done)
            }
        }
    }

    /// The report; writes the CSV and the interval log if asked for.
    pub fn finish(mut self) -> Result<PlantReport, ProcessError> {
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
        let report = PlantReport {
            run: self.plant.report(self.config),
            transport: self.counts,
            realtime: self.realtime_settings,
            latency,
            misses: self.monitor.report(),
            verdict,
        };
        self.log.finish().map_err(ProcessError::Io)?;
        Ok(report)
    }
}

/// Runs the plant process to the end of the run.
pub fn run_plant(config: &SimConfig, options: &LoopOptions, plant_options: &PlantOptions) -> Result<PlantReport, ProcessError> {
    let mut plant = PlantLoop::new(config, options, plant_options)?;
    while plant.cycle()? == Flow::Continue {}
    plant.linger();
    plant.finish()
}

/// The controller process's loop: set up by [`ControllerLoop::new`], run by
/// [`ControllerLoop::cycle`] until [`Flow::Done`], reported by [`ControllerLoop::finish`].
pub struct ControllerLoop<'a> {
    options: &'a LoopOptions,
    controller_options: ControllerOptions,
    config: &'a SimConfig,
    controller: AttitudeController,
    endpoint: ControllerEndpoint<ipc::Service>,
    dt: f64,
    period: u64,
    compute: LatencyHistogram,
    state_one_way: LatencyHistogram,
    monitor: DeadlineMonitor,
    report: ControllerReport,
    /// The newest seq seen, accepted or rejected: older ones are out of order.
    last_seq: Option<u64>,
    /// The seq of the last state the controller stepped on: the step advances by the gap.
    last_stepped: Option<u64>,
    expected_ns: u64,
    started_at: SystemTime,
    first_ns: Option<u64>,
    cpu_started: u64,
}

impl<'a> ControllerLoop<'a> {
    /// Opens the services, waits for the plant, applies the real-time settings and allocates
    /// everything the loop needs.
    pub fn new(config: &'a SimConfig, options: &'a LoopOptions, controller_options: &ControllerOptions) -> Result<Self, ProcessError> {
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
            rejected: StateRejections::default(),
            step_refused: 0,
            plant_losses: 0,
            restarts: 0,
            stopped_by_signal: false,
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
            controller_options: *controller_options,
            config,
            controller,
            endpoint,
            dt: config.period(),
            period: period_ns(config),
            compute,
            state_one_way: LatencyHistogram::new("state_one_way"),
            monitor,
            report,
            last_seq: None,
            last_stepped: None,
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

    /// Waits for the next state; after `silence_periods` without one, checks whether the plant
    /// is gone and then exits or waits for a new one as configured.
    fn await_state(&mut self) -> Result<Option<StateSample>, ProcessError> {
        let started = monotonic_ns();
        let patience = if self.last_seq.is_none() { self.options.connect_timeout_ns } else { self.options.peer_timeout_ns };
        let slice = self.options.silence_periods * self.period;
        let mut waited = 0;
        loop {
            let deadline = started + waited + slice;
            match self.options.wait.receive(&self.endpoint, self.expected_ns, deadline)? {
                Received::Sample(state) => return Ok(Some(state)),
                Received::Stopped => {
                    self.report.stopped_by_signal = true;
                    return Ok(None);
                }
                Received::TimedOut => waited += slice,
            }
            let Some(last_seq) = self.last_seq else {
                if waited >= patience {
                    return Err(ProcessError::NoPeer {
                        peer: "plant",
                        prefix: self.options.prefix.clone(),
                        waited_s: seconds(waited),
                    });
                }
                continue;
            };
            cleanup_dead_nodes::<ipc::Service>();
            if !self.endpoint.peer_connected() {
                self.report.plant_losses += 1;
                match self.controller_options.on_plant_loss {
                    PlantLoss::Exit => {
                        return Err(ProcessError::PeerLost {
                            peer: "plant",
                            last_seq,
                            silent_s: seconds(monotonic_ns() - started),
                        })
                    }
                    PlantLoss::Wait => {
                        await_peer(&self.endpoint, self.options, "plant")?;
                        waited = 0;
                    }
                }
            } else if waited >= patience {
                return Err(ProcessError::PeerSilent {
                    peer: "plant",
                    last_seq,
                    silent_s: seconds(waited),
                });
            }
        }
    }

    /// One cycle: wait for the newest state, check it, step the controller, publish the answer.
    pub fn cycle(&mut self) -> Result<Flow, ProcessError> {
        let budgets = self.options.budgets;
        let Some(mut state) = self.await_state()? else {
            return Ok(Flow::Done);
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
        state.check_version()?;
        if let Some(last) = self.last_seq {
            if state.seq == 0 && last > 0 {
                // A new plant started over: so does the controller.
                self.controller = AttitudeController::new(self.config.controller)
                    .map_err(|e| ProcessError::Config(SimConfigError::Controller(e)))?;
                self.last_stepped = None;
                self.report.restarts += 1;
            } else if state.seq <= last {
                self.report.rejected.out_of_order += 1;
                return Ok(Flow::Continue);
            }
        }
        self.last_seq = Some(state.seq);
        let measured = match check_state(&state, arrived, self.controller_options.max_state_age_ns) {
            Ok(measured) => measured,
            Err(why) => {
                // Answered with zero torque; the control law never sees the sample.
                self.report.rejected.record(why);
                self.endpoint.send(&TorqueSample::rejection(&state, monotonic_ns()))?;
                self.report.published += 1;
                return Ok(if state.is_last() { Flow::Done } else { Flow::Continue });
            }
        };
        if let (Some(applied), Some(last)) = (state.applied(), self.last_stepped) {
            if state.seq == last + 1 {
                self.controller.correct_applied_torque(&applied);
            }
        }
        let gap = match self.last_stepped {
            Some(last) => state.seq - last,
            None => {
                // Joining a running loop: start the reference where the airframe is.
                if state.seq > 0 {
                    self.controller.start_at(&measured);
                }
                1
            }
        };
        if gap > 1 {
            self.monitor.record(MissKind::StateMissing, gap - 1, gap - 1);
        }
        self.last_stepped = Some(state.seq);
        // Superseded, lost or rejected states still took their periods: the reference model
        // catches up with them; the step itself keeps its period (a longer one could leave the
        // sampled sliding loop's stability range, formulation §7).
        let step_start = monotonic_ns();
        self.controller.advance_reference(self.dt, gap - 1);
        let stepped = self.controller.step(self.dt, &measured);
        let step_ns = monotonic_ns() - step_start;
        self.compute.record(step_ns);
        if step_ns > budgets.compute_ns {
            self.monitor.record(MissKind::ComputeOverrun, 1, step_ns);
        }
        let answer = match stepped {
            Ok(output) => TorqueSample::answer(&state, monotonic_ns(), &output),
            Err(_) => {
                self.report.step_refused += 1;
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
pub fn run_controller(
    config: &SimConfig,
    options: &LoopOptions,
    controller_options: &ControllerOptions,
) -> Result<ControllerReport, ProcessError> {
    let mut controller = ControllerLoop::new(config, options, controller_options)?;
    while controller.cycle()? == Flow::Continue {}
    controller.finish()
}
