//! The options shared by every command that runs a scenario, and their merge into the config
//! file's settings.

use super::args::{set, WorldChoice};
use super::scenario_name::{parse_scenario, ScenarioName};
use attitude_closed_loop::actuation::MissPolicy;
use attitude_closed_loop::quadrotor::FlightSettings;
use attitude_closed_loop::sim_config::{parse_fault, Scenario};
use attitude_controller::flight::estimator::AttitudeSource;
use attitude_controller::{Adaptation, BarrierForm, Law};
use attitude_plant::quadrotor::QuadrotorConfig;
use attitude_plant::DisturbanceAxes;
use attitude_rt::settings::Settings;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// `on` or `off`.
#[derive(Clone, Copy, ValueEnum)]
enum Switch {
    On,
    Off,
}

impl From<Switch> for bool {
    fn from(s: Switch) -> bool {
        matches!(s, Switch::On)
    }
}

/// Options shared by every command that runs a scenario; each overrides the config file.
#[derive(Args)]
pub struct ScenarioArgs {
    /// The world: the paper's 3-axis airframe, or the full 6-DOF quadrotor (`docs/quadrotor.md`).
    #[arg(long, value_enum, default_value = "paper")]
    pub world: WorldChoice,
    /// TOML configuration: the closed loop (sections [controller], [plant]) and the processes
    /// ([transport], [plant_process], [controller_process]); options below override it.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Control law [default: pbntsmc].
    #[arg(long, value_enum)]
    controller: Option<Law>,
    /// Scenario: the paper world's disturbance (nominal, chirp_a, chirp_b, step, chirp_stress,
    /// custom) or the quadrotor's flight (hover, attitude, position_step, circle, gust)
    /// [default: chirp_b; the quadrotor's: hover].
    #[arg(long, value_parser = parse_scenario, value_name = "NAME")]
    scenario: Option<ScenarioName>,
    /// Control rate [Hz] [default: 1000].
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// Simulated time [s] [default: 10].
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Matched uncertainty Ξ in the plant [default: on].
    #[arg(long, value_enum)]
    uncertainty: Option<Switch>,
    /// Factor on the plant's true inertias [default: 1].
    #[arg(long, value_name = "X")]
    inertia_scale: Option<f64>,
    /// Residual rotor speed Ωr [rad/s], known to plant and controller [default: 0].
    #[arg(long, value_name = "W")]
    omega_r: Option<f64>,
    /// Axes the disturbance acts on [default: roll].
    #[arg(long, value_enum)]
    dist_axes: Option<DisturbanceAxes>,
    /// Adaptive-law signs [default: lyapunov].
    #[arg(long, value_enum)]
    adapt: Option<Adaptation>,
    /// Barrier term form [default: cross].
    #[arg(long, value_enum)]
    barrier: Option<BarrierForm>,
    /// Projection of ĥ1, ĥ2 onto their bounds [default: on].
    #[arg(long, value_enum)]
    projection: Option<Switch>,
    /// Boundary layer ε of sat(Y/ε) [default: 0.2].
    #[arg(long, value_name = "EPS")]
    epsilon: Option<f64>,
    /// What the plant applies instead of a torque that is missing, late or rejected (`limit`
    /// is --miss-limit) [default: hold].
    #[arg(long, value_enum)]
    on_miss: Option<MissPolicy>,
    /// Consecutive misses that `hold` tolerates before zero torque, and `abort` before it
    /// stops; also when a silent controller is reported as an outage [default: 3].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    miss_limit: Option<u32>,
    /// Largest torque the actuator applies [N·m]: the plant rejects a larger one (replaced by
    /// the miss policy's) and the controller saturates at it, unless `[controller]
    /// torque_limit` says otherwise [default: 5].
    #[arg(long, value_name = "NM")]
    torque_limit: Option<f64>,
    /// Injects a fault, after the config file's `[[faults]]` (repeatable, at most 16 in all),
    /// e.g. `target=rate,type=bias,value=0.1,axes=roll,start=2,duration=0.5` (docs/faults.md).
    #[arg(long = "fault", value_name = "SPEC")]
    faults: Vec<String>,
    /// The quadrotor's controller flies on the measured pose, or on its estimate from the IMU
    /// and the pose fix (`imu` turns the IMU on; docs/quadrotor.md, "Attitude from the IMU")
    /// [default: pose].
    #[arg(long, value_enum, value_name = "SOURCE")]
    attitude_source: Option<AttitudeSource>,
}

