//! Everything between the attitude-rt processes: the versioned wire types, the iceoryx2
//! services, and the runtime of the loop (clock, wait strategies, stop signal).
//!
//! It opens every iceoryx2 service of a loop. iceoryx2's types are also named, through this
//! crate's ports, by the `attitude-rt` process loops, live statistics, monitor and transport
//! benchmark, and by `attitude-gateway`, which bridges the services to Zenoh; the control laws,
//! the plant and the in-process closed loop (`sim`) use none of it.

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
