//! Live statistics of a process (`P/stats`): the loop thread hands one [`CycleRecord`] per cycle
//! through a wait-free single-producer ring (rtrb) to a thread of its own, which keeps the
//! histograms and publishes a snapshot ten times a second. The loop never waits for the
//! statistics: a full ring drops the record, and the snapshots say how many were dropped by
//! counting fewer values than the report. With a recording, every snapshot also goes to its
//! writer (`/plant/stats`, `/controller/stats`).

use crate::recording::SnapshotFeed;
use attitude_bridge::clock::{monotonic_ns, process_cpu_ns};
use attitude_bridge::latency::LatencyHistogram;
use attitude_bridge::rt::RtReport;
use attitude_bridge::stats::StatsPublisher;
use attitude_wire::statistics::{
    StatsSample, TrackingStats, STATS_FLAG_ENDED, STATS_FLAG_FIFO, STATS_FLAG_MLOCKED, STATS_FLAG_TRACKING, STATS_HISTOGRAMS,
};
use iceoryx2::prelude::ipc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Cycles the ring holds: ten seconds at 1 kHz, a second at 10 kHz; the thread drains it ten
/// times a second.
const RING: usize = 10_000;
/// How often a snapshot is published.
const SNAPSHOT_PERIOD: Duration = Duration::from_millis(100);
/// The window of the `last_second` percentiles [ns].
const SECOND_NS: u64 = 1_000_000_000;
/// A slot of [`CycleRecord::latencies`] with no value this cycle.
const NONE: u64 = u64::MAX;

/// What one cycle hands to the statistics thread: the latencies it recorded (one slot per
/// histogram) and the loop's counters after it.
#[derive(Debug, Clone, Copy)]
pub struct CycleRecord {
    latencies: [u64; STATS_HISTOGRAMS],
    cycles: u64,
    misses: [u64; 4],
    outages: u64,
    silent_cycles: u32,
    tracking: Option<TrackingStats>,
    /// Only in the first record: the real-time settings in force (flags, FIFO priority, CPU).
    settings: Option<(u32, u32, i32)>,
}

/// The loop thread's end of the statistics: it fills a record during the cycle and pushes it
/// at the cycle's end, without allocating, locking or waiting.
pub struct StatsTap {
    producer: Option<rtrb::Producer<CycleRecord>>,
    record: CycleRecord,
    thread: Option<JoinHandle<()>>,
}

/// The real-time settings in force as snapshot fields: flags, FIFO priority, pinned CPU.
fn settings_in_force(rt: &RtReport) -> (u32, u32, i32) {
    let priority = rt.fifo_priority();
    let flags = if priority.is_some() { STATS_FLAG_FIFO } else { 0 } | if rt.memory_locked() { STATS_FLAG_MLOCKED } else { 0 };
    let cpu = rt.pinned_cpu().and_then(|c| i32::try_from(c).ok()).unwrap_or(-1);
    (flags, priority.unwrap_or(0), cpu)
}

impl StatsTap {
    /// Starts the statistics thread of a process with `template` (role, period, the names of
    /// its histograms) publishing on `P/stats` in `domain`, and handing every snapshot to
    /// `recording`'s feed; `None` (with a warning printed) when the service cannot be opened:
    /// the loop runs without live statistics.
    pub fn start(domain: &str, prefix: &str, template: StatsSample, recording: Option<SnapshotFeed>) -> Option<StatsTap> {
        let (producer, consumer) = rtrb::RingBuffer::new(RING);
        let (opened, outcome) = std::sync::mpsc::sync_channel(1);
        let (domain, prefix) = (domain.to_string(), prefix.to_string());
        // The publisher is the thread's own (iceoryx2 ports stay on the thread that made them).
        let thread = std::thread::Builder::new()
            .name("stats".into())
            .spawn(move || match StatsPublisher::<ipc::Service>::open(&domain, &prefix) {
                Ok(publisher) => {
                    let _ = opened.send(Ok(()));
                    publish_snapshots(consumer, publisher, recording, template);
                }
                Err(e) => {
                    let _ = opened.send(Err(e));
                }
            })
            .ok()?;
        match outcome.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                eprintln!("warning: no live statistics for the monitor: {e}");
                let _ = thread.join();
                return None;
            }
            Err(_) => return None,
        }
        Some(StatsTap {
            producer: Some(producer),
            record: CycleRecord {
                latencies: [NONE; STATS_HISTOGRAMS],
                cycles: 0,
                misses: [0; 4],
                outages: 0,
                silent_cycles: 0,
                tracking: None,
                settings: None,
            },
            thread: Some(thread),
        })
    }

    /// Records a latency of histogram `slot` for this cycle.
    pub fn latency(&mut self, slot: usize, ns: u64) {
        self.record.latencies[slot] = ns;
    }

    /// Sets the plant's latest sample.
    pub fn tracking(&mut self, tracking: TrackingStats) {
        self.record.tracking = Some(tracking);
    }

    /// Ends the cycle with the loop's counters: hands the record over, or drops it when the
    /// statistics thread is behind.
    pub fn end_cycle(&mut self, cycles: u64, misses: [u64; 4], outages: u64, silent_cycles: u32) {
        self.record.cycles = cycles;
        self.record.misses = misses;
        self.record.outages = outages;
        self.record.silent_cycles = silent_cycles;
        self.push();
        self.record.latencies = [NONE; STATS_HISTOGRAMS];
    }

    /// Tells the statistics thread the real-time settings in force (once, before the loop).
    pub fn settings(&mut self, rt: &RtReport) {
        self.record.settings = Some(settings_in_force(rt));
        self.push();
        self.record.settings = None;
    }

    fn push(&mut self) {
        if let Some(producer) = self.producer.as_mut() {
            let _ = producer.push(self.record);
        }
    }
}

