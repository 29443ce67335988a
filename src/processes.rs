//! The plant and controller processes: thin loops that move samples between the iceoryx2
//! services and the pure libraries, plus their reports.

use crate::closed_loop::{PlantSide, Progress, RunReport};
use crate::config::{SimConfig, SimConfigError};
use crate::metrics::Sample;
use attitude_bridge::clock::{monotonic_ns, sleep_until, PeriodicClock, NANOS_PER_SEC};
use attitude_bridge::rt::{self, RtReport, RtRequest};
use attitude_bridge::signal::stop_requested;
use attitude_bridge::transport::{ControllerEndpoint, PlantEndpoint, TransportError};
use attitude_bridge::wait::{Received, WaitStrategy};
use attitude_bridge::wire::{SampleError, StateSample, TorqueSample, STATE_FLAG_LAST, TORQUE_STATUS_OK};
use attitude_controller::{AttitudeController, ControlOutput};
use iceoryx2::prelude::ipc;
use serde::{Deserialize, Serialize};
use std::io;

/// How the plant paces the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Publish state k, wait for the torque answering k, integrate, repeat, as fast as the
    /// controller answers.
    Lockstep,
    /// Publish state k at its wall-clock deadline, wait for its torque until the cycle's budget,
    /// then integrate with it (or with the held previous torque, counted late).
    Realtime,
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
}

/// Options of the plant process only.
#[derive(Debug, Clone, Copy)]
pub struct PlantOptions {
    /// Lockstep or real-time pacing.
    pub mode: Mode,
    /// Real-time mode: time after the state's deadline by which its torque must arrive [ns].
    pub budget_ns: u64,
    /// Real-time mode: sleep to each deadline minus this, then spin [ns].
    pub spin_margin_ns: u64,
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
    /// States answered in time (real-time) or at all (lockstep).
    pub answered: u64,
    /// Real-time: states whose torque missed the budget; the previous torque was held.
    pub late: u64,
    /// Torque samples that arrived after their state's budget and were discarded.
    pub late_answers_discarded: u64,
    /// Late states whose torque had not arrived by the end of the run.
    pub lost: u64,
    /// Real-time: deadlines skipped after overruns.
    pub deadlines_skipped: u64,
    /// Wall time of the loop [s].
    pub wall_time_s: f64,
    /// Closed-loop steps per wall-clock second.
    pub steps_per_s: f64,
}

/// The plant process's report: the run's metrics plus its transport counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantReport {
    /// Metrics of the run, as `sim` reports them.
    #[serde(flatten)]
    pub run: RunReport,
    /// Counts of the plant's side of the transport.
    pub transport: PlantTransportReport,
    /// Real-time settings of the plant's loop thread.
    pub realtime: RtReport,
}

/// Sample counts of the controller process.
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
    /// Real-time settings of the controller's loop thread.
    pub realtime: RtReport,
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
    /// SIGINT or SIGTERM arrived.
    Stopped,
    /// Writing the time series failed.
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
            ProcessError::Stopped => f.write_str("stopped by signal"),
            ProcessError::Io(e) => write!(f, "writing the time series failed: {e}"),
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

/// Applies the requested real-time settings to this (the loop) thread, warning once on stderr
/// about those not in force.
fn enter_realtime(request: &RtRequest) -> RtReport {
    let report = rt::apply(request);
    if let Some(warning) = report.warning() {
        eprintln!("{warning}");
    }
    report
}

fn seconds(ns: u64) -> f64 {
    ns as f64 / NANOS_PER_SEC as f64
}

