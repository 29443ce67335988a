//! Every option of a run as one TOML document, and the one typed layer of options: the closed
//! loop's [`SimConfig`] plus the tables `[transport]`, `[plant_process]` and
//! `[controller_process]`. Durations are [`Duration`]s, written in the document in the unit
//! their key names (`…_us` in microseconds, timeouts in seconds). Command-line options are
//! merged into it once; `run` writes the resolved document and both children read it, and the
//! process loops read it as it is, so each side runs with exactly the options the user gave.

use attitude_bridge::rt::RtRequest;
use attitude_bridge::transport::{Role, DEFAULT_PREFIX};
use attitude_bridge::wait::Wait;
use attitude_closed_loop::quadrotor::{FlightSettings, QuadrotorRun};
use attitude_closed_loop::sim_config::{SimConfig, SimConfigError};
use attitude_controller::flight::estimator::AttitudeSource;
use attitude_plant::quadrotor::{QuadrotorConfig, QuadrotorConfigError};
use attitude_wire::validate::PeerClock;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// Whether to try real-time settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
#[serde(rename_all = "snake_case")]
pub enum RtChoice {
    /// Pin plant and controller to different CPUs, lock memory, set a 1 ns timer slack and use
    /// SCHED_FIFO on a side that does not busy-poll without end.
    Auto,
    /// Change nothing.
    Off,
}

/// Options of the transport, the real-time setup and the budgets, shared by both processes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransportSettings {
    /// Service prefix (`<prefix>/state`, `<prefix>/torque`, `<prefix>/diagnostics`); unset: the
    /// command's default.
    pub prefix: Option<String>,
    /// iceoryx2 domain: its own file prefix, so that loops of two domains never meet in shared
    /// memory, whatever their service prefix; unset: iceoryx2's default domain.
    pub domain: Option<String>,
    /// How the waiting side waits for the peer's sample (default `poll`).
    pub wait: Wait,
    /// With `wait = "hybrid"`: start polling this long before the sample is expected (key
    /// `hybrid_margin_us`, µs); unset: measured by the controller at start-up, as the plant's
    /// spin margin, and reported.
    #[serde(rename = "hybrid_margin_us", with = "micros")]
    pub hybrid_margin: Option<Duration>,
    /// Keep the cycle's working set in the cache while busy-waiting: the endpoint's next send,
    /// and on the controller the law stepped on a scratch copy (`docs/benchmarks.md`, "Warm
    /// path").
    pub warm_path: bool,
    /// How long to wait for the peer process to connect (seconds in the document; > 0, default
    /// 10 s).
    #[serde(with = "seconds")]
    pub connect_timeout: Duration,
    /// How long the peer may stay silent before the run fails (seconds in the document; > 0,
    /// default 2 s).
    #[serde(with = "seconds")]
    pub peer_timeout: Duration,
    /// Real-time settings to try.
    pub rt: RtChoice,
    /// SCHED_FIFO priority (1–99) instead of the automatic choice; 0 keeps SCHED_OTHER.
    pub fifo_priority: Option<u8>,
    /// Round-trip budget, state publish → torque receive (key `budget_us`, µs); unset: half
    /// the period.
    #[serde(rename = "budget_us", with = "micros")]
    pub budget: Option<Duration>,
    /// Budget of one control step (key `compute_budget_us`, µs); unset: a tenth of the period.
    #[serde(rename = "compute_budget_us", with = "micros")]
    pub compute_budget: Option<Duration>,
    /// Budget of the plant's wake-up, deadline → publish (key `wake_budget_us`, µs); unset: a
    /// tenth of the period.
    #[serde(rename = "wake_budget_us", with = "micros")]
    pub wake_budget: Option<Duration>,
    /// Exit with code 3 when any cycle missed a budget.
    pub fail_on_miss: bool,
    /// Periods without a state after which the controller checks whether the plant's process
    /// is gone (at least 1, default 3; the check reads iceoryx2's node list, which allocates).
    pub silence_periods: u64,
    /// Lockstep: how long the plant waits for an answer before it checks whether the
    /// controller is gone and publishes the awaited state again (key `lockstep_silence_ms`,
    /// ms; > 0, default 100 ms: wall time, whatever the rate, so that a slower peer, an
    /// interpreted one or one behind a gateway, does not trip it in a fault-free run).
    #[serde(rename = "lockstep_silence_ms", with = "millis")]
    pub lockstep_silence: Duration,
    /// `other` when the peer runs on another host (behind a Zenoh gateway): its time stamps
    /// are on its own clock and are not compared with ours (default `same`).
    pub peer_clock: PeerClock,
}

