//! The controller process's loop: wait for the newest state, check it, let the controller side
//! answer it, publish the torque, then the diagnostics.

use super::liveness::{await_peer, peer_alive};
use super::misses::Misses;
use super::stats::{self, StatsTap};
use super::options::{period_ns, ControllerOptions, LoopOptions, PlantLoss};
use super::report::{loop_exit, verdict, ControllerReport, ProcessError};
use super::{cpu_percent, enter_realtime, seconds, spin_whole_periods_if_needed, write_hdr_log, Flow};
use crate::closed_loop::{Answer, ControllerSide};
use crate::config::SimConfig;
use crate::exit::ExitCause;
use crate::wire::{control_input, diagnostics_sample, torque_sample};
use attitude_bridge::clock::{calibrate_spin_margin, monotonic_ns, process_cpu_ns, sleep_until, thread_cpu_ns};
use attitude_bridge::deadline::{compute_miss, MissKind};
use attitude_bridge::latency::LatencyHistogram;
use attitude_bridge::signal::stop_requested;
use attitude_bridge::stats::ROLE_CONTROLLER;
use attitude_bridge::transport::ControllerEndpoint;
use attitude_bridge::validate::{check_state, PeerClock, StateRejections};
use attitude_bridge::wait::{Received, WaitStrategy};
use attitude_controller::ControlInput;
use attitude_bridge::wire::{StateSample, TorqueSample, TORQUE_STATUS_STATE_REJECTED};
use iceoryx2::prelude::ipc;
use std::time::SystemTime;

/// Test-only: `US/EVERY` adds US µs of busy work to every EVERY-th control step, inside the
/// step's measured window, so that tests can inject the software's own overrun.
pub const INJECT_BUSY_STEP_ENV: &str = "ATTITUDE_RT_TEST_BUSY_STEP";

/// The busy work [`INJECT_BUSY_STEP_ENV`] asks for: nanoseconds, and every how many steps.
fn injected_busy_step() -> Option<(u64, u64)> {
    let value = std::env::var(INJECT_BUSY_STEP_ENV).ok()?;
    let (us, every) = value.split_once('/')?;
    Some((us.parse::<u64>().ok()?.saturating_mul(1000), every.parse::<u64>().ok()?.max(1)))
}

/// One control step of `controller` on `input`, the `n`-th state received, with the test-only
/// busy work `injected` asks for; the same for the step and its replay.
fn step(controller: &mut ControllerSide, input: &ControlInput, injected: Option<(u64, u64)>, n: u64) -> Answer {
    let start = monotonic_ns();
    let answer = controller.answer(input);
    if let Some((busy_ns, every)) = injected {
        if n % every == 0 {
            while monotonic_ns() < start + busy_ns {
                core::hint::spin_loop();
            }
        }
    }
    answer
}

/// Busy-wait iterations between two rehearsals of the law.
const REHEARSE_EVERY: u32 = 16;

/// What the controller keeps in the cache while it busy-waits for a state: a scratch copy of
/// the law, stepped every [`REHEARSE_EVERY`] spins on the last input, and the endpoint's send
/// path, written with the last answer. The real law never sees it.
struct Rehearsal {
    scratch: ControllerSide,
    input: ControlInput,
    spins: u32,
}

impl Rehearsal {
    /// One warm-up between two receives, writing `last_answer` (if any) into the loaned chunk.
    fn warm(&mut self, controller: &ControllerSide, last_answer: Option<&TorqueSample>, endpoint: &mut ControllerEndpoint<ipc::Service>) {
        if let Some(answer) = last_answer {
            endpoint.warm(answer);
        }
        self.spins = self.spins.wrapping_add(1);
        if self.spins % REHEARSE_EVERY == 0 {
            self.scratch.clone_from(controller);
            core::hint::black_box(self.scratch.answer(&self.input));
        }
    }
}

