//! The recording of a run as MCAP (`--record FILE.mcap`): what each process published and
//! received, when, and what it did with it, as ROS 2 messages (`msg/`, CDR encoded) that any
//! MCAP reader decodes. The loop hands [`Record`]s to [`Recording::push`], a wait-free ring;
//! a writer thread encodes and writes them, so that the loop never waits for the disk. A full
//! ring drops the record and counts it, per channel. [`read`] reads a file back, [`replay`]
//! reproduces a run from it. `docs/recording.md` has the channels and the definitions. The
//! recording is written against a world's messages ([`world::WorldMessages`]), and names its world
//! in its metadata; the paper's are the default.

pub mod msgs;
pub mod quadrotor_msgs;
pub mod read;
pub mod replay;
pub mod resim;
pub mod sim_tape;
mod target;
pub mod world;

use attitude_wire::samples::IdentitySample;
use attitude_wire::statistics::StatsSample;
use msgs::{EventMsg, FaultMsg, IdentityMsg, MissMsg, OutageMsg, RecordMessage, StatsMsg};
use world::{PaperMessages, Recordable, WorldMessages};

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;
pub use target::{Compression, RecordTarget};

/// The seconds of records the ring holds at the rate in force, [`RECORDS_PER_PERIOD`] a period.
pub const RING_SECONDS: u64 = 2;
/// The records a period may hand over: the state, the torque, the step or the diagnostics, and
/// one more (an event, a superseded state, a fault request).
pub const RECORDS_PER_PERIOD: u64 = 4;
/// The statistics snapshots their ring holds: ten seconds of snapshots, ten a second.
const SNAPSHOT_RING: usize = 100;
/// How long the writer sleeps when the ring is empty.
const WRITER_NAP: Duration = Duration::from_millis(1);
/// How often the writer ends its chunk and flushes the file: a process killed loses at most
/// this much of its recording.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// A channel of the recording: its topic and message type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Channel {
    /// Every state the plant published.
    PlantState,
    /// Every torque the plant took from the transport, with its fate.
    PlantTorque,
    /// Every sample of the plant: the fresh torque and what was applied.
    PlantStep,
    /// Every live fault request the plant took.
    PlantFault,
    /// The plant loop's life: controller lost, stop, withheld states.
    PlantEvent,
    /// The plant's misses (written at the end, from its journal).
    PlantMiss,
    /// The plant's outages of control (written at the end).
    PlantOutage,
    /// The plant's live statistics snapshots (`P/stats`).
    PlantStats,
    /// Every identity the controller published, as the plant took it: who was judged.
    PlantIdentity,
    /// Every state the controller took from the transport, with what it did with it.
    ControllerState,
    /// Every torque the controller sent.
    ControllerTorque,
    /// The law's diagnostics the controller sent.
    ControllerDiagnostics,
    /// The controller loop's life: plant lost, restarts, re-joins, stop.
    ControllerEvent,
    /// The controller's misses (written at the end, from its journal).
    ControllerMiss,
    /// The controller's live statistics snapshots (`P/stats`).
    ControllerStats,
}

impl Channel {
    /// Every channel, in the order of [`Channel::index`].
    pub const ALL: [Channel; 15] = [
        Channel::PlantState,
        Channel::PlantTorque,
        Channel::PlantStep,
        Channel::PlantFault,
        Channel::PlantEvent,
        Channel::PlantMiss,
        Channel::PlantOutage,
        Channel::PlantStats,
        Channel::PlantIdentity,
        Channel::ControllerState,
        Channel::ControllerTorque,
        Channel::ControllerDiagnostics,
        Channel::ControllerEvent,
        Channel::ControllerMiss,
        Channel::ControllerStats,
    ];

