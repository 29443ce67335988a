//! The flight stack's outer stages for the full quadrotor (`docs/quadrotor.md`): the position
//! loop that turns a position reference into attitude commands and a collective thrust
//! ([`outer`]), and the mixer that turns the wrench into rotor-speed commands ([`mixer`]). The
//! inner loop between them is one of the paper's laws, tracking the outer loop's attitude. The
//! attitude it flies on is the measured pose's or the IMU's ([`estimator`]).

pub mod estimator;
pub mod mixer;
pub mod outer;
pub mod stack;

#[cfg(test)]
mod tests;
