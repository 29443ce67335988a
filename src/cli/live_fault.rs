//! `fault`: asks a running plant to take, clear or list faults over its live fault service
//! `<prefix>/faults` (docs/faults.md, "Live faults").

use super::args::FaultArgs;
use super::Failure;
use attitude_bridge::control::request;
use attitude_bridge::transport::{fault_service_name, DEFAULT_PREFIX};
use attitude_closed_loop::sim_config::parse_fault;
use attitude_plant::faults::FaultSpec;
use attitude_rt::codec::{fault_from_wire, fault_wire};
use attitude_rt::exit::ExitCause;
use attitude_wire::fault_control::{
    FaultRequest, FaultResponse, FaultSpecWire, FAULT_CONTROL_VERSION, FAULT_OP_ADD, FAULT_OP_CLEAR, FAULT_OP_LIST, FAULT_STATUS_OK,
};
use iceoryx2::prelude::ipc;
use std::time::Duration;

/// How long the plant has to answer: it serves requests once per cycle.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(2);

/// A live spec: `--fault`'s form, where `start` defaults to the plant's next sample and
/// `duration` to "until `--clear`".
fn live_spec(spec: &str) -> Result<FaultSpecWire, Failure> {
    let mut full = spec.to_string();
    for (key, default) in [("start", "0"), ("duration", "1e9")] {
        if !spec.split(',').any(|pair| pair.trim_start().starts_with(&format!("{key}="))) {
            full.push_str(&format!(",{key}={default}"));
        }
    }
    parse_fault(&full).map(|f| fault_wire(&f)).map_err(|e| Failure::Usage(e.replacen(&full, spec, 1)))
}

/// `attitude-rt fault`.
pub fn fault(args: &FaultArgs) -> Result<(), Failure> {
    let (op, spec) = match (&args.spec, args.clear, args.list) {
        (Some(spec), false, false) => (FAULT_OP_ADD, live_spec(spec)?),
        (None, true, false) => (FAULT_OP_CLEAR, FaultSpecWire::default()),
        (None, false, true) => (FAULT_OP_LIST, FaultSpecWire::default()),
        _ => return Err(Failure::Usage("give one of SPEC, --clear or --list".into())),
    };
    let prefix = args.prefix.as_deref().unwrap_or(DEFAULT_PREFIX);
    let name = fault_service_name(prefix);
    let domain = args.domain.as_deref().unwrap_or("");
    let asked = FaultRequest { version: FAULT_CONTROL_VERSION, op, spec };
    let response: FaultResponse = request::<ipc::Service, _, _>(domain, &name, asked, ANSWER_TIMEOUT)
        .map_err(|e| Failure::Run(e.to_string()))?
        .ok_or_else(|| Failure::Ended(ExitCause::NoPeer, format!("no plant answered on {name} within {} s", ANSWER_TIMEOUT.as_secs())))?;
    if response.status != FAULT_STATUS_OK {
        return Err(Failure::Usage(format!("the plant refused the fault: {}", response.message())));
    }
    match op {
        FAULT_OP_ADD => println!("taken: in effect from sample {}", response.seq),
        FAULT_OP_CLEAR => println!("cleared: no live fault from sample {} on", response.seq),
        _ => println!("at sample {}:", response.seq),
    }
    for (slot, _, line) in listed(&response) {
        println!("fault {slot}: {line}");
    }
    Ok(())
}

/// The faults of a response: slot, whether it covers the plant's current sample, and the spec.
fn listed(response: &FaultResponse) -> Vec<(usize, bool, String)> {
    response
        .faults
        .iter()
        .enumerate()
        .filter(|(_, w)| w.present != 0)
        .filter_map(|(slot, wire)| {
            let f = fault_from_wire(wire)?;
            let (start, end) = f.window_ns();
            let now = (response.period_ns > 0).then(|| response.seq.saturating_mul(response.period_ns));
            let active = now.is_some_and(|t| start <= t && t < end);
            Some((slot, active, spec_text(&f)))
        })
        .collect()
}

/// The faults the plant on `prefix` holds, each with whether it is in effect now; `None` when no
/// plant answered within `timeout`.
pub fn list_faults(domain: &str, prefix: &str, timeout: Duration) -> Option<Vec<(bool, String)>> {
    let asked = FaultRequest { version: FAULT_CONTROL_VERSION, op: FAULT_OP_LIST, spec: FaultSpecWire::default() };
    let response: FaultResponse = request::<ipc::Service, _, _>(domain, &fault_service_name(prefix), asked, timeout).ok()??;
    (response.status == FAULT_STATUS_OK).then(|| listed(&response).into_iter().map(|(_, active, line)| (active, line)).collect())
}

/// The configuration name of an enum (its serde name).
fn name(value: &impl serde::Serialize) -> String {
    serde_json::to_value(value).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
}

/// A fault in `--fault`'s form, which reads back as the same fault.
pub fn spec_text(f: &FaultSpec) -> String {
    let axes: Vec<&str> = ["roll", "pitch", "yaw"].into_iter().zip(f.axes).filter(|(_, on)| *on).map(|(n, _)| n).collect();
    let rotors: Vec<&str> = ["1", "2", "3", "4"].into_iter().zip(f.rotors).filter(|(_, on)| *on).map(|(n, _)| n).collect();
    let which = if rotors.is_empty() { format!("axes={}", axes.join("+")) } else { format!("rotors={}", rotors.join("+")) };
    format!("target={},type={},value={},{which},start={},duration={},seed={}", name(&f.target), name(&f.kind), f.value, f.start, f.duration, f.seed)
}
