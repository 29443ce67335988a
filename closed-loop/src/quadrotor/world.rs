//! The quadrotor as a [`World`]: its truth stepped under the held rotor-speed command and the
//! scenario's wrench, measured as pose (and IMU) through the sensor faults, and judged by
//! [`Judge`] and, per fault, by the fault judge.

use super::faults::{check_fault, FlightFaultJudgement};
use super::fix::FixSource;
use super::judge::Judge;
use super::maneuver::Reference6;
use super::{FlightDiagnostics, QuadrotorRun, QuadrotorRunError, QuadrotorSummary};
use crate::fault_judge::{FaultJudge, SampleTorque};
use crate::world::{FaultedWorld, Logged, LoopEnd, Timing, World};
use crate::DIVERGENCE_LIMIT;
use attitude_controller::flight::estimator::{AttitudeSource, PoseFix};
use attitude_controller::flight::stack::FLIGHT_REFERENCE;
use attitude_model::{AttitudeState, Reference};
use attitude_plant::faults::{FaultSpec, FaultTarget, Faults, InjectError, MAX_FAULTS};
use attitude_plant::quadrotor::{euler_of_quaternion, quaternion_of_euler, ImuSample, Quadrotor, QuadrotorConfigError, POS, QUAT, RATE, ROTOR, VEL};
use attitude_wire::validate::TorqueRejection;

/// What the quadrotor publishes at a sample: the measured pose, the IMU and the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadMeasurement {
    /// Sample index k.
    pub k: u64,
    /// Sample time t_k [s].
    pub t: f64,
    /// Position ξ [m], world frame, z up.
    pub position: [f64; 3],
    /// Velocity v [m/s], world frame.
    pub velocity: [f64; 3],
    /// Attitude quaternion (w, x, y, z), body to world.
    pub quaternion: [f64; 4],
    /// Roll, pitch, yaw of the quaternion (ZYX) [rad].
    pub euler: [f64; 3],
    /// Body rates (p, q, r) [rad/s].
    pub rates: [f64; 3],
    /// The IMU sample k, with the IMU on.
    pub imu: Option<ImuSample>,
    /// The latest pose fix published, once one was.
    pub fix: Option<PoseFix>,
    /// What the scenario asks at t_k.
    pub reference: Reference6,
    /// The rotor-speed command held over the period that ended at this sample [rad/s].
    pub applied: Option<[f64; 4]>,
}

/// What the judge logs of one sample: the truth, the reference, the command and, once they
/// came, the controller's diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadSample {
    /// Sample index k.
    pub k: u64,
    /// Sample time t_k [s].
    pub t: f64,
    /// True position [m].
    pub position: [f64; 3],
    /// True velocity [m/s].
    pub velocity: [f64; 3],
    /// True roll, pitch, yaw [rad].
    pub euler: [f64; 3],
    /// True body rates [rad/s].
    pub rates: [f64; 3],
    /// True rotor speeds [rad/s].
    pub rotors: [f64; 4],
    /// The scenario's reference at t_k.
    pub reference: Reference6,
    /// ψ1 per axis of the judge's reference model, in `attitude` only [rad].
    pub psi: Option<[f64; 3]>,
    /// The rotor-speed command applied from this sample on, before the plant's clip [rad/s].
    pub command: [f64; 4],
    /// What the controller reported of this sample.
    pub reported: Option<FlightDiagnostics>,
}

impl Logged for QuadSample {
    type Diagnostics = FlightDiagnostics;

    fn k(&self) -> u64 {
        self.k
    }

    fn is_reported(&self) -> bool {
        self.reported.is_some()
    }

    fn attach(&mut self, diagnostics: FlightDiagnostics) {
        self.reported = Some(diagnostics);
    }
}