impl Default for TransportSettings {
    fn default() -> Self {
        TransportSettings {
            prefix: None,
            domain: None,
            wait: Wait::Poll,
            hybrid_margin: None,
            warm_path: true,
            connect_timeout: Duration::from_secs(10),
            peer_timeout: Duration::from_secs(2),
            rt: RtChoice::Auto,
            fifo_priority: None,
            budget: None,
            compute_budget: None,
            wake_budget: None,
            fail_on_miss: false,
            silence_periods: 3,
            lockstep_silence: Duration::from_millis(100),
            peer_clock: PeerClock::Same,
        }
    }
}

/// Options of the plant process only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantProcessSettings {
    /// Pin the plant's loop thread to this CPU instead of the automatic choice.
    pub cpu: Option<usize>,
    /// Lockstep or real-time pacing.
    pub mode: Mode,
    /// Real-time mode: sleep to each deadline minus this margin, then spin (key
    /// `spin_margin_us`, µs); unset: measured at start-up (`bridge::clock::calibrate_spin_margin`)
    /// and reported.
    #[serde(rename = "spin_margin_us", with = "micros")]
    pub spin_margin: Option<Duration>,
}

impl Default for PlantProcessSettings {
    fn default() -> Self {
        PlantProcessSettings { cpu: None, mode: Mode::Lockstep, spin_margin: None }
    }
}

/// Options of the controller process only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerProcessSettings {
    /// Pin the controller's loop thread to this CPU instead of the automatic choice.
    pub cpu: Option<usize>,
    /// What to do when the plant's process is gone: exit, or wait for a new plant.
    pub on_plant_loss: PlantLoss,
    /// Reject states published longer ago than this (key `max_state_age_us`, µs); unset: no
    /// age check.
    #[serde(rename = "max_state_age_us", with = "micros")]
    pub max_state_age: Option<Duration>,
    /// A compute fault (docs/faults.md): busy work added to every n-th control step, inside the
    /// step's measured window; unset: none.
    pub busy_step: Option<BusyStep>,
}

impl Default for ControllerProcessSettings {
    fn default() -> Self {
        ControllerProcessSettings { cpu: None, on_plant_loss: PlantLoss::Exit, max_state_age: None, busy_step: None }
    }
}

/// Busy work added to every `every`-th control step (`[controller_process.busy_step]`,
/// `--busy-step US/EVERY`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusyStep {
    /// How long each faulted step busy-waits besides its work (key `busy_us`, µs).
    #[serde(rename = "busy_us", with = "micros_required")]
    pub busy: Duration,
    /// Every how many steps (≥ 1; the first faulted step is the `every`-th).
    pub every: u64,
}

impl core::str::FromStr for BusyStep {
    type Err = String;

    /// `US/EVERY`, e.g. `300/50`.
    fn from_str(text: &str) -> Result<BusyStep, String> {
        let (us, every) = text.split_once('/').ok_or("--busy-step is US/EVERY, e.g. 300/50")?;
        let busy = Duration::from_micros(us.trim().parse().map_err(|_| format!("--busy-step: `{us}` is not a whole number of µs"))?);
        let every: u64 = every.trim().parse().map_err(|_| format!("--busy-step: `{every}` is not a whole number of steps"))?;
        if every == 0 {
            return Err("--busy-step: EVERY must be at least 1".into());
        }
        Ok(BusyStep { busy, every })
    }
}

/// The process tables of the document, as serialized after the [`SimConfig`].
#[derive(Serialize)]
struct ProcessTables<'a> {
    transport: &'a TransportSettings,
    plant_process: &'a PlantProcessSettings,
    controller_process: &'a ControllerProcessSettings,
    #[serde(skip_serializing_if = "Option::is_none")]
    quadrotor: Option<&'a QuadrotorConfig>,
    #[serde(skip_serializing_if = "Option::is_none")]
    flight: Option<&'a FlightSettings>,
}

