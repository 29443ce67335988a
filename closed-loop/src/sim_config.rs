//! The configuration of one closed-loop run: scenario, rate, duration, controller and plant,
//! read from TOML and overridden by command-line options.

use crate::actuation::Actuation;
use attitude_controller::{ConfigError, ControllerConfig};
use attitude_plant::faults::{FaultSpec, FaultSpecError, MAX_FAULTS};
use attitude_plant::{Disturbance, PlantConfig, PlantConfigError};
use serde::{Deserialize, Serialize};

/// A named disturbance scenario (formulation Section 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    /// No disturbance.
    Nominal,
    /// Paper chirp (a): A = 0.5, 0.1 → 1 Hz over 10 s.
    ChirpA,
    /// Paper chirp (b): A = 5, 1 → 10 Hz over 10 s.
    ChirpB,
    /// Stress test: n = 10 rad/s² from t = 2 s.
    Step,
    /// Stress test: A = 20, 0.1 → 1 Hz over 10 s.
    ChirpStress,
    /// The disturbance given in `[plant.disturbance]` of the config file.
    Custom,
}

impl Scenario {
    /// The scenario's name as written in configs, JSON and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Nominal => "nominal",
            Scenario::ChirpA => "chirp_a",
            Scenario::ChirpB => "chirp_b",
            Scenario::Step => "step",
            Scenario::ChirpStress => "chirp_stress",
            Scenario::Custom => "custom",
        }
    }

    /// The preset disturbance, or `None` for `custom`.
    pub fn disturbance(self) -> Option<Disturbance> {
        match self {
            Scenario::Nominal => Some(Disturbance::None),
            Scenario::ChirpA => Some(Disturbance::CHIRP_A),
            Scenario::ChirpB => Some(Disturbance::CHIRP_B),
            Scenario::Step => Some(Disturbance::STEP),
            Scenario::ChirpStress => Some(Disturbance::CHIRP_STRESS),
            Scenario::Custom => None,
        }
    }
}

/// Everything that defines one closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Disturbance scenario (default `chirp_b`); sets `plant.disturbance` unless `custom`.
    pub scenario: Scenario,
    /// Control rate f_c [Hz] (default 1000).
    pub rate_hz: f64,
    /// Simulated time T_end [s] (default 10).
    pub duration: f64,
    /// Commanded attitude θd [rad] of roll, pitch, yaw (default [0.3, 0.25, 0.2]); the plant
    /// publishes it with every state and judges tracking against its reference trajectory.
    pub setpoint: [f64; 3],
    /// Angle limits kc [rad] of roll, pitch, yaw the plant checks (default [0.5, 0.4, 0.3]).
    pub angle_limit: [f64; 3],
    /// What the plant applies when the controller's torque is missing or rejected.
    pub actuation: Actuation,
    /// Controller gains and options.
    pub controller: ControllerConfig,
    /// Simulated airframe, uncertainty and disturbance.
    pub plant: PlantConfig,
    /// Faults injected during the run (`[[faults]]`, docs/faults.md); none by default.
    #[serde(skip_serializing_if = "FaultSchedule::is_empty")]
    pub faults: FaultSchedule,
}

/// Up to [`MAX_FAULTS`] scheduled faults, in order, in room of fixed size (a configuration
/// stays `Copy`, and a run allocates nothing for them); a list in TOML.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultSchedule(pub [Option<FaultSpec>; MAX_FAULTS]);

impl FaultSchedule {
    /// Whether no fault is scheduled.
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(Option::is_none)
    }

    /// Appends `spec`; `Err` when [`MAX_FAULTS`] are scheduled already.
    pub fn push(&mut self, spec: FaultSpec) -> Result<(), SimConfigError> {
        let free = self.0.iter_mut().find(|s| s.is_none()).ok_or(SimConfigError::Run { field: "faults", requirement: "holds at most 16 faults" })?;
        *free = Some(spec);
        Ok(())
    }

    /// The scheduled faults, in order.
    pub fn iter(&self) -> impl Iterator<Item = &FaultSpec> {
        self.0.iter().flatten()
    }
}