/// The controller process's loop: set up by [`ControllerLoop::new`], run by
/// [`ControllerLoop::cycle`] until [`Flow::Done`], reported by [`ControllerLoop::finish`].
pub struct ControllerLoop<'a> {
    options: &'a LoopOptions,
    controller_options: ControllerOptions,
    controller: ControllerSide,
    rehearsal: Option<Rehearsal>,
    endpoint: ControllerEndpoint<ipc::Service>,
    wait: WaitStrategy,
    period: u64,
    compute: LatencyHistogram,
    state_one_way: LatencyHistogram,
    misses: Misses,
    /// Whether the last state stepped on was paced (a real-time plant's).
    last_paced: bool,
    /// Test-only busy work in the step ([`INJECT_BUSY_STEP_ENV`]).
    injected: Option<(u64, u64)>,
    /// The controller as it was before its next step, to replay a step that overran.
    before_step: ControllerSide,
    /// The torque answering the last state stepped on, for a lockstep plant that republishes it.
    last_answer: Option<TorqueSample>,
    report: ControllerReport,
    /// The newest seq seen, accepted or rejected: older ones are out of order.
    last_seq: Option<u64>,
    /// Whether the last state answered was the run's last and got diagnostics.
    ended_with_diagnostics: bool,
    expected_ns: u64,
    started_at: SystemTime,
    first_ns: Option<u64>,
    cpu_started: u64,
    stats: Option<StatsTap>,
}

/// Slots of the controller's histograms in its live statistics.
const STATS_COMPUTE: usize = 0;
const STATS_ONE_WAY: usize = 1;

impl<'a> ControllerLoop<'a> {
    /// Opens the services, waits for the plant, applies the real-time settings and allocates
    /// everything the loop needs.
    pub fn new(config: &'a SimConfig, options: &'a LoopOptions, controller_options: &ControllerOptions) -> Result<Self, ProcessError> {
        let controller_config = config.controller_config();
        let controller = ControllerSide::new(&controller_config, config.period()).map_err(ProcessError::Config)?;
        let endpoint = ControllerEndpoint::<ipc::Service>::open_in(&options.domain, &options.prefix, options.wait.wake_ups())?;
        // Started before the real-time settings, so that its thread keeps the normal ones.
        let template = stats::template(ROLE_CONTROLLER, period_ns(config), &["compute", "state_one_way"]);
        let mut stats = StatsTap::start(&options.domain, &options.prefix, template);
        let mut realtime = enter_realtime(&options.rt);
        // Measured under the settings just applied, on this thread, before the plant publishes.
        let calibration = options.calibrate_hybrid.then(|| calibrate_spin_margin(period_ns(config)));
        spin_whole_periods_if_needed(calibration.as_ref(), &mut realtime, "controller");
        let wait = match (options.wait, calibration) {
            (WaitStrategy::Hybrid { .. }, Some(c)) => WaitStrategy::Hybrid { margin_ns: c.margin_ns },
            (wait, _) => wait,
        };
        if let Some(stats) = stats.as_mut() {
            stats.settings(&realtime);
        }
        await_peer(&endpoint, options, "plant")?;
        let rehearsal = options.warm_path.then(|| Rehearsal {
            scratch: controller.clone(),
            input: control_input(&StateSample::blank()),
            spins: 0,
        });
        let compute = LatencyHistogram::new("compute");
        let misses = Misses::new(monotonic_ns());
        let report = ControllerReport {
            exit_cause: ExitCause::Completed,
            exit_reason: "completed".into(),
            prefix: options.prefix.clone(),
            hybrid_margin_us: match wait {
                WaitStrategy::Hybrid { margin_ns } => Some(margin_ns as f64 / 1000.0),
                _ => None,
            },
            hybrid_calibration: calibration,
            received: 0,
            published: 0,
            diagnostics_published: 0,
            rejected: StateRejections::default(),
            step_refused: 0,
            plant_losses: 0,
            restarts: 0,
            reanswered: 0,
            torque_limit: controller_config.torque_limit,
            saturated: 0,
            rejoined: 0,
            stopped_by_signal: false,
            superseded: 0,
            wall_time_s: 0.0,
            cpu_percent: 0.0,
            realtime,
            latency: Vec::new(),
            misses: misses.report(),
            misses_not_journaled: 0,
            verdict: verdict(options.budgets, 0, misses.monitor(), misses.classes(), &compute.summary(), true),
        };
        Ok(ControllerLoop {
            options,
            controller_options: *controller_options,
            before_step: controller.clone(),
            last_answer: None,
            controller,
            rehearsal,
            endpoint,
            wait,
            period: period_ns(config),
            compute,
            state_one_way: LatencyHistogram::new("state_one_way"),
            misses,
            last_paced: false,
            injected: injected_busy_step(),
            report,
            last_seq: None,
            ended_with_diagnostics: false,
            expected_ns: monotonic_ns(),
            started_at: SystemTime::now(),
            first_ns: None,
            cpu_started: process_cpu_ns(),
            stats,
        })
    }

