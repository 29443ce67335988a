//! Everything between the attitude-rt processes: the versioned wire types, the iceoryx2
//! services, and the runtime of the loop (clock, wait strategies, stop signal).
//!
//! This is the only crate that knows about iceoryx2.

pub mod attribution;
pub mod clock;
pub mod deadline;
pub mod latency;
pub mod rt;
pub mod signal;
pub mod stats;
pub mod transport;
pub mod validate;
pub mod wait;
pub mod wire;
