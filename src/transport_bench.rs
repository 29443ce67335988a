//! The transport benchmark: the round trip of one state sample out and one torque sample back
//! between two processes, over iceoryx2 and over loopback sockets, with the real payload sizes.

use attitude_bridge::clock::{monotonic_ns, process_cpu_ns, sleep_until};
use attitude_bridge::latency::{LatencyHistogram, LatencySummary};
use attitude_bridge::transport::{ControllerEndpoint, PlantEndpoint, TransportError};
use attitude_bridge::wait::{Received, Wait};
use attitude_wire::header::CommandWire;
use attitude_wire::samples::{StateSample, TorqueSample, STATE_FLAG_APPLIED, TORQUE_STATUS_OK};
use bytemuck::{bytes_of, Pod};
use core::fmt::Debug;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;
use serde::Serialize;
use std::io::{self, ErrorKind};
use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::path::Path;
use std::time::Duration;

/// A transport and the way its receiving sides wait.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Transport {
    /// iceoryx2 publish-subscribe alone, default service settings, busy receive: the floor our
    /// endpoint is compared with (no wake-up events, loan-ahead or validation).
    Iceoryx2Bare,
    /// Bare iceoryx2 paced as the real-time loop is, at its best: the measuring side sleeps to
    /// the deadline minus a margin and spins the rest with its next chunk loaned and written,
    /// the echo spins with its answer's chunk loaned ahead; the floor of the paced round trip.
    Iceoryx2BarePaced,
    /// iceoryx2 shared memory, busy receive.
    Iceoryx2Poll,
    /// iceoryx2 shared memory, blocking on the event listener.
    Iceoryx2Event,
    /// iceoryx2 shared memory, paced: sleep until the sample is expected minus a margin, poll.
    Iceoryx2Hybrid,
    /// UDP on 127.0.0.1, non-blocking busy receive.
    UdpPoll,
    /// UDP on 127.0.0.1, blocking receive.
    UdpBlocking,
    /// Unix datagram socket, non-blocking busy receive.
    UnixPoll,
    /// Unix datagram socket, blocking receive.
    UnixBlocking,
}

/// Every transport, in table order.
pub const TRANSPORTS: [Transport; 9] = [
    Transport::Iceoryx2Bare,
    Transport::Iceoryx2BarePaced,
    Transport::Iceoryx2Poll,
    Transport::Iceoryx2Event,
    Transport::Iceoryx2Hybrid,
    Transport::UdpPoll,
    Transport::UdpBlocking,
    Transport::UnixPoll,
    Transport::UnixBlocking,
];

/// Period of the paced (hybrid) round trips [ns]: 1 kHz, the control rate.
pub const HYBRID_PERIOD_NS: u64 = 1_000_000;
/// How long before the expected sample the hybrid side starts polling [ns].
pub const HYBRID_MARGIN_NS: u64 = 100_000;
/// How long before its deadline the bare paced side stops sleeping and spins [ns]: as the
/// plant's calibrated spin margin on these machines (about 250 µs).
const BARE_SPIN_MARGIN_NS: u64 = 250_000;
/// Longest wait for one answer before the benchmark fails [ns].
const ANSWER_TIMEOUT_NS: u64 = 2_000_000_000;

impl Transport {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Iceoryx2Bare => "iceoryx2-bare",
            Transport::Iceoryx2BarePaced => "iceoryx2-bare-paced",
            Transport::Iceoryx2Poll => "iceoryx2-poll",
            Transport::Iceoryx2Event => "iceoryx2-event",
            Transport::Iceoryx2Hybrid => "iceoryx2-hybrid",
            Transport::UdpPoll => "udp-poll",
            Transport::UdpBlocking => "udp-blocking",
            Transport::UnixPoll => "unix-poll",
            Transport::UnixBlocking => "unix-blocking",
        }
    }

    /// Whether the round trips are paced at [`HYBRID_PERIOD_NS`] instead of back to back.
    pub fn paced(self) -> bool {
        matches!(self, Transport::Iceoryx2Hybrid | Transport::Iceoryx2BarePaced)
    }

    fn wait(self) -> Wait {
        match self {
            Transport::Iceoryx2Event => Wait::Event,
            Transport::Iceoryx2Hybrid => Wait::Hybrid,
            _ => Wait::Poll,
        }
    }

    fn blocking(self) -> bool {
        matches!(self, Transport::UdpBlocking | Transport::UnixBlocking)
    }

    /// Whether `endpoint` is an iceoryx2 prefix (else a socket directory).
    pub fn iceoryx2(self) -> bool {
        matches!(
            self,
            Transport::Iceoryx2Bare | Transport::Iceoryx2BarePaced | Transport::Iceoryx2Poll | Transport::Iceoryx2Event | Transport::Iceoryx2Hybrid
        )
    }
}