/// Polls until the endpoint's peer has connected, or fails after the connect timeout.
fn await_peer<Out, In>(
    endpoint: &attitude_bridge::transport::Endpoint<ipc::Service, Out, In>,
    options: &LoopOptions,
    peer: &'static str,
) -> Result<(), ProcessError>
where
    Out: attitude_bridge::transport::Payload,
    In: attitude_bridge::transport::Payload,
{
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

/// Simulation time of sample k in whole nanoseconds.
fn sim_time_ns(plant: &PlantSide) -> u64 {
    (plant.time() * NANOS_PER_SEC as f64).round() as u64
}

/// Runs the plant process: owns the simulation clock and the metrics, exchanges samples with
/// the controller process, and hands every logged sample to `on_sample`.
pub fn run_plant(
    config: &SimConfig,
    options: &LoopOptions,
    plant_options: &PlantOptions,
    mut on_sample: impl FnMut(&Sample) -> io::Result<()>,
) -> Result<PlantReport, ProcessError> {
    let mut plant = PlantSide::new(config).map_err(ProcessError::Config)?;
    let endpoint = PlantEndpoint::<ipc::Service>::open(&options.prefix, options.wait.wake_ups())?;
    await_peer(&endpoint, options, "controller")?;
    let realtime = enter_realtime(&options.rt);

    let intervals = config.intervals();
    let period_ns = (plant.period() * NANOS_PER_SEC as f64).round() as u64;
    let mut clock = PeriodicClock::new(monotonic_ns() + period_ns, period_ns, plant_options.spin_margin_ns);
    let mut counts = PlantTransportReport {
        mode: plant_options.mode,
        prefix: options.prefix.clone(),
        published: 0,
        received: 0,
        answered: 0,
        late: 0,
        late_answers_discarded: 0,
        lost: 0,
        deadlines_skipped: 0,
        wall_time_s: 0.0,
        steps_per_s: 0.0,
    };
    let mut held = ControlOutput::default();
    let started = monotonic_ns();
    loop {
        let k = plant.index();
        if plant_options.mode == Mode::Realtime {
            clock.tick();
        }
        let flags = if k == intervals { STATE_FLAG_LAST } else { 0 };
        let state = StateSample::new(k, sim_time_ns(&plant), monotonic_ns(), &plant.measurement(), flags);
        endpoint.send(&state)?;
        counts.published += 1;

        // The controller's budget runs from the publish: a late wake-up of the plant is the
        // plant's miss, not the controller's.
        let answer_deadline = match plant_options.mode {
            Mode::Lockstep => state.t_pub_ns + options.peer_timeout_ns,
            Mode::Realtime => state.t_pub_ns + plant_options.budget_ns,
        };
        let answer = loop {
            match options.wait.receive(&endpoint, monotonic_ns(), answer_deadline)? {
                Received::Sample(torque) => {
                    counts.received += 1;
                    if torque.seq == k {
                        break Some(torque);
                    }
                    counts.late_answers_discarded += 1;
                }
                Received::TimedOut => break None,
                Received::Stopped => return Err(ProcessError::Stopped),
            }
        };
        let output = match (answer, plant_options.mode) {
            (Some(torque), _) => {
                counts.answered += 1;
                answer_output(&torque)?.unwrap_or(held)
            }
            (None, Mode::Realtime) => {
                counts.late += 1;
                held
            }
            (None, Mode::Lockstep) => {
                return Err(ProcessError::PeerSilent {
                    peer: "controller",
                    last_seq: k,
                    silent_s: seconds(options.peer_timeout_ns),
                })
            }
        };
        held = output;
        let progress = plant.apply(&output);
        on_sample(plant.last_sample()).map_err(ProcessError::Io)?;
        match progress {
            Progress::Continue => {}
            Progress::Finished => break,
            Progress::Diverged => {
                // Tell the controller the run is over; it answers into the void and stops.
                let end = StateSample::new(k + 1, sim_time_ns(&plant), monotonic_ns(), &plant.measurement(), STATE_FLAG_LAST);
                endpoint.send(&end)?;
                counts.published += 1;
                break;
            }
        }
    }
    let wall = monotonic_ns() - started;
    counts.deadlines_skipped = clock.skipped_total();
    counts.lost = counts.late.saturating_sub(counts.late_answers_discarded);
    counts.wall_time_s = seconds(wall);
    counts.steps_per_s = plant.index() as f64 / counts.wall_time_s.max(1e-12);
    Ok(PlantReport {
        run: plant.report(config),
        transport: counts,
        realtime,
    })
}

/// The output a torque sample carries; `None` when the controller refused the state (the plant
/// then holds its previous torque).
fn answer_output(torque: &TorqueSample) -> Result<Option<ControlOutput>, SampleError> {
    let output = torque.output()?;
    Ok((torque.status == TORQUE_STATUS_OK).then_some(output))
}

/// Runs the controller process: answers every state sample with one control step until the
/// plant's last sample.
pub fn run_controller(config: &SimConfig, options: &LoopOptions) -> Result<ControllerReport, ProcessError> {
    let mut controller = AttitudeController::new(config.controller)
        .map_err(|e| ProcessError::Config(SimConfigError::Controller(e)))?;
    let dt = config.period();
    let period_ns = (dt * NANOS_PER_SEC as f64).round() as u64;
    let endpoint = ControllerEndpoint::<ipc::Service>::open(&options.prefix, options.wait.wake_ups())?;
    await_peer(&endpoint, options, "plant")?;
    let realtime = enter_realtime(&options.rt);

    let mut report = ControllerReport {
        prefix: options.prefix.clone(),
        received: 0,
        published: 0,
        rejected: 0,
        out_of_order: 0,
        superseded: 0,
        wall_time_s: 0.0,
        realtime,
    };
    let mut last_seq: Option<u64> = None;
    let mut expected_ns = monotonic_ns();
    let mut first_ns = None;
    loop {
        let now = monotonic_ns();
        let deadline = now + if last_seq.is_none() { options.connect_timeout_ns } else { options.peer_timeout_ns };
        let mut state = match options.wait.receive(&endpoint, expected_ns, deadline)? {
            Received::Sample(state) => state,
            Received::TimedOut => {
                return Err(ProcessError::PeerSilent {
                    peer: "plant",
                    last_seq: last_seq.unwrap_or(0),
                    silent_s: seconds(deadline - now),
                })
            }
            Received::Stopped => return Err(ProcessError::Stopped),
        };
        report.received += 1;
        // Control acts on the newest state: older buffered ones are superseded, never answered
        // late one after the other.
        while let Some(newer) = endpoint.try_receive()? {
            report.received += 1;
            report.superseded += 1;
            state = newer;
        }
        first_ns.get_or_insert_with(monotonic_ns);
        // Anchored on the plant's publish clock, not on our own (late) arrival, so that wake-up
        // errors do not accumulate.
        expected_ns = state.t_pub_ns + period_ns;
        let measured = state.state()?;
        if last_seq.is_some_and(|last| state.seq <= last) {
            report.out_of_order += 1;
            continue;
        }
        // A superseded or lost state still took its period: the controller advances by the
        // simulated time since the last state it stepped on.
        let elapsed = dt * last_seq.map_or(1, |last| state.seq - last) as f64;
        last_seq = Some(state.seq);
        let answer = match controller.step(elapsed, &measured) {
            Ok(output) => TorqueSample::answer(&state, monotonic_ns(), &output),
            Err(_) => {
                report.rejected += 1;
                TorqueSample::rejection(&state, monotonic_ns())
            }
        };
        endpoint.send(&answer)?;
        report.published += 1;
        if state.is_last() {
            break;
        }
    }
    report.wall_time_s = seconds(monotonic_ns() - first_ns.unwrap_or_else(monotonic_ns));
    Ok(report)
}