/// The quadrotor flying one scenario, with its judge.
#[derive(Debug, Clone)]
pub struct QuadrotorWorld {
    run: QuadrotorRun,
    quad: Quadrotor,
    origin: [f64; 3],
    timing: Timing,
    imu: Option<ImuSample>,
    /// Roll, pitch, yaw of the truth now: measured, logged and disturbed by alike.
    euler: [f64; 3],
    /// The inner loop's reference model and the set-points that drive it, in `attitude`.
    reference: Option<(Reference, [f64; 3])>,
    hover: [f64; 4],
    judge: Judge,
    /// The schedule's faults on the pose's sensors, the IMU, the rotors, the fix and the links.
    faults: Faults<[f64; 4]>,
    fault_judge: FaultJudge,
    fix: FixSource,
}

impl QuadrotorWorld {
    /// What the run was configured with.
    pub fn run(&self) -> &QuadrotorRun {
        &self.run
    }

    /// The truth's roll, pitch, yaw now [rad].
    pub fn attitude(&self) -> [f64; 3] {
        self.euler
    }

    /// The body torque [N·m] the rotor speeds `command` give at steady state, clipped as the
    /// plant clips them (§3).
    pub fn torque_of(&self, command: &[f64; 4]) -> [f64; 3] {
        let a = self.quad.airframe();
        let w = self.quad.clip(command);
        let wrench = a.rotors.wrench(a.k, a.b, &w.map(|v| v * v));
        [wrench[1], wrench[2], wrench[3]]
    }
}

/// An IMU sample as the IMU's faults take it: the gyro as `angle`, the accelerometer as `rate`.
fn reading_of(s: &ImuSample) -> AttitudeState {
    AttitudeState { angle: s.gyro, rate: s.accel }
}

/// The truth's attitude as the sensor faults take it: roll, pitch, yaw and the body rates.
fn attitude_of(euler: &[f64; 3], quad: &Quadrotor) -> AttitudeState {
    AttitudeState { angle: *euler, rate: part(quad.state(), RATE) }
}

/// The truth of sample `k` as a pose fix measures it: position, velocity, yaw.
fn truth_fix(k: u64, quad: &Quadrotor, euler: &[f64; 3]) -> PoseFix {
    PoseFix { sample: k, position: part(quad.state(), POS), velocity: part(quad.state(), VEL), yaw: euler[2] }
}

fn euler_of(quad: &Quadrotor) -> [f64; 3] {
    euler_of_quaternion(&part(quad.state(), QUAT))
}

fn part<const N: usize>(x: &[f64], at: usize) -> [f64; N] {
    core::array::from_fn(|i| x[at + i])
}

impl World for QuadrotorWorld {
    type Config = QuadrotorRun;
    type Error = QuadrotorRunError;
    type State = [f64; attitude_plant::quadrotor::STATE_LEN];
    type Measurement = QuadMeasurement;
    type Command = [f64; 4];
    type Refusal = TorqueRejection;
    type Diagnostics = FlightDiagnostics;
    type Sample = QuadSample;
    type Summary = QuadrotorSummary;