/// A bare iceoryx2 ping-pong side: one publisher and one subscriber on services created with
/// iceoryx2's default settings, nothing of our endpoint.
struct Bare<Out: ZeroCopySend + Debug + Copy + 'static, In: ZeroCopySend + Debug + Copy + 'static> {
    out_service: publish_subscribe::PortFactory<ipc::Service, Out, ()>,
    in_service: publish_subscribe::PortFactory<ipc::Service, In, ()>,
    publisher: Publisher<ipc::Service, Out, ()>,
    subscriber: Subscriber<ipc::Service, In, ()>,
    _node: Node<ipc::Service>,
}

fn bare_error(what: &str, e: impl Debug) -> BenchError {
    BenchError::Transport(TransportError::Setup(format!("bare iceoryx2: {what}: {e:?}")))
}

impl<Out: ZeroCopySend + Debug + Copy + 'static, In: ZeroCopySend + Debug + Copy + 'static> Bare<Out, In> {
    fn open(out_name: &str, in_name: &str) -> Result<Self, BenchError> {
        let node = NodeBuilder::new().create::<ipc::Service>().map_err(|e| bare_error("node", e))?;
        let service = |name: &str| -> Result<ServiceName, BenchError> { name.try_into().map_err(|e| bare_error(name, e)) };
        let out_service =
            node.service_builder(&service(out_name)?).publish_subscribe::<Out>().open_or_create().map_err(|e| bare_error(out_name, e))?;
        let in_service = node.service_builder(&service(in_name)?).publish_subscribe::<In>().open_or_create().map_err(|e| bare_error(in_name, e))?;
        Ok(Bare {
            subscriber: in_service.subscriber_builder().create().map_err(|e| bare_error("subscriber", e))?,
            publisher: out_service.publisher_builder().create().map_err(|e| bare_error("publisher", e))?,
            out_service,
            in_service,
            _node: node,
        })
    }

    fn peer_connected(&self) -> bool {
        self.out_service.dynamic_config().number_of_subscribers() >= 1 && self.in_service.dynamic_config().number_of_publishers() >= 1
    }

    fn send(&self, sample: Out) -> Result<(), BenchError> {
        self.send_loaned(self.loan()?, sample)
    }

    fn loan(&self) -> Result<BareLoan<Out>, BenchError> {
        self.publisher.loan_uninit().map_err(|e| bare_error("loan", e))
    }

    fn send_loaned(&self, loaned: BareLoan<Out>, sample: Out) -> Result<(), BenchError> {
        loaned.write_payload(sample).send().map_err(|e| bare_error("send", e))?;
        Ok(())
    }

    /// Spins until a sample arrives; `None` after the answer timeout.
    fn receive(&self) -> Result<Option<In>, BenchError> {
        let deadline = monotonic_ns() + ANSWER_TIMEOUT_NS;
        loop {
            if let Some(sample) = self.subscriber.receive().map_err(|e| bare_error("receive", e))? {
                return Ok(Some(*sample));
            }
            if monotonic_ns() > deadline {
                return Ok(None);
            }
            core::hint::spin_loop();
        }
    }
}

/// A loaned, not yet written chunk of a bare publisher.
type BareLoan<Out> = iceoryx2::sample_mut_uninit::SampleMutUninit<ipc::Service, core::mem::MaybeUninit<Out>, ()>;

fn bare_names(endpoint: &str) -> (String, String) {
    (format!("{endpoint}/bare-state"), format!("{endpoint}/bare-torque"))
}

fn state(seq: u64) -> StateSample {
    StateSample { flags: STATE_FLAG_APPLIED, seq, t_pub_ns: monotonic_ns(), period_ns: HYBRID_PERIOD_NS, ..StateSample::blank() }
}

fn from_bytes<T: Pod>(bytes: &[u8]) -> Option<T> {
    (bytes.len() == size_of::<T>()).then(|| bytemuck::pod_read_unaligned(bytes))
}

