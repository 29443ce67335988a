//! Forwarding between the local iceoryx2 services and Zenoh. What the network brings is handed
//! to the local side in Zenoh's own callback, on the thread that received it; what the local
//! side publishes is taken by the gateway's thread, which blocks on the local peer's wake-up
//! until then. Neither direction polls, so that on a small machine no thread of the gateway
//! takes a core from Zenoh's I/O or from the loop's two processes.

use crate::{decode, key, publisher, Flow};
use attitude_bridge::signal::stop_requested;
use attitude_bridge::transport::{state_service_name, torque_service_name, ControllerEndpoint, Payload, PlantEndpoint, TransportError, WakeUps};
use attitude_bridge::wake::WakeUpListener;
use attitude_wire::samples::{DiagnosticsSample, IdentitySample, StateSample, TorqueSample};
use bytemuck::Pod;
use iceoryx2::prelude::ipc_threadsafe;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::Wait;

/// The local services' variant: the endpoint is shared with Zenoh's callback threads.
type Local = ipc_threadsafe::Service;

/// Longest block on the local peer's wake-up: how soon a stop request is seen, and a
/// diagnostics or identity sample, which the controller publishes without a wake-up after its
/// torque, goes out when no torque follows (the run's last).
const LOCAL_WAIT: Duration = Duration::from_millis(1);

/// The samples of one service that crossed, counted from whichever thread moved them.
#[derive(Debug, Default)]
pub struct Counts {
    forwarded: AtomicU64,
    dropped: AtomicU64,
    malformed: AtomicU64,
}

impl Counts {
    /// What the report says of them.
    pub fn flow(&self) -> Flow {
        let n = |c: &AtomicU64| c.load(Ordering::Relaxed);
        Flow { forwarded: n(&self.forwarded), dropped: n(&self.dropped), malformed: n(&self.malformed) }
    }

    /// Counts one sample forwarded (`sent`) or dropped.
    fn count(&self, sent: bool) {
        let counter = if sent { &self.forwarded } else { &self.dropped };
        counter.fetch_add(1, Ordering::Relaxed);
    }
}

/// The counts of a loop's four services.
#[derive(Debug, Default)]
pub struct Flows {
    /// `P/state`.
    pub state: Arc<Counts>,
    /// `P/torque`.
    pub torque: Arc<Counts>,
    /// `P/diagnostics`.
    pub diagnostics: Arc<Counts>,
    /// `P/identity`.
    pub identity: Arc<Counts>,
}

/// Where a gateway forwards: its session, loop and local domain.
pub struct Bridge<'a> {
    /// The Zenoh session.
    pub session: &'a zenoh::Session,
    /// The loop's service prefix.
    pub prefix: &'a str,
    /// The local iceoryx2 domain.
    pub domain: &'a str,
}

/// The endpoint behind its lock (a poisoned lock still holds a whole endpoint: every use of it
/// is one call).
fn lock<T>(endpoint: &Mutex<T>) -> MutexGuard<'_, T> {
    endpoint.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Bridge<'_> {
    /// On the plant's host: states out; torques, diagnostics and identities in. Until a stop
    /// request or a local error.
    pub fn plant_side(&self, flows: &Flows) -> Result<(), String> {
        let local = ControllerEndpoint::<Local>::open_in(self.domain, self.prefix, WakeUps::Ignore).map_err(|e| e.to_string())?;
        let local = Arc::new(Mutex::new(local));
        let wake = WakeUpListener::<Local>::open_in(self.domain, &state_service_name(self.prefix)).map_err(|e| e.to_string())?;
        let state_out = self.publisher("state")?;
        let (a, b, c) = (local.clone(), local.clone(), local.clone());
        let _torques = self.incoming("torque", &flows.torque, move |t: TorqueSample| lock(&a).send(&t))?;
        let _diagnostics = self.incoming("diagnostics", &flows.diagnostics, move |d: DiagnosticsSample| lock(&b).publish_diagnostics(&d))?;
        let _identities = self.incoming("identity", &flows.identity, move |i: IdentitySample| lock(&c).publish_identity(&i))?;
        forward(&wake, || outgoing(|| lock(&local).try_receive(), &state_out, &flows.state)).map_err(|e| e.to_string())
    }

    /// On the controller's host: states in; torques, identities and diagnostics out. Until a
    /// stop request or a local error.
    pub fn controller_side(&self, flows: &Flows) -> Result<(), String> {
        let local = PlantEndpoint::<Local>::open_in(self.domain, self.prefix, WakeUps::Ignore).map_err(|e| e.to_string())?;
        let local = Arc::new(Mutex::new(local));
        let wake = WakeUpListener::<Local>::open_in(self.domain, &torque_service_name(self.prefix)).map_err(|e| e.to_string())?;
        let (torque_out, identity_out, diagnostics_out) = (self.publisher("torque")?, self.publisher("identity")?, self.publisher("diagnostics")?);
        let l = local.clone();
        let _states = self.incoming("state", &flows.state, move |s: StateSample| lock(&l).send(&s))?;
        forward(&wake, || {
            outgoing(|| lock(&local).try_receive(), &torque_out, &flows.torque)?;
            outgoing(|| lock(&local).try_receive_identity(), &identity_out, &flows.identity)?;
            outgoing(|| lock(&local).try_receive_diagnostics(), &diagnostics_out, &flows.diagnostics)
        })
        .map_err(|e| e.to_string())
    }

    fn publisher(&self, service: &str) -> Result<Publisher<'_>, String> {
        publisher(self.session, service, key(self.prefix, service)).map_err(|e| format!("cannot declare the Zenoh publisher of {service}: {e}"))
    }

    /// Hands every sample of `service` the network brings to `send`, in Zenoh's callback.
    fn incoming<T: Pod + Send>(
        &self,
        service: &str,
        counts: &Arc<Counts>,
        send: impl Fn(T) -> Result<(), TransportError> + Send + Sync + 'static,
    ) -> Result<Subscriber<()>, String> {
        let counts = counts.clone();
        self.session
            .declare_subscriber(key(self.prefix, service))
            .callback(move |sample| match decode::<T>(&sample.payload().to_bytes()) {
                Some(value) => counts.count(send(value).is_ok()),
                None => {
                    counts.malformed.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(|e| format!("cannot declare the Zenoh subscriber of {service}: {e}"))
    }
}

/// Runs `step` (every sample the local side has, out), then blocks on the local peer's wake-up,
/// until a stop request or an error.
fn forward(wake: &WakeUpListener<Local>, mut step: impl FnMut() -> Result<(), TransportError>) -> Result<(), TransportError> {
    while !stop_requested() {
        step()?;
        wake.wait(LOCAL_WAIT)?;
    }
    Ok(())
}

/// Puts every sample `receive` has onto the network.
fn outgoing<T: Payload + Pod>(
    receive: impl Fn() -> Result<Option<T>, TransportError>,
    publisher: &Publisher<'_>,
    counts: &Counts,
) -> Result<(), TransportError> {
    while let Some(sample) = receive()? {
        counts.count(publisher.put(bytemuck::bytes_of(&sample).to_vec()).wait().is_ok());
    }
    Ok(())
}
