//! Gains and options of the attitude controller, with the formulation's defaults and their checks.

use attitude_model::{Airframe, ReferenceModel};
use serde::{Deserialize, Serialize};

/// Which sliding surface the robust channel uses (formulation Section 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum Law {
    /// MRA-BLF-PBNTSMC: PID-type backstepping nonsingular terminal sliding mode (the paper's proposal).
    Pbntsmc,
    /// MRA-BLF-BNTSMC: backstepping nonsingular terminal sliding mode, no integral term.
    Bntsmc,
    /// MRA-BLF-BSMC: backstepping linear sliding mode Y = j2·λ1 + kb·λ2.
    Bsmc,
}

impl Law {
    /// All laws, in the paper's order.
    pub const ALL: [Law; 3] = [Law::Pbntsmc, Law::Bntsmc, Law::Bsmc];

    /// The command-line and config name (`pbntsmc`, `bntsmc`, `bsmc`).
    pub const fn name(self) -> &'static str {
        match self {
            Law::Pbntsmc => "pbntsmc",
            Law::Bntsmc => "bntsmc",
            Law::Bsmc => "bsmc",
        }
    }
}

/// Sign convention of the MRAC adaptive laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum Adaptation {
    /// Signs consistent with the Lyapunov function for e = x − ψ (formulation D1; default).
    Lyapunov,
    /// The paper's Eq. 43/47 signs, which destabilise the loop: kept as a demonstration.
    Paper,
    /// No adaptation: the gains stay at their ideal initial values.
    Off,
}

/// Form of the barrier-Lyapunov term in the robust law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum BarrierForm {
    /// j8·λ1/(j9² − λ1²), the BLF cross term (formulation D3; default).
    Cross,
    /// The paper's j12·λ1/√(j9² − λ1²)·sgn(Y), with sgn replaced by sat(Y/ε) as everywhere (D5).
    Sgn,
    /// No barrier term.
    None,
}

/// Every gain and option of the three-axis controller; defaults are the formulation's Section 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Sliding surface: `pbntsmc` (default), `bntsmc` or `bsmc`.
    pub law: Law,
    /// Adaptive-law signs: `lyapunov` (default), `paper` or `off`.
    pub adapt: Adaptation,
    /// Barrier term: `cross` (default), `sgn` or `none`.
    pub barrier: BarrierForm,
    /// Clamp ĥ1 and ĥ2 to their bounds after each update (default true; formulation D2).
    pub projection: bool,
    /// Reference model (w, ζr, vr).
    pub reference: ReferenceModel,
    /// Weight Q of the Lyapunov equation Arᵀ·P + P·Ar = −Q. Default diag(1600, 100).
    pub q: [[f64; 2]; 2],
    /// Disturbance-observer gain ζ [1/s]. Default 70.
    pub zeta: f64,
    /// Virtual-control gain j1 [1/s]. Default 1.
    pub j1: f64,
    /// Dynamic-surface filter time constant Θ [s]. Default 0.001.
    pub theta: f64,
    /// Surface weight j2 on λ1 (and on ∫λ1 for PBNTSMC). Default 1.
    pub j2: f64,
    /// j3: the terminal term is (1/j3)·sig^(j5/j6)(λ2). Default 10.
    pub j3: f64,
    /// Numerator j5 of the terminal exponent j5/j6. Default 7.
    pub j5: f64,
    /// Denominator j6 of the terminal exponent j5/j6. Default 5.
    pub j6: f64,
    /// Barrier gain j8. Default 1.
    pub j8: f64,
    /// Barrier width j9 on λ1 [rad] of roll, pitch, yaw. Default [0.05, 0.035, 0.01].
    pub j9: [f64; 3],
    /// Reaching-law gain j12 on √(2|Y|). Default 5.
    pub j12: f64,
    /// Reaching-law constant gain j13. Default 100.
    pub j13: f64,
    /// BSMC weight kb on λ2. Default 2.
    pub kb: f64,
    /// Boundary layer ε of sat(Y/ε). Default 0.2.
    pub epsilon: f64,
    /// Adaptation gain Gx of Ĥ (paper j13a). Default identity.
    pub gx: [[f64; 2]; 2],
    /// Adaptation gain g1 of ĥ1 (paper j14a). Default 50.
    pub g1: f64,
    /// Adaptation gain g2 of ĥ2 (paper j14b). Default 50.
    pub g2: f64,
    /// Adaptation gain GXi of Ξ̂ (paper j13b). Default identity.
    pub gxi: [[f64; 2]; 2],
    /// Projection interval [min, max] of ĥ1. Default [1, 4].
    pub h1_bounds: [f64; 2],
    /// Projection interval [min, max] of ĥ2. Default [−2, −0.25].
    pub h2_bounds: [f64; 2],
    /// Nominal airframe used by the feedback linearization (Table 1).
    pub model: Airframe,
    /// Residual rotor speed Ωr [rad/s] known to the controller. Default 0.
    pub omega_r: f64,
    /// Actuator limit [N·m]: each axis' torque saturates at ±limit and the observer integrates
    /// the saturated torque. Default none (the paper's unsaturated law).
    pub torque_limit: Option<f64>,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            law: Law::Pbntsmc,
            adapt: Adaptation::Lyapunov,
            barrier: BarrierForm::Cross,
            projection: true,
            reference: ReferenceModel::default(),
            q: [[1600.0, 0.0], [0.0, 100.0]],
            zeta: 70.0,
            j1: 1.0,
            theta: 0.001,
            j2: 1.0,
            j3: 10.0,
            j5: 7.0,
            j6: 5.0,
            j8: 1.0,
            j9: [0.05, 0.035, 0.01],
            j12: 5.0,
            j13: 100.0,
            kb: 2.0,
            epsilon: 0.2,
            gx: [[1.0, 0.0], [0.0, 1.0]],
            g1: 50.0,
            g2: 50.0,
            gxi: [[1.0, 0.0], [0.0, 1.0]],
            h1_bounds: [1.0, 4.0],
            h2_bounds: [-2.0, -0.25],
            model: Airframe::default(),
            omega_r: 0.0,
            torque_limit: None,
        }
    }
}