/// A datagram socket of either family.
enum Socket {
    Udp(UdpSocket),
    Unix(UnixDatagram),
}

impl Socket {
    fn send(&self, bytes: &[u8]) -> io::Result<usize> {
        match self {
            Socket::Udp(s) => s.send(bytes),
            Socket::Unix(s) => s.send(bytes),
        }
    }

    fn recv(&self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            Socket::Udp(s) => s.recv(buf),
            Socket::Unix(s) => s.recv(buf),
        }
    }

    fn set_nonblocking(&self, on: bool) -> io::Result<()> {
        match self {
            Socket::Udp(s) => s.set_nonblocking(on),
            Socket::Unix(s) => s.set_nonblocking(on),
        }
    }

    fn set_read_timeout(&self, timeout: Duration) -> io::Result<()> {
        match self {
            Socket::Udp(s) => s.set_read_timeout(Some(timeout)),
            Socket::Unix(s) => s.set_read_timeout(Some(timeout)),
        }
    }

    /// Receives one datagram, spinning when non-blocking; `None` after the timeout.
    fn receive(&self, buf: &mut [u8], blocking: bool) -> io::Result<Option<usize>> {
        let deadline = monotonic_ns() + ANSWER_TIMEOUT_NS;
        loop {
            match self.recv(buf) {
                Ok(n) => return Ok(Some(n)),
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    if monotonic_ns() > deadline {
                        return Ok(None);
                    }
                    if !blocking {
                        std::hint::spin_loop();
                    }
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }
}

fn setup_socket(socket: &Socket, blocking: bool) -> io::Result<()> {
    socket.set_nonblocking(!blocking)?;
    if blocking {
        socket.set_read_timeout(Duration::from_nanos(ANSWER_TIMEOUT_NS))?;
    }
    Ok(())
}

/// Why a benchmark side failed.
#[derive(Debug)]
pub enum BenchError {
    /// The iceoryx2 transport failed.
    Transport(TransportError),
    /// A socket failed.
    Io(io::Error),
    /// The peer did not answer in time.
    Timeout(u64),
}

impl core::fmt::Display for BenchError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BenchError::Transport(e) => write!(f, "{e}"),
            BenchError::Io(e) => write!(f, "{e}"),
            BenchError::Timeout(seq) => write!(f, "no answer to round trip {seq} within 2 s"),
        }
    }
}

impl From<TransportError> for BenchError {
    fn from(e: TransportError) -> Self {
        BenchError::Transport(e)
    }
}

impl From<io::Error> for BenchError {
    fn from(e: io::Error) -> Self {
        BenchError::Io(e)
    }
}