impl Drop for StatsTap {
    /// Ends the statistics: the thread publishes a last snapshot marked ended and stops.
    fn drop(&mut self) {
        drop(self.producer.take());
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Adds one record of the loop to the `snapshot` and to the run's and the second's histograms.
fn take_record(r: &CycleRecord, snapshot: &mut StatsSample, totals: &mut [LatencyHistogram], seconds: &mut [LatencyHistogram]) {
    if let Some((flags, priority, cpu)) = r.settings {
        (snapshot.fifo_priority, snapshot.cpu) = (priority, cpu);
        snapshot.flags |= flags;
        return;
    }
    for (slot, &ns) in r.latencies.iter().enumerate().filter(|(_, &ns)| ns != NONE) {
        totals[slot].record(ns);
        seconds[slot].record(ns);
    }
    snapshot.cycles = r.cycles;
    snapshot.misses = r.misses;
    snapshot.outages = r.outages;
    snapshot.silent_cycles = r.silent_cycles;
    if let Some(t) = r.tracking {
        snapshot.tracking = t;
        snapshot.flags |= STATS_FLAG_TRACKING;
    }
}

/// The statistics thread: drains the ring into the histograms and publishes a snapshot every
/// [`SNAPSHOT_PERIOD`] (to `recording` too) until the loop's end of the ring is dropped.
fn publish_snapshots(
    mut consumer: rtrb::Consumer<CycleRecord>,
    publisher: StatsPublisher<ipc::Service>,
    mut recording: Option<SnapshotFeed>,
    mut snapshot: StatsSample,
) {
    let mut totals: Vec<LatencyHistogram> = (0..STATS_HISTOGRAMS).map(|_| LatencyHistogram::new("total")).collect();
    let mut seconds: Vec<LatencyHistogram> = (0..STATS_HISTOGRAMS).map(|_| LatencyHistogram::new("second")).collect();
    let (started, cpu_started) = (monotonic_ns(), process_cpu_ns());
    let mut second_ends = started + SECOND_NS;
    loop {
        std::thread::sleep(SNAPSHOT_PERIOD);
        let ended = consumer.is_abandoned();
        while let Ok(r) = consumer.pop() {
            take_record(&r, &mut snapshot, &mut totals, &mut seconds);
        }
        let now = monotonic_ns();
        if now >= second_ends {
            for (slot, second) in seconds.iter_mut().enumerate() {
                snapshot.histograms[slot].last_second = second.stats();
                second.reset();
            }
            second_ends = now + SECOND_NS;
        }
        for (slot, total) in totals.iter().enumerate() {
            snapshot.histograms[slot].total = total.stats();
        }
        snapshot.cpu_percent = 100.0 * process_cpu_ns().saturating_sub(cpu_started) as f64 / now.saturating_sub(started).max(1) as f64;
        snapshot.t_pub_ns = now;
        if ended {
            snapshot.flags |= STATS_FLAG_ENDED;
        }
        let _ = publisher.publish(&snapshot);
        if let Some(feed) = recording.as_mut() {
            feed.push(&snapshot);
        }
        snapshot.seq += 1;
        if ended {
            // A monitor polls ten times a second; the last snapshot dies with the publisher.
            if publisher.subscribers() > 0 {
                std::thread::sleep(2 * SNAPSHOT_PERIOD);
            }
            return;
        }
    }
}

/// A snapshot template: `role`, the period and the histograms' names, in slot order.
pub fn template(role: u32, period_ns: u64, names: &[&str]) -> StatsSample {
    let mut s = StatsSample::new(role);
    s.period_ns = period_ns;
    for (slot, name) in names.iter().enumerate() {
        let n = name.len().min(16);
        s.histograms[slot].name[..n].copy_from_slice(&name.as_bytes()[..n]);
    }
    s
}
