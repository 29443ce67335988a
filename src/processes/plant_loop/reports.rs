//! The plant loop's take of the controller's reports: its diagnostics and its identity.

use super::{Pacing, PlantLoop};
use crate::processes::plant_recorder::PlantEvent;
use crate::processes::process_error::ProcessError;
use crate::processes::world::PlantWorld;
use crate::settings::duration_ns;
use attitude_bridge::clock::{monotonic_ns, sleep_until};
use attitude_bridge::signal::stop_requested;
use attitude_wire::header::DiagnosticsWire;
use attitude_wire::validate::{diagnostics_are_valid, identity_is_valid};

/// Once it has one, a lockstep plant looks for a (new) controller's identity every this many
/// samples, a fraction of a millisecond: a look that finds nothing is a receive of about
/// 0.1 µs, and a lockstep cycle is the plant's own work (docs/benchmarks.md).
const IDENTITY_EVERY: u64 = 64;

/// How much of what the controller reported a take receives.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Take {
    /// Between two steps: the diagnostics up to those of the last sample stepped on (the
    /// newest the controller can have sent, but for the one it may be writing now), and, in
    /// lockstep once an identity came, a new identity only every [`IDENTITY_EVERY`] samples.
    Cycle,
    /// At the end: everything that arrived.
    All,
}

impl<W: PlantWorld> PlantLoop<'_, W> {
    /// Takes the controller's diagnostics that arrived so far, and logs every sample that is
    /// final with them: at least once between two steps (lockstep before its step, real time
    /// after it), so that the samples waiting for diagnostics stay within the memory reserved
    /// for them.
    pub(super) fn take_reports(&mut self, take: Take) -> Result<(), ProcessError> {
        self.receive_reports(take)?;
        let recorder = &mut self.recorder;
        let refused = self.plant.take_reports(&self.reports, |sample| recorder.log(sample));
        self.recorder.record(PlantEvent::ReportsRefused(refused));
        self.recorder.log_error()
    }

    /// Receives the controller's diagnostics that arrived so far into `reports` (at most its
    /// capacity; the rest wait for the next cycle), as far as `take` says.
    fn receive_reports(&mut self, take: Take) -> Result<(), ProcessError> {
        let k = self.plant.index();
        let identity_due = take == Take::All || self.identity.is_none() || matches!(self.pacing, Pacing::Paced(_)) || k % IDENTITY_EVERY == 0;
        if identity_due {
            while let Some(identity) = self.endpoint.try_receive_identity()? {
                let valid = identity_is_valid(&identity);
                self.recorder.record(PlantEvent::Identity { identity, valid, seq: k });
                if valid {
                    self.identity = Some(identity);
                }
            }
        }
        // A controller reports on a sample after it answered it, so nothing newer than the
        // last sample stepped on can be here but the one it may be sending now: the next take
        // gets that.
        let newest = k.checked_sub(1).filter(|_| take == Take::Cycle);
        self.reports.clear();
        while self.reports.len() < self.reports.capacity() {
            let Some(d) = self.endpoint.try_receive_diagnostics()? else { break };
            let valid = diagnostics_are_valid(&d);
            self.recorder.record(PlantEvent::Diagnostics { valid });
            if valid {
                self.last_reported = Some(d.seq());
                self.reports.push((d.seq(), W::reported(&d)));
                if newest.is_some_and(|n| d.seq() >= n) {
                    break;
                }
            }
        }
        Ok(())
    }

    /// Keeps the services up until the controller has read the last state: until its
    /// diagnostics of that state arrived, or it left, at most one peer timeout. A controller
    /// that publishes diagnostics waits for the plant to take them before it leaves.
    pub fn linger(&mut self) -> Result<(), ProcessError> {
        let until = monotonic_ns() + duration_ns(self.settings.transport.peer_timeout);
        loop {
            self.take_reports(Take::All)?;
            let done = self.last_reported == Some(self.last_seq) || !self.endpoint.peer_connected();
            if done || monotonic_ns() >= until || stop_requested() {
                return Ok(());
            }
            sleep_until(monotonic_ns() + 200_000);
        }
    }
}
