//! Live statistics of a running loop as they travel on `P/stats`: the [`StatsSample`] that the
//! plant and the controller each publish about ten times a second (`docs/wire-format.md`,
//! "Statistics"). The service itself is `attitude_bridge::stats`.

use bytemuck::{Pod, Zeroable};
#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Version of the statistics layout carried in every [`StatsSample`].
pub const STATS_VERSION: u32 = 1;
/// iceoryx2 type name of [`StatsSample`].
pub const STATS_TYPE_NAME: &str = "attitude_rt::StatsSample.v1";
/// `StatsSample::role` of the plant.
pub const ROLE_PLANT: u32 = 1;
/// `StatsSample::role` of the controller.
pub const ROLE_CONTROLLER: u32 = 2;
/// `StatsSample::flags` bit: the process's loop has ended; this is its last snapshot.
pub const STATS_FLAG_ENDED: u32 = 1;
/// `StatsSample::flags` bit: the plant paces the loop on a wall-clock schedule (real time).
pub const STATS_FLAG_PACED: u32 = 2;
/// `StatsSample::flags` bit: the loop thread runs under SCHED_FIFO.
pub const STATS_FLAG_FIFO: u32 = 4;
/// `StatsSample::flags` bit: the process's memory is locked.
pub const STATS_FLAG_MLOCKED: u32 = 8;
/// `StatsSample::flags` bit: `tracking` holds the plant's latest sample.
pub const STATS_FLAG_TRACKING: u32 = 16;
/// Histograms per snapshot.
pub const STATS_HISTOGRAMS: usize = 3;

/// Percentiles of one latency histogram [ns] (all 0 while it is empty): the one latency
/// summary of the project, in the live statistics, the reports (`attitude_bridge::latency::LatencySummary`
/// names one) and the benchmarks.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable, Serialize, Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::LatencyStats.v1"))]
pub struct LatencyStats {
    /// Values recorded.
    pub count: u64,
    /// Median.
    pub p50_ns: u64,
    /// 90th percentile.
    pub p90_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p99_9_ns: u64,
    /// 99.99th percentile.
    pub p99_99_ns: u64,
    /// Largest value.
    pub max_ns: u64,
}

impl LatencyStats {
    /// p50, p90, p99, p99.9, p99.99 and max [ns].
    pub fn percentiles_ns(&self) -> [u64; 6] {
        [self.p50_ns, self.p90_ns, self.p99_ns, self.p99_9_ns, self.p99_99_ns, self.max_ns]
    }

    /// p50, p90, p99, p99.9, p99.99 and max [µs], for the columns of a table.
    pub fn percentiles_us(&self) -> [f64; 6] {
        self.percentiles_ns().map(|ns| ns as f64 / 1000.0)
    }
}

/// One named histogram: since the loop started and over the last whole second.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::HistogramStats.v1"))]
pub struct HistogramStats {
    /// The histogram's name, ASCII, zero-padded (`round_trip`, `wake_up_error`, `compute`, …).
    pub name: [u8; 16],
    /// Since the loop's first cycle.
    pub total: LatencyStats,
    /// Over the last whole second.
    pub last_second: LatencyStats,
}

impl HistogramStats {
    /// The name as text (empty for an unused slot).
    pub fn name(&self) -> &str {
        let end = self.name.iter().position(|&b| b == 0).unwrap_or(self.name.len());
        core::str::from_utf8(&self.name[..end]).unwrap_or("")
    }
}

/// What the plant measured at its latest sample, per axis roll, pitch, yaw.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::TrackingStats.v1"))]
pub struct TrackingStats {
    /// Simulation time of the sample [s].
    pub t: f64,
    /// Angle x1 [rad].
    pub angle: [f64; 3],
    /// Set-point θd [rad].
    pub setpoint: [f64; 3],
    /// The plant's reference ψ1 [rad].
    pub reference: [f64; 3],
    /// Torque applied [N·m].
    pub torque: [f64; 3],
    /// Angle limits kc (the barrier of the plots) [rad].
    pub angle_limit: [f64; 3],
    /// Largest torque the plant accepts [N·m].
    pub torque_limit: f64,
}

