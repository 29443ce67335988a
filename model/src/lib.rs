//! What both sides of the attitude loop share, and nothing else: the attitude state and axis
//! names, the airframe's rigid-body parameters and model coefficients (the paper's Eq. 1–2),
//! and the second-order reference model (Eq. 8–9) that turns a set-point into the trajectory
//! the controller tracks and the plant judges against.
//!
//! Pure `Copy` data and functions: no I/O, no clock, no allocation.

mod airframe;
mod reference;
mod rotors;
mod state;

pub use airframe::{Airframe, Coefficients};
pub use reference::{Reference, ReferenceModel};
pub use rotors::{Layout, Rotors};
pub use state::{AttitudeState, Axis, AXES};