    /// Its position in [`Channel::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// Its topic.
    pub fn topic(self) -> &'static str {
        match self {
            Channel::PlantState => "/plant/state",
            Channel::PlantTorque => "/plant/torque",
            Channel::PlantStep => "/plant/step",
            Channel::PlantFault => "/plant/fault",
            Channel::PlantEvent => "/plant/event",
            Channel::PlantMiss => "/plant/miss",
            Channel::PlantOutage => "/plant/outage",
            Channel::PlantStats => "/plant/stats",
            Channel::PlantIdentity => "/plant/identity",
            Channel::ControllerState => "/controller/state",
            Channel::ControllerTorque => "/controller/torque",
            Channel::ControllerDiagnostics => "/controller/diagnostics",
            Channel::ControllerEvent => "/controller/event",
            Channel::ControllerMiss => "/controller/miss",
            Channel::ControllerStats => "/controller/stats",
        }
    }

    /// The channel of `topic`.
    pub fn of_topic(topic: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.topic() == topic)
    }

    /// Its message type's name and definition, in a world that records `M`.
    fn schema<M: WorldMessages>(self) -> (&'static str, &'static str) {
        fn of<M: RecordMessage>() -> (&'static str, &'static str) {
            (M::NAME, M::DEFINITION)
        }
        match self {
            Channel::PlantState | Channel::ControllerState => of::<M::State>(),
            Channel::PlantTorque | Channel::ControllerTorque => of::<M::Torque>(),
            Channel::PlantStep => of::<M::Step>(),
            Channel::PlantFault => of::<FaultMsg>(),
            Channel::PlantEvent | Channel::ControllerEvent => of::<EventMsg>(),
            Channel::PlantMiss | Channel::ControllerMiss => of::<MissMsg>(),
            Channel::PlantOutage => of::<OutageMsg>(),
            Channel::PlantIdentity => of::<IdentityMsg>(),
            Channel::ControllerDiagnostics => of::<M::Diagnostics>(),
            Channel::PlantStats | Channel::ControllerStats => of::<StatsMsg>(),
        }
    }

    /// Whether the channel belongs to `role` (sim has no live statistics).
    fn of_role(self, role: Role) -> bool {
        let plant = self.index() < Channel::ControllerState.index();
        match role {
            Role::Plant => plant,
            Role::Controller => !plant,
            Role::Sim => !matches!(self, Channel::PlantStats | Channel::ControllerStats),
        }
    }

    /// The statistics channel of `role` (sim has none).
    fn stats_of(role: Role) -> Option<Channel> {
        match role {
            Role::Plant => Some(Channel::PlantStats),
            Role::Controller => Some(Channel::ControllerStats),
            Role::Sim => None,
        }
    }
}

/// Who records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The plant process.
    Plant,
    /// The controller process.
    Controller,
    /// `sim`: both halves in one process, on simulation time.
    Sim,
}

impl Role {
    /// Its name in the file's metadata.
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Controller => "controller",
            Role::Sim => "sim",
        }
    }
}

/// What one cycle hands over: a message of a ring channel, in a world that records `M`. Plain
/// data, copied into the ring.
#[derive(Debug, Clone, Copy)]
// Copied into a ring reserved up front: boxing the large variants would allocate in the cycle.
#[allow(clippy::large_enum_variant)]
pub enum Record<M: WorldMessages = PaperMessages> {
    /// A state, on the plant's or the controller's channel.
    State(Channel, M::State),
    /// A torque, on the plant's or the controller's channel.
    Torque(Channel, M::Torque),
    /// A plant sample.
    Step(M::Step),
    /// The law's diagnostics.
    Diagnostics(M::Diagnostics),
    /// A live fault request.
    Fault(FaultMsg),
    /// A change in the loop's life, on the plant's or the controller's channel.
    Event(Channel, EventMsg),
    /// An identity the plant took, with whether it was accepted, when it came [ns] and the
    /// plant's sample then (its texts are read in the writer: nothing allocates in the loop).
    Identity(IdentitySample, bool, u64, u64),
}

