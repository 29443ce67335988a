//! The pose fix (`docs/quadrotor.md`, "Attitude from the IMU"): position, velocity and yaw of
//! the truth, measured every `rate_hz` and published `latency` samples later, as a motion-capture
//! system or a GPS receiver gives them; and its faults, `pose_fix` `off` (no fix is measured in
//! the window) and `delay` (the fix published at k is the one measured at k − latency − value).

use attitude_controller::flight::estimator::PoseFix;
use attitude_plant::faults::{FaultTarget, FaultType, Faults, MAX_DELAY};
use serde::{Deserialize, Serialize};

/// The `[flight.pose_fix]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseFixSettings {
    /// How often a fix is measured [Hz]: the loop rate divided by a whole number (default 50).
    pub rate_hz: f64,
    /// Samples from a fix's measurement to its publication, 0 to 64 (default 0).
    pub latency: u64,
}

impl Default for PoseFixSettings {
    fn default() -> PoseFixSettings {
        PoseFixSettings { rate_hz: 50.0, latency: 0 }
    }
}

impl PoseFixSettings {
    /// Samples between two fixes at the loop rate `loop_hz`, or what is wrong.
    pub fn every(&self, loop_hz: f64) -> Result<u64, &'static str> {
        let ratio = loop_hz / self.rate_hz;
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && ratio >= 1.0) {
            return Err("rate_hz must be a finite number > 0, at most the loop rate");
        }
        if (ratio - ratio.round()).abs() > 1e-9 * ratio {
            return Err("rate_hz must divide the loop rate a whole number of times");
        }
        if self.latency > MAX_DELAY {
            return Err("latency is a whole number of samples from 0 to 64");
        }
        Ok(ratio.round() as u64)
    }
}

/// Truths kept: enough for the latency and a `delay` fault, each up to [`MAX_DELAY`].
const KEPT: usize = 2 * MAX_DELAY as usize + 1;

/// The fixes of one run: the truths of the last [`KEPT`] samples and the fix published last.
#[derive(Debug, Clone, Copy)]
pub struct FixSource {
    every: u64,
    latency: u64,
    truths: [PoseFix; KEPT],
    published: Option<PoseFix>,
}

impl FixSource {
    /// A fix measured every `every` samples and published `latency` later, from the truth of
    /// sample 0 `first`.
    pub fn new(every: u64, latency: u64, first: PoseFix) -> FixSource {
        FixSource { every: every.max(1), latency, truths: [first; KEPT], published: None }
    }

    /// The truth of sample `truth.sample`, each sample in order.
    pub fn observe(&mut self, truth: PoseFix) {
        self.truths[(truth.sample % KEPT as u64) as usize] = truth;
    }

    /// The fix published at sample `k` under `faults`: the one measured at k − latency − d
    /// (d: the `delay` covering k) if a fix was measured then and not lost, and it is newer
    /// than the last published; else the last published.
    pub fn at<C: Copy>(&self, k: u64, faults: &Faults<C>) -> Option<PoseFix> {
        let period_ns = faults.period_ns();
        let covering = |kind, at| faults.specs().find(move |s| s.target == FaultTarget::PoseFix && s.kind == kind && s.covers(at, period_ns));
        let delay = covering(FaultType::Delay, k).map_or(0, |s| s.value as u64);
        let Some(j) = k.checked_sub(self.latency + delay) else { return self.published };
        let newer = self.published.is_none_or(|p| j > p.sample);
        match j % self.every == 0 && newer && covering(FaultType::Off, j).is_none() {
            true => Some(self.truths[(j % KEPT as u64) as usize]),
            false => self.published,
        }
    }

    /// Sample `k` was published: its fix is the last published.
    pub fn published(&mut self, k: u64, faults: &Faults<impl Copy>) {
        self.published = self.at(k, faults);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use attitude_model::AttitudeState;
    use attitude_plant::faults::{FaultSpec, MAX_FAULTS};

    const PERIOD_NS: u64 = 1_000_000;

    fn truth(k: u64) -> PoseFix {
        PoseFix { sample: k, position: [k as f64, 0.0, 0.0], velocity: [0.0; 3], yaw: 0.0 }
    }

    fn schedule(specs: &[FaultSpec]) -> Faults<[f64; 4]> {
        let mut slots = [None; MAX_FAULTS];
        for (slot, spec) in slots.iter_mut().zip(specs) {
            *slot = Some(*spec);
        }
        Faults::new(slots, PERIOD_NS, AttitudeState::default())
    }

    /// The sample each of samples 0..n publishes the fix of.
    fn published(every: u64, latency: u64, faults: &Faults<[f64; 4]>, n: u64) -> Vec<Option<u64>> {
        let mut source = FixSource::new(every, latency, truth(0));
        (0..n)
            .map(|k| {
                source.observe(truth(k));
                let fix = source.at(k, faults).map(|f| f.sample);
                source.published(k, faults);
                fix
            })
            .collect()
    }

    fn fault(kind: FaultType, value: f64, start: f64, duration: f64) -> FaultSpec {
        FaultSpec { target: FaultTarget::PoseFix, kind, value, axes: [true; 3], start, duration, seed: 1, rotors: [false; 4] }
    }

    #[test]
    fn a_fix_is_measured_every_so_many_samples_and_published_latency_later() {
        let got = published(4, 2, &schedule(&[]), 12);
        let want = [None, None, Some(0), Some(0), Some(0), Some(0), Some(4), Some(4), Some(4), Some(4), Some(8), Some(8)];
        assert_eq!(got, want);
    }

    #[test]
    fn a_dropout_loses_the_fixes_measured_in_it_and_a_delay_holds_the_last_until_a_newer_comes() {
        // Fixes every 2 samples; `off` over samples 4..8 loses those of 4 and 6.
        let got = published(2, 0, &schedule(&[fault(FaultType::Off, 0.0, 0.004, 0.004)]), 11);
        assert_eq!(got, [Some(0), Some(0), Some(2), Some(2), Some(2), Some(2), Some(2), Some(2), Some(8), Some(8), Some(10)]);
        // A 3-sample delay over samples 4..8: sample k publishes the fix of k − 3 when it is
        // newer, so the fix of 2 is kept until that of 4 arrives at 7; after the window, that
        // of 8 arrives at once.
        let got = published(2, 0, &schedule(&[fault(FaultType::Delay, 3.0, 0.004, 0.004)]), 10);
        assert_eq!(got, [Some(0), Some(0), Some(2), Some(2), Some(2), Some(2), Some(2), Some(4), Some(8), Some(8)]);
    }

    #[test]
    fn the_rate_must_divide_the_loop_rate_and_the_latency_fit_the_kept_truths() {
        let fix = |rate_hz, latency| PoseFixSettings { rate_hz, latency }.every(1000.0);
        assert_eq!((fix(50.0, 0), fix(1000.0, 64)), (Ok(20), Ok(1)));
        for bad in [fix(0.0, 0), fix(f64::NAN, 0), fix(2000.0, 0), fix(300.0, 0), fix(50.0, 65)] {
            assert!(bad.is_err(), "{bad:?}");
        }
    }
}
