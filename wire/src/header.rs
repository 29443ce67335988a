//! What the loops read of any world's samples: the header each state, command and diagnostics
//! sample carries ahead of its world's values, and the checks of those values that only the
//! world's own layout can make. The loops, the transport and the validation are written against
//! these traits; the paper's 3-axis samples implement them ([`PaperWire`](crate::samples::PaperWire)),
//! and so does every further world's.

use crate::samples::{STATE_FLAG_LAST, STATE_FLAG_PACED, WIRE_VERSION};
use crate::validate::StateRejection;
use bytemuck::Pod;
use core::fmt::Debug;

/// A world's state sample: the header the loops schedule, validate and answer by, and the checks
/// of the measurement it carries.
pub trait StateWire: Pod + Debug + PartialEq + Send + 'static {
    /// The wire layout version its `version` field must hold (the paper's by default).
    const VERSION: u32 = WIRE_VERSION;
    /// An all-zero sample of the current wire version, to fill in.
    fn blank() -> Self;
    /// Wire layout version.
    fn version(&self) -> u32;
    /// Bit set of `STATE_FLAG_*`.
    fn flags(&self) -> u32;
    /// Sample index k.
    fn seq(&self) -> u64;
    /// CLOCK_MONOTONIC of the publisher at publish [ns].
    fn t_pub_ns(&self) -> u64;
    /// Control period dt [ns].
    fn period_ns(&self) -> u64;
    /// Stamps a publish (again) at `t_pub_ns`.
    fn set_t_pub_ns(&mut self, t_pub_ns: u64);
    /// The checks of the measurement itself (finite, in range), made after the version's.
    fn check_values(&self) -> Result<(), StateRejection>;
    /// Whether `other` carries the same measurement: one state published twice.
    fn same_measurement(&self, other: &Self) -> bool;

    /// Whether this is the run's last sample.
    fn is_last(&self) -> bool {
        self.flags() & STATE_FLAG_LAST != 0
    }

    /// Whether the plant publishes on a wall-clock schedule (`STATE_FLAG_PACED`).
    fn is_paced(&self) -> bool {
        self.flags() & STATE_FLAG_PACED != 0
    }
}

/// A world's command sample, the controller's answer to one state: the header the plant matches
/// it to its state by, and the values the world takes.
pub trait CommandWire: Pod + Debug + PartialEq + Send + 'static {
    /// What the command carries to the world (body torques, rotor speeds); the default is zero.
    type Values: Copy + Debug + PartialEq + Default;
    /// The wire layout version its `version` field must hold (the paper's by default).
    const VERSION: u32 = WIRE_VERSION;
    /// The answer to `state` with `status` (`TORQUE_STATUS_*`) and `values`, published at `t_pub_ns`.
    fn answer<S: StateWire>(state: &S, t_pub_ns: u64, status: u32, values: Self::Values) -> Self;
    /// Wire layout version.
    fn version(&self) -> u32;
    /// `TORQUE_STATUS_*`.
    fn status(&self) -> u32;
    /// `seq` of the state this answers.
    fn seq(&self) -> u64;
    /// `t_pub_ns` of the state this answers [ns].
    fn state_t_pub_ns(&self) -> u64;
    /// CLOCK_MONOTONIC of the controller at publish [ns].
    fn t_pub_ns(&self) -> u64;
    /// The values it carries.
    fn values(&self) -> Self::Values;
    /// The same answer to a republished state: echoing `state_t_pub_ns`, stamped `t_pub_ns`.
    fn restamped(&self, state_t_pub_ns: u64, t_pub_ns: u64) -> Self;
}

/// A world's diagnostics sample: what the controller reports of one answered state, off the
/// round trip.
pub trait DiagnosticsWire: Pod + Debug + PartialEq + Send + 'static {
    /// The wire layout version its `version` field must hold (the paper's by default).
    const VERSION: u32 = WIRE_VERSION;
    /// Wire layout version.
    fn version(&self) -> u32;
    /// `seq` of the state these diagnostics belong to.
    fn seq(&self) -> u64;
    /// Whether every value it carries is finite (its version is checked apart).
    fn values_finite(&self) -> bool;
}

/// The three samples of one world's round trip, as one type to name a world's wire by.
pub trait WireSet: 'static {
    /// What the plant publishes once per period.
    type State: StateWire;
    /// What the controller answers with.
    type Command: CommandWire;
    /// What the controller reports besides.
    type Diagnostics: DiagnosticsWire;
}
