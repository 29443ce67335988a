//! The live fault service `<prefix>/faults` of a running plant (docs/faults.md, "Live faults"):
//! a thread of its own serves the requests of `attitude-rt fault` and hands each to the loop
//! through a wait-free ring (rtrb); the loop answers it between cycles and hands the answer
//! back the same way. iceoryx2's request-response ports, which allocate when a client connects,
//! stay off the loop thread.

use attitude_bridge::clock::{monotonic_ns, sleep_until};
use attitude_bridge::control::ControlServer;
use attitude_bridge::transport::{fault_service_name, TransportError};
use attitude_wire::fault_control::{FaultRequest, FaultResponse, FaultSpecWire, FAULT_SLOTS, FAULT_STATUS_REFUSED};
use iceoryx2::prelude::ipc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// How often the service thread looks for requests [ns].
const POLL_NS: u64 = 1_000_000;
/// How long a request waits for the loop to answer it [ns]: a loop that stopped answers none.
const ANSWER_NS: u64 = 1_000_000_000;

/// The loop thread's end of the service.
pub(super) struct FaultDesk {
    requests: rtrb::Consumer<FaultRequest>,
    responses: rtrb::Producer<FaultResponse>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl FaultDesk {
    /// Opens `<prefix>/faults` in `domain` on a thread of its own.
    pub(super) fn start(domain: &str, prefix: &str) -> Result<FaultDesk, TransportError> {
        let (request_in, requests) = rtrb::RingBuffer::new(4);
        let (responses, response_out) = rtrb::RingBuffer::new(4);
        let stop = Arc::new(AtomicBool::new(false));
        let (opened, outcome) = std::sync::mpsc::sync_channel(1);
        let (domain, name, stopping) = (domain.to_string(), fault_service_name(prefix), stop.clone());
        let thread = std::thread::Builder::new()
            .name("faults".into())
            .spawn(move || match ControlServer::<ipc::Service, FaultRequest, FaultResponse>::open(&domain, &name) {
                Ok(server) => {
                    let _ = opened.send(Ok(()));
                    serve(&server, request_in, response_out, &stopping);
                }
                Err(e) => {
                    let _ = opened.send(Err(e));
                }
            })
            .map_err(|e| TransportError::Setup(format!("cannot start the fault service's thread: {e}")))?;
        match outcome.recv() {
            Ok(Ok(())) => Ok(FaultDesk { requests, responses, stop, thread: Some(thread) }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => Err(TransportError::Setup("the fault service's thread ended at its start".into())),
        }
    }

    /// Answers every request waiting with `answer` (in the loop, between cycles; no allocation);
    /// returns how many.
    pub(super) fn answer(&mut self, mut answer: impl FnMut(&FaultRequest) -> FaultResponse) -> usize {
        let mut answered = 0;
        while let Ok(request) = self.requests.pop() {
            let _ = self.responses.push(answer(&request));
            answered += 1;
        }
        answered
    }
}

impl Drop for FaultDesk {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The service thread: each request goes to the loop, and its answer back to the client.
fn serve(
    server: &ControlServer<ipc::Service, FaultRequest, FaultResponse>,
    mut to_loop: rtrb::Producer<FaultRequest>,
    mut from_loop: rtrb::Consumer<FaultResponse>,
    stop: &AtomicBool,
) {
    let refused = |why: &str| FaultResponse::new(FAULT_STATUS_REFUSED, 0, 0, [FaultSpecWire::default(); FAULT_SLOTS], &[why]);
    while !stop.load(Ordering::Relaxed) {
        let served = server.serve(|request| {
            if to_loop.push(*request).is_err() {
                return refused("the plant is busy with other fault requests; ask again");
            }
            let until = monotonic_ns() + ANSWER_NS;
            while monotonic_ns() < until && !stop.load(Ordering::Relaxed) {
                if let Ok(response) = from_loop.pop() {
                    return response;
                }
                sleep_until(monotonic_ns() + POLL_NS / 10);
            }
            refused("the plant's loop did not answer (its run has ended)")
        });
        if served.is_err() {
            return;
        }
        sleep_until(monotonic_ns() + POLL_NS);
    }
}