/// Every option of one run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Settings {
    /// The closed loop: scenario, rate, duration, set-points, controller and plant.
    pub config: SimConfig,
    /// Transport, real-time setup and budgets of both processes.
    pub transport: TransportSettings,
    /// The plant process's pacing and miss handling.
    pub plant_process: PlantProcessSettings,
    /// The controller process's own options.
    pub controller_process: ControllerProcessSettings,
    /// The full quadrotor's `[quadrotor]` table, when the file has one (`docs/quadrotor.md`).
    pub quadrotor: Option<QuadrotorConfig>,
    /// The quadrotor's `[flight]` table (scenario and judge), when the file or `--scenario`
    /// gives one.
    pub flight: Option<FlightSettings>,
}

/// Why the options of a run are refused: its closed loop's configuration, or a process option.
#[derive(Debug)]
pub enum SettingsError {
    /// The closed loop's configuration is refused.
    Loop(SimConfigError),
    /// A process table does not parse.
    Parse(String),
    /// The `[quadrotor]` table is refused.
    Quadrotor(QuadrotorConfigError),
    /// A process option is out of range.
    Process {
        /// The offending option, as `table.key`.
        field: &'static str,
        /// What is required of it.
        requirement: &'static str,
    },
}

impl std::fmt::Display for SettingsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SettingsError::Loop(e) => e.fmt(f),
            SettingsError::Parse(message) => write!(f, "invalid config: {message}"),
            SettingsError::Quadrotor(e) => e.fmt(f),
            SettingsError::Process { field, requirement } => write!(f, "{field} {requirement}"),
        }
    }
}

impl std::error::Error for SettingsError {}

impl From<SimConfigError> for SettingsError {
    /// The closed loop's refusal.
    fn from(e: SimConfigError) -> SettingsError {
        SettingsError::Loop(e)
    }
}

fn table<T: serde::de::DeserializeOwned + Default>(root: &mut toml::Table, name: &str) -> Result<T, SettingsError> {
    match root.remove(name) {
        None => Ok(T::default()),
        Some(value) => value.try_into().map_err(|e: toml::de::Error| SettingsError::Parse(format!("[{name}]: {e}"))),
    }
}

/// A process option out of range.
pub fn invalid(field: &'static str, requirement: &'static str) -> SettingsError {
    SettingsError::Process { field, requirement }
}

impl Settings {
    /// Parses the document; every table is optional and defaults as documented.
    pub fn from_toml(text: &str) -> Result<Settings, SettingsError> {
        let mut root: toml::Table = toml::from_str(text).map_err(|e| SettingsError::Parse(e.to_string()))?;
        let transport = table(&mut root, "transport")?;
        let plant_process = table(&mut root, "plant_process")?;
        let controller_process = table(&mut root, "controller_process")?;
        let quadrotor = match root.contains_key("quadrotor") {
            true => Some(table(&mut root, "quadrotor")?),
            false => None,
        };
        let flight = match root.contains_key("flight") {
            true => Some(table(&mut root, "flight")?),
            false => None,
        };
        Ok(Settings { config: SimConfig::from_table(root)?, transport, plant_process, controller_process, quadrotor, flight })
    }

    /// The document as TOML text that [`Settings::from_toml`] reads back exactly.
    pub fn to_toml(&self) -> String {
        let tables = ProcessTables {
            transport: &self.transport,
            plant_process: &self.plant_process,
            controller_process: &self.controller_process,
            quadrotor: self.quadrotor.as_ref(),
            flight: self.flight.as_ref(),
        };
        let tables = toml::to_string(&tables).expect("the process tables always serialize to TOML");
        format!("{}\n{tables}", self.config.to_toml())
    }

