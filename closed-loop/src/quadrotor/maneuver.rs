//! The quadrotor's scenarios: each a reference the flight stack follows and a disturbance the
//! airframe feels (`docs/quadrotor.md`, "Scenarios").
//!
//! A disturbance is a wrench sampled at t_k from the truth and held over the interval, like the
//! command. Where a scenario has "the uncertainty on", it is the paper's matched uncertainty
//! Ξᵀ·[η_i, ν_i] (Ξ = [−2, 0.5]) as a body torque I_i·(Ξ1 η_i + Ξ2 ν_i) on every axis; the
//! paper's chirp n(t) [rad/s²] acts on roll as the torque Ixx·n(t).

use attitude_controller::flight::outer::Setpoint;
use attitude_plant::quadrotor::External;
use attitude_plant::Disturbance;
use core::f64::consts::PI;
use serde::{Deserialize, Serialize};

/// The attitude set-points of the paper's maneuver [rad].
pub const ATTITUDE_SETPOINTS: [f64; 3] = [0.3, 0.25, 0.2];
/// The target of `position_step` [m].
pub const STEP_TARGET: [f64; 3] = [1.0, 1.0, 0.5];
/// Radius [m], period [s] and altitude [m] of `circle`.
pub const CIRCLE: [f64; 3] = [1.0, 5.0, 1.0];
/// The paper's matched uncertainty Ξ = [Ξ1 (1/s²), Ξ2 (1/s)].
pub const UNCERTAINTY: [f64; 2] = [-2.0, 0.5];
/// The gusts of `gust`: from [s], until [s], horizontal force in W [N].
pub const GUSTS: [(f64, f64, [f64; 2]); 2] = [(1.0, 3.0, [0.3, 0.0]), (3.0, 5.0, [0.0, -0.3])];

/// A named quadrotor scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum Maneuver {
    /// Hold the start under the paper's chirp (b) on roll, with the uncertainty on.
    #[default]
    Hover,
    /// The paper's set-points 0.3 / 0.25 / 0.2 rad straight to the inner loop, the outer loop
    /// holding altitude only, under chirp (b) with the uncertainty on: the airframe accelerates
    /// sideways.
    Attitude,
    /// 1 m in x and y and 0.5 m up from t = 0.
    PositionStep,
    /// A circle of radius 1 m and period 5 s at 1 m altitude, starting at the origin.
    Circle,
    /// Hold the start through steps of horizontal wind force.
    Gust,
}

/// What the flight stack is asked to follow at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference6 {
    /// Position, velocity, acceleration and yaw.
    pub setpoint: Setpoint,
    /// Attitude set-points straight to the inner loop, in `attitude` only.
    pub attitude: Option<[f64; 3]>,
}

impl Maneuver {
    /// Every scenario, in the table's order.
    pub const ALL: [Maneuver; 5] = [Maneuver::Hover, Maneuver::Attitude, Maneuver::PositionStep, Maneuver::Circle, Maneuver::Gust];

    /// The name in configs, JSON and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Maneuver::Hover => "hover",
            Maneuver::Attitude => "attitude",
            Maneuver::PositionStep => "position_step",
            Maneuver::Circle => "circle",
            Maneuver::Gust => "gust",
        }
    }

    /// The reference at `t` [s], relative to the start position `origin` [m].
    pub fn reference(self, t: f64, origin: &[f64; 3]) -> Reference6 {
        let at = |p: [f64; 3]| core::array::from_fn(|i| origin[i] + p[i]);
        let setpoint = match self {
            Maneuver::Hover | Maneuver::Attitude | Maneuver::Gust => Setpoint { position: *origin, ..Setpoint::default() },
            Maneuver::PositionStep => Setpoint { position: at(STEP_TARGET), ..Setpoint::default() },
            Maneuver::Circle => {
                let [radius, period, altitude] = CIRCLE;
                let w = 2.0 * PI / period;
                let (s, c) = (w * t).sin_cos();
                Setpoint {
                    position: at([radius * (c - 1.0), radius * s, altitude]),
                    velocity: [-radius * w * s, radius * w * c, 0.0],
                    acceleration: [-radius * w * w * c, -radius * w * w * s, 0.0],
                    yaw: 0.0,
                }
            }
        };
        Reference6 { setpoint, attitude: (self == Maneuver::Attitude).then_some(ATTITUDE_SETPOINTS) }
    }

    /// The wrench on the airframe at `t` [s], at attitude `euler` [rad] and body rates `rates`
    /// [rad/s], for body inertias `inertia` [kg·m²]; none in the calm scenarios.
    pub fn disturbance(self, t: f64, euler: &[f64; 3], rates: &[f64; 3], inertia: &[f64; 3]) -> Option<External> {
        match self {
            Maneuver::Hover | Maneuver::Attitude => {
                let chirp = Disturbance::CHIRP_B.at(t);
                let [xi1, xi2] = UNCERTAINTY;
                let torque = core::array::from_fn(|i| inertia[i] * (xi1 * euler[i] + xi2 * rates[i] + if i == 0 { chirp } else { 0.0 }));
                Some(External { force: [0.0; 3], torque })
            }
            Maneuver::Gust => {
                let [fx, fy] = GUSTS.iter().find(|(from, until, _)| (*from..*until).contains(&t)).map_or([0.0; 2], |g| g.2);
                Some(External { force: [fx, fy, 0.0], torque: [0.0; 3] })
            }
            Maneuver::PositionStep | Maneuver::Circle => None,
        }
    }
}