/// A fault from its one-line form `key=value,key=value,…` with the keys of `[[faults]]`
/// (`axes` as names joined by `+`, `rotors` as numbers joined by `+`), e.g.
/// `target=rate,type=bias,value=0.1,axes=roll,start=2,duration=0.5`; the error names the field.
pub fn parse_fault(spec: &str) -> Result<FaultSpec, String> {
    let mut table = toml::Table::new();
    for pair in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').ok_or_else(|| format!("fault `{spec}`: `{pair}` is not key=value"))?;
        let (key, value) = (key.trim(), value.trim());
        let value = match key {
            "axes" => toml::Value::Array(value.split('+').map(|a| toml::Value::String(a.trim().to_string())).collect()),
            "rotors" => toml::Value::Array(
                value
                    .split('+')
                    .map(|r| r.trim().parse().map(toml::Value::Integer).map_err(|_| format!("fault `{spec}`: rotors are numbers 1 to 4 joined by +")))
                    .collect::<Result<_, _>>()?,
            ),
            "seed" => toml::Value::Integer(value.parse().map_err(|_| format!("fault `{spec}`: seed must be a whole number ≥ 0"))?),
            "target" | "type" => toml::Value::String(value.to_string()),
            _ => toml::Value::Float(value.parse().map_err(|_| format!("fault `{spec}`: {key} must be a number"))?),
        };
        if table.insert(key.to_string(), value).is_some() {
            return Err(format!("fault `{spec}`: {key} is given twice"));
        }
    }
    let fault: FaultSpec = toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| format!("fault `{spec}`: {}", e.message()))?;
    fault.validate().map_err(|e| format!("fault `{spec}`: {} {}", e.field, e.requirement))?;
    Ok(fault)
}

impl Serialize for FaultSchedule {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.iter())
    }
}

impl<'de> Deserialize<'de> for FaultSchedule {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let specs = Vec::<FaultSpec>::deserialize(deserializer)?;
        if specs.len() > MAX_FAULTS {
            return Err(serde::de::Error::custom(format!("faults: at most {MAX_FAULTS}, found {}", specs.len())));
        }
        let mut schedule = FaultSchedule::default();
        for (slot, spec) in schedule.0.iter_mut().zip(specs) {
            *slot = Some(spec);
        }
        Ok(schedule)
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            scenario: Scenario::ChirpB,
            rate_hz: 1000.0,
            duration: 10.0,
            setpoint: [0.3, 0.25, 0.2],
            angle_limit: [0.5, 0.4, 0.3],
            actuation: Actuation::default(),
            controller: ControllerConfig::default(),
            plant: PlantConfig { disturbance: Disturbance::CHIRP_B, ..PlantConfig::default() },
            faults: FaultSchedule::default(),
        }
    }
}

/// Why a configuration cannot be run.
#[derive(Debug)]
pub enum SimConfigError {
    /// The TOML text does not parse into the configuration (unknown key, wrong type, …).
    Parse(String),
    /// A run parameter is out of range.
    Run {
        /// The offending field.
        field: &'static str,
        /// What is required of it.
        requirement: &'static str,
    },
    /// A controller parameter is refused.
    Controller(ConfigError),
    /// A plant parameter is refused.
    Plant(PlantConfigError),
    /// Scheduled fault `index` (from 0) is refused.
    Fault {
        /// Its place in the schedule.
        index: usize,
        /// The field and what it needs.
        error: FaultSpecError,
    },
}

impl core::fmt::Display for SimConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SimConfigError::Parse(message) => write!(f, "invalid config: {message}"),
            SimConfigError::Run { field, requirement } => write!(f, "{field} {requirement}"),
            SimConfigError::Controller(e) => e.fmt(f),
            SimConfigError::Plant(e) => e.fmt(f),
            SimConfigError::Fault { index, error } => write!(f, "faults[{index}].{} {}", error.field, error.requirement),
        }
    }
}