    fn new(run: &QuadrotorRun) -> Result<QuadrotorWorld, QuadrotorRunError> {
        if !(run.duration.is_finite() && run.duration > 0.0) {
            return Err(QuadrotorRunError::Airframe(QuadrotorConfigError { field: "duration", requirement: "must be a finite number > 0" }));
        }
        let mut quad = Quadrotor::new(&run.airframe, run.rate_hz).map_err(QuadrotorRunError::Airframe)?;
        let every = run.pose_fix.every(run.rate_hz).map_err(QuadrotorRunError::PoseFix)?;
        if run.attitude_source == AttitudeSource::Imu && !run.airframe.imu {
            return Err(QuadrotorRunError::NoImu);
        }
        let imu = quad.draw_imu();
        let dt = run.dt();
        let timing =
            Timing { dt, period_ns: (dt * 1e9).round() as u64, intervals: run.intervals(), on_miss: run.on_miss, miss_limit: run.miss_limit };
        let reference = run.maneuver.reference(0.0, &run.airframe.position).attitude.map(|set| (Reference::new(&FLIGHT_REFERENCE), set));
        let judge = Judge::new(run, run.intervals());
        let (origin, hover, euler) = (run.airframe.position, [run.airframe.hover_speed(); 4], euler_of(&quad));
        for (index, spec) in run.faults.iter().enumerate() {
            check_fault(spec, run.airframe.imu).map_err(|e| QuadrotorRunError::Fault(index, e))?;
        }
        let faults = Faults::new(run.faults.0, timing.period_ns, attitude_of(&euler, &quad))
            .with_rotors(&part(quad.state(), ROTOR))
            .with_imu(&imu.map(|s| reading_of(&s)).unwrap_or_default());
        let fault_judge = FaultJudge::new(timing.period_ns, [run.limits.position_tolerance; 3]);
        let fix = FixSource::new(every, run.pose_fix.latency, truth_fix(0, &quad, &euler));
        Ok(QuadrotorWorld { origin, hover, run: *run, quad, timing, imu, euler, reference, judge, faults, fault_judge, fix })
    }

    fn timing(&self) -> Timing {
        self.timing
    }

    fn truth(&self) -> Self::State {
        *self.quad.state()
    }

    /// The pose, with the angle and rate faults of sample `k` on the Euler angles and the body
    /// rates; under an angle fault the quaternion is the faulted angles'.
    fn measure(&self, k: u64, t: f64, applied: Option<[f64; 4]>) -> QuadMeasurement {
        let x = self.quad.state();
        let measured = self.faults.measure(k, &attitude_of(&self.euler, &self.quad));
        let angle_fault = self.faults.specs().any(|s| s.target == FaultTarget::Angle && s.covers(k, self.timing.period_ns));
        QuadMeasurement {
            k,
            t,
            position: part(x, POS),
            velocity: part(x, VEL),
            quaternion: if angle_fault { quaternion_of_euler(&measured.angle) } else { part(x, QUAT) },
            euler: measured.angle,
            rates: measured.rate,
            imu: self.imu.map(|s| {
                let read = self.faults.measure_imu(k, &reading_of(&s));
                ImuSample { gyro: read.angle, accel: read.rate }
            }),
            fix: self.fix.at(k, &self.faults),
            reference: self.run.maneuver.reference(t, &self.origin),
            applied,
        }
    }

    fn renumber(m: &QuadMeasurement, k: u64, t: f64) -> QuadMeasurement {
        QuadMeasurement { k, t, ..*m }
    }

    fn prepare(&mut self, _k: u64) {}

    /// Refuses a NaN or infinite speed; the plant clips a finite one to [ω_min, ω_max].
    fn check(&self, command: &[f64; 4]) -> Result<[f64; 4], TorqueRejection> {
        if command.iter().all(|w| w.is_finite()) {
            Ok(*command)
        } else {
            Err(TorqueRejection::NonFinite)
        }
    }

    /// The safe command is level hover (ω_h on every rotor), not the rotors off.
    fn zero(&self) -> [f64; 4] {
        self.hover
    }

    fn command_bounded(&self, command: &[f64; 4]) -> bool {
        self.check(command).is_ok()
    }

    fn log(&self, k: u64, t: f64, command: &[f64; 4], reported: Option<FlightDiagnostics>) -> QuadSample {
        let x = self.quad.state();
        QuadSample {
            k,
            t,
            position: part(x, POS),
            velocity: part(x, VEL),
            euler: self.euler,
            rates: part(x, RATE),
            rotors: part(x, ROTOR),
            reference: self.run.maneuver.reference(t, &self.origin),
            psi: self.reference.map(|(r, _)| r.psi().map(|axis| axis[0])),
            command: *command,
            reported,
        }
    }

