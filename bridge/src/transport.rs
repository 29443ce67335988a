//! The iceoryx2 services between plant and controller under one prefix:
//! `<prefix>/state` and `<prefix>/torque`, each a publish-subscribe service paired with an event
//! service of the same name for wake-ups, and `<prefix>/diagnostics`, the controller's
//! telemetry, a publish-subscribe service off the round trip with buffers deep enough for an
//! observer to keep up at kilohertz rates, and `<prefix>/identity`, who the controller is.

use attitude_wire::header::WireSet;
use attitude_wire::samples::{DiagnosticsSample, IdentitySample, PaperWire, WIRE_VERSION};
use core::fmt::Debug;
use core::time::Duration;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::sample_mut_uninit::SampleMutUninit;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern;

/// Default service prefix.
pub const DEFAULT_PREFIX: &str = "attitude-rt";

/// Subscribers a service admits besides the peer: listeners and loggers of other stacks.
pub const MAX_SUBSCRIBERS: usize = 8;

/// Samples a subscriber buffers; older ones are overwritten (safe overflow).
pub const SUBSCRIBER_BUFFER: usize = 4;

/// Samples each subscriber of `<prefix>/diagnostics` buffers: a second at 1 kHz.
pub const DIAGNOSTICS_BUFFER: usize = 1024;

/// Name of the publish-subscribe and event service carrying plant state under `prefix`.
pub fn state_service_name(prefix: &str) -> String {
    format!("{prefix}/state")
}

/// Name of the publish-subscribe and event service carrying controller torque under `prefix`.
pub fn torque_service_name(prefix: &str) -> String {
    format!("{prefix}/torque")
}

/// Name of the publish-subscribe service carrying the controller's diagnostics under `prefix`.
pub fn diagnostics_service_name(prefix: &str) -> String {
    format!("{prefix}/diagnostics")
}

/// Name of the publish-subscribe service carrying the controller's identity under `prefix`.
pub fn identity_service_name(prefix: &str) -> String {
    format!("{prefix}/identity")
}

/// Name of the request-response service on which a running plant takes live faults.
pub fn fault_service_name(prefix: &str) -> String {
    format!("{prefix}/faults")
}

/// Whether an endpoint listens for the peer's wake-up events.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeUps {
    /// Create a listener: needed to block until the peer's sample arrives.
    Listen,
    /// No listener: the endpoint polls, and the peer's notify costs no system call.
    Ignore,
}

/// Which side of the loop an endpoint serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Publishes state, receives torque.
    Plant,
    /// Publishes torque, receives state.
    Controller,
}

impl Role {
    /// Lower-case name, also the iceoryx2 node name's suffix.
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Controller => "controller",
        }
    }
}

/// Why the transport could not be set up or used.
#[derive(Debug)]
pub enum TransportError {
    /// Setting up a node, service or port failed; the message says which and why.
    Setup(String),
    /// Another process already publishes on this prefix in the same role.
    RoleTaken {
        /// The role already taken.
        role: Role,
        /// The service prefix.
        prefix: String,
    },
    /// The service exists with another payload type, size or alignment (another wire version
    /// or a foreign layout).
    IncompatibleLayout {
        /// The service name.
        service: String,
        /// The payload the service was created with, when it could be read.
        found: Option<PayloadLayout>,
        /// This build's payload for the service.
        ours: PayloadLayout,
    },
    /// Sending a sample failed.
    Send(SendError),
    /// Receiving a sample failed.
    Receive(ReceiveError),
    /// Waiting on the event listener failed.
    Wait,
}

