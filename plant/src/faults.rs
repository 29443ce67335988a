//! Faults the bench injects (docs/faults.md): what a sensor, an actuator or the link does wrong
//! during a window of control samples. Pure functions of the sample index and of values the
//! caller keeps; no allocation, no clock, and no randomness but the documented generator, so that
//! every run with the same schedule is the same run.

use attitude_model::AttitudeState;
use serde::{Deserialize, Serialize};

/// Faults one run can schedule at most.
pub const MAX_FAULTS: usize = 16;
/// Largest sensor delay [samples]: the truths the plant keeps.
pub const MAX_DELAY: u64 = 64;

/// What a fault hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultTarget {
    /// The measured angles published to the controller.
    Angle,
    /// The measured rates published to the controller.
    Rate,
    /// The torque applied to the airframe.
    Actuator,
    /// The state samples on their way to the controller.
    StateLink,
    /// The torque samples on their way to the plant.
    TorqueLink,
    /// The quadrotor's rotors named by `rotors`: the speed each is driven to.
    Rotor,
    /// The quadrotor IMU's gyro, on its x, y, z axes (named `roll`, `pitch`, `yaw`).
    Gyro,
    /// The quadrotor IMU's accelerometer, on its x, y, z axes (named `roll`, `pitch`, `yaw`).
    Accel,
    /// The quadrotor's pose fix (position, velocity, yaw at a lower rate).
    PoseFix,
}

impl FaultTarget {
    /// Every target, in the order of its wire code (docs/faults.md, "Live faults").
    pub const ALL: [FaultTarget; 9] = [
        FaultTarget::Angle,
        FaultTarget::Rate,
        FaultTarget::Actuator,
        FaultTarget::StateLink,
        FaultTarget::TorqueLink,
        FaultTarget::Rotor,
        FaultTarget::Gyro,
        FaultTarget::Accel,
        FaultTarget::PoseFix,
    ];

    /// Its wire code: its place in [`FaultTarget::ALL`].
    pub fn code(self) -> u32 {
        FaultTarget::ALL.iter().position(|t| *t == self).unwrap_or(0) as u32
    }

    /// The target of a wire code.
    pub fn from_code(code: u32) -> Option<FaultTarget> {
        FaultTarget::ALL.get(code as usize).copied()
    }
}

impl FaultType {
    /// Every type, in the order of its wire code.
    pub const ALL: [FaultType; 11] = [
        FaultType::Bias,
        FaultType::Scale,
        FaultType::Stuck,
        FaultType::Delay,
        FaultType::Noise,
        FaultType::Garbage,
        FaultType::Off,
        FaultType::Effectiveness,
        FaultType::Offset,
        FaultType::Limit,
        FaultType::Drop,
    ];

    /// Its wire code: its place in [`FaultType::ALL`].
    pub fn code(self) -> u32 {
        FaultType::ALL.iter().position(|t| *t == self).unwrap_or(0) as u32
    }

    /// The type of a wire code.
    pub fn from_code(code: u32) -> Option<FaultType> {
        FaultType::ALL.get(code as usize).copied()
    }
}

/// What the fault does; which types fit which target is checked by [`FaultSpec::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultType {
    /// Sensor: truth + `value`; actuator: torque + `value` (`offset`).
    Bias,
    /// Sensor: `value` · truth.
    Scale,
    /// Sensor: the truth of the last sample before the window, held; actuator: the torque applied
    /// in the last sample before the window, held.
    Stuck,
    /// Sensor: the truth of sample k − `value` (whole samples, at most [`MAX_DELAY`]), not before
    /// sample 0. State link: the state published at sample k carries what sample k − `value`
    /// carried (not before sample 0), under sample k's number. Torque link: the plant applies,
    /// at sample k, the torque that answered sample k − `value` (the miss policy's when that one
    /// had none, or before sample 0). Pose fix: the fix published at sample k is the one
    /// measured at k − latency − `value`.
    Delay,
    /// Sensor: truth + `value` · N(0, 1) from the seeded generator ([`normal`]).
    Noise,
    /// Sensor: NaN.
    Garbage,
    /// Sensor (either target): no state is published for the samples of the window. Rotor: the
    /// rotor is driven to 0 rad/s (it spins down through its motor lag). Pose fix: no fix is
    /// measured in the window (a dropout).
    Off,
    /// Actuator: `value` · the torque the plant would apply. Rotor: its speed · √`value`, so
    /// that its thrust and drag torque are `value` times theirs at steady state.
    Effectiveness,
    /// Actuator: the torque the plant would apply + `value` [N·m].
    Offset,
    /// Actuator: the torque the plant would apply, clamped to ±`value` [N·m]. Rotor: its speed
    /// at most `value` [rad/s].
    Limit,
    /// Link: each sample of the window is dropped with probability `value`, seeded.
    Drop,
}