impl<M: WorldMessages> Record<M> {
    /// Its channel.
    pub fn channel(&self) -> Channel {
        match self {
            Record::State(c, _) | Record::Torque(c, _) | Record::Event(c, _) => *c,
            Record::Step(_) => Channel::PlantStep,
            Record::Diagnostics(_) => Channel::ControllerDiagnostics,
            Record::Fault(_) => Channel::PlantFault,
            Record::Identity(..) => Channel::PlantIdentity,
        }
    }

    /// Its log time (CLOCK_MONOTONIC when it was seen; simulation time in sim) and its
    /// simulation time, [ns].
    fn times(&self, period_ns: u64, role: Role) -> (u64, u64) {
        let (seen, sim) = match self {
            Record::State(_, m) => m.times(period_ns),
            Record::Torque(_, m) => m.times(period_ns),
            Record::Step(m) => m.times(period_ns),
            Record::Diagnostics(m) => m.times(period_ns),
            Record::Fault(m) => (m.seen_ns, m.at_sample.saturating_mul(period_ns)),
            Record::Event(_, m) => (m.seen_ns, m.seq.saturating_mul(period_ns)),
            Record::Identity(_, _, seen_ns, seq) => (*seen_ns, seq.saturating_mul(period_ns)),
        };
        (if role == Role::Sim { sim } else { seen }, sim)
    }

    /// The message, CDR encoded.
    fn encode(&self) -> Vec<u8> {
        match self {
            Record::State(_, m) => cdr_encode(m),
            Record::Torque(_, m) => cdr_encode(m),
            Record::Step(m) => cdr_encode(m),
            Record::Diagnostics(m) => cdr_encode(m),
            Record::Fault(m) => cdr_encode(m),
            Record::Event(_, m) => cdr_encode(m),
            Record::Identity(identity, accepted, seen_ns, seq) => cdr_encode(&IdentityMsg::new(identity, *accepted, *seen_ns, *seq)),
        }
    }
}

/// `message` as CDR, little endian, with its encapsulation header.
pub fn cdr_encode(message: &impl serde::Serialize) -> Vec<u8> {
    cdr::serialize::<_, _, cdr::CdrLe>(message, cdr::Infinite).expect("the recording's messages always encode")
}

/// What to do with a record when the ring is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overflow {
    /// Count it as dropped (a real-time loop never waits for the disk).
    Drop,
    /// Wait for the writer (sim, which has no deadline).
    Wait,
}

/// What the end of a run adds to its recording: everything not handed over cycle by cycle.
#[derive(Debug, Clone, Default)]
pub struct Ending {
    /// Why the run ended, in words.
    pub exit_reason: String,
    /// The real-time settings that were in force, as the report gives them (JSON).
    pub realtime: String,
    /// The journal's misses.
    pub misses: Vec<MissMsg>,
    /// The plant's outages, each with its log time: its first cycle's CLOCK_MONOTONIC [ns].
    pub outages: Vec<(u64, OutageMsg)>,
}

/// How many records of each channel a recording wrote and dropped.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecordingSummary {
    /// Written, by channel.
    pub written: BTreeMap<&'static str, u64>,
    /// Dropped because the ring was full, by channel.
    pub dropped: BTreeMap<&'static str, u64>,
    /// The writer thread's CPU time [ns].
    pub writer_cpu_ns: u64,
    /// The file's size once finished [bytes].
    pub bytes: u64,
}

/// A recording under way, of a world that records `M`: the producer half of the ring and the
/// writer thread.
pub struct Recording<M: WorldMessages = PaperMessages> {
    ring: rtrb::Producer<Record<M>>,
    overflow: Overflow,
    dropped: [u64; Channel::ALL.len()],
    /// The statistics thread's feed, until it takes it.
    snapshots: Option<SnapshotFeed>,
    /// Snapshots the feed dropped, counted by the statistics thread.
    snapshots_dropped: Arc<AtomicU64>,
    done: Arc<AtomicBool>,
    writer: JoinHandle<io::Result<Writer>>,
    path: PathBuf,
}