    fn judge(&mut self, sample: &QuadSample, applied: bool, fate: SampleTorque) {
        let torque = self.torque_of(&sample.command);
        self.judge.add(sample, applied, fate, self.quad.omega_limits(), torque);
        let error: [f64; 3] = core::array::from_fn(|i| sample.position[i] - sample.reference.setpoint.position[i]);
        self.fault_judge.add(self.faults.slots(), sample.k, &error, &sample.euler, fate);
    }

    fn judge_reported(&mut self, sample: &QuadSample) {
        self.judge.add_reported(sample);
    }

    fn step(&mut self, k: u64, t: f64, command: &[f64; 4]) -> bool {
        self.fix.published(k, &self.faults);
        let external = self.run.maneuver.disturbance(t, &self.euler, &part(self.quad.state(), RATE), &self.quad.airframe().inertia);
        let driven = self.faults.drive_rotors(k, &self.quad.clip(command));
        self.faults.rotors_driven(&driven);
        self.quad.step_driven(&driven, external.as_ref());
        if let Some((reference, setpoints)) = self.reference.as_mut() {
            for (i, &theta_d) in setpoints.iter().enumerate() {
                let r = reference.command(theta_d);
                reference.advance_axis(i, r, self.timing.dt);
            }
        }
        self.euler = euler_of(&self.quad);
        self.fix.observe(truth_fix(k + 1, &self.quad, &self.euler));
        self.faults.advance(k, &attitude_of(&self.euler, &self.quad));
        self.imu = self.quad.draw_imu();
        if let Some(s) = &self.imu {
            self.faults.advance_imu(k, &reading_of(s));
        }
        let x = self.quad.state();
        x.iter().all(|v| v.is_finite()) && x[POS..RATE + 3].iter().all(|v| v.abs() <= DIVERGENCE_LIMIT)
    }

    fn ended(&mut self, k: u64, aborted: bool) {
        self.fault_judge.ended_at(self.faults.slots(), k, aborted);
    }

    fn summary(&self, run: &QuadrotorRun, end: &LoopEnd) -> QuadrotorSummary {
        let faults = self.fault_judge.finish(self.faults.slots()).into_iter().map(|j| FlightFaultJudgement::of(j, end)).collect();
        self.judge.summary(run, end, part(self.quad.state(), POS), faults)
    }

    /// Below the ground plane (`ground_clearance` under the origin) while descending, or
    /// |roll| or |pitch| beyond `crash_angle`.
    fn crashed(&self) -> Option<&'static str> {
        let x = self.quad.state();
        let limits = &self.run.limits;
        if x[POS + 2] < self.origin[2] - limits.ground_clearance && x[VEL + 2] < 0.0 {
            return Some("below the ground plane, descending");
        }
        (self.euler[0].abs() > limits.crash_angle || self.euler[1].abs() > limits.crash_angle)
            .then_some("turned over: |roll| or |pitch| beyond the crash angle")
    }

    fn schedule(&self) -> Option<&Faults<[f64; 4]>> {
        Some(&self.faults)
    }

    fn schedule_mut(&mut self) -> Option<&mut Faults<[f64; 4]>> {
        Some(&mut self.faults)
    }
}

/// Its faults are the schedule's on the pose's sensors (`angle`, `rate`), its IMU (`gyro`,
/// `accel`), its rotors, its pose fix and the links; the paper's actuator's are refused ([`check_fault`]).
impl FaultedWorld for QuadrotorWorld {
    fn fault_slots(&self) -> &[Option<FaultSpec>; MAX_FAULTS] {
        self.faults.slots()
    }

    fn inject(&mut self, spec: FaultSpec, k: u64) -> Result<u64, InjectError> {
        check_fault(&spec, self.run.airframe.imu).map_err(InjectError::Invalid)?;
        self.faults.add_live(spec, k)
    }

    fn end_live_faults(&mut self, k: u64) {
        self.faults.end_live(k);
    }
}