/// One process's snapshot of its loop (the plant's or the controller's, `role`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::StatsSample.v1"))]
pub struct StatsSample {
    /// Layout version, [`STATS_VERSION`].
    pub version: u32,
    /// [`ROLE_PLANT`] or [`ROLE_CONTROLLER`].
    pub role: u32,
    /// Snapshot index, from 0.
    pub seq: u64,
    /// CLOCK_MONOTONIC at publish [ns].
    pub t_pub_ns: u64,
    /// Control period [ns].
    pub period_ns: u64,
    /// Cycles so far: states published (plant) or received (controller).
    pub cycles: u64,
    /// Bit set of `STATS_FLAG_*`.
    pub flags: u32,
    /// SCHED_FIFO priority of the loop thread (0: none).
    pub fifo_priority: u32,
    /// CPU the loop thread is pinned to, −1 when not pinned.
    pub cpu: i32,
    /// Consecutive cycles without the peer's sample now (0: none missing).
    pub silent_cycles: u32,
    /// CPU used by the process since the loop started, % of one core.
    pub cpu_percent: f64,
    /// Latency histograms (plant: `round_trip`, `wake_up_error`, `period_jitter`; controller:
    /// `compute`, `state_one_way`; unused slots have an empty name).
    pub histograms: [HistogramStats; STATS_HISTOGRAMS],
    /// Deadline misses so far by class: own_overrun, preempted, machine_stall, peer_late.
    pub misses: [u64; 4],
    /// Outages so far (plant: silences of `--miss-limit` states; controller: plants lost).
    pub outages: u64,
    /// The plant's latest sample (with `STATS_FLAG_TRACKING`).
    pub tracking: TrackingStats,
}

impl StatsSample {
    /// An empty snapshot of `role`.
    pub fn new(role: u32) -> StatsSample {
        StatsSample { version: STATS_VERSION, role, cpu: -1, ..Zeroable::zeroed() }
    }

    /// The histogram named `name`, if this snapshot has one.
    pub fn histogram(&self, name: &str) -> Option<&HistogramStats> {
        self.histograms.iter().find(|h| h.name() == name)
    }

    /// Whether this is the process's last snapshot.
    pub fn ended(&self) -> bool {
        self.flags & STATS_FLAG_ENDED != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{offset_of, size_of};

    #[test]
    fn layout_is_the_documented_abi() {
        assert_eq!(size_of::<LatencyStats>(), 56);
        assert_eq!(size_of::<HistogramStats>(), 128);
        assert_eq!(size_of::<TrackingStats>(), 136);
        assert_eq!(offset_of!(StatsSample, cpu), 48);
        assert_eq!(offset_of!(StatsSample, cpu_percent), 56);
        assert_eq!(offset_of!(StatsSample, histograms), 64);
        assert_eq!(offset_of!(StatsSample, misses), 448);
        assert_eq!(offset_of!(StatsSample, outages), 480);
        assert_eq!(offset_of!(StatsSample, tracking), 488);
        assert_eq!(size_of::<StatsSample>(), 624);
    }

    #[test]
    #[cfg(feature = "iceoryx2")]
    fn the_type_name_is_the_published_constant() {
        assert_eq!(unsafe { StatsSample::type_name() }, STATS_TYPE_NAME);
    }

    #[test]
    fn histograms_are_found_by_name() {
        let mut s = StatsSample::new(ROLE_PLANT);
        s.histograms[1].name[..10].copy_from_slice(b"round_trip");
        s.histograms[1].total.count = 7;
        assert_eq!(s.histogram("round_trip").map(|h| h.total.count), Some(7));
        assert!(s.histogram("compute").is_none());
        assert_eq!((s.version, s.cpu, s.ended()), (STATS_VERSION, -1, false));
    }
}