/// The echoing side, run in its own process: answers `round_trips` states with a torque.
/// `endpoint` is the iceoryx2 prefix, or the socket directory for the socket transports;
/// `domain` the iceoryx2 domain of our endpoint's transports (`""`: the default one).
pub fn echo(transport: Transport, domain: &str, endpoint: &str, round_trips: u64) -> Result<(u64, u64), BenchError> {
    // CPU and wall time from the first request to the last answer.
    let mut cpu_start = 0;
    let mut wall_start = 0;
    let mut started = |seq: u64| {
        if seq == 0 {
            cpu_start = process_cpu_ns();
            wall_start = monotonic_ns();
        }
    };
    let (cpu_end, wall_end);
    match transport {
        Transport::Iceoryx2Bare | Transport::Iceoryx2BarePaced => {
            let (state_name, torque_name) = bare_names(endpoint);
            let bare = Bare::<TorqueSample, StateSample>::open(&torque_name, &state_name)?;
            // The paced echo loans its answer's chunk ahead; the back-to-back one, as bare
            // iceoryx2 is used, in the round trip.
            let mut next = if transport.paced() { Some(bare.loan()?) } else { None };
            for seq in 0..round_trips {
                let state = bare.receive()?.ok_or(BenchError::Timeout(seq))?;
                started(seq);
                let answer = TorqueSample::answer(&state, monotonic_ns(), TORQUE_STATUS_OK, [0.0; 3]);
                match next.take() {
                    Some(loaned) => {
                        bare.send_loaned(loaned, answer)?;
                        next = Some(bare.loan()?);
                    }
                    None => bare.send(answer)?,
                }
            }
            (cpu_end, wall_end) = (process_cpu_ns(), monotonic_ns());
            std::thread::sleep(Duration::from_millis(100));
        }
        Transport::Iceoryx2Poll | Transport::Iceoryx2Event | Transport::Iceoryx2Hybrid => {
            let mut ep = ControllerEndpoint::<ipc::Service>::open_in(domain, endpoint, transport.wait().wake_ups())?;
            let mut expected = monotonic_ns();
            for seq in 0..round_trips {
                let state = match transport.wait().receive(HYBRID_MARGIN_NS, &mut ep, expected, monotonic_ns() + ANSWER_TIMEOUT_NS, |_| {})? {
                    Received::Sample { sample: s, .. } => s,
                    _ => return Err(BenchError::Timeout(seq)),
                };
                started(seq);
                ep.send(&TorqueSample::answer(&state, monotonic_ns(), TORQUE_STATUS_OK, [0.0; 3]))?;
                expected = state.t_pub_ns + HYBRID_PERIOD_NS;
            }
            (cpu_end, wall_end) = (process_cpu_ns(), monotonic_ns());
            // Let the last answer be read before the publisher goes away.
            std::thread::sleep(Duration::from_millis(100));
        }
        _ => {
            let dir = Path::new(endpoint);
            let socket = match transport {
                Transport::UdpPoll | Transport::UdpBlocking => {
                    let s = UdpSocket::bind("127.0.0.1:0")?;
                    std::fs::write(dir.join("echo.port"), s.local_addr()?.port().to_string())?;
                    let port: u16 = wait_for_file(&dir.join("parent.port"))?.trim().parse().map_err(io::Error::other)?;
                    s.connect(("127.0.0.1", port))?;
                    Socket::Udp(s)
                }
                _ => {
                    let s = UnixDatagram::bind(dir.join("echo.sock"))?;
                    wait_for_file(&dir.join("parent.ready"))?;
                    s.connect(dir.join("parent.sock"))?;
                    Socket::Unix(s)
                }
            };
            setup_socket(&socket, transport.blocking())?;
            let mut buf = [0u8; 512];
            for seq in 0..round_trips {
                let n = socket.receive(&mut buf, transport.blocking())?.ok_or(BenchError::Timeout(seq))?;
                let state: StateSample = from_bytes(&buf[..n]).ok_or(BenchError::Timeout(seq))?;
                started(seq);
                socket.send(bytes_of(&TorqueSample::answer(&state, monotonic_ns(), TORQUE_STATUS_OK, [0.0; 3])))?;
            }
            (cpu_end, wall_end) = (process_cpu_ns(), monotonic_ns());
        }
    }
    Ok((cpu_end - cpu_start, wall_end - wall_start))
}