impl core::fmt::Display for TransportError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            TransportError::Setup(message) => f.write_str(message),
            TransportError::RoleTaken { role, prefix } => write!(
                f,
                "a {} is already running on prefix '{prefix}' (one {} per loop); stop it or choose another --prefix",
                role.name(),
                role.name()
            ),
            TransportError::IncompatibleLayout { service, found, ours } => {
                write!(f, "service '{service}' exists with an incompatible payload")?;
                match found {
                    Some(theirs) if theirs.type_name == ours.type_name => write!(
                        f,
                        ": type '{}' is this build's, but its size is {} bytes (alignment {}) where this build's is {} bytes (alignment {}): \
                         a foreign layout under our type name",
                        theirs.type_name, theirs.size, theirs.alignment, ours.size, ours.alignment
                    )?,
                    Some(theirs) => write!(
                        f,
                        " type '{}' ({} bytes) where this build's is '{}' ({} bytes): the peer speaks another wire version or layout, \
                         this build speaks wire version {WIRE_VERSION}",
                        theirs.type_name, theirs.size, ours.type_name, ours.size
                    )?,
                    None => write!(f, " layout: this build speaks wire version {WIRE_VERSION} ('{}', {} bytes)", ours.type_name, ours.size)?,
                }
                f.write_str("; refusing to use it")
            }
            TransportError::Send(e) => write!(f, "sending a sample failed: {e:?}"),
            TransportError::Receive(e) => write!(f, "receiving a sample failed: {e:?}"),
            TransportError::Wait => f.write_str("waiting for a wake-up event failed"),
        }
    }
}

impl std::error::Error for TransportError {}

/// The iceoryx2 configuration of `domain`: the built-in defaults, never a config file from the
/// working directory or the user's home. The default domain (`""`) is iceoryx2's own; any other
/// gets the file prefix `attrt_<domain>_`, so that its services never meet another domain's in
/// shared memory even under the same service prefix. A domain is 1 to 64 ASCII letters, digits,
/// `-` or `_`.
pub fn iceoryx2_config(domain: &str) -> Result<Config, TransportError> {
    let mut config = Config::default();
    if domain.is_empty() {
        return Ok(config);
    }
    let valid = domain.len() <= 64 && domain.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    let prefix = format!("attrt_{domain}_");
    config.global.prefix = match FileName::new(prefix.as_bytes()) {
        Ok(name) if valid => name,
        _ => return Err(TransportError::Setup(format!("domain '{domain}': 1 to 64 ASCII letters, digits, '-' or '_' expected"))),
    };
    Ok(config)
}

/// Removes what iceoryx2 keeps in `/dev/shm` of a domain after its last process ended (its
/// files `attrt_<domain>_<40 hex digits>_…`: the global management segment); call it only when
/// no process of `domain` runs any more. The hex digits keep domain `a` off domain `a_b`'s
/// files. Returns how many files went.
pub fn remove_domain_leftovers(domain: &str) -> usize {
    let prefix = format!("attrt_{domain}_");
    let of_domain = |name: &str| {
        name.strip_prefix(&prefix)
            .is_some_and(|rest| rest.len() > 41 && rest.as_bytes()[..40].iter().all(u8::is_ascii_hexdigit) && rest.as_bytes()[40] == b'_')
    };
    let mut removed = 0;
    for entry in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
        if of_domain(&entry.file_name().to_string_lossy()) && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// What the last process of a domain leaves behind is removed by it: once no node of `domain`
/// is alive (a dead one's resources are removed first), its global management segment goes
/// too. Called by each process as it ends; the default domain (`""`) is iceoryx2's own and
/// shared with other programs, so nothing of it is touched. Returns how many files went.
pub fn release_domain(domain: &str) -> usize {
    if domain.is_empty() {
        return 0;
    }
    let Ok(config) = iceoryx2_config(domain) else { return 0 };
    cleanup_dead_nodes::<ipc::Service>(&config);
    let mut in_use = false;
    let listed = Node::<ipc::Service>::list(&config, |state| {
        in_use |= !matches!(state, NodeState::Dead(_));
        CallbackProgression::Continue
    });
    if listed.is_err() || in_use {
        return 0;
    }
    remove_domain_leftovers(domain)
}

/// Silences iceoryx2's own logging below errors unless `IOX2_LOG_LEVEL` asks for more.
pub fn quiet_iceoryx2_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// Removes the stale resources of every dead iceoryx2 node (a process that died without
/// cleaning up, e.g. after SIGKILL), so that a restarted peer can take its place; returns how
/// many nodes were removed.
pub fn cleanup_dead_nodes<S: Service>(config: &Config) -> usize {
    let mut removed = 0;
    // A node list that cannot be read leaves nothing to remove.
    let _ = Node::<S>::list(config, |state| {
        if let NodeState::Dead(dead) = state {
            if dead.try_remove_stale_resources().is_ok() {
                removed += 1;
            }
        }
        CallbackProgression::Continue
    });
    removed
}

/// A payload's iceoryx2 type name, size and alignment, as a service records them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PayloadLayout {
    /// The type name (`attitude_rt::StateSample.v3`, …).
    pub type_name: String,
    /// Size [bytes].
    pub size: usize,
    /// Alignment [bytes].
    pub alignment: usize,
}

