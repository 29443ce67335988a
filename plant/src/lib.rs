//! Quadrotor attitude dynamics as a pure library: the truth airframe with matched uncertainty,
//! external disturbances and a classical RK4 integrator with zero-order-hold torque.
//!
//! Everything here is `Copy` data stepped by pure functions: no I/O, no clock, no allocation.
//! The model is Section 1 of `docs/formulation.md` (the paper's Eq. 2 with the uncertainty
//! Ξᵀ·Δ(x) and the disturbance n(t) added to each rate equation). The state and airframe types
//! are the model crate's, shared with the controller.

mod disturbance;
mod dynamics;
pub mod faults;
pub mod quadrotor;

pub use disturbance::{Disturbance, DisturbanceAxes};
pub use dynamics::{Plant, PlantConfig, PlantConfigError, TableLength};
