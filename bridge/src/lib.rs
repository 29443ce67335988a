//! The iceoryx2 services between the attitude-rt processes and the runtime of the loop (clock,
//! wait strategies, real-time settings, deadline attribution, latency histograms, stop signal).
//! The samples it carries and their checks are `attitude-wire`, which needs no iceoryx2.
//!
//! It opens every iceoryx2 service of a loop. iceoryx2's types are also named, through this
//! crate's ports, by the `attitude-rt` process loops, live statistics, monitor and transport
//! benchmark, and by `attitude-gateway`, which bridges the services to Zenoh; the control laws,
//! the plant, the wire crate and the in-process closed loop (`sim`) use none of it.

pub mod attribution;
pub mod clock;
pub mod control;
pub mod deadline;
pub mod latency;
pub mod rt;
pub mod signal;
pub mod stats;
pub mod transport;
pub mod wait;
pub mod wake;