/// One scheduled fault as written in the scenario (`[[faults]]`) or given to `--fault`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// What it hits.
    pub target: FaultTarget,
    /// What it does.
    #[serde(rename = "type")]
    pub kind: FaultType,
    /// Its parameter (see [`FaultType`]); 0 for the types that take none.
    #[serde(default)]
    pub value: f64,
    /// The axes it hits: roll, pitch, yaw (default all three; links and `off` hit the sample).
    #[serde(default = "all_axes", with = "axis_names")]
    pub axes: [bool; 3],
    /// Start of the window [s].
    pub start: f64,
    /// Length of the window [s].
    pub duration: f64,
    /// Seed of `noise` and `drop` (default 1).
    #[serde(default = "one")]
    pub seed: u64,
    /// The rotors a `rotor` fault hits, 1 to 4 (`rotors = [1, 3]`, `rotors=1+3`); none for the
    /// other targets.
    #[serde(default, with = "rotor_set", skip_serializing_if = "no_rotors")]
    pub rotors: [bool; 4],
}

fn no_rotors(rotors: &[bool; 4]) -> bool {
    !rotors.contains(&true)
}

/// `rotors` as a list of rotor numbers 1 to 4.
mod rotor_set {
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(rotors: &[bool; 4], serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq((1u32..=4).zip(rotors).filter(|(_, on)| **on).map(|(n, _)| n))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<[bool; 4], D::Error> {
        let numbers = Vec::<i64>::deserialize(deserializer)?;
        let mut rotors = [false; 4];
        for n in numbers {
            let i = usize::try_from(n - 1).ok().filter(|i| *i < 4).ok_or_else(|| D::Error::custom(format!("unknown rotor {n}: 1, 2, 3 or 4")))?;
            rotors[i] = true;
        }
        Ok(rotors)
    }
}

fn all_axes() -> [bool; 3] {
    [true; 3]
}

fn one() -> u64 {
    1
}

/// `axes` as a list of axis names.
mod axis_names {
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serializer};

    const NAMES: [&str; 3] = ["roll", "pitch", "yaw"];

    pub fn serialize<S: Serializer>(axes: &[bool; 3], serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(NAMES.iter().zip(axes).filter(|(_, on)| **on).map(|(n, _)| *n))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<[bool; 3], D::Error> {
        let names = Vec::<String>::deserialize(deserializer)?;
        let mut axes = [false; 3];
        for name in &names {
            let i = NAMES.iter().position(|n| n == name).ok_or_else(|| D::Error::custom(format!("unknown axis `{name}`: roll, pitch or yaw")))?;
            axes[i] = true;
        }
        Ok(axes)
    }
}

/// Why a fault cannot be scheduled: the field and what it needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultSpecError {
    /// The offending field (`type`, `value`, `start`, …).
    pub field: &'static str,
    /// What is required of it.
    pub requirement: &'static str,
}

