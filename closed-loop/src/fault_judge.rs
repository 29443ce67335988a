//! The plant's judgement of each scheduled fault, from its own truth: how the tracking error
//! and the angle fared during the fault's window and after it, how often the error left the
//! barrier, and how long after the window it was back for good (docs/faults.md, "Judged per
//! fault"). Accumulated sample by sample in room of fixed size.

use attitude_plant::faults::{FaultSpec, MAX_FAULTS};
use serde::{Deserialize, Serialize};

/// The tracking of one stretch of samples, per axis roll, pitch, yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Stretch {
    /// Samples in it.
    pub samples: u64,
    /// √(mean λ1²) [rad] (`null` without samples).
    pub rmse_lambda1: [Option<f64>; 3],
    /// max |λ1| [rad].
    pub max_abs_lambda1: [f64; 3],
    /// max |x1| [rad], against the angle limit.
    pub max_abs_angle: [f64; 3],
    /// Times |λ1| went from inside the barrier to on or outside it.
    pub barrier_crossings: [u64; 3],
    /// Samples at which the plant applied the miss policy's torque (no fresh torque: missing,
    /// late, rejected, withheld or dropped).
    pub torques_replaced: u64,
    /// Samples whose answer was refused: by the plant's checks of the wire or its torque limit,
    /// or by the controller (status 1: a state it refused).
    pub answers_rejected: u64,
}

/// What the plant judged of one scheduled fault.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultJudgement {
    /// The fault as scheduled.
    pub fault: FaultSpec,
    /// During its window.
    pub during: Stretch,
    /// From the end of its window to the end of the run.
    pub after: Stretch,
    /// Per axis, the time from the window's end until |λ1| < j9 for good [s]: 0 if it never
    /// left the barrier after the window, `null` if it was still outside at the run's end (or
    /// the run ended before the window did).
    pub back_within_barrier_s: [Option<f64>; 3],
    /// Whether the run diverged during the window.
    pub diverged_in_window: bool,
    /// Whether the miss policy `abort` ended the run during the window.
    pub aborted_in_window: bool,
}

/// What became of one sample's torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SampleTorque {
    /// The miss policy's torque was applied.
    pub replaced: bool,
    /// The answer was refused (by the plant or by the controller).
    pub rejected: bool,
}

#[derive(Debug, Clone, Copy, Default)]
struct StretchAcc {
    samples: u64,
    sum_sq: [f64; 3],
    max_lambda1: [f64; 3],
    max_angle: [f64; 3],
    crossings: [u64; 3],
    replaced: u64,
    rejected: u64,
}

impl StretchAcc {
    fn add(&mut self, lambda1: &[f64; 3], angle: &[f64; 3], crossed: &[bool; 3], torque: SampleTorque) {
        self.samples += 1;
        for i in 0..3 {
            self.sum_sq[i] += lambda1[i] * lambda1[i];
            self.max_lambda1[i] = self.max_lambda1[i].max(lambda1[i].abs());
            self.max_angle[i] = self.max_angle[i].max(angle[i].abs());
            self.crossings[i] += u64::from(crossed[i]);
        }
        self.replaced += u64::from(torque.replaced);
        self.rejected += u64::from(torque.rejected);
    }

