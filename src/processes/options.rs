//! The options of the two processes: pacing, budgets, transport and fault handling.

use attitude_closed_loop::sim_config::SimConfig;
use attitude_bridge::rt::RtRequest;
use attitude_wire::validate::PeerClock;
use attitude_bridge::wait::WaitStrategy;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// How the plant paces the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Publish state k, wait for the torque answering k, integrate, repeat, as fast as the
    /// controller answers.
    Lockstep,
    /// Publish state k at its wall-clock deadline, wait for its torque until the round-trip
    /// budget, then integrate with it (or with what the miss policy says).
    Realtime,
}

/// The time budgets every cycle is measured against [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Budgets {
    /// State publish → torque receive at the plant.
    pub round_trip_ns: u64,
    /// One control step.
    pub compute_ns: u64,
    /// Plant deadline → state publish.
    pub wake_ns: u64,
}

impl Budgets {
    /// Defaults for a period: round trip half the period, compute and wake-up a tenth.
    pub fn for_period(period_ns: u64) -> Budgets {
        Budgets {
            round_trip_ns: period_ns / 2,
            compute_ns: period_ns / 10,
            wake_ns: period_ns / 10,
        }
    }
}

/// Options of the transport and the loop, shared by both processes.
#[derive(Debug, Clone)]
pub struct LoopOptions {
    /// iceoryx2 domain (`""`: the default one; see `attitude_bridge::transport::iceoryx2_config`).
    pub domain: String,
    /// Service prefix.
    pub prefix: String,
    /// How the waiting side waits for the peer's sample.
    pub wait: WaitStrategy,
    /// With a hybrid wait: the controller measures its margin at start-up and replaces the one
    /// in `wait`.
    pub calibrate_hybrid: bool,
    /// Keep the cycle's working set in the cache while busy-waiting.
    pub warm_path: bool,
    /// How long to wait for the peer to connect at start-up [ns].
    pub connect_timeout_ns: u64,
    /// How long the peer may stay silent before the run fails [ns].
    pub peer_timeout_ns: u64,
    /// Real-time settings of the loop thread.
    pub rt: RtRequest,
    /// Budgets of every cycle.
    pub budgets: Budgets,
    /// Write the latency histograms as an HdrHistogram interval log here.
    pub hdr_log: Option<PathBuf>,
    /// Write every miss with its class and evidence as CSV here.
    pub miss_log: Option<PathBuf>,
    /// Periods without the awaited sample after which the waiting side checks whether its
    /// peer is gone (the check reads iceoryx2's node list, which allocates).
    pub silence_periods: u64,
    /// Whose clock the peer's time stamps are on.
    pub peer_clock: PeerClock,
}

/// Options of the plant process only.
#[derive(Debug, Clone)]
pub struct PlantOptions {
    /// Lockstep or real-time pacing.
    pub mode: Mode,
    /// Real-time mode: sleep to each deadline minus this, then spin [ns]; `None`: calibrated at
    /// start-up.
    pub spin_margin_ns: Option<u64>,
    /// Write the time series to this CSV file: streamed in lockstep mode, kept in memory
    /// reserved before the loop and written after it in real-time mode.
    pub csv: Option<PathBuf>,
}

/// What the controller does when the plant is gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
#[serde(rename_all = "snake_case")]
pub enum PlantLoss {
    /// Exit with an error.
    Exit,
    /// Wait for a plant to connect again; a plant that starts over (seq 0) gets a fresh
    /// controller, one that continues is picked up where it is.
    Wait,
}

/// Options of the controller process only.
#[derive(Debug, Clone, Copy)]
pub struct ControllerOptions {
    /// Reject states published longer ago than this [ns].
    pub max_state_age_ns: Option<u64>,
    /// What to do when the plant is gone.
    pub on_plant_loss: PlantLoss,
}

/// The control period of a configuration in whole nanoseconds.
pub fn period_ns(config: &SimConfig) -> u64 {
    crate::codec::nanos(config.period())
}