impl FaultSpec {
    /// Checks that the type fits the target and the parameter its type.
    pub fn validate(&self) -> Result<(), FaultSpecError> {
        use FaultTarget::*;
        use FaultType::*;
        let fail = |field, requirement| Err(FaultSpecError { field, requirement });
        let fits = match self.target {
            Angle | Rate => matches!(self.kind, Bias | Scale | Stuck | Delay | Noise | Garbage | Off),
            Actuator => matches!(self.kind, Effectiveness | Stuck | Offset | Limit),
            StateLink | TorqueLink => matches!(self.kind, Drop | Delay),
            Rotor => matches!(self.kind, Effectiveness | Stuck | Off | Limit),
            Gyro | Accel => matches!(self.kind, Bias | Scale | Stuck | Delay | Noise),
            PoseFix => matches!(self.kind, Off | Delay),
        };
        if !fits {
            return fail("type", "does not fit the target: angle and rate take bias, scale, stuck, delay, noise, garbage or off; actuator effectiveness, stuck, offset or limit; state_link and torque_link drop or delay; rotor effectiveness, stuck, off or limit; gyro and accel bias, scale, stuck, delay or noise; pose_fix off or delay");
        }
        if (self.target == Rotor) == no_rotors(&self.rotors) {
            return fail("rotors", "names the rotors (1 to 4) of a rotor fault, and only of one");
        }
        if self.target == Rotor && self.kind == Effectiveness && !(0.0..=1.0).contains(&self.value) {
            return fail("value", "of a rotor's effectiveness is a fraction in [0, 1]");
        }
        if !(self.start.is_finite() && self.start >= 0.0) {
            return fail("start", "must be a finite number of seconds ≥ 0");
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return fail("duration", "must be a finite number of seconds > 0");
        }
        if !self.value.is_finite() {
            return fail("value", "must be finite");
        }
        match self.kind {
            Delay if !(self.value >= 1.0 && self.value <= MAX_DELAY as f64 && self.value.fract() == 0.0) => {
                fail("value", "of a delay is a whole number of samples from 1 to 64")
            }
            Noise if self.value < 0.0 => fail("value", "of noise is a standard deviation ≥ 0"),
            Limit if self.value < 0.0 => fail("value", "of a limit is a torque ≥ 0"),
            Drop if !(0.0..=1.0).contains(&self.value) => fail("value", "of a drop is a probability in [0, 1]"),
            Stuck | Garbage | Off if self.value != 0.0 => fail("value", "is not taken by this type (leave it out)"),
            _ if !self.axes.contains(&true) => fail("axes", "must name at least one axis"),
            _ => Ok(()),
        }
    }

    /// The window [start, start + duration) in whole nanoseconds.
    pub fn window_ns(&self) -> (u64, u64) {
        let start = (self.start * 1e9).round() as u64;
        (start, start.saturating_add((self.duration * 1e9).round() as u64))
    }

    /// Whether control sample `k` of a run with period `period_ns` is in the window:
    /// start ≤ k·T < start + duration, in integer nanoseconds.
    pub fn covers(&self, k: u64, period_ns: u64) -> bool {
        let (start, end) = self.window_ns();
        let t = k.saturating_mul(period_ns);
        start <= t && t < end
    }

    /// Whether it acts on the pose the controller gets (the IMU's faults act on the IMU).
    pub fn is_sensor(&self) -> bool {
        matches!(self.target, FaultTarget::Angle | FaultTarget::Rate)
    }
}