    /// The quadrotor's closed-loop run: the `[flight]` scenario and judge (hover by default), the
    /// `[quadrotor]` airframe, and the law, rate, duration and miss policy of the closed loop.
    pub fn quadrotor_run(&self) -> QuadrotorRun {
        let flight = self.flight.unwrap_or_default();
        let c = &self.config;
        QuadrotorRun {
            maneuver: flight.scenario,
            law: c.controller.law,
            rate_hz: c.rate_hz,
            duration: c.duration,
            airframe: self.quadrotor.unwrap_or_default(),
            limits: flight.judge,
            on_miss: c.actuation.on_miss,
            miss_limit: c.actuation.miss_limit,
            faults: c.faults,
            attitude_source: flight.attitude_source,
            pose_fix: flight.pose_fix,
        }
    }

    /// Checks the closed loop, then every process option.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if let Some(quadrotor) = &self.quadrotor {
            quadrotor.validate().map_err(SettingsError::Quadrotor)?;
        }
        if let Some(flight) = &self.flight {
            let j = &flight.judge;
            let positive = [j.angle_limit, j.position_tolerance, j.circle_tolerance, j.j9[0], j.j9[1], j.j9[2]];
            if positive.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(invalid("flight.judge", "angle_limit, position_tolerance, circle_tolerance and j9 must be finite numbers > 0"));
            }
            flight.pose_fix.every(self.config.rate_hz).map_err(|e| invalid("flight.pose_fix", e))?;
            if flight.attitude_source == AttitudeSource::Imu && !self.quadrotor.unwrap_or_default().imu {
                return Err(invalid("flight.attitude_source", "imu needs the IMU: set imu = true in [quadrotor]"));
            }
            if !(j.settle_fraction > 0.0 && j.settle_fraction <= 1.0) {
                return Err(invalid("flight.judge.settle_fraction", "must be in (0, 1]"));
            }
            if !(j.ground_clearance.is_finite() && j.ground_clearance > 0.0) {
                return Err(invalid("flight.judge.ground_clearance", "must be a finite number > 0 m"));
            }
            if !(j.crash_angle > 0.0 && j.crash_angle <= core::f64::consts::PI) {
                return Err(invalid("flight.judge.crash_angle", "must be in (0, π] rad"));
            }
        }
        self.config.validate()?;
        let t = &self.transport;
        if t.connect_timeout.is_zero() {
            return Err(invalid("transport.connect_timeout", "must be a number of seconds > 0"));
        }
        if t.peer_timeout.is_zero() {
            return Err(invalid("transport.peer_timeout", "must be a number of seconds > 0"));
        }
        if t.fifo_priority.is_some_and(|p| p > 99) {
            return Err(invalid("transport.fifo_priority", "must be in 0..=99 (0 keeps SCHED_OTHER)"));
        }
        if t.silence_periods == 0 {
            return Err(invalid("transport.silence_periods", "must be at least 1"));
        }
        if t.lockstep_silence.is_zero() {
            return Err(invalid("transport.lockstep_silence_ms", "must be a number of milliseconds > 0"));
        }
        if self.controller_process.busy_step.is_some_and(|b| b.every == 0) {
            return Err(invalid("controller_process.busy_step.every", "must be at least 1"));
        }
        if t.peer_clock == PeerClock::Other && self.controller_process.max_state_age.is_some() {
            return Err(invalid("controller_process.max_state_age_us", "needs the plant's clock: not with transport.peer_clock = \"other\""));
        }
        if let Some(domain) = &t.domain {
            if domain.is_empty() || attitude_bridge::transport::iceoryx2_config(domain).is_err() {
                return Err(invalid("transport.domain", "must be 1 to 64 ASCII letters, digits, '-' or '_'"));
            }
        }
        Ok(())
    }

    /// The service prefix: the one given, else the default (`attitude-rt`).
    pub fn prefix(&self) -> &str {
        self.transport.prefix.as_deref().unwrap_or(DEFAULT_PREFIX)
    }

    /// The iceoryx2 domain (`""`: iceoryx2's default one).
    pub fn domain(&self) -> &str {
        self.transport.domain.as_deref().unwrap_or_default()
    }

    /// The control period in whole nanoseconds.
    pub fn period_ns(&self) -> u64 {
        self.config.period_ns()
    }

    /// Whether `role` busy-polls without end: a polling controller, and a polling plant in
    /// lockstep (in real time the plant polls only within each cycle's budget, then sleeps).
    pub fn busy_polls(&self, role: Role) -> bool {
        self.transport.wait == Wait::Poll && (role == Role::Controller || self.plant_process.mode == Mode::Lockstep)
    }

    /// The real-time settings `role`'s loop thread asks for: the automatic choice (or none with
    /// `rt = "off"`), with the CPU and FIFO priority given in force over it.
    pub fn rt_request(&self, role: Role) -> RtRequest {
        let t = &self.transport;
        let mut rt = match t.rt {
            RtChoice::Auto => RtRequest::automatic(role, self.busy_polls(role)),
            RtChoice::Off => RtRequest::default(),
        };
        let cpu = match role {
            Role::Plant => self.plant_process.cpu,
            Role::Controller => self.controller_process.cpu,
        };
        if cpu.is_some() {
            rt.cpu = cpu;
        }
        if let Some(priority) = t.fifo_priority {
            rt.fifo_priority = (priority > 0).then_some(priority);
        }
        rt
    }

    /// The budgets every cycle is measured against: those given, else the period's defaults.
    pub fn budgets(&self) -> Budgets {
        let defaults = Budgets::for_period(self.period_ns());
        let t = &self.transport;
        Budgets {
            round_trip_ns: t.budget.map_or(defaults.round_trip_ns, duration_ns),
            compute_ns: t.compute_budget.map_or(defaults.compute_ns, duration_ns),
            wake_ns: t.wake_budget.map_or(defaults.wake_ns, duration_ns),
        }
    }
}