impl ScenarioArgs {
    /// The scenario given on the command line, if one was.
    pub fn scenario_name(&self) -> Option<ScenarioName> {
        self.scenario
    }

    /// The options given that only the paper's world reads.
    pub fn paper_options(&self) -> Vec<&'static str> {
        let given = [
            ("--uncertainty", self.uncertainty.is_some()),
            ("--inertia-scale", self.inertia_scale.is_some()),
            ("--omega-r", self.omega_r.is_some()),
            ("--dist-axes", self.dist_axes.is_some()),
            ("--adapt", self.adapt.is_some()),
            ("--barrier", self.barrier.is_some()),
            ("--projection", self.projection.is_some()),
            ("--epsilon", self.epsilon.is_some()),
            ("--torque-limit", self.torque_limit.is_some()),
        ];
        given.iter().filter(|(_, set)| *set).map(|(name, _)| *name).collect()
    }

    /// The options given that only the quadrotor's world reads.
    pub fn quadrotor_options(&self) -> Vec<&'static str> {
        [("--attitude-source", self.attitude_source.is_some())].iter().filter(|(_, set)| *set).map(|(name, _)| *name).collect()
    }

    /// The config file (or the defaults) with the scenario options applied, not yet validated.
    pub fn resolve(&self) -> Result<Settings, String> {
        let mut settings = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
                Settings::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))?
            }
            None => Settings::default(),
        };
        match self.scenario {
            Some(ScenarioName::Paper(Scenario::Custom)) => {
                return Err("--scenario custom needs a [plant.disturbance] table in --config; set scenario = \"custom\" there".into());
            }
            Some(ScenarioName::Paper(s)) => settings.config.set_scenario(s),
            Some(ScenarioName::Flight(m)) => settings.flight.get_or_insert_with(FlightSettings::default).scenario = m,
            None => {}
        }
        let c = &mut settings.config;
        if let Some(v) = self.controller {
            c.controller.law = v;
        }
        if let Some(v) = self.rate {
            c.rate_hz = v;
        }
        if let Some(v) = self.duration {
            c.duration = v;
        }
        if let Some(v) = self.uncertainty {
            c.plant.uncertainty = v.into();
        }
        if let Some(v) = self.inertia_scale {
            c.plant.inertia_scale = v;
        }
        if let Some(v) = self.omega_r {
            c.plant.omega_r = v;
            c.controller.omega_r = v;
        }
        if let Some(v) = self.dist_axes {
            c.plant.disturbance_axes = v;
        }
        if let Some(v) = self.adapt {
            c.controller.adapt = v;
        }
        if let Some(v) = self.barrier {
            c.controller.barrier = v;
        }
        if let Some(v) = self.projection {
            c.controller.projection = v.into();
        }
        if let Some(v) = self.epsilon {
            c.controller.epsilon = v;
        }
        set(&mut c.actuation.on_miss, self.on_miss);
        set(&mut c.actuation.miss_limit, self.miss_limit);
        set(&mut c.actuation.torque_limit, self.torque_limit);
        for spec in &self.faults {
            c.faults.push(parse_fault(spec)?).map_err(|e| e.to_string())?;
        }
        self.apply_quadrotor_options(&mut settings);
        Ok(settings)
    }

    /// The quadrotor's options: `--attitude-source` (`imu` turns the IMU on).
    fn apply_quadrotor_options(&self, settings: &mut Settings) {
        if let Some(source) = self.attitude_source {
            settings.flight.get_or_insert_with(FlightSettings::default).attitude_source = source;
            if source == AttitudeSource::Imu {
                settings.quadrotor.get_or_insert_with(QuadrotorConfig::default).imu = true;
            }
        }
    }
}
