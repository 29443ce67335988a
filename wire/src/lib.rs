//! The attitude-rt wire format, without a transport: the versioned `#[repr(C)]` samples
//! ([`samples`]) and the header every world's samples share ([`header`]), the checks every receiver makes before using one and their counters
//! ([`validate`], counted by cause in a [`tally::Tally`]), and the live statistics snapshot
//! ([`statistics`]). The gateway, the fuzz
//! tests, the C header (`include/attitude_rt.h`) and any other client need only this crate; the
//! `iceoryx2` feature adds iceoryx2's `ZeroCopySend` and type names for the programs that open
//! the services (`attitude-bridge`).

pub mod fault_control;
pub mod header;
pub mod quadrotor;
pub mod samples;
pub mod statistics;
pub mod tally;
pub mod validate;
