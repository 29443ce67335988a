//! attitude-rt: the plant and controller processes around the pure closed loop
//! (`attitude-closed-loop`), the options of a run, and the transport benchmark.
//!
//! [`processes`] holds the two loops: each cycle reads a sample from iceoryx2, steps its pure half
//! ([`attitude_closed_loop::PlantSide`] or [`attitude_closed_loop::ControllerSide`]) and writes the
//! answer, reporting what happened to one recorder. [`settings`] is every option of a run as one
//! document, [`codec`] converts between the wire samples and the libraries' types, and
//! [`transport_bench`] measures round trips over iceoryx2 and sockets. The command-line program,
//! the monitor's UI, the figures and the tables are the `attitude-rt` binary's (`src/cli/`).

pub mod codec;
pub mod exit;
pub mod processes;
pub mod quadrotor_codec;
pub mod recording;
pub mod sample_csv;
pub mod settings;
pub mod transport_bench;