impl PayloadLayout {
    /// This build's layout of `T`.
    pub fn of<T: ZeroCopySend>() -> PayloadLayout {
        PayloadLayout {
            // SAFETY: the name is only read for a message; nothing is sent or received as `T`.
            type_name: unsafe { <T as ZeroCopySend>::type_name() }.to_string(),
            size: core::mem::size_of::<T>(),
            alignment: core::mem::align_of::<T>(),
        }
    }
}

/// The payload layout the existing service `name` was created with, if it can be read.
fn existing_payload<S: Service>(config: &Config, name: &str) -> Option<PayloadLayout> {
    let mut found = None;
    let _ = S::list(config, |details| {
        if details.static_details.name().as_str() == name {
            if let MessagingPattern::PublishSubscribe(config) = details.static_details.messaging_pattern() {
                let payload = &config.message_type_details().payload;
                found = Some(PayloadLayout { type_name: payload.type_name().to_string(), size: payload.size(), alignment: payload.alignment() });
            }
        }
        CallbackProgression::Continue
    });
    found
}

/// A payload that can travel through the services.
pub trait Payload: Debug + ZeroCopySend + Copy + 'static {}
impl<T: Debug + ZeroCopySend + Copy + 'static> Payload for T {}

/// A world's wire whose three samples iceoryx2 can carry: what the endpoints are typed by.
pub trait Wire: WireSet<State: Payload, Command: Payload, Diagnostics: Payload> {}
impl<W: WireSet<State: Payload, Command: Payload, Diagnostics: Payload>> Wire for W {}

/// The ports of an endpoint off the round trip, diagnostics and identity, by role: the
/// controller publishes them ([`TelemetryOut`]), the plant subscribes ([`TelemetryIn`]), and each
/// role's endpoint has the methods of its own ports only.
pub trait Telemetry<S: Service>: Sized {
    /// The role whose ports these are.
    const ROLE: Role;
    /// The world's diagnostics sample.
    type Diagnostics: Payload;
    /// Opens the ports on the two services.
    fn open(
        diagnostics: &publish_subscribe::PortFactory<S, Self::Diagnostics, ()>,
        identity: &publish_subscribe::PortFactory<S, IdentitySample, ()>,
        prefix: &str,
    ) -> Result<Self, TransportError>;
}

/// The controller's telemetry ports: it publishes its diagnostics and identity.
pub struct TelemetryOut<S: Service, D: Payload = DiagnosticsSample> {
    diagnostics: Publisher<S, D, ()>,
    identity: Publisher<S, IdentitySample, ()>,
}

/// The plant's telemetry ports: it receives the controller's diagnostics and identity.
pub struct TelemetryIn<S: Service, D: Payload = DiagnosticsSample> {
    diagnostics: Subscriber<S, D, ()>,
    identity: Subscriber<S, IdentitySample, ()>,
}

/// A publisher on `name` as `role`; a service that has its one publisher already is taken.
fn role_publisher<S: Service, T: Payload>(
    service: &publish_subscribe::PortFactory<S, T, ()>,
    role: Role,
    prefix: &str,
) -> Result<Publisher<S, T, ()>, TransportError> {
    use iceoryx2::port::publisher::PublisherCreateError;
    service.publisher_builder().create().map_err(|e| match e {
        PublisherCreateError::ExceedsMaxSupportedPublishers => TransportError::RoleTaken { role, prefix: prefix.to_string() },
        e => setup_error("create publisher on", &service.name().to_string(), e),
    })
}

/// A subscriber on `service`.
fn subscriber_on<S: Service, T: Payload>(service: &publish_subscribe::PortFactory<S, T, ()>) -> Result<Subscriber<S, T, ()>, TransportError> {
    service.subscriber_builder().create().map_err(|e| setup_error("create subscriber on", &service.name().to_string(), e))
}

impl<S: Service, D: Payload> Telemetry<S> for TelemetryOut<S, D> {
    const ROLE: Role = Role::Controller;
    type Diagnostics = D;