/// SplitMix64 of `x`: the documented generator of `noise` and `drop`.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A uniform number in (0, 1) from the generator at (`seed`, `k`, `lane`).
fn uniform(seed: u64, k: u64, lane: u64) -> f64 {
    let bits = splitmix64(seed ^ splitmix64(k.wrapping_mul(8).wrapping_add(lane)));
    ((bits >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// N(0, 1) for sample `k` and axis `axis` under `seed`: Box–Muller of two uniforms of
/// SplitMix64 (docs/faults.md).
pub fn normal(seed: u64, k: u64, axis: usize) -> f64 {
    let (u1, u2) = (uniform(seed, k, 2 * axis as u64), uniform(seed, k, 2 * axis as u64 + 1));
    (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
}

/// Whether sample `k` is dropped under `seed` with probability `p`.
pub fn dropped(seed: u64, k: u64, p: f64) -> bool {
    uniform(seed, k, 7) < p
}

/// The place of sample `k` in the rings of the last [`MAX_DELAY`] samples.
pub fn ring(k: u64) -> usize {
    (k % (MAX_DELAY + 1)) as usize
}

/// A run's fault schedule with what the faults need to remember: the truths of the last
/// [`MAX_DELAY`] samples, the values a `stuck` fault holds, the torque last applied, and the
/// fresh commands `C` of a world (the paper's torques by default; the quadrotor's rotor speeds).
#[derive(Debug, Clone, Copy)]
pub struct Faults<C: Copy = [f64; 3]> {
    specs: [Option<FaultSpec>; MAX_FAULTS],
    period_ns: u64,
    history: [AttitudeState; MAX_DELAY as usize + 1],
    /// The IMU readings of the last [`MAX_DELAY`] samples, gyro as `angle` and accelerometer as
    /// `rate`, for the IMU's delays.
    imu_history: [AttitudeState; MAX_DELAY as usize + 1],
    held: [[f64; 3]; MAX_FAULTS],
    last_applied: [f64; 3],
    /// The rotor speeds a rotor's `stuck` fault holds, and those the rotors were last driven to.
    held_rotors: [[f64; 4]; MAX_FAULTS],
    last_rotors: [f64; 4],
    /// The fresh commands of the last [`MAX_DELAY`] samples (`None`: none came), for delays.
    fresh: [Option<C>; MAX_DELAY as usize + 1],
    /// Which slots hold a fault taken live (while the run was running).
    live: [bool; MAX_FAULTS],
}

/// Why a live fault was not taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InjectError {
    /// The spec is refused.
    Invalid(FaultSpecError),
    /// [`MAX_FAULTS`] faults are scheduled already.
    Full,
}

impl<C: Copy> Faults<C> {
    /// The schedule `specs` for a run with period `period_ns` starting at `initial`.
    pub fn new(specs: [Option<FaultSpec>; MAX_FAULTS], period_ns: u64, initial: AttitudeState) -> Faults<C> {
        let mut faults = Faults {
            specs,
            period_ns,
            history: [initial; MAX_DELAY as usize + 1],
            imu_history: [AttitudeState::default(); MAX_DELAY as usize + 1],
            held: [[0.0; 3]; MAX_FAULTS],
            last_applied: [0.0; 3],
            held_rotors: [[0.0; 4]; MAX_FAULTS],
            last_rotors: [0.0; 4],
            fresh: [None; MAX_DELAY as usize + 1],
            live: [false; MAX_FAULTS],
        };
        // A window from sample 0 holds the initial state (or no torque).
        faults.capture(0, &initial);
        faults
    }

    /// The scheduled faults, in order.
    pub fn specs(&self) -> impl Iterator<Item = &FaultSpec> {
        self.specs.iter().flatten()
    }

    /// The period the windows are counted in [ns].
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The slots: every scheduled fault at its place.
    pub fn slots(&self) -> &[Option<FaultSpec>; MAX_FAULTS] {
        &self.specs
    }

    /// Takes `spec` while the run is at sample `k` (not yet applied): a window that starts
    /// before k starts at k. Returns the first sample it covers.
    pub fn add_live(&mut self, mut spec: FaultSpec, k: u64) -> Result<u64, InjectError> {
        spec.validate().map_err(InjectError::Invalid)?;
        let slot = self.specs.iter().position(Option::is_none).ok_or(InjectError::Full)?;
        let now_ns = k.saturating_mul(self.period_ns);
        let (start, _) = spec.window_ns();
        let first = if start <= now_ns { k } else { start.div_ceil(self.period_ns.max(1)) };
        if start < now_ns {
            spec.start = now_ns as f64 * 1e-9;
        }
        self.specs[slot] = Some(spec);
        self.live[slot] = true;
        let before = self.history[ring(k.saturating_sub(1))];
        self.capture(k, &before);
        Ok(first)
    }

    /// Ends every fault taken live at sample `k`: it covers no sample from k on (one that had
    /// not begun is removed, and its slot freed).
    pub fn end_live(&mut self, k: u64) {
        let now_ns = k.saturating_mul(self.period_ns);
        for (slot, live) in self.specs.iter_mut().zip(self.live.iter_mut()) {
            let Some(spec) = slot.as_mut().filter(|_| *live) else { continue };
            let (start, end) = spec.window_ns();
            if start >= now_ns {
                *slot = None;
                *live = false;
            } else if end > now_ns {
                spec.duration = (now_ns - start) as f64 * 1e-9;
            }
        }
    }

    /// What the controller measures at sample `k` whose truth is `truth`: the sensor faults in
    /// schedule order, each on the value the previous left (`stuck` and `delay` replace it with
    /// an earlier truth).
    pub fn measure(&self, k: u64, truth: &AttitudeState) -> AttitudeState {
        self.measured(k, truth, [FaultTarget::Angle, FaultTarget::Rate], &self.history)
    }

    /// What the quadrotor's IMU reads at sample `k` when it would read `reading` (gyro as
    /// `angle`, accelerometer as `rate`): the `gyro` and `accel` faults, as [`Faults::measure`]
    /// applies the pose's.
    pub fn measure_imu(&self, k: u64, reading: &AttitudeState) -> AttitudeState {
        self.measured(k, reading, [FaultTarget::Gyro, FaultTarget::Accel], &self.imu_history)
    }

    /// `truth` through the faults on `targets` (the first acting on `angle`, the second on
    /// `rate`), delays reading `history`.
    fn measured(&self, k: u64, truth: &AttitudeState, targets: [FaultTarget; 2], history: &[AttitudeState; MAX_DELAY as usize + 1]) -> AttitudeState {
        let mut measured = *truth;
        for (i, spec) in self.specs.iter().enumerate() {
            let Some(spec) = spec.filter(|s| targets.contains(&s.target) && s.covers(k, self.period_ns)) else { continue };
            let rate = spec.target == targets[1];
            for axis in (0..3).filter(|&a| spec.axes[a]) {
                let value = if rate { &mut measured.rate[axis] } else { &mut measured.angle[axis] };
                *value = match spec.kind {
                    FaultType::Bias => *value + spec.value,
                    FaultType::Scale => spec.value * *value,
                    FaultType::Stuck => self.held[i][axis],
                    FaultType::Delay => {
                        let past = &history[ring(k.saturating_sub(spec.value as u64))];
                        if rate {
                            past.rate[axis]
                        } else {
                            past.angle[axis]
                        }
                    }
                    FaultType::Noise => *value + spec.value * normal(spec.seed, k, axis),
                    FaultType::Garbage => f64::NAN,
                    _ => *value,
                };
            }
        }
        measured
    }

    /// Whether no state is published at sample `k` (`off`, or a `state_link` drop).
    pub fn withholds_state(&self, k: u64) -> bool {
        self.specs().any(|s| {
            s.covers(k, self.period_ns)
                && ((s.is_sensor() && s.kind == FaultType::Off)
                    || (s.target == FaultTarget::StateLink && s.kind == FaultType::Drop && dropped(s.seed, k, s.value)))
        })
    }

    /// The delay d of a `state_link` delay covering sample `k`: its state carries what sample
    /// k − d carried (the first such fault in schedule order).
    pub fn state_delay(&self, k: u64) -> Option<u64> {
        self.specs().find(|s| s.target == FaultTarget::StateLink && s.kind == FaultType::Delay && s.covers(k, self.period_ns)).map(|s| s.value as u64)
    }

    /// Whether the torque answering sample `k` is lost on its way (`torque_link` drop).
    pub fn drops_torque(&self, k: u64) -> bool {
        self.specs()
            .any(|s| s.target == FaultTarget::TorqueLink && s.kind == FaultType::Drop && s.covers(k, self.period_ns) && dropped(s.seed, k, s.value))
    }

    /// The fresh command the plant gets at sample `k` when `fresh` answered it: the answer of
    /// sample k − d under a `torque_link` delay of d, else `fresh`. Call once per sample, in
    /// order (it keeps the answers for later samples).
    pub fn deliver(&mut self, k: u64, fresh: Option<C>) -> Option<C> {
        self.fresh[ring(k)] = fresh;
        let delay = self.specs().find(|s| s.target == FaultTarget::TorqueLink && s.kind == FaultType::Delay && s.covers(k, self.period_ns));
        match delay {
            Some(spec) => k.checked_sub(spec.value as u64).and_then(|past| self.fresh[ring(past)]),
            None => fresh,
        }
    }

    /// The torque the airframe gets at sample `k` when the plant applies `torque`.
    pub fn actuate(&self, k: u64, torque: &[f64; 3]) -> [f64; 3] {
        let mut applied = *torque;
        for (i, spec) in self.specs.iter().enumerate() {
            let Some(spec) = spec.filter(|s| s.target == FaultTarget::Actuator && s.covers(k, self.period_ns)) else { continue };
            for axis in (0..3).filter(|&a| spec.axes[a]) {
                applied[axis] = match spec.kind {
                    FaultType::Effectiveness => spec.value * applied[axis],
                    FaultType::Stuck => self.held[i][axis],
                    FaultType::Offset => applied[axis] + spec.value,
                    FaultType::Limit => applied[axis].clamp(-spec.value, spec.value),
                    _ => applied[axis],
                };
            }
        }
        applied
    }

    /// Sample `k` was applied with `airframe_torque`: what an actuator's `stuck` fault starting
    /// at k + 1 holds. Call before [`Faults::advance`] of the same sample.
    pub fn applied(&mut self, airframe_torque: &[f64; 3]) {
        self.last_applied = *airframe_torque;
    }

    /// The speeds the quadrotor's rotors are driven to at sample `k` when the plant drives them
    /// to `speeds` (its command after its clip) [rad/s]: the rotor faults in schedule order.
    pub fn drive_rotors(&self, k: u64, speeds: &[f64; 4]) -> [f64; 4] {
        let mut driven = *speeds;
        for (i, spec) in self.specs.iter().enumerate() {
            let Some(spec) = spec.filter(|s| s.target == FaultTarget::Rotor && s.covers(k, self.period_ns)) else { continue };
            for rotor in (0..4).filter(|&r| spec.rotors[r]) {
                driven[rotor] = match spec.kind {
                    FaultType::Effectiveness => spec.value.sqrt() * driven[rotor],
                    FaultType::Stuck => self.held_rotors[i][rotor],
                    FaultType::Off => 0.0,
                    FaultType::Limit => driven[rotor].min(spec.value),
                    _ => driven[rotor],
                };
            }
        }
        driven
    }

    /// The schedule of a quadrotor whose rotors start at `speeds` [rad/s]: what a rotor's
    /// `stuck` fault from sample 0 holds.
    pub fn with_rotors(mut self, speeds: &[f64; 4]) -> Faults<C> {
        self.last_rotors = *speeds;
        let initial = self.history[ring(0)];
        self.capture(0, &initial);
        self
    }

    /// The schedule of a quadrotor whose IMU first reads `reading` (gyro as `angle`,
    /// accelerometer as `rate`): what an IMU's `stuck` fault from sample 0 holds.
    pub fn with_imu(mut self, reading: &AttitudeState) -> Faults<C> {
        self.imu_history = [*reading; MAX_DELAY as usize + 1];
        let initial = self.history[ring(0)];
        self.capture(0, &initial);
        self
    }

    /// The IMU reads `next` at sample k + 1 (before its faults): kept for the IMU's delays and
    /// `stuck` faults. Call with [`Faults::advance`] of sample `k`, after it.
    pub fn advance_imu(&mut self, k: u64, next: &AttitudeState) {
        self.imu_history[ring(k + 1)] = *next;
    }

    /// Sample `k`'s rotors were driven to `driven`: what a rotor's `stuck` fault starting at
    /// k + 1 holds. Call before [`Faults::advance`] of the same sample.
    pub fn rotors_driven(&mut self, driven: &[f64; 4]) {
        self.last_rotors = *driven;
    }

    /// After sample `k` was applied and the plant advanced to `next` (the truth of sample
    /// k + 1): keeps the truth for delays and what the `stuck` faults starting at k + 1 hold.
    pub fn advance(&mut self, k: u64, next: &AttitudeState) {
        let next_k = k + 1;
        self.history[ring(next_k)] = *next;
        let truth = self.history[ring(k)];
        self.capture(next_k, &truth);
    }

    /// For every `stuck` fault whose window begins at sample `k`: holds `before` (the truth of
    /// the sample before, or the initial state at k = 0), the IMU's reading of that sample, or
    /// the torque last applied.
    fn capture(&mut self, k: u64, before: &AttitudeState) {
        let imu = self.imu_history[ring(k.saturating_sub(1))];
        for (i, spec) in self.specs.iter().enumerate() {
            let Some(spec) = spec.filter(|s| s.kind == FaultType::Stuck) else { continue };
            let begins = spec.covers(k, self.period_ns) && (k == 0 || !spec.covers(k - 1, self.period_ns));
            if begins {
                self.held[i] = match spec.target {
                    FaultTarget::Angle => before.angle,
                    FaultTarget::Rate => before.rate,
                    FaultTarget::Gyro => imu.angle,
                    FaultTarget::Accel => imu.rate,
                    _ => self.last_applied,
                };
                self.held_rotors[i] = self.last_rotors;
            }
        }
    }
}
