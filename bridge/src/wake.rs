//! Blocking until a peer's wake-up event: a `ppoll` on an iceoryx2 listener's descriptor, and a
//! listener of its own for a process whose endpoint other threads share (the gateway).

use crate::clock::{monotonic_ns, sleep_until};
use crate::transport::{iceoryx2_config, open_event, open_node, setup_error, TransportError};
use core::time::Duration;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use nix::errno::Errno;
use nix::poll::{ppoll, PollFd, PollFlags};
use nix::sys::time::TimeSpec;
use std::os::fd::BorrowedFd;

/// Blocks until a wake-up event arrives at `listener` or `timeout` passes (`None`: no listener,
/// a sleep of `timeout`), then drains pending events.
///
/// The listener's own `timed_wait` is a socket receive timeout, which Linux keeps in scheduler
/// ticks: a wait of 500 µs lasted 4–8 ms (measured: a plant whose controller went silent skipped
/// 2 640 deadlines in 3 s). The wait is therefore a `ppoll` on the listener's descriptor, whose
/// timeout is a high-resolution timer, and the events are then taken without blocking.
pub(crate) fn wait_on<S: Service>(listener: Option<&Listener<S>>, timeout: Duration) -> Result<(), TransportError>
where
    Listener<S>: FileDescriptorBased,
{
    let Some(listener) = listener else {
        sleep_until(monotonic_ns() + timeout.as_nanos() as u64);
        return Ok(());
    };
    // SAFETY: the descriptor belongs to the listener, which the caller keeps open for the
    // duration of the call; it is only polled here.
    let fd = unsafe { BorrowedFd::borrow_raw(listener.file_descriptor().native_handle()) };
    let mut fds = [PollFd::new(fd, PollFlags::POLLIN)];
    match ppoll(&mut fds, Some(TimeSpec::from_duration(timeout)), None) {
        // A signal woke us: the caller checks for a stop request.
        Ok(_) | Err(Errno::EINTR) => {}
        Err(_) => return Err(TransportError::Wait),
    }
    // Level-triggered: take what is pending, so that the next wait blocks again.
    listener.try_wait(|_| {}).map_err(|_| TransportError::Wait)?;
    Ok(())
}

/// A listener of its own on the wake-up event service `name` (the service a peer notifies when
/// it publishes there), for a process that takes the samples through an endpoint opened with
/// `WakeUps::Ignore` and shared with other threads: it blocks here without holding the endpoint.
pub struct WakeUpListener<S: Service> {
    listener: Listener<S>,
    /// Keeps the node, which owns the listener's liveness record, for the listener's lifetime.
    _node: Node<S>,
}

impl<S: Service> WakeUpListener<S> {
    /// Listens on the event service `name` in iceoryx2 domain `domain` (`""`: the default).
    pub fn open_in(domain: &str, name: &str) -> Result<Self, TransportError> {
        let node = open_node::<S>(&iceoryx2_config(domain)?, "attitude-rt-wake-up")?;
        let listener = open_event(&node, name)?.listener_builder().create().map_err(|e| setup_error("create listener on", name, e))?;
        Ok(WakeUpListener { listener, _node: node })
    }

    /// Blocks until the peer's wake-up or `timeout`, then drains pending events.
    pub fn wait(&self, timeout: Duration) -> Result<(), TransportError>
    where
        Listener<S>: FileDescriptorBased,
    {
        wait_on(Some(&self.listener), timeout)
    }
}