    fn open(
        diagnostics: &publish_subscribe::PortFactory<S, D, ()>,
        identity: &publish_subscribe::PortFactory<S, IdentitySample, ()>,
        prefix: &str,
    ) -> Result<Self, TransportError> {
        Ok(TelemetryOut {
            diagnostics: role_publisher(diagnostics, Role::Controller, prefix)?,
            identity: role_publisher(identity, Role::Controller, prefix)?,
        })
    }
}

impl<S: Service, D: Payload> Telemetry<S> for TelemetryIn<S, D> {
    const ROLE: Role = Role::Plant;
    type Diagnostics = D;

    fn open(
        diagnostics: &publish_subscribe::PortFactory<S, D, ()>,
        identity: &publish_subscribe::PortFactory<S, IdentitySample, ()>,
        _prefix: &str,
    ) -> Result<Self, TransportError> {
        Ok(TelemetryIn { diagnostics: subscriber_on(diagnostics)?, identity: subscriber_on(identity)? })
    }
}

/// Publishes one sample on `publisher` (loaned, written and sent at once).
fn publish_once<S: Service, T: Payload>(publisher: &Publisher<S, T, ()>, sample: &T) -> Result<(), TransportError> {
    let loaned = publisher.loan_uninit().map_err(|e| TransportError::Send(SendError::LoanError(e)))?;
    loaned.write_payload(*sample).send().map_err(TransportError::Send)?;
    Ok(())
}

/// The oldest sample buffered on `subscriber`, copied out of shared memory.
fn receive_once<S: Service, T: Payload>(subscriber: &Subscriber<S, T, ()>) -> Result<Option<T>, TransportError> {
    subscriber.receive().map(|sample| sample.map(|s| *s)).map_err(TransportError::Receive)
}

/// One side of the loop: publishes `Out` with a wake-up, receives `In`, and has its role's
/// telemetry ports `T`.
pub struct Endpoint<S: Service, Out: Payload, In: Payload, T: Telemetry<S>> {
    out_service: publish_subscribe::PortFactory<S, Out, ()>,
    in_service: publish_subscribe::PortFactory<S, In, ()>,
    publisher: Publisher<S, Out, ()>,
    next_loan: Option<Loan<S, Out>>,
    wake_service: event::PortFactory<S>,
    notifier: Notifier<S>,
    subscriber: Subscriber<S, In, ()>,
    listener: Option<Listener<S>>,
    telemetry: T,
    /// Keeps the node, which owns the ports' liveness record, for the endpoint's lifetime.
    _node: Node<S>,
}

/// A loaned, not yet written sample of the endpoint's publisher.
type Loan<S, Out> = SampleMutUninit<S, core::mem::MaybeUninit<Out>, ()>;

/// The plant's endpoint in world wire `W`: publishes state, receives commands, diagnostics and
/// identity.
pub type PlantEndpoint<S, W = PaperWire> = Endpoint<S, <W as WireSet>::State, <W as WireSet>::Command, TelemetryIn<S, <W as WireSet>::Diagnostics>>;
/// The controller's endpoint in world wire `W`: publishes commands, diagnostics and identity,
/// receives state.
pub type ControllerEndpoint<S, W = PaperWire> =
    Endpoint<S, <W as WireSet>::Command, <W as WireSet>::State, TelemetryOut<S, <W as WireSet>::Diagnostics>>;

/// A set-up failure: what could not be done to `name`, and iceoryx2's reason.
pub(crate) fn setup_error(what: &str, name: &str, e: impl Debug) -> TransportError {
    TransportError::Setup(format!("cannot {what} '{name}': {e:?}"))
}

/// A node called `name` under `config`, with iceoryx2's signal handling off (the processes
/// install their own).
pub(crate) fn open_node<S: Service>(config: &Config, name: &str) -> Result<Node<S>, TransportError> {
    let node_name: NodeName = name.try_into().map_err(|e| setup_error("use node name", name, e))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(|e| setup_error("create node", name, e))
}

fn open_pubsub<S: Service, T: Payload>(
    node: &Node<S>,
    name: &str,
    buffer: usize,
) -> Result<publish_subscribe::PortFactory<S, T, ()>, TransportError> {
    let service_name: ServiceName = name.try_into().map_err(|e| setup_error("use service name", name, e))?;
    node.service_builder(&service_name)
        .publish_subscribe::<T>()
        .max_publishers(1)
        .max_subscribers(MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(buffer)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| {
            use iceoryx2::service::builder::publish_subscribe::{
                PublishSubscribeOpenError as Open, PublishSubscribeOpenOrCreateError as OpenOrCreate,
            };
            match e {
                OpenOrCreate::PublishSubscribeOpenError(Open::IncompatibleTypes) => TransportError::IncompatibleLayout {
                    service: name.to_string(),
                    found: existing_payload::<S>(node.config(), name),
                    ours: PayloadLayout::of::<T>(),
                },
                e => setup_error("open or create service", name, e),
            }
        })
}

