//! What both loops set up before they wait for their peer, in one order: the recording (its
//! threads keep the normal scheduling), the live statistics, the real-time settings, and the
//! spin margin measured under them.

use super::process_error::ProcessError;
use super::stats_tap::StatsTap;
use super::{enter_realtime, spin_whole_periods_if_needed, Outputs};
use crate::recording::{RecordTarget, SnapshotFeed};
use crate::settings::Settings;
use attitude_bridge::attribution::JournalEntry;
use attitude_bridge::clock::{calibrate_spin_margin, SpinCalibration};
use attitude_bridge::rt::RtReport;
use attitude_bridge::transport::Role;
use attitude_wire::statistics::StatsSample;
use std::io;

/// A loop's recording of its run.
pub trait LoopTape: Sized {
    /// Starts recording to `target` (before the loop takes its real-time settings).
    fn start(target: &RecordTarget, settings: &Settings) -> io::Result<Self>;
    /// The feed of the statistics thread's snapshots into the recording.
    fn snapshot_feed(&mut self) -> Option<SnapshotFeed>;
    /// Keeps the miss journal for the end of the recording.
    fn journal(&mut self, journal: &[JournalEntry]);
}

/// The spin margin a loop runs with: the one given, or, when it needs one and none was given,
/// one measured at start-up.
pub(super) struct Margin {
    /// The margin given in the settings [ns].
    pub given_ns: Option<u64>,
    /// Whether the loop spins before its wake-ups (and so needs a margin).
    pub needed: bool,
}

/// What a loop started with.
pub(super) struct LoopStart<T> {
    /// The recording, when asked for.
    pub tape: Option<T>,
    /// The live statistics, when their service could be opened.
    pub stats: Option<StatsTap>,
    /// The real-time settings in force on the loop's thread.
    pub realtime: RtReport,
    /// The spin margin in force [ns]: given, measured, or 0.
    pub margin_ns: u64,
    /// The start-up measurement the margin was chosen from, when none was given.
    pub calibration: Option<SpinCalibration>,
}

/// Starts the loop of `role`: its recording, its live statistics from `template`, its
/// real-time settings and its spin margin, measured under them on this thread.
pub(super) fn start_loop<T: LoopTape>(
    settings: &Settings,
    outputs: &Outputs,
    role: Role,
    template: StatsSample,
    margin: Margin,
) -> Result<LoopStart<T>, ProcessError> {
    let mut tape = match &outputs.record {
        Some(target) => Some(T::start(target, settings).map_err(ProcessError::Io)?),
        None => None,
    };
    let mut stats = StatsTap::start(settings.domain(), settings.prefix(), template, tape.as_mut().and_then(T::snapshot_feed));
    let mut realtime = enter_realtime(&settings.rt_request(role));
    let calibration = (margin.needed && margin.given_ns.is_none()).then(|| calibrate_spin_margin(settings.period_ns()));
    spin_whole_periods_if_needed(calibration.as_ref(), &mut realtime, role.name());
    if let Some(stats) = stats.as_mut() {
        stats.settings(&realtime);
    }
    let margin_ns = margin.given_ns.or(calibration.map(|c| c.margin_ns)).unwrap_or(0);
    Ok(LoopStart { tape, stats, realtime, margin_ns, calibration })
}
