//! The live fault service `<prefix>/faults` (docs/faults.md, "Live faults"): a request-response
//! service on which `attitude-rt fault` asks a running plant to take, clear or list faults. Its
//! own layout version, [`FAULT_CONTROL_VERSION`]; every type is `bytemuck::Pod`, no padding.

use bytemuck::{Pod, Zeroable};
#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Layout version of the fault service's payloads.
pub const FAULT_CONTROL_VERSION: u32 = 1;
/// iceoryx2 type name of [`FaultRequest`].
pub const FAULT_REQUEST_TYPE_NAME: &str = "attitude_rt::FaultRequest.v1";
/// iceoryx2 type name of [`FaultResponse`].
pub const FAULT_RESPONSE_TYPE_NAME: &str = "attitude_rt::FaultResponse.v1";

/// [`FaultRequest::op`]: take the fault in `spec`.
pub const FAULT_OP_ADD: u32 = 1;
/// [`FaultRequest::op`]: end every fault taken live, from the next sample on.
pub const FAULT_OP_CLEAR: u32 = 2;
/// [`FaultRequest::op`]: list the faults scheduled now.
pub const FAULT_OP_LIST: u32 = 3;

/// [`FaultResponse::status`]: done.
pub const FAULT_STATUS_OK: u32 = 0;
/// [`FaultResponse::status`]: refused; `message` says why; nothing changed.
pub const FAULT_STATUS_REFUSED: u32 = 1;

/// Faults a response lists at most (the plant's schedule).
pub const FAULT_SLOTS: usize = 16;

/// One fault on the wire: the codes of its target and type (their order in docs/faults.md),
/// its parameter, axes and window. Its serde form is its fields in order.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable, Serialize, Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::FaultSpec.v1"))]
pub struct FaultSpecWire {
    /// Target code: 0 angle, 1 rate, 2 actuator, 3 state_link, 4 torque_link.
    pub target: u32,
    /// Type code: 0 bias, 1 scale, 2 stuck, 3 delay, 4 noise, 5 garbage, 6 off, 7 effectiveness,
    /// 8 offset, 9 limit, 10 drop.
    pub kind: u32,
    /// Bit 0 roll, bit 1 pitch, bit 2 yaw.
    pub axes: u32,
    /// 1 if this slot holds a fault (in a response's list), else 0.
    pub present: u32,
    /// The type's parameter.
    pub value: f64,
    /// Seed of noise and drop.
    pub seed: u64,
    /// Start of the window [s]; one already past starts at the plant's next sample.
    pub start: f64,
    /// Length of the window [s].
    pub duration: f64,
}

/// A request to the fault service.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::FaultRequest.v1"))]
pub struct FaultRequest {
    /// [`FAULT_CONTROL_VERSION`].
    pub version: u32,
    /// `FAULT_OP_*`.
    pub op: u32,
    /// The fault to take (`FAULT_OP_ADD`).
    pub spec: FaultSpecWire,
}

/// The plant's answer to a [`FaultRequest`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::FaultResponse.v1"))]
pub struct FaultResponse {
    /// [`FAULT_CONTROL_VERSION`].
    pub version: u32,
    /// `FAULT_STATUS_*`.
    pub status: u32,
    /// Add: the first sample the fault covers; clear: the first sample no live fault covers;
    /// list: the plant's current sample.
    pub seq: u64,
    /// The plant's control period [ns]: sample k is at k·period_ns.
    pub period_ns: u64,
    /// The faults scheduled after the request, at their slots.
    pub faults: [FaultSpecWire; FAULT_SLOTS],
    /// Why a request was refused: UTF-8, NUL-padded.
    pub message: [u8; 128],
}

impl FaultResponse {
    /// A response of `status` at sample `seq` of a plant at `period_ns` with the schedule `faults` and a message of the
    /// `parts` one after the other (cut at a character to fit; no allocation).
    pub fn new(status: u32, seq: u64, period_ns: u64, faults: [FaultSpecWire; FAULT_SLOTS], parts: &[&str]) -> FaultResponse {
        let mut text = [0u8; 128];
        let mut used = 0;
        for part in parts {
            let mut end = part.len().min(text.len() - used);
            while !part.is_char_boundary(end) {
                end -= 1;
            }
            text[used..used + end].copy_from_slice(&part.as_bytes()[..end]);
            used += end;
        }
        FaultResponse { version: FAULT_CONTROL_VERSION, status, seq, period_ns, faults, message: text }
    }

    /// The message, up to its first NUL.
    pub fn message(&self) -> String {
        let end = self.message.iter().position(|&b| b == 0).unwrap_or(self.message.len());
        String::from_utf8_lossy(&self.message[..end]).into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::size_of;

    #[test]
    fn the_layouts_have_no_padding() {
        assert_eq!(size_of::<FaultSpecWire>(), 48);
        assert_eq!(size_of::<FaultRequest>(), 56);
        assert_eq!(size_of::<FaultResponse>(), 24 + 16 * 48 + 128);
        let r = FaultResponse::new(FAULT_STATUS_REFUSED, 7, 1_000_000, [FaultSpecWire::default(); FAULT_SLOTS], &["value", " ", "must be finite"]);
        assert_eq!(r.message(), "value must be finite");
        let long = "é".repeat(100);
        assert_eq!(FaultResponse::new(0, 0, 0, [FaultSpecWire::default(); FAULT_SLOTS], &[&long]).message(), "é".repeat(64));
    }
}