impl std::error::Error for SimConfigError {}

/// Largest control rate accepted [Hz].
pub const MAX_RATE_HZ: f64 = 1e6;
/// Largest number of control samples in one run.
pub const MAX_SAMPLES: f64 = 1e9;

impl SimConfig {
    /// Parses a TOML configuration; a named scenario fills `plant.disturbance`. `setpoint` and
    /// `angle_limit` are read at the top level, or from `[controller]` where earlier versions
    /// kept them (not both).
    pub fn from_toml(text: &str) -> Result<SimConfig, SimConfigError> {
        SimConfig::from_table(toml::from_str(text).map_err(|e| SimConfigError::Parse(e.to_string()))?)
    }

    /// [`SimConfig::from_toml`] of an already parsed TOML table.
    pub fn from_table(mut table: toml::Table) -> Result<SimConfig, SimConfigError> {
        let explicit_disturbance = table.get("plant").and_then(|p| p.as_table()).is_some_and(|p| p.contains_key("disturbance"));
        for key in ["setpoint", "angle_limit"] {
            let legacy = table.get_mut("controller").and_then(|c| c.as_table_mut()).and_then(|c| c.remove(key));
            if let Some(value) = legacy {
                if table.contains_key(key) {
                    return Err(SimConfigError::Parse(format!("{key} is given twice: at the top level and in [controller]")));
                }
                table.insert(key.to_string(), value);
            }
        }
        let mut config: SimConfig = table.try_into().map_err(|e: toml::de::Error| SimConfigError::Parse(e.to_string()))?;
        match (config.scenario.disturbance(), explicit_disturbance) {
            (Some(preset), true) if preset != config.plant.disturbance => {
                return Err(SimConfigError::Run {
                    field: "plant.disturbance",
                    requirement: "differs from the named scenario's; use scenario = \"custom\" for your own",
                })
            }
            (None, false) => return Err(SimConfigError::Run { field: "scenario", requirement: "= \"custom\" needs a [plant.disturbance] table" }),
            (Some(preset), _) => config.plant.disturbance = preset,
            (None, true) => {}
        }
        Ok(config)
    }

