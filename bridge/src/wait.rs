//! How the waiting side of the loop waits for the peer's next sample.

use crate::clock::{monotonic_ns, sleep_until};
use crate::signal::stop_requested;
use crate::transport::{Endpoint, Payload, Telemetry, TransportError, WakeUps};
use core::time::Duration;
use iceoryx2::prelude::Service;
use serde::{Deserialize, Serialize};

/// Longest single blocking wait, so that a stop request is seen promptly.
const MAX_BLOCK_NS: u64 = 50_000_000;

/// How the waiting side waits for the peer's next sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum Wait {
    /// Busy receive: lowest latency, a whole core.
    Poll,
    /// Block on the iceoryx2 listener until the peer's wake-up event.
    Event,
    /// Sleep until the sample is expected minus the hybrid margin, then busy receive.
    Hybrid,
}

/// How a wait for a sample ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Received<T> {
    /// A sample arrived.
    Sample(T),
    /// The deadline passed with no sample.
    TimedOut,
    /// SIGINT or SIGTERM arrived.
    Stopped,
}

impl Wait {
    /// Whether this way of waiting blocks on the peer's wake-up events.
    pub fn wake_ups(self) -> WakeUps {
        match self {
            Wait::Event => WakeUps::Listen,
            Wait::Poll | Wait::Hybrid => WakeUps::Ignore,
        }
    }

    /// Waits for the endpoint's next sample until `deadline_ns` (CLOCK_MONOTONIC), expecting it
    /// at `expected_ns`: `Hybrid` sleeps until `hybrid_margin_ns` before it (the others ignore
    /// the margin). While it busy-receives it calls `warm` between receives, so that the caller
    /// can keep what it does next in the cache.
    pub fn receive<S: Service, Out: Payload, In: Payload, T: Telemetry<S>>(
        self,
        hybrid_margin_ns: u64,
        endpoint: &mut Endpoint<S, Out, In, T>,
        expected_ns: u64,
        deadline_ns: u64,
        mut warm: impl FnMut(&mut Endpoint<S, Out, In, T>),
    ) -> Result<Received<In>, TransportError>
    where
        iceoryx2::port::listener::Listener<S>: iceoryx2::prelude::FileDescriptorBased,
    {
        if self == Wait::Hybrid {
            let wake = expected_ns.saturating_sub(hybrid_margin_ns).min(deadline_ns);
            if wake > monotonic_ns() {
                sleep_until(wake);
            }
        }
        loop {
            if let Some(sample) = endpoint.try_receive()? {
                return Ok(Received::Sample(sample));
            }
            if stop_requested() {
                return Ok(Received::Stopped);
            }
            let now = monotonic_ns();
            if now >= deadline_ns {
                return Ok(Received::TimedOut);
            }
            match self {
                Wait::Poll | Wait::Hybrid => {
                    warm(endpoint);
                    core::hint::spin_loop();
                }
                Wait::Event => {
                    let block = (deadline_ns - now).min(MAX_BLOCK_NS);
                    endpoint.wait_for_event(Duration::from_nanos(block))?;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::PlantEndpoint;
    use iceoryx2::prelude::ipc;

    #[test]
    fn an_event_wait_with_under_a_microsecond_left_times_out() {
        let (done, finished) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let prefix = format!("attitude-rt-test/{}/sub-microsecond", std::process::id());
            let mut endpoint = PlantEndpoint::<ipc::Service>::open(&prefix, WakeUps::Listen).unwrap();
            for left in [1, 500, 999, 1_001] {
                let now = monotonic_ns();
                let received = Wait::Event.receive(0, &mut endpoint, now, now + left, |_| {}).unwrap();
                assert_eq!(received, Received::TimedOut);
            }
            done.send(()).unwrap();
        });
        finished.recv_timeout(Duration::from_secs(5)).expect("a wait with under a microsecond left blocked");
    }
}
