//! The plant and controller processes: thin loops that move samples between the iceoryx2
//! services and the pure halves of the closed loop ([`attitude_closed_loop`]), measure every
//! cycle against its budget, and report. One job per module.

mod controller_loop;
mod controller_recorder;
mod fault_desk;
mod liveness;
mod loop_start;
mod misses;
mod outages;
mod plant_loop;
mod plant_recorder;
mod process_error;
mod record_tap;
mod report;
mod sample_log;
mod stats_tap;
mod world;

pub use controller_loop::{run_controller, ControllerLoop};
pub use controller_recorder::{ControllerEvent, SentKind, StateFate, StepTiming};
pub use loop_start::LoopTape;
pub use misses::{JOURNAL_CAPACITY, JOURNAL_HEADER};
pub use outages::MAX_LISTED_OUTAGES;
pub use plant_loop::{run_plant, PlantLoop};
pub use plant_recorder::{PlantEvent, ANSWER_WINDOW};
pub use process_error::ProcessError;
pub use record_tap::{ControllerTape, PlantTape};
pub use report::{verdict, ControllerReport, Outage, PlantReport, PlantTransportReport, RecordingReport, RoundTripBreakdown, Verdict};
pub use sample_log::{SampleLog, MAX_KEPT_SAMPLES};
pub use world::{
    CommandOf, ControllerTaping, DiagnosticsOf, PlantTaping, PlantWorld, ProcessControl, ProcessRun, RecordedControl, RecordedWorld, SampleSink,
    StateOf, StepFacts,
};

use attitude_bridge::clock::{SpinCalibration, NANOS_PER_SEC};
use attitude_bridge::deadline::MissReport;
use attitude_bridge::latency::{write_interval_log, LatencyHistogram, LatencySummary};
use attitude_bridge::rt::{self, RtReport, RtRequest};
use std::io;
use std::path::PathBuf;
use std::time::SystemTime;

/// The files a process writes besides its JSON report (not options of the run: each process
/// of a run writes its own).
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    /// Write the latency histograms as an HdrHistogram interval log here.
    pub hdr_log: Option<PathBuf>,
    /// Write every miss with its class and evidence as CSV here.
    pub miss_log: Option<PathBuf>,
    /// The plant's time series as CSV: streamed in lockstep mode, kept in memory reserved
    /// before the loop and written after it in real-time mode.
    pub csv: Option<PathBuf>,
    /// Record the run to this MCAP file (`docs/recording.md`).
    pub record: Option<crate::recording::RecordTarget>,
}

/// What a loop's recorder kept of its run once the last cycle ended: one shape for both loops.
struct Recorded<C, T> {
    /// The loop's counters.
    counts: C,
    /// The latency summaries, the headline one first.
    latency: Vec<LatencySummary>,
    /// The misses by kind and class.
    misses: MissReport,
    /// Misses counted but left out of the miss journal.
    misses_not_journaled: u64,
    /// The cycles judged against their budgets.
    verdict: Verdict,
    /// An output that could not be written.
    failed: Option<ProcessError>,
    /// The recording, to be ended once the report has its exit reason.
    tape: Option<T>,
    /// CLOCK_MONOTONIC of the loop's first sample [ns] (published or received), where the
    /// outages' wall clock starts.
    first_ns: u64,
}

/// What a loop does after one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Run another cycle.
    Continue,
    /// The run is complete.
    Done,
}

fn seconds(ns: u64) -> f64 {
    ns as f64 / NANOS_PER_SEC as f64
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

/// After a calibration that found sleeping too late for the period, leaves SCHED_FIFO (the loop
/// will spin whole periods) and says so once on stderr.
fn spin_whole_periods_if_needed(calibration: Option<&SpinCalibration>, realtime: &mut RtReport, who: &str) {
    let Some(c) = calibration.filter(|c| c.whole_periods) else { return };
    let why = format!("left: the {who} spins whole periods, its sleeps wake {:.1} µs late at p50", c.p50_ns as f64 / 1000.0);
    if realtime.leave_fifo(&why) {
        eprintln!("warning: {why}, more than a quarter period; SCHED_FIFO would hold the CPU against every other thread");
    }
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