/// The statistics thread's way into a recording: a ring of its own (the loop's ring has one
/// producer, the loop thread), drained by the same writer. Wait-free; a full ring drops the
/// snapshot and counts it.
pub struct SnapshotFeed {
    ring: rtrb::Producer<StatsSample>,
    dropped: Arc<AtomicU64>,
}

impl SnapshotFeed {
    /// Hands the snapshot `s` to the writer, or counts it as dropped.
    pub fn push(&mut self, s: &StatsSample) {
        if self.ring.push(*s).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The writer thread's half: the MCAP writer and the channels' ids.
struct Writer {
    mcap: mcap::Writer<BufWriter<File>>,
    ids: [u16; Channel::ALL.len()],
    written: [u64; Channel::ALL.len()],
    sequence: u32,
    role: Role,
    period_ns: u64,
    /// The writer thread's CPU time when it handed the writer back [ns].
    cpu_ns: u64,
}

fn mcap_error(path: &Path, e: mcap::McapError) -> io::Error {
    io::Error::other(format!("recording {}: {e}", path.display()))
}

/// What a host calls itself.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname").map(|s| s.trim().to_string()).unwrap_or_else(|_| "unknown".into())
}

/// Creates the MCAP file of `target` with the schema and channel of every one of `channels` of
/// a world that records `M`; returns the writer and the channels' ids, by [`Channel::index`] (0
/// for the others).
fn open_mcap<M: WorldMessages>(
    target: &RecordTarget,
    channels: impl Iterator<Item = Channel>,
) -> io::Result<(mcap::Writer<BufWriter<File>>, [u16; Channel::ALL.len()])> {
    let path = &target.path;
    let file = File::create(path).map_err(|e| io::Error::new(e.kind(), format!("cannot create {}: {e}", path.display())))?;
    let options =
        mcap::WriteOptions::new().compression(target.compression.mcap()).profile("ros2").library(concat!("attitude-rt ", env!("CARGO_PKG_VERSION")));
    let mut mcap = options.create(BufWriter::new(file)).map_err(|e| mcap_error(path, e))?;
    let mut ids = [0; Channel::ALL.len()];
    add_channels::<M>(&mut mcap, &mut ids, channels, path)?;
    Ok((mcap, ids))
}

/// Adds the schema and channel of every one of `channels` of a world that records `M` to
/// `mcap`, their ids into `ids`.
fn add_channels<M: WorldMessages>(
    mcap: &mut mcap::Writer<BufWriter<File>>,
    ids: &mut [u16; Channel::ALL.len()],
    channels: impl Iterator<Item = Channel>,
    path: &Path,
) -> io::Result<()> {
    for channel in channels {
        let (name, definition) = channel.schema::<M>();
        let schema = mcap.add_schema(name, "ros2msg", definition.as_bytes()).map_err(|e| mcap_error(path, e))?;
        ids[channel.index()] = mcap.add_channel(schema, channel.topic(), "cdr", &BTreeMap::new()).map_err(|e| mcap_error(path, e))?;
    }
    Ok(())
}

impl Writer {
    fn create<M: WorldMessages>(target: &RecordTarget, role: Role, period_ns: u64, settings_toml: &str) -> io::Result<Writer> {
        let path = &target.path;
        let (mut mcap, ids) = open_mcap::<M>(target, Channel::ALL.into_iter().filter(|c| c.of_role(role)))?;
        let metadata = BTreeMap::from([
            ("role".to_string(), role.name().to_string()),
            ("world".to_string(), M::WORLD.to_string()),
            ("program_version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
            ("wire_version".to_string(), attitude_wire::samples::WIRE_VERSION.to_string()),
            ("host".to_string(), host_name()),
            ("settings".to_string(), settings_toml.to_string()),
            ("period_ns".to_string(), period_ns.to_string()),
            ("ring_capacity".to_string(), target.capacity(period_ns).to_string()),
        ]);
        mcap.write_metadata(&mcap::records::Metadata { name: format!("attitude_rt.{}", role.name()), metadata }).map_err(|e| mcap_error(path, e))?;
        // On disk before the run starts: a process killed later leaves a file that says what ran.
        mcap.flush().map_err(|e| mcap_error(path, e))?;
        Ok(Writer { mcap, ids, written: [0; Channel::ALL.len()], sequence: 0, role, period_ns, cpu_ns: 0 })
    }

    fn write(&mut self, channel: Channel, log_time: u64, publish_time: u64, data: &[u8]) -> Result<(), mcap::McapError> {
        let header = mcap::records::MessageHeader { channel_id: self.ids[channel.index()], sequence: self.sequence, log_time, publish_time };
        self.sequence = self.sequence.wrapping_add(1);
        self.written[channel.index()] += 1;
        self.mcap.write_to_known_channel(&header, data)
    }

    fn write_record<M: WorldMessages>(&mut self, record: &Record<M>) -> Result<(), mcap::McapError> {
        let (log_time, sim) = record.times(self.period_ns, self.role);
        self.write(record.channel(), log_time, sim, &record.encode())
    }

    /// A statistics snapshot, at its publish time; its simulation time is its cycles' periods.
    fn write_snapshot(&mut self, s: &StatsSample) -> Result<(), mcap::McapError> {
        let Some(channel) = Channel::stats_of(self.role) else { return Ok(()) };
        self.write(channel, s.t_pub_ns, s.cycles.saturating_mul(self.period_ns), &cdr_encode(&StatsMsg::new(s)))
    }
}

/// The ring's capacity at a period of `period_ns`: [`RING_SECONDS`] of
/// [`RECORDS_PER_PERIOD`] records a period.
pub fn ring_capacity(period_ns: u64) -> usize {
    let periods = (RING_SECONDS * 1_000_000_000).div_ceil(period_ns.max(1));
    (periods * RECORDS_PER_PERIOD).max(1024) as usize
}

impl<M: WorldMessages> Recording<M> {
    /// Creates the file, writes its schemas, channels and the run's metadata (the resolved
    /// `settings_toml` among them), and starts the writer thread. Call it before the loop
    /// thread takes its real-time settings: the writer keeps the normal ones.
    pub fn start(target: &RecordTarget, role: Role, period_ns: u64, settings_toml: &str, overflow: Overflow) -> io::Result<Recording<M>> {
        let mut writer = Writer::create::<M>(target, role, period_ns, settings_toml)?;
        let (ring, mut from_ring) = rtrb::RingBuffer::new(target.capacity(period_ns));
        let (snapshot_ring, mut from_snapshots) = rtrb::RingBuffer::new(SNAPSHOT_RING);
        let snapshots_dropped = Arc::new(AtomicU64::new(0));
        let snapshots = Channel::stats_of(role).map(|_| SnapshotFeed { ring: snapshot_ring, dropped: Arc::clone(&snapshots_dropped) });
        let done = Arc::new(AtomicBool::new(false));
        let finished = Arc::clone(&done);
        let path = target.path.clone();
        let thread_path = path.clone();
        let writer = std::thread::Builder::new().name("recording".into()).spawn(move || {
            let mut flushed = std::time::Instant::now();
            loop {
                let last = finished.load(Ordering::Acquire);
                let mut took = false;
                while let Ok(record) = from_ring.pop() {
                    took = true;
                    writer.write_record(&record).map_err(|e| mcap_error(&thread_path, e))?;
                }
                while let Ok(snapshot) = from_snapshots.pop() {
                    took = true;
                    writer.write_snapshot(&snapshot).map_err(|e| mcap_error(&thread_path, e))?;
                }
                if last {
                    writer.cpu_ns = attitude_bridge::clock::thread_cpu_ns();
                    return Ok(writer);
                }
                if flushed.elapsed() >= FLUSH_EVERY {
                    writer.mcap.flush().map_err(|e| mcap_error(&thread_path, e))?;
                    flushed = std::time::Instant::now();
                }
                if !took {
                    std::thread::sleep(WRITER_NAP);
                }
            }
        })?;
        Ok(Recording { ring, overflow, dropped: [0; Channel::ALL.len()], snapshots, snapshots_dropped, done, writer, path })
    }