fn wait_for_file(path: &Path) -> io::Result<String> {
    let deadline = monotonic_ns() + 10 * ANSWER_TIMEOUT_NS;
    loop {
        if let Ok(text) = std::fs::read_to_string(path) {
            if !text.is_empty() {
                return Ok(text);
            }
        }
        if monotonic_ns() > deadline {
            return Err(io::Error::new(ErrorKind::TimedOut, format!("{} never appeared", path.display())));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The measuring side's result for one transport.
#[derive(Debug, Clone, Serialize)]
pub struct Measured {
    /// Round-trip percentiles.
    pub round_trip: LatencySummary,
    /// Round trips per second of wall time.
    pub round_trips_per_s: f64,
    /// CPU of the measuring process in % of a core.
    pub cpu_percent: f64,
}

/// The measuring side: sends `round_trips` states and times each answer, in iceoryx2 domain
/// `domain` as [`echo`]. `start_echo` is called once the side is ready for the echo process to
/// connect.
pub fn measure(
    transport: Transport,
    domain: &str,
    endpoint: &str,
    round_trips: u64,
    warm_up: u64,
    start_echo: impl FnOnce() -> io::Result<()>,
) -> Result<Measured, BenchError> {
    let mut histogram = LatencyHistogram::new("round_trip");
    let total = round_trips + warm_up;
    let mut cpu_start = process_cpu_ns();
    let mut wall_start = monotonic_ns();
    let mut pace = monotonic_ns();
    let mut timed = |seq: u64, histogram: &mut LatencyHistogram, round_trip_ns: u64| {
        if seq == warm_up {
            cpu_start = process_cpu_ns();
            wall_start = monotonic_ns();
        }
        if seq >= warm_up {
            histogram.record(round_trip_ns);
        }
    };
    match transport {
        Transport::Iceoryx2Bare | Transport::Iceoryx2BarePaced => {
            let (state_name, torque_name) = bare_names(endpoint);
            let bare = Bare::<StateSample, TorqueSample>::open(&state_name, &torque_name)?;
            start_echo()?;
            while !bare.peer_connected() {
                std::thread::sleep(Duration::from_millis(1));
            }
            for seq in 0..total {
                let sent = if transport.paced() {
                    pace += HYBRID_PERIOD_NS;
                    let mut next = bare.loan()?;
                    sleep_until(pace.saturating_sub(BARE_SPIN_MARGIN_NS));
                    while monotonic_ns() < pace {
                        next.payload_mut().write(state(seq));
                        core::hint::spin_loop();
                    }
                    let sent = state(seq);
                    bare.send_loaned(next, sent)?;
                    sent
                } else {
                    let sent = state(seq);
                    bare.send(sent)?;
                    sent
                };
                bare.receive()?.ok_or(BenchError::Timeout(seq))?;
                timed(seq, &mut histogram, monotonic_ns() - sent.t_pub_ns);
            }
        }
        Transport::Iceoryx2Poll | Transport::Iceoryx2Event | Transport::Iceoryx2Hybrid => {
            let mut ep = PlantEndpoint::<ipc::Service>::open_in(domain, endpoint, transport.wait().wake_ups())?;
            start_echo()?;
            while !ep.peer_connected() {
                std::thread::sleep(Duration::from_millis(1));
            }
            for seq in 0..total {
                if transport.paced() {
                    pace += HYBRID_PERIOD_NS;
                    sleep_until(pace);
                }
                let sent = state(seq);
                ep.send(&sent)?;
                let received = transport.wait().receive(HYBRID_MARGIN_NS, &mut ep, sent.t_pub_ns, sent.t_pub_ns + ANSWER_TIMEOUT_NS, |_| {})?;
                let Received::Sample { .. } = received else { return Err(BenchError::Timeout(seq)) };
                timed(seq, &mut histogram, monotonic_ns() - sent.t_pub_ns);
            }
        }
        _ => {
            let dir = Path::new(endpoint);
            let socket = match transport {
                Transport::UdpPoll | Transport::UdpBlocking => {
                    let s = UdpSocket::bind("127.0.0.1:0")?;
                    std::fs::write(dir.join("parent.port"), s.local_addr()?.port().to_string())?;
                    start_echo()?;
                    let port: u16 = wait_for_file(&dir.join("echo.port"))?.trim().parse().map_err(io::Error::other)?;
                    s.connect(("127.0.0.1", port))?;
                    Socket::Udp(s)
                }
                _ => {
                    let s = UnixDatagram::bind(dir.join("parent.sock"))?;
                    std::fs::write(dir.join("parent.ready"), "ready")?;
                    start_echo()?;
                    let deadline = monotonic_ns() + 10 * ANSWER_TIMEOUT_NS;
                    while s.connect(dir.join("echo.sock")).is_err() {
                        if monotonic_ns() > deadline {
                            return Err(BenchError::Timeout(0));
                        }
                        std::thread::sleep(Duration::from_millis(1));
                    }
                    Socket::Unix(s)
                }
            };
            setup_socket(&socket, transport.blocking())?;
            let mut buf = [0u8; 512];
            for seq in 0..total {
                let sent = state(seq);
                // The echo side may not be bound yet for the very first datagram: retry it.
                while let Err(e) = socket.send(bytes_of(&sent)) {
                    if seq > 0 || !matches!(e.kind(), ErrorKind::ConnectionRefused | ErrorKind::NotFound) {
                        return Err(e.into());
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                socket.receive(&mut buf, transport.blocking())?.ok_or(BenchError::Timeout(seq))?;
                timed(seq, &mut histogram, monotonic_ns() - sent.t_pub_ns);
            }
        }
    }
    let wall = monotonic_ns() - wall_start;
    Ok(Measured {
        round_trip: histogram.summary(),
        round_trips_per_s: round_trips as f64 * 1e9 / wall.max(1) as f64,
        cpu_percent: 100.0 * (process_cpu_ns() - cpu_start) as f64 / wall.max(1) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn table_names_are_the_command_line_names() {
        for t in TRANSPORTS {
            assert_eq!(t.to_possible_value().unwrap().get_name(), t.name());
        }
        assert_eq!(Transport::value_variants().len(), TRANSPORTS.len());
    }
}