    /// Samples published so far on the torque and diagnostics services (one iceoryx2 loan
    /// each).
    pub fn published(&self) -> u64 {
        self.report.published + self.report.diagnostics_published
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
            let (controller, rehearsal, last_answer) = (&self.controller, &mut self.rehearsal, self.last_answer.as_ref());
            let warm = |endpoint: &mut ControllerEndpoint<ipc::Service>| {
                if let Some(r) = rehearsal.as_mut() {
                    r.warm(controller, last_answer, endpoint);
                }
            };
            match self.wait.receive(&mut self.endpoint, self.expected_ns, deadline, warm)? {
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
            if !peer_alive(&self.endpoint) {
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

    /// One cycle: wait for the newest state, check it, step the controller, publish the answer
    /// and then the diagnostics.
    pub fn cycle(&mut self) -> Result<Flow, ProcessError> {
        let budgets = self.options.budgets;
        // The previous cycle's misses are charged now, before the wait for this one's state.
        self.misses.end_cycle(self.last_seq.unwrap_or(0), monotonic_ns(), self.last_paced);
        if let Some(stats) = self.stats.as_mut() {
            stats.end_cycle(self.report.received, self.misses.classes().counts(), self.report.plant_losses, 0);
        }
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
        // Nothing of a rejected state is trusted, not its seq, stamps or flags: it is answered
        // with zero torque, and neither the control law nor the loop's timing sees it.
        let same_clock = self.options.peer_clock == PeerClock::Same;
        if let Err(why) = check_state(&state, arrived, self.period, self.controller_options.max_state_age_ns, self.options.peer_clock) {
            self.report.rejected.record(why);
            self.endpoint.send(&TorqueSample::answer(&state, monotonic_ns(), TORQUE_STATUS_STATE_REJECTED, [0.0; 3]))?;
            self.report.published += 1;
            return Ok(Flow::Continue);
        }
        // Anchored on the plant's publish clock, not on our own (late) arrival, so that wake-up
        // errors do not accumulate; a plant on another clock leaves only the arrival.
        let anchor = if same_clock { state.t_pub_ns } else { arrived };
        self.expected_ns = anchor.saturating_add(self.period);
        let flow = if state.is_last() { Flow::Done } else { Flow::Continue };
        if let Some(last) = self.last_seq {
            if state.seq == 0 && last > 0 {
                // A new plant started over: so does the controller.
                self.controller.restart();
                self.before_step.clone_from(&self.controller);
                self.report.restarts += 1;
            } else if state.seq == last && !state.is_paced() && self.last_answer.is_some_and(|a| a.seq == last) {
                // A lockstep plant republished the state it still awaits: our answer was lost
                // on the way (a network between, a stall). It gets the same answer again; the
                // law steps once per state.
                let answer = self.last_answer.expect("checked");
                self.endpoint.send(&answer)?;
                self.report.published += 1;
                self.report.reanswered += 1;
                return Ok(flow);
            } else if state.seq <= last {
                self.report.rejected.out_of_order += 1;
                return Ok(Flow::Continue);
            }
        }
        self.last_seq = Some(state.seq);
        self.last_paced = state.is_paced();
        // On-CPU time around the wall-clock window: a step over budget in wall time but not on
        // the CPU was preempted or stalled, not slow. The second reading (a system call) waits
        // until the torque is out; the send's CPU time it adds is far below any budget.
        let cpu_start = thread_cpu_ns();
        let step_start = monotonic_ns();
        let input = control_input(&state);
        let answer = step(&mut self.controller, &input, self.injected, self.report.received);
        let step_ns = monotonic_ns() - step_start;
        let torque = torque_sample(&state, monotonic_ns(), &answer);
        self.endpoint.send(&torque)?;
        self.last_answer = Some(torque);
        let step_cpu_ns = thread_cpu_ns().saturating_sub(cpu_start);
        self.report.published += 1;
        // The bookkeeping of the state waits until its answer is out. Its one-way time needs
        // the plant's clock; only a paced state has a deadline to be late for.
        let one_way = arrived.saturating_sub(state.t_pub_ns);
        if same_clock {
            self.state_one_way.record(one_way);
            if let Some(stats) = self.stats.as_mut() {
                stats.latency(STATS_ONE_WAY, one_way);
            }
            if state.is_paced() && one_way > budgets.round_trip_ns / 2 {
                self.misses.record(MissKind::StateLate, 1, one_way, one_way - budgets.round_trip_ns / 2, None);
            }
        }
        if let Some(r) = self.rehearsal.as_mut() {
            r.input = input;
        }
        self.compute.record(step_ns);
        if let Some(stats) = self.stats.as_mut() {
            stats.latency(STATS_COMPUTE, step_ns);
        }
        if let Some(mut kind) = compute_miss(step_ns, step_cpu_ns, budgets.compute_ns) {
            // A virtual machine counts the time the host stole as the thread's CPU time: a step
            // over budget on the CPU is the software's own only if it is again when replayed
            // from the same state on the same input (the law is deterministic).
            if kind == MissKind::ComputeOverrun {
                let mut replay = self.before_step.clone();
                let replay_start = thread_cpu_ns();
                core::hint::black_box(step(&mut replay, &input, self.injected, self.report.received));
                if thread_cpu_ns().saturating_sub(replay_start) <= budgets.compute_ns {
                    kind = MissKind::ComputePreempted;
                }
            }
            self.misses.record(kind, 1, step_ns, step_ns - budgets.compute_ns, Some((step_ns, step_cpu_ns)));
        }
        self.before_step.clone_from(&self.controller);
        match answer {
            Answer::Torque(output) => {
                self.report.saturated += u64::from(output.saturated.contains(&true));
                self.report.rejoined += u64::from(output.rejoined);
                if output.missed > 0 {
                    let late = output.missed.saturating_mul(self.period);
                    self.misses.record(MissKind::StateMissing, output.missed, output.missed, late, None);
                }
                self.endpoint.publish_diagnostics(&diagnostics_sample(state.seq, monotonic_ns(), &output.axes))?;
                self.report.diagnostics_published += 1;
                self.ended_with_diagnostics = flow == Flow::Done;
            }
            Answer::Refused(_) | Answer::Diverged => self.report.step_refused += 1,
        }
        Ok(flow)
    }

    /// After the last state: stays until the plant has taken the diagnostics (it leaves once it
    /// has), at most one peer timeout: samples of a publisher that is gone cannot be received.
    pub fn linger(&self) {
        if !self.ended_with_diagnostics {
            return;
        }
        let until = monotonic_ns() + self.options.peer_timeout_ns;
        while self.endpoint.peer_connected() && monotonic_ns() < until && !stop_requested() {
            sleep_until(monotonic_ns() + 200_000);
        }
    }

    /// The report of the cycles that ran, however the run `ended` (`None`: as planned), and
    /// the interval log if asked for.
    pub fn finish(mut self, ended: Option<ProcessError>) -> ControllerReport {
        let first = self.first_ns.unwrap_or_else(monotonic_ns);
        let wall = monotonic_ns() - first;
        self.report.wall_time_s = seconds(wall);
        self.report.cpu_percent = cpu_percent(process_cpu_ns() - self.cpu_started, wall);
        let logged = write_hdr_log(&self.options.hdr_log, self.started_at, wall, &[&self.compute, &self.state_one_way]);
        self.report.latency = vec![self.compute.summary(), self.state_one_way.summary()];
        self.misses.end_cycle(self.last_seq.unwrap_or(0), monotonic_ns(), self.last_paced);
        if let Some(stats) = self.stats.as_mut() {
            stats.end_cycle(self.report.received, self.misses.classes().counts(), self.report.plant_losses, 0);
        }
        let journaled = match &self.options.miss_log {
            Some(path) => self.misses.write_journal(path, "controller").map_err(ProcessError::Io).err(),
            None => None,
        };
        self.report.misses = self.misses.report();
        self.report.misses_not_journaled = self.misses.journal_dropped();
        // The compute budget is the controller's own in either pacing mode.
        self.report.verdict = verdict(self.options.budgets, self.report.received, self.misses.monitor(), self.misses.classes(), &self.report.latency[0], true);
        if let Some(exit) = loop_exit(ended.or(logged.err()).or(journaled).as_ref(), self.report.stopped_by_signal) {
            (self.report.exit_cause, self.report.exit_reason) = exit;
        }
        self.report
    }
}

/// Runs the controller process until the plant's last sample. Fails only when no cycle could
/// run; after the first cycle every ending is the report's exit cause.
pub fn run_controller(
    config: &SimConfig,
    options: &LoopOptions,
    controller_options: &ControllerOptions,
) -> Result<ControllerReport, ProcessError> {
    let mut controller = ControllerLoop::new(config, options, controller_options)?;
    let ended = loop {
        match controller.cycle() {
            Ok(Flow::Continue) => {}
            Ok(Flow::Done) => {
                controller.linger();
                break None;
            }
            Err(e) => break Some(e),
        }
    };
    Ok(controller.finish(ended))
}