    /// The statistics thread's feed (once; `None` in sim, which has no statistics thread).
    pub fn snapshot_feed(&mut self) -> Option<SnapshotFeed> {
        self.snapshots.take()
    }

    /// The file it writes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What a full ring does with the next record from now on.
    pub fn set_overflow(&mut self, overflow: Overflow) {
        self.overflow = overflow;
    }

    /// What a full ring does with a record.
    pub fn overflow(&self) -> Overflow {
        self.overflow
    }

    /// Hands `record` to the writer: wait-free, no allocation. A full ring drops it and counts
    /// it (or, with [`Overflow::Wait`], waits for room).
    pub fn push(&mut self, record: Record<M>) {
        let mut record = record;
        loop {
            match self.ring.push(record) {
                Ok(()) => return,
                Err(rtrb::PushError::Full(back)) if self.overflow == Overflow::Wait && !self.writer.is_finished() => {
                    record = back;
                    std::thread::yield_now();
                }
                Err(rtrb::PushError::Full(back)) => {
                    self.dropped[back.channel().index()] += 1;
                    return;
                }
            }
        }
    }

    /// Ends the recording: the writer writes what is left in the ring, then `ending` (the
    /// misses, the outages, and the end's metadata with the dropped counts), and the summary.
    pub fn finish(mut self, ending: Ending) -> io::Result<RecordingSummary> {
        self.done.store(true, Ordering::Release);
        let mut writer =
            self.writer.join().map_err(|_| io::Error::other(format!("recording {}: the writer thread panicked", self.path.display())))??;
        let path = &self.path;
        let miss_channel = if writer.role == Role::Controller { Channel::ControllerMiss } else { Channel::PlantMiss };
        if writer.role != Role::Sim {
            for miss in &ending.misses {
                writer
                    .write(miss_channel, miss.t_ns, miss.seq.saturating_mul(writer.period_ns), &cdr_encode(miss))
                    .map_err(|e| mcap_error(path, e))?;
            }
        }
        if writer.role == Role::Plant {
            for (log_ns, outage) in &ending.outages {
                writer.write(Channel::PlantOutage, *log_ns, (outage.from_t * 1e9) as u64, &cdr_encode(outage)).map_err(|e| mcap_error(path, e))?;
            }
        }
        let mut summary = RecordingSummary::default();
        let mut metadata =
            BTreeMap::from([("exit_reason".to_string(), ending.exit_reason.clone()), ("realtime".to_string(), ending.realtime.clone())]);
        if let Some(stats) = Channel::stats_of(writer.role) {
            self.dropped[stats.index()] = self.snapshots_dropped.load(Ordering::Relaxed);
        }
        for channel in Channel::ALL.into_iter().filter(|c| c.of_role(writer.role)) {
            let (written, dropped) = (writer.written[channel.index()], self.dropped[channel.index()]);
            summary.written.insert(channel.topic(), written);
            summary.dropped.insert(channel.topic(), dropped);
            metadata.insert(format!("dropped{}", channel.topic()), dropped.to_string());
        }
        let name = format!("attitude_rt.{}.end", writer.role.name());
        writer.mcap.write_metadata(&mcap::records::Metadata { name, metadata }).map_err(|e| mcap_error(path, e))?;
        writer.mcap.finish().map_err(|e| mcap_error(path, e))?;
        drop(writer.mcap);
        summary.writer_cpu_ns = writer.cpu_ns;
        summary.bytes = std::fs::metadata(path).map_or(0, |m| m.len());
        Ok(summary)
    }
}