pub(crate) fn open_event<S: Service>(node: &Node<S>, name: &str) -> Result<event::PortFactory<S>, TransportError> {
    let service_name: ServiceName = name.try_into().map_err(|e| setup_error("use service name", name, e))?;
    node.service_builder(&service_name).event().open_or_create().map_err(|e| setup_error("open or create event service", name, e))
}

impl<S: Service, Out: Payload, In: Payload, T: Telemetry<S>> Endpoint<S, Out, In, T> {
    fn open_named(domain: &str, prefix: &str, out_name: &str, in_name: &str, wake_ups: WakeUps) -> Result<Self, TransportError> {
        let role = T::ROLE;
        let config = iceoryx2_config(domain)?;
        cleanup_dead_nodes::<S>(&config);
        let node = open_node::<S>(&config, &format!("attitude-rt-{}", role.name()))?;
        let out_service = open_pubsub::<S, Out>(&node, out_name, SUBSCRIBER_BUFFER)?;
        let in_service = open_pubsub::<S, In>(&node, in_name, SUBSCRIBER_BUFFER)?;
        let publisher = role_publisher(&out_service, role, prefix)?;
        let subscriber = subscriber_on(&in_service)?;
        let diagnostics_service = open_pubsub::<S, T::Diagnostics>(&node, &diagnostics_service_name(prefix), DIAGNOSTICS_BUFFER)?;
        let identity_service = open_pubsub::<S, IdentitySample>(&node, &identity_service_name(prefix), SUBSCRIBER_BUFFER)?;
        let telemetry = T::open(&diagnostics_service, &identity_service, prefix)?;
        let wake_service = open_event(&node, out_name)?;
        let notifier = wake_service.notifier_builder().create().map_err(|e| setup_error("create notifier on", out_name, e))?;
        let listener = match wake_ups {
            WakeUps::Listen => {
                Some(open_event(&node, in_name)?.listener_builder().create().map_err(|e| setup_error("create listener on", in_name, e))?)
            }
            WakeUps::Ignore => None,
        };
        Ok(Endpoint { out_service, in_service, publisher, next_loan: None, wake_service, notifier, subscriber, listener, telemetry, _node: node })
    }

    /// Removes the stale resources of dead nodes in this endpoint's domain (see
    /// [`cleanup_dead_nodes`]); reads iceoryx2's node list, which allocates.
    pub fn cleanup_dead_nodes(&self) -> usize {
        cleanup_dead_nodes::<S>(self._node.config())
    }

    /// Whether the peer's ports are connected: it subscribes to what we publish and publishes
    /// what we subscribe to.
    pub fn peer_connected(&self) -> bool {
        self.out_service.dynamic_config().number_of_subscribers() >= 1 && self.in_service.dynamic_config().number_of_publishers() >= 1
    }

    fn loan(&self) -> Result<Loan<S, Out>, TransportError> {
        self.publisher.loan_uninit().map_err(|e| TransportError::Send(SendError::LoanError(e)))
    }

    /// Publishes one sample into the pre-loaned chunk, wakes the peer's listener, then loans
    /// the chunk for the next sample.
    ///
    /// iceoryx2 0.10 heap-allocates a small shared state for every loaned sample; loaning
    /// ahead keeps that allocation out of the time between receiving and answering.
    pub fn send(&mut self, sample: &Out) -> Result<(), TransportError> {
        self.publish(sample)?;
        self.loan_ahead()
    }

    /// [`Endpoint::send`] without its loan of the next chunk, for a caller that awaits an
    /// answer right after publishing: it calls [`Endpoint::loan_ahead`] where it has time to
    /// spare (a chunk loaned after a sleep costs microseconds more than a warm one).
    pub fn publish(&mut self, sample: &Out) -> Result<(), TransportError> {
        let loaned = match self.next_loan.take() {
            Some(loaned) => loaned,
            None => self.loan()?,
        };
        loaned.write_payload(*sample).send().map_err(TransportError::Send)?;
        // A polling peer has no listener: skip the wake-up then; reaching nobody is not an error.
        if self.wake_service.dynamic_config().number_of_listeners() > 0 {
            let _ = self.notifier.notify();
        }
        Ok(())
    }