    fn finish(&self) -> Stretch {
        Stretch {
            samples: self.samples,
            rmse_lambda1: self.sum_sq.map(|s| (self.samples > 0).then(|| (s / self.samples as f64).sqrt())),
            max_abs_lambda1: self.max_lambda1,
            max_abs_angle: self.max_angle,
            barrier_crossings: self.crossings,
            torques_replaced: self.replaced,
            answers_rejected: self.rejected,
        }
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct FaultAcc {
    during: StretchAcc,
    after: StretchAcc,
    /// The last sample after the window at which |λ1| ≥ j9, per axis.
    last_outside_after: [Option<u64>; 3],
    /// Whether the last sample after the window was outside, per axis.
    outside_at_end: [bool; 3],
    diverged: bool,
    aborted: bool,
}

/// The judgement of every scheduled fault, fed one sample at a time with the schedule's slots
/// (which live faults change: a slot is freed only for a fault that covered no sample, so a
/// slot's judgement never mixes two faults).
#[derive(Debug, Clone, Copy)]
pub struct FaultJudge {
    acc: [FaultAcc; MAX_FAULTS],
    period_ns: u64,
    barrier: [f64; 3],
    /// Whether |λ1| was on or outside the barrier at the previous sample, per axis.
    outside: [bool; 3],
}

impl FaultJudge {
    /// A judge for a run at `period_ns` with barriers `barrier` [rad].
    pub fn new(period_ns: u64, barrier: [f64; 3]) -> FaultJudge {
        FaultJudge { acc: [FaultAcc::default(); MAX_FAULTS], period_ns, barrier, outside: [false; 3] }
    }

    /// Adds sample `k` under the schedule `specs`: its tracking error and angle per axis, and
    /// what became of its torque.
    pub fn add(&mut self, specs: &[Option<FaultSpec>; MAX_FAULTS], k: u64, lambda1: &[f64; 3], angle: &[f64; 3], torque: SampleTorque) {
        // NaN counts as outside, as in the run's own barrier check.
        let outside: [bool; 3] = core::array::from_fn(|i| lambda1[i].abs() >= self.barrier[i] || lambda1[i].is_nan());
        let crossed: [bool; 3] = core::array::from_fn(|i| outside[i] && !self.outside[i]);
        self.outside = outside;
        let t = k.saturating_mul(self.period_ns);
        for (spec, acc) in specs.iter().zip(self.acc.iter_mut()) {
            let Some(spec) = spec else { continue };
            let (start, end) = spec.window_ns();
            if start <= t && t < end {
                acc.during.add(lambda1, angle, &crossed, torque);
            } else if t >= end {
                acc.after.add(lambda1, angle, &crossed, torque);
                for (last, &out) in acc.last_outside_after.iter_mut().zip(&outside) {
                    if out {
                        *last = Some(k);
                    }
                }
                acc.outside_at_end = outside;
            }
        }
    }

    /// The run ended at sample `k` under the schedule `specs`: diverged, or aborted by the miss
    /// policy.
    pub fn ended_at(&mut self, specs: &[Option<FaultSpec>; MAX_FAULTS], k: u64, aborted: bool) {
        let t = k.saturating_mul(self.period_ns);
        for (spec, acc) in specs.iter().zip(self.acc.iter_mut()) {
            let Some(spec) = spec else { continue };
            let (start, end) = spec.window_ns();
            if start <= t && t < end {
                if aborted {
                    acc.aborted = true;
                } else {
                    acc.diverged = true;
                }
            }
        }
    }

    /// The judgement of every fault of the schedule `specs`, in schedule order.
    pub fn finish(&self, specs: &[Option<FaultSpec>; MAX_FAULTS]) -> Vec<FaultJudgement> {
        specs
            .iter()
            .zip(self.acc.iter())
            .filter_map(|(spec, acc)| {
                let spec = (*spec)?;
                let (_, end) = spec.window_ns();
                let back = core::array::from_fn(|i| {
                    if acc.after.samples == 0 || acc.outside_at_end[i] {
                        return None;
                    }
                    Some(acc.last_outside_after[i].map_or(0.0, |k| ((k + 1).saturating_mul(self.period_ns).saturating_sub(end)) as f64 * 1e-9))
                });
                Some(FaultJudgement {
                    fault: spec,
                    during: acc.during.finish(),
                    after: acc.after.finish(),
                    back_within_barrier_s: back,
                    diverged_in_window: acc.diverged,
                    aborted_in_window: acc.aborted,
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> FaultSpec {
        crate::sim_config::parse_fault("target=rate,type=bias,value=1,start=0.002,duration=0.002").unwrap()
    }

    #[test]
    fn a_window_is_judged_during_and_after_with_its_recovery() {
        let mut specs = [None; MAX_FAULTS];
        specs[0] = Some(spec());
        let mut judge = FaultJudge::new(1_000_000, [0.1; 3]);
        // λ1 on roll: inside, inside, outside (in the window), inside (in it), outside, outside,
        // inside, inside (after it: back for good after sample 5).
        for (k, l) in [0.0, 0.05, 0.2, 0.05, 0.3, 0.15, 0.0, 0.01].into_iter().enumerate() {
            // Sample 3's answer was refused (so replaced); sample 6's missing (replaced only).
            let torque = SampleTorque { replaced: k == 3 || k == 6, rejected: k == 3 };
            judge.add(&specs, k as u64, &[l, 0.0, 0.0], &[l, 0.0, 0.0], torque);
        }
        let j = &judge.finish(&specs)[0];
        assert_eq!((j.during.samples, j.after.samples), (2, 4));
        assert_eq!(j.during.max_abs_lambda1[0], 0.2);
        assert_eq!(j.during.barrier_crossings, [1, 0, 0]);
        assert_eq!((j.during.torques_replaced, j.during.answers_rejected), (1, 1));
        assert_eq!((j.after.torques_replaced, j.after.answers_rejected), (1, 0));
        assert_eq!(j.after.barrier_crossings[0], 1, "out again at sample 4");
        assert_eq!(j.after.max_abs_lambda1[0], 0.3);
        // The window ends at 4 ms; the last sample outside after it is 5 (5 ms): back at 6 ms.
        let back = j.back_within_barrier_s[0].unwrap();
        assert!((back - 0.002).abs() < 1e-12, "{back}");
        assert_eq!(j.back_within_barrier_s[1], Some(0.0));
        assert_eq!(j.during.rmse_lambda1[0], Some(((0.2f64 * 0.2 + 0.05 * 0.05) / 2.0).sqrt()));
        // Still outside at the run's end: never back.
        judge.add(&specs, 8, &[0.5, 0.0, 0.0], &[0.0; 3], SampleTorque::default());
        assert_eq!(judge.finish(&specs)[0].back_within_barrier_s[0], None);
        judge.ended_at(&specs, 3, true);
        assert!(judge.finish(&specs)[0].aborted_in_window);
    }
}