/// A configuration value the controller refuses, naming the field and the rule it breaks.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// Dotted name of the field, e.g. `controller.theta` or `controller.j9[2]`.
    pub field: String,
    /// The rule the value breaks, e.g. `must be > 0`.
    pub requirement: String,
    /// The offending value as written.
    pub value: String,
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} {} (got {})", self.field, self.requirement, self.value)
    }
}

impl std::error::Error for ConfigError {}

pub(crate) fn config_error(field: &str, requirement: &str, value: impl core::fmt::Debug) -> ConfigError {
    ConfigError { field: format!("controller.{field}"), requirement: requirement.to_string(), value: format!("{value:?}") }
}

type Check = Result<(), ConfigError>;

fn finite(field: &str, v: f64) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        Err(config_error(field, "must be a finite number", v))
    }
}

fn positive(field: &str, v: f64) -> Check {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(config_error(field, "must be a finite number > 0", v))
    }
}

fn non_negative(field: &str, v: f64) -> Check {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(config_error(field, "must be a finite number >= 0", v))
    }
}

fn interval(field: &str, bounds: [f64; 2], must_contain: f64) -> Check {
    let [lo, hi] = bounds;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(config_error(field, "must be [min, max] with finite min < max", bounds));
    }
    if !(lo <= must_contain && must_contain <= hi) {
        return Err(config_error(
            field,
            &format!("must contain the ideal gain {must_contain} (projection keeps the Lyapunov argument only then)"),
            bounds,
        ));
    }
    Ok(())
}

impl ControllerConfig {
    /// Its options and gains in one line, as the controller's identity publishes them.
    pub fn summary(&self) -> String {
        let r = &self.reference;
        format!(
            "adapt {:?}, barrier {:?}, projection {}, w {} zeta_r {} vr {}, zeta {}, j1 {}, theta {}, j2 {}, j3 {}, j5/j6 {}/{}, j8 {}, j9 {:?}, j12 {}, j13 {}, kb {}, eps {}, g1 {}, g2 {}",
            self.adapt, self.barrier, if self.projection { "on" } else { "off" }, r.natural_frequency, r.damping, r.input_gain,
            self.zeta, self.j1, self.theta, self.j2, self.j3, self.j5, self.j6, self.j8, self.j9, self.j12, self.j13, self.kb,
            self.epsilon, self.g1, self.g2
        )
    }

    /// Checks every field that the design does not derive; `Design::new` checks the rest.
    pub(crate) fn validate_fields(&self) -> Check {
        positive("zeta", self.zeta)?;
        positive("j1", self.j1)?;
        positive("theta", self.theta)?;
        positive("j2", self.j2)?;
        positive("j3", self.j3)?;
        positive("j5", self.j5)?;
        positive("j6", self.j6)?;
        let ratio = self.j5 / self.j6;
        if !(1.0 < ratio && ratio < 2.0) {
            return Err(config_error("j5", &format!("and controller.j6 must satisfy 1 < j5/j6 < 2 (j5/j6 = {ratio})"), self.j5));
        }
        non_negative("j8", self.j8)?;
        for (i, &v) in self.j9.iter().enumerate() {
            positive(&format!("j9[{i}]"), v)?;
        }
        non_negative("j12", self.j12)?;
        non_negative("j13", self.j13)?;
        positive("kb", self.kb)?;
        positive("epsilon", self.epsilon)?;
        non_negative("g1", self.g1)?;
        non_negative("g2", self.g2)?;
        for (name, m) in [("gx", self.gx), ("gxi", self.gxi)] {
            for (r, row) in m.iter().enumerate() {
                for (c, &v) in row.iter().enumerate() {
                    finite(&format!("{name}[{r}][{c}]"), v)?;
                }
            }
        }
        positive("reference.natural_frequency", self.reference.natural_frequency)?;
        positive("reference.damping", self.reference.damping)?;
        if !(self.reference.input_gain.is_finite() && self.reference.input_gain != 0.0) {
            return Err(config_error("reference.input_gain", "must be a finite non-zero number", self.reference.input_gain));
        }
        if let Some((name, value)) = self.model.invalid_field() {
            return Err(config_error(&format!("model.{name}"), "must be a finite number > 0", value));
        }
        finite("omega_r", self.omega_r)?;
        match self.torque_limit {
            Some(limit) => positive("torque_limit", limit),
            None => Ok(()),
        }
    }

    /// Checks the projection bounds against the ideal gains h1* and h2*.
    pub(crate) fn validate_bounds(&self, h1_star: f64, h2_star: f64) -> Check {
        interval("h1_bounds", self.h1_bounds, h1_star)?;
        interval("h2_bounds", self.h2_bounds, h2_star)
    }
}