    /// Loans the chunk the next [`Endpoint::publish`] writes into, unless one is loaned.
    pub fn loan_ahead(&mut self) -> Result<(), TransportError> {
        if self.next_loan.is_none() {
            self.next_loan = Some(self.loan()?);
        }
        Ok(())
    }

    /// Touches what the next [`Endpoint::publish`] will touch (the pre-loaned chunk, written
    /// with `sample`, and the listener count) without publishing, so that the publish finds
    /// them in the cache.
    pub fn warm(&mut self, sample: &Out) {
        if let Some(loaned) = self.next_loan.as_mut() {
            loaned.payload_mut().write(*sample);
        }
        core::hint::black_box(self.wake_service.dynamic_config().number_of_listeners());
    }

    /// Touches the subscriber's queue, which the next [`Endpoint::try_receive`] reads, without
    /// taking anything: for a spin that does not receive meanwhile (a wait that receives reads
    /// the queue at every look anyway).
    pub fn warm_receive(&self) {
        core::hint::black_box(self.subscriber.has_samples().ok());
    }

    /// The oldest buffered sample, if any, copied out of shared memory.
    pub fn try_receive(&self) -> Result<Option<In>, TransportError> {
        receive_once(&self.subscriber)
    }

    /// Blocks until a wake-up event arrives or `timeout` passes, then drains pending events;
    /// without a listener (opened with [`WakeUps::Ignore`]) sleeps for `timeout`
    /// ([`crate::wake::wait_on`] says why it is a `ppoll`).
    pub fn wait_for_event(&self, timeout: Duration) -> Result<(), TransportError>
    where
        Listener<S>: FileDescriptorBased,
    {
        crate::wake::wait_on(self.listener.as_ref(), timeout)
    }
}

impl<S: Service, State: Payload, Command: Payload, D: Payload> Endpoint<S, State, Command, TelemetryIn<S, D>> {
    /// Opens (creating if needed) the services under `prefix` as the plant, in the default domain.
    pub fn open(prefix: &str, wake_ups: WakeUps) -> Result<Self, TransportError> {
        Self::open_in("", prefix, wake_ups)
    }

    /// Opens the services under `prefix` as the plant in `domain` (see [`iceoryx2_config`]).
    pub fn open_in(domain: &str, prefix: &str, wake_ups: WakeUps) -> Result<Self, TransportError> {
        Endpoint::open_named(domain, prefix, &state_service_name(prefix), &torque_service_name(prefix), wake_ups)
    }

    /// The oldest buffered diagnostics sample of the controller.
    pub fn try_receive_diagnostics(&self) -> Result<Option<D>, TransportError> {
        receive_once(&self.telemetry.diagnostics)
    }

    /// The oldest buffered identity sample of the controller.
    pub fn try_receive_identity(&self) -> Result<Option<IdentitySample>, TransportError> {
        receive_once(&self.telemetry.identity)
    }
}

impl<S: Service, Command: Payload, State: Payload, D: Payload> Endpoint<S, Command, State, TelemetryOut<S, D>> {
    /// Opens (creating if needed) the services under `prefix` as the controller, in the default
    /// domain.
    pub fn open(prefix: &str, wake_ups: WakeUps) -> Result<Self, TransportError> {
        Self::open_in("", prefix, wake_ups)
    }

    /// Opens the services under `prefix` as the controller in `domain` (see [`iceoryx2_config`]).
    pub fn open_in(domain: &str, prefix: &str, wake_ups: WakeUps) -> Result<Self, TransportError> {
        Endpoint::open_named(domain, prefix, &torque_service_name(prefix), &state_service_name(prefix), wake_ups)
    }

    /// Publishes the controller's diagnostics of one sample.
    pub fn publish_diagnostics(&self, sample: &D) -> Result<(), TransportError> {
        publish_once(&self.telemetry.diagnostics, sample)
    }

    /// Publishes the controller's identity.
    pub fn publish_identity(&self, sample: &IdentitySample) -> Result<(), TransportError> {
        publish_once(&self.telemetry.identity, sample)
    }
}
