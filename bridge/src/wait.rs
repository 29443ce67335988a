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
    Sample {
        /// The sample.
        sample: T,
        /// When this wait last found no sample, before it took this one (`None`: its first
        /// look found it, so others may be buffered behind it).
        seen_empty_ns: Option<u64>,
    },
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
        let mut seen_empty_ns = None;
        loop {
            if let Some(sample) = endpoint.try_receive()? {
                return Ok(Received::Sample { sample, seen_empty_ns });
            }
            if stop_requested() {
                return Ok(Received::Stopped);
            }
            let now = monotonic_ns();
            seen_empty_ns = Some(now);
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
    use crate::transport::{ControllerEndpoint, PlantEndpoint};
    use attitude_wire::samples::StateSample;
    use iceoryx2::prelude::ipc;

    #[test]
    fn a_wait_says_whether_and_when_it_last_found_no_sample() {
        use std::sync::atomic::{AtomicBool, Ordering};
        use std::sync::{mpsc, Arc};
        let prefix = format!("attitude-rt-test/{}/seen-empty", std::process::id());
        let (first_sent, first_is_out) = mpsc::channel();
        let looked = Arc::new(AtomicBool::new(false));
        let (opened, is_open) = mpsc::channel();
        let waiter = {
            let (prefix, looked) = (prefix.clone(), looked.clone());
            std::thread::spawn(move || {
                let mut controller = ControllerEndpoint::<ipc::Service>::open(&prefix, WakeUps::Ignore).unwrap();
                opened.send(()).unwrap();
                let mut wait = |warm: &mut dyn FnMut()| {
                    let start = monotonic_ns();
                    let received = Wait::Poll.receive(0, &mut controller, start, start + 10_000_000_000, |_| warm()).unwrap();
                    (start, received, monotonic_ns())
                };
                first_is_out.recv().unwrap();
                let (_, first, _) = wait(&mut || panic!("the buffered sample was not found at the first look"));
                // Published only once this wait has found nothing at least once.
                let (start, second, end) = wait(&mut || looked.store(true, Ordering::Release));
                (first, start, second, end)
            })
        };
        is_open.recv_timeout(Duration::from_secs(10)).expect("the controller side did not open");
        let mut plant = PlantEndpoint::<ipc::Service>::open(&prefix, WakeUps::Ignore).unwrap();
        plant.send(&StateSample { seq: 1, ..StateSample::blank() }).unwrap();
        first_sent.send(()).unwrap();
        while !looked.load(Ordering::Acquire) {
            std::thread::sleep(Duration::from_millis(1));
        }
        plant.send(&StateSample { seq: 2, ..StateSample::blank() }).unwrap();
        let (first, start, second, end) = waiter.join().unwrap();
        // Buffered before the wait: its first look found it, and others may be behind it.
        assert!(matches!(first, Received::Sample { sample, seen_empty_ns: None } if sample.seq == 1), "{first:?}");
        // Sent while the wait looked: its last empty look is within the wait.
        let Received::Sample { sample, seen_empty_ns: Some(seen) } = second else { panic!("{second:?}") };
        assert_eq!(sample.seq, 2);
        assert!((start..=end).contains(&seen), "{seen} outside the wait [{start}, {end}]");
    }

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
