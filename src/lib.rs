//! attitude-rt: the closed-loop simulation shared by the in-process simulator and the
//! two-process runs, its configuration and its metrics.
//!
//! The control law lives in `attitude-controller`, the airframe in `attitude-plant`; this crate
//! only connects them: [`closed_loop::PlantSide`] owns the simulation clock, the plant and the
//! metrics, and accepts one [`attitude_controller::ControlOutput`] per sample, wherever the
//! controller runs.

pub mod actuation;
pub mod bench;
pub mod check;
pub mod closed_loop;
pub mod config;
pub mod exit;
pub mod figures;
pub mod metrics;
pub mod monitor;
pub mod processes;
pub mod settings;
pub mod wire;
pub mod table;
