//! Peer liveness: waiting for the peer to connect and checking whether it is still there.

use super::process_error::ProcessError;
use super::seconds;
use crate::settings::{duration_ns, Settings};
use attitude_bridge::clock::{monotonic_ns, sleep_until};
use attitude_bridge::signal::stop_requested;
use attitude_bridge::transport::{Endpoint, Payload, Telemetry};
use iceoryx2::prelude::ipc;

/// Polls until the endpoint's peer has connected, or fails after the connect timeout (or at a
/// stop request).
pub(super) fn await_peer<Out: Payload, In: Payload, T: Telemetry<ipc::Service>>(
    endpoint: &Endpoint<ipc::Service, Out, In, T>,
    settings: &Settings,
    peer: &'static str,
) -> Result<(), ProcessError> {
    let start = monotonic_ns();
    let timeout_ns = duration_ns(settings.transport.connect_timeout);
    while !endpoint.peer_connected() {
        let waited = monotonic_ns() - start;
        if stop_requested() || waited > timeout_ns {
            return Err(ProcessError::NoPeer { peer, prefix: settings.prefix().to_string(), waited_s: seconds(waited.min(timeout_ns)) });
        }
        sleep_until(monotonic_ns() + 1_000_000);
    }
    Ok(())
}

/// Whether the peer is still there: dead nodes are cleaned up first, so that a killed peer's
/// ports disappear and a restarted one can take its place. Reads iceoryx2's node list, which
/// allocates: call it only after a silence, never in a steady-state cycle.
pub(super) fn peer_alive<Out: Payload, In: Payload, T: Telemetry<ipc::Service>>(endpoint: &Endpoint<ipc::Service, Out, In, T>) -> bool {
    endpoint.cleanup_dead_nodes();
    endpoint.peer_connected()
}
