//! The one closed-loop path, in two pure halves that `sim` and the two processes share,
//! written against a world ([`world::World`]): what an airframe gives the loop.
//!
//! [`PlantSide`] owns the simulation clock, the miss policy and the window in which the
//! controller's diagnostics may come; its world owns the truth, the sensors, the limits and the
//! judge, scoring tracking from its own state. A controller of the world ([`world::Control`])
//! answers each measurement with an [`Answer`]. [`simulate_world`] runs both in this process.
//! The paper's 3-axis airframe and our three laws are [`paper`]; [`simulate`] runs them.
//!
//! With them: the plant's actuation rule ([`actuation`]), the run's configuration
//! ([`sim_config`]), the paper judge's metrics ([`metrics`], [`fault_judge`]) and why a run
//! ended ([`exit`]). This crate links no transport, command-line or UI crate (the optional
//! `clap` feature only derives `clap::ValueEnum` on its option enums); the processes and the
//! program are `attitude-rt`.

pub mod actuation;
pub mod exit;
pub mod fault_judge;
pub mod metrics;
pub mod paper;
pub mod plant_side;
pub mod quadrotor;
pub mod sim_config;
pub mod simulate;
pub mod world;

#[cfg(test)]
mod tests;

pub use paper::{ControllerSide, LawSettings, Measurement, PaperAnswer, PaperWorld, Report, RunReport, TrackingVerdict};
pub use plant_side::{Aborted, Actuated, PlantSide, Progress, Stepped, SteppedOf};
pub use simulate::{aborted_reason, simulate, simulate_observed, simulate_world, Observer, SimulateError, Simulated};
pub use world::{Answer, Control, Delivery, FaultEdges, FaultedWorld, World};

use serde::{Deserialize, Serialize};

/// Magnitude beyond which a state, a torque or a controller value counts as diverged.
pub const DIVERGENCE_LIMIT: f64 = 1e3;

/// Samples the plant side keeps waiting for the controller's diagnostics before it logs them
/// as not reported (a second at 1 kHz).
pub const DIAGNOSTICS_WINDOW: usize = 1024;

/// Who found that the run diverged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergedBy {
    /// The plant: its state or the applied command left [`DIVERGENCE_LIMIT`] or became
    /// non-finite.
    Plant,
    /// The controller: its step could not stay finite or its own state left the limit.
    Controller,
}

impl DivergedBy {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            DivergedBy::Plant => "plant",
            DivergedBy::Controller => "controller",
        }
    }
}