    /// The configuration as TOML text that [`SimConfig::from_toml`] reads back exactly.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a SimConfig always serializes to TOML")
    }

    /// Switches to a named scenario (not `custom`), replacing the plant's disturbance.
    pub fn set_scenario(&mut self, scenario: Scenario) {
        if let Some(disturbance) = scenario.disturbance() {
            self.scenario = scenario;
            self.plant.disturbance = disturbance;
        }
    }

    /// The control period in whole nanoseconds, round(dt·1e9): the clock of fault windows and
    /// of the processes.
    pub fn period_ns(&self) -> u64 {
        (self.period() * 1e9).round() as u64
    }

    /// The control period dt = 1/f_c [s].
    pub fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The number of control intervals N = round(T_end·f_c); samples k = 0..=N.
    pub fn intervals(&self) -> u64 {
        (self.duration * self.rate_hz).round() as u64
    }

    /// The controller's configuration as run: unless `controller.torque_limit` is set, it
    /// saturates its torque at the actuator's `actuation.torque_limit`.
    pub fn controller_config(&self) -> ControllerConfig {
        ControllerConfig { torque_limit: self.controller.torque_limit.or(Some(self.actuation.torque_limit)), ..self.controller }
    }

    /// Checks the run parameters, then the controller and the plant.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= MAX_RATE_HZ) {
            return Err(SimConfigError::Run { field: "rate_hz", requirement: "must be a number in (0, 1e6] Hz" });
        }
        if !(self.duration.is_finite() && self.duration >= 0.0 && self.duration * self.rate_hz <= MAX_SAMPLES) {
            return Err(SimConfigError::Run { field: "duration", requirement: "must be a number >= 0 s with duration·rate_hz <= 1e9" });
        }
        for (i, &v) in self.setpoint.iter().enumerate() {
            if !(v.is_finite() && v.abs() < core::f64::consts::FRAC_PI_2) {
                return Err(SimConfigError::Run {
                    field: ["setpoint[0]", "setpoint[1]", "setpoint[2]"][i],
                    requirement: "must be a finite angle in (-pi/2, pi/2) rad",
                });
            }
        }
        for (i, &v) in self.angle_limit.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimConfigError::Run {
                    field: ["angle_limit[0]", "angle_limit[1]", "angle_limit[2]"][i],
                    requirement: "must be a finite number > 0",
                });
            }
        }
        let limit = self.actuation.torque_limit;
        if !(limit.is_finite() && limit > 0.0) {
            return Err(SimConfigError::Run { field: "actuation.torque_limit", requirement: "must be a finite number > 0 N·m" });
        }
        if self.actuation.miss_limit == 0 {
            return Err(SimConfigError::Run { field: "actuation.miss_limit", requirement: "must be at least 1" });
        }
        for (index, spec) in self.faults.iter().enumerate() {
            spec.validate().map_err(|error| SimConfigError::Fault { index, error })?;
        }
        attitude_controller::AttitudeController::new(self.controller_config()).map_err(SimConfigError::Controller)?;
        self.plant.validate().map_err(SimConfigError::Plant)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_paper_chirp_b_run() {
        let c = SimConfig::default();
        assert_eq!(c.intervals(), 10_000);
        assert_eq!(c.plant.disturbance, Disturbance::CHIRP_B);
        c.validate().unwrap();
    }

    #[test]
    fn toml_scenario_sets_the_disturbance() {
        let c = SimConfig::from_toml("scenario = \"chirp_a\"\nrate_hz = 4000\n[controller]\nlaw = \"bsmc\"\n").unwrap();
        assert_eq!(c.plant.disturbance, Disturbance::CHIRP_A);
        assert_eq!(c.rate_hz, 4000.0);
        assert_eq!(c.controller.law, attitude_controller::Law::Bsmc);
    }

    #[test]
    fn custom_disturbance_needs_custom_scenario() {
        let text = "scenario = \"custom\"\n[plant.disturbance]\nkind = \"step\"\nmagnitude = 3.0\nonset = 1.0\n";
        let c = SimConfig::from_toml(text).unwrap();
        assert_eq!(c.plant.disturbance, Disturbance::Step { magnitude: 3.0, onset: 1.0 });
        let err = SimConfig::from_toml(&text.replace("custom", "nominal")).unwrap_err();
        assert!(err.to_string().contains("plant.disturbance"), "{err}");
        let err = SimConfig::from_toml("scenario = \"custom\"\n").unwrap_err();
        assert!(err.to_string().starts_with("scenario"), "{err}");
    }

    #[test]
    fn toml_round_trip_is_exact() {
        let mut c = SimConfig::default();
        c.set_scenario(Scenario::ChirpA);
        c.rate_hz = 3000.0;
        c.controller.epsilon = 0.1 + 0.2;
        c.plant.inertia_scale = 1.2;
        assert_eq!(SimConfig::from_toml(&c.to_toml()).unwrap(), c);
        assert_eq!(SimConfig::from_toml(&SimConfig::default().to_toml()).unwrap(), SimConfig::default());
    }

    #[test]
    fn malformed_toml_is_refused_with_the_key() {
        let err = SimConfig::from_toml("rate = 1000\n").unwrap_err();
        assert!(err.to_string().contains("unknown field `rate`"), "{err}");
        let err = SimConfig::from_toml("rate_hz = \"fast\"\n").unwrap_err();
        assert!(err.to_string().contains("rate_hz"), "{err}");
        let err = SimConfig::from_toml("[plant]\ninertia_scale = -1.0\n").unwrap();
        assert!(err.validate().unwrap_err().to_string().starts_with("plant.inertia_scale"));
    }

    #[test]
    fn setpoint_and_limits_are_read_where_earlier_versions_kept_them() {
        let legacy = SimConfig::from_toml("[controller]\nsetpoint = [0.1, 0.2, 0.0]\nangle_limit = [0.4, 0.4, 0.4]\n").unwrap();
        assert_eq!((legacy.setpoint, legacy.angle_limit), ([0.1, 0.2, 0.0], [0.4; 3]));
        let top = SimConfig::from_toml("setpoint = [0.1, 0.2, 0.0]\n").unwrap();
        assert_eq!(top.setpoint, legacy.setpoint);
        let err = SimConfig::from_toml("setpoint = [0.1, 0.2, 0.0]\n[controller]\nsetpoint = [0.1, 0.2, 0.0]\n").unwrap_err();
        assert!(err.to_string().contains("setpoint is given twice"), "{err}");
        let wild = SimConfig::from_toml("setpoint = [0.3, 1.6, 0.2]\n").unwrap();
        assert!(wild.validate().unwrap_err().to_string().starts_with("setpoint[1]"));
        let flat = SimConfig::from_toml("angle_limit = [0.5, 0.4, 0.0]\n").unwrap();
        assert!(flat.validate().unwrap_err().to_string().starts_with("angle_limit[2]"));
    }

    #[test]
    fn run_parameters_are_checked() {
        for (config, field) in [
            (SimConfig { rate_hz: 0.0, ..SimConfig::default() }, "rate_hz"),
            (SimConfig { rate_hz: f64::NAN, ..SimConfig::default() }, "rate_hz"),
            (SimConfig { duration: -1.0, ..SimConfig::default() }, "duration"),
            (SimConfig { duration: f64::INFINITY, ..SimConfig::default() }, "duration"),
        ] {
            assert!(config.validate().unwrap_err().to_string().starts_with(field));
        }
    }

    /// The default run with the faults `specs`.
    fn with_faults(specs: &[&str]) -> SimConfig {
        let mut faults = FaultSchedule::default();
        for spec in specs {
            faults.push(parse_fault(spec).unwrap()).unwrap();
        }
        SimConfig { duration: 0.02, faults, ..SimConfig::default() }
    }

    #[test]
    fn a_bad_fault_spec_names_its_field() {
        for (spec, says) in [
            ("target=rate,type=bais,start=0,duration=1", "unknown variant `bais`"),
            ("target=rate,type=bias,value=1,duration=1", "missing field `start`"),
            ("target=rate,type=delay,value=1.5,start=0,duration=1", "value of a delay"),
            ("target=actuator,type=noise,value=1,start=0,duration=1", "type does not fit the target"),
            ("target=rate,type=bias,value=1,start=0,duration=0", "duration must be"),
            ("target=rate,type=bias,value=1,axes=roll+tail,start=0,duration=1", "unknown axis `tail`"),
            ("target=rate,type=bias,value=x,start=0,duration=1", "value must be a number"),
            ("target=rate,type=bias,start=0,start=1,duration=1", "start is given twice"),
        ] {
            let err = parse_fault(spec).unwrap_err();
            assert!(err.contains(says), "{spec}: {err}");
        }
        let mut c = SimConfig::default();
        c.faults.push(parse_fault("target=rate,type=bias,value=1,start=0,duration=1").unwrap()).unwrap();
        c.faults.0[0].as_mut().unwrap().value = f64::NAN;
        assert_eq!(c.validate().unwrap_err().to_string(), "faults[0].value must be finite");
    }

    #[test]
    fn no_fault_leaves_the_run_as_it_was_and_a_schedule_survives_the_toml() {
        let with = with_faults(&[
            "target=rate,type=noise,value=0.01,start=0.001,duration=0.005,seed=3",
            "target=actuator,type=limit,value=0.1,axes=yaw,start=0,duration=1",
        ]);
        assert_eq!(SimConfig::from_toml(&with.to_toml()).unwrap(), with);
        assert!(!SimConfig::default().to_toml().contains("faults"));
    }
}