/// How the plant paces the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Publish state k, wait for the torque answering k, integrate, repeat, as fast as the
    /// controller answers.
    Lockstep,
    /// Publish state k at its wall-clock deadline, wait for its torque until the round-trip
    /// budget, then integrate with it (or with what the miss policy says).
    Realtime,
}

/// What the controller does when the plant is gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
#[serde(rename_all = "snake_case")]
pub enum PlantLoss {
    /// Exit with an error.
    Exit,
    /// Wait for a plant to connect again; a plant that starts over (seq 0) gets a fresh
    /// controller, one that continues is picked up where it is.
    Wait,
}

/// The time budgets every cycle is measured against, resolved for the period [ns] (as the
/// reports show them).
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
        Budgets { round_trip_ns: period_ns / 2, compute_ns: period_ns / 10, wake_ns: period_ns / 10 }
    }
}

/// A duration in whole nanoseconds, saturating at `u64::MAX` (about 584 years).
pub fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

/// An optional duration written as whole microseconds.
mod micros {
    use serde::{Deserialize, Deserializer, Serializer};
    use std::time::Duration;

    pub fn serialize<S: Serializer>(d: &Option<Duration>, s: S) -> Result<S::Ok, S::Error> {
        match d {
            Some(d) => s.serialize_u64(u64::try_from(d.as_micros()).unwrap_or(u64::MAX)),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Duration>, D::Error> {
        Ok(Option::<u64>::deserialize(d)?.map(Duration::from_micros))
    }
}

/// A required duration written as whole microseconds.
mod micros_required {
    use serde::{Deserialize, Deserializer, Serializer};
    use std::time::Duration;

    pub fn serialize<S: Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(u64::try_from(d.as_micros()).unwrap_or(u64::MAX))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
        Ok(Duration::from_micros(u64::deserialize(d)?))
    }
}

/// A duration written as whole milliseconds.
mod millis {
    use serde::{Deserialize, Deserializer, Serializer};
    use std::time::Duration;

    pub fn serialize<S: Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
        Ok(Duration::from_millis(u64::deserialize(d)?))
    }
}

/// A duration written as a number of seconds.
mod seconds {
    use serde::{de, Deserialize, Deserializer, Serializer};
    use std::time::Duration;

    pub fn serialize<S: Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(d.as_secs_f64())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
        let secs = f64::deserialize(d)?;
        Duration::try_from_secs_f64(secs).map_err(|_| de::Error::custom(format!("{secs} is not a number of seconds ≥ 0")))
    }
}

#[cfg(test)]
mod tests;
