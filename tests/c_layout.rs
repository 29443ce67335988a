//! The C header declares the same layout as the Rust wire types: a C program compiled against
//! it prints every size, alignment and offset, and every constant, which must equal Rust's.

mod common;

use attitude_bridge::transport::{DIAGNOSTICS_BUFFER, MAX_SUBSCRIBERS, SUBSCRIBER_BUFFER};
use attitude_wire::samples::{
    AxisDiagnosticsWire, DiagnosticsSample, IdentitySample, StateSample, TorqueSample, DIAGNOSTICS_TYPE_NAME, IDENTITY_FIELD_BYTES,
    IDENTITY_SUMMARY_BYTES, IDENTITY_TYPE_NAME, STATE_FLAG_APPLIED, STATE_FLAG_LAST, STATE_FLAG_PACED, STATE_TYPE_NAME, TORQUE_STATUS_DIVERGED,
    TORQUE_STATUS_OK, TORQUE_STATUS_STATE_REJECTED, TORQUE_TYPE_NAME, WIRE_VERSION,
};
use attitude_wire::statistics::{
    HistogramStats, LatencyStats, StatsSample, TrackingStats, STATS_FLAG_ENDED, STATS_FLAG_TRACKING, STATS_TYPE_NAME, STATS_VERSION,
};
use common::Scratch;
use core::mem::{align_of, offset_of, size_of};

const PROGRAM: &str = r#"
#include <stdio.h>
#include <stddef.h>
#include "attitude_rt.h"
#define S(t) printf(#t " size %zu align %zu\n", sizeof(t), _Alignof(t))
#define O(t, f) printf(#t "." #f " %zu\n", offsetof(t, f))
int main(void) {
    S(attitude_rt_state_sample); S(attitude_rt_axis_diagnostics); S(attitude_rt_torque_sample);
    S(attitude_rt_diagnostics_sample); S(attitude_rt_identity_sample);
    S(attitude_rt_latency_stats); S(attitude_rt_histogram_stats); S(attitude_rt_tracking_stats); S(attitude_rt_stats_sample);
    O(attitude_rt_histogram_stats, total); O(attitude_rt_histogram_stats, last_second);
    O(attitude_rt_tracking_stats, angle); O(attitude_rt_tracking_stats, torque_limit);
    O(attitude_rt_stats_sample, seq); O(attitude_rt_stats_sample, cycles); O(attitude_rt_stats_sample, flags);
    O(attitude_rt_stats_sample, cpu); O(attitude_rt_stats_sample, cpu_percent); O(attitude_rt_stats_sample, histograms);
    O(attitude_rt_stats_sample, misses); O(attitude_rt_stats_sample, outages); O(attitude_rt_stats_sample, tracking);
    printf("stats_version %u\nstats_type %s\nstats_ended %u\nstats_tracking %u\n", ATTITUDE_RT_STATS_VERSION,
        ATTITUDE_RT_STATS_TYPE_NAME, ATTITUDE_RT_STATS_FLAG_ENDED, ATTITUDE_RT_STATS_FLAG_TRACKING);
    O(attitude_rt_state_sample, version); O(attitude_rt_state_sample, flags); O(attitude_rt_state_sample, seq);
    O(attitude_rt_state_sample, t_sim_ns); O(attitude_rt_state_sample, t_pub_ns); O(attitude_rt_state_sample, period_ns);
    O(attitude_rt_state_sample, angle); O(attitude_rt_state_sample, rate); O(attitude_rt_state_sample, applied_torque);
    O(attitude_rt_state_sample, setpoint); O(attitude_rt_state_sample, reference_angle);
    O(attitude_rt_state_sample, reference_rate); O(attitude_rt_state_sample, barrier);
    O(attitude_rt_state_sample, angle_limit); O(attitude_rt_state_sample, torque_limit);
    O(attitude_rt_state_sample, inertia); O(attitude_rt_state_sample, arm_length);
    O(attitude_rt_identity_sample, version); O(attitude_rt_identity_sample, flags); O(attitude_rt_identity_sample, name);
    O(attitude_rt_identity_sample, law); O(attitude_rt_identity_sample, software); O(attitude_rt_identity_sample, summary);
    printf("identity_type %s\nidentity_field %u\nidentity_summary %u\n", ATTITUDE_RT_IDENTITY_TYPE_NAME,
        ATTITUDE_RT_IDENTITY_FIELD_BYTES, ATTITUDE_RT_IDENTITY_SUMMARY_BYTES);
    O(attitude_rt_axis_diagnostics, lambda1); O(attitude_rt_axis_diagnostics, lambda2); O(attitude_rt_axis_diagnostics, psi);
    O(attitude_rt_axis_diagnostics, sliding); O(attitude_rt_axis_diagnostics, robust_input);
    O(attitude_rt_axis_diagnostics, mrac_input); O(attitude_rt_axis_diagnostics, disturbance_estimate);
    O(attitude_rt_axis_diagnostics, h); O(attitude_rt_axis_diagnostics, h1); O(attitude_rt_axis_diagnostics, h2);
    O(attitude_rt_axis_diagnostics, xi_hat); O(attitude_rt_axis_diagnostics, projection_hit);
    O(attitude_rt_axis_diagnostics, reserved);
    O(attitude_rt_torque_sample, version); O(attitude_rt_torque_sample, status); O(attitude_rt_torque_sample, seq);
    O(attitude_rt_torque_sample, state_t_pub_ns); O(attitude_rt_torque_sample, t_pub_ns);
    O(attitude_rt_torque_sample, torque);
    O(attitude_rt_diagnostics_sample, version); O(attitude_rt_diagnostics_sample, flags);
    O(attitude_rt_diagnostics_sample, seq); O(attitude_rt_diagnostics_sample, t_pub_ns);
    O(attitude_rt_diagnostics_sample, axes);
    printf("version %u\nstate_type %s\ntorque_type %s\ndiagnostics_type %s\nflag_last %u\nflag_applied %u\nflag_paced %u\n"
           "status_ok %u\nstatus_rejected %u\nstatus_diverged %u\nsubscribers %u\nbuffer %u\ndiagnostics_buffer %u\n",
        ATTITUDE_RT_WIRE_VERSION, ATTITUDE_RT_STATE_TYPE_NAME, ATTITUDE_RT_TORQUE_TYPE_NAME,
        ATTITUDE_RT_DIAGNOSTICS_TYPE_NAME, ATTITUDE_RT_STATE_FLAG_LAST, ATTITUDE_RT_STATE_FLAG_APPLIED, ATTITUDE_RT_STATE_FLAG_PACED,
        ATTITUDE_RT_TORQUE_STATUS_OK, ATTITUDE_RT_TORQUE_STATUS_STATE_REJECTED, ATTITUDE_RT_TORQUE_STATUS_DIVERGED,
        ATTITUDE_RT_MAX_SUBSCRIBERS, ATTITUDE_RT_SUBSCRIBER_BUFFER, ATTITUDE_RT_DIAGNOSTICS_BUFFER);
    return 0;
}
"#;

macro_rules! s {
    ($c:literal, $t:ty) => {
        format!("{} size {} align {}\n", $c, size_of::<$t>(), align_of::<$t>())
    };
}

macro_rules! o {
    ($c:literal, $t:ty, $($f:ident),+) => {
        [$(format!("{}.{} {}\n", $c, stringify!($f), offset_of!($t, $f))),+].concat()
    };
}

fn rust_layout() -> String {
    [
        s!("attitude_rt_state_sample", StateSample),
        s!("attitude_rt_axis_diagnostics", AxisDiagnosticsWire),
        s!("attitude_rt_torque_sample", TorqueSample),
        s!("attitude_rt_diagnostics_sample", DiagnosticsSample),
        s!("attitude_rt_identity_sample", IdentitySample),
        s!("attitude_rt_latency_stats", LatencyStats),
        s!("attitude_rt_histogram_stats", HistogramStats),
        s!("attitude_rt_tracking_stats", TrackingStats),
        s!("attitude_rt_stats_sample", StatsSample),
        o!("attitude_rt_histogram_stats", HistogramStats, total, last_second),
        o!("attitude_rt_tracking_stats", TrackingStats, angle, torque_limit),
        o!("attitude_rt_stats_sample", StatsSample, seq, cycles, flags, cpu, cpu_percent, histograms, misses, outages, tracking),
        format!("stats_version {STATS_VERSION}\nstats_type {STATS_TYPE_NAME}\nstats_ended {STATS_FLAG_ENDED}\nstats_tracking {STATS_FLAG_TRACKING}\n"),
        o!(
            "attitude_rt_state_sample",
            StateSample,
            version,
            flags,
            seq,
            t_sim_ns,
            t_pub_ns,
            period_ns,
            angle,
            rate,
            applied_torque,
            setpoint,
            reference_angle,
            reference_rate,
            barrier,
            angle_limit,
            torque_limit,
            inertia,
            arm_length
        ),
        o!("attitude_rt_identity_sample", IdentitySample, version, flags, name, law, software, summary),
        format!("identity_type {IDENTITY_TYPE_NAME}\nidentity_field {IDENTITY_FIELD_BYTES}\nidentity_summary {IDENTITY_SUMMARY_BYTES}\n"),
        o!(
            "attitude_rt_axis_diagnostics",
            AxisDiagnosticsWire,
            lambda1,
            lambda2,
            psi,
            sliding,
            robust_input,
            mrac_input,
            disturbance_estimate,
            h,
            h1,
            h2,
            xi_hat,
            projection_hit,
            reserved
        ),
        o!("attitude_rt_torque_sample", TorqueSample, version, status, seq, state_t_pub_ns, t_pub_ns, torque),
        o!("attitude_rt_diagnostics_sample", DiagnosticsSample, version, flags, seq, t_pub_ns, axes),
        format!(
            "version {WIRE_VERSION}\nstate_type {STATE_TYPE_NAME}\ntorque_type {TORQUE_TYPE_NAME}\n\
             diagnostics_type {DIAGNOSTICS_TYPE_NAME}\nflag_last {STATE_FLAG_LAST}\n\
             flag_applied {STATE_FLAG_APPLIED}\nflag_paced {STATE_FLAG_PACED}\nstatus_ok {TORQUE_STATUS_OK}\nstatus_rejected {TORQUE_STATUS_STATE_REJECTED}\n\
             status_diverged {TORQUE_STATUS_DIVERGED}\nsubscribers {MAX_SUBSCRIBERS}\nbuffer {SUBSCRIBER_BUFFER}\n\
             diagnostics_buffer {DIAGNOSTICS_BUFFER}\n"
        ),
    ]
    .concat()
}

#[test]
fn the_c_header_matches_the_rust_wire_layout() {
    assert_eq!(c_layout(PROGRAM, "c_layout"), rust_layout());
}

const QUADROTOR_PROGRAM: &str = r#"
#include <stdio.h>
#include <stddef.h>
#include "attitude_rt.h"
#define S(t) printf(#t " size %zu align %zu\n", sizeof(t), _Alignof(t))
#define O(t, f) printf(#t "." #f " %zu\n", offsetof(t, f))
#define Q(f) O(attitude_rt_quadrotor_state_sample, f)
int main(void) {
    S(attitude_rt_quadrotor_state_sample); S(attitude_rt_rotor_sample); S(attitude_rt_flight_diagnostics_sample);
    Q(version); Q(flags); Q(seq); Q(t_sim_ns); Q(t_pub_ns); Q(period_ns); Q(position); Q(velocity); Q(quaternion); Q(euler);
    Q(rates); Q(gyro); Q(accel); Q(applied_rotors); Q(reference_position); Q(reference_velocity); Q(reference_acceleration);
    Q(reference_yaw); Q(reference_attitude); Q(angle_limit); Q(omega_min); Q(omega_max); Q(mass); Q(gravity); Q(arm_length);
    Q(thrust_coefficient); Q(torque_coefficient); Q(spin); Q(layout); Q(reserved); Q(fix_seq); Q(fix_position);
    Q(fix_velocity); Q(fix_yaw);
    O(attitude_rt_rotor_sample, version); O(attitude_rt_rotor_sample, status); O(attitude_rt_rotor_sample, seq);
    O(attitude_rt_rotor_sample, state_t_pub_ns); O(attitude_rt_rotor_sample, t_pub_ns); O(attitude_rt_rotor_sample, omega);
    O(attitude_rt_flight_diagnostics_sample, version); O(attitude_rt_flight_diagnostics_sample, mixer);
    O(attitude_rt_flight_diagnostics_sample, seq); O(attitude_rt_flight_diagnostics_sample, t_pub_ns);
    O(attitude_rt_flight_diagnostics_sample, lambda1); O(attitude_rt_flight_diagnostics_sample, attitude);
    O(attitude_rt_flight_diagnostics_sample, thrust); O(attitude_rt_flight_diagnostics_sample, estimate);
    printf("version %u\ntypes %s %s %s\nflags %u %u %u\nlayouts %u %u\nmixer %u %u %u %u\n", ATTITUDE_RT_QUADROTOR_WIRE_VERSION,
        ATTITUDE_RT_QUADROTOR_STATE_TYPE_NAME, ATTITUDE_RT_ROTOR_TYPE_NAME, ATTITUDE_RT_FLIGHT_DIAGNOSTICS_TYPE_NAME,
        ATTITUDE_RT_QUAD_FLAG_IMU, ATTITUDE_RT_QUAD_FLAG_ATTITUDE, ATTITUDE_RT_QUAD_FLAG_FIX, ATTITUDE_RT_LAYOUT_PLUS, ATTITUDE_RT_LAYOUT_X, ATTITUDE_RT_MIXER_ROLL_PITCH,
        ATTITUDE_RT_MIXER_YAW, ATTITUDE_RT_MIXER_COLLECTIVE, ATTITUDE_RT_MIXER_ROTOR1_AT_LIMIT);
    return 0;
}
"#;

fn rust_quadrotor_layout() -> String {
    use attitude_wire::quadrotor::*;
    [
        s!("attitude_rt_quadrotor_state_sample", QuadrotorStateSample),
        s!("attitude_rt_rotor_sample", RotorSample),
        s!("attitude_rt_flight_diagnostics_sample", FlightDiagnosticsSample),
        o!(
            "attitude_rt_quadrotor_state_sample",
            QuadrotorStateSample,
            version,
            flags,
            seq,
            t_sim_ns,
            t_pub_ns,
            period_ns,
            position,
            velocity,
            quaternion,
            euler,
            rates,
            gyro,
            accel,
            applied_rotors,
            reference_position,
            reference_velocity,
            reference_acceleration,
            reference_yaw,
            reference_attitude,
            angle_limit,
            omega_min,
            omega_max,
            mass,
            gravity,
            arm_length,
            thrust_coefficient,
            torque_coefficient,
            spin,
            layout,
            reserved,
            fix_seq,
            fix_position,
            fix_velocity,
            fix_yaw
        ),
        o!("attitude_rt_rotor_sample", RotorSample, version, status, seq, state_t_pub_ns, t_pub_ns, omega),
        o!("attitude_rt_flight_diagnostics_sample", FlightDiagnosticsSample, version, mixer, seq, t_pub_ns, lambda1, attitude, thrust, estimate),
        format!(
            "version {QUADROTOR_WIRE_VERSION}\ntypes {QUADROTOR_STATE_TYPE_NAME} {ROTOR_TYPE_NAME} {FLIGHT_DIAGNOSTICS_TYPE_NAME}\n\
             flags {QUAD_FLAG_IMU} {QUAD_FLAG_ATTITUDE} {QUAD_FLAG_FIX}\n\
             layouts {LAYOUT_PLUS} {LAYOUT_X}\nmixer {MIXER_ROLL_PITCH} {MIXER_YAW} {MIXER_COLLECTIVE} {MIXER_ROTOR1_AT_LIMIT}\n"
        ),
    ]
    .concat()
}

/// The printout of `program` compiled against the header.
fn c_layout(program: &str, name: &str) -> String {
    let scratch = Scratch::new(name);
    let source = scratch.file("layout.c");
    let binary = scratch.file("layout");
    std::fs::write(&source, program).unwrap();
    let include = concat!(env!("CARGO_MANIFEST_DIR"), "/wire/include");
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let built = std::process::Command::new(&compiler)
        .args(["-std=c11", "-Wall", "-Werror", "-I", include, "-o"])
        .arg(&binary)
        .arg(&source)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler {compiler}: {e}"));
    assert!(built.status.success(), "{}", String::from_utf8_lossy(&built.stderr));
    let out = std::process::Command::new(&binary).output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn the_c_header_matches_the_rust_quadrotor_layout() {
    assert_eq!(c_layout(QUADROTOR_PROGRAM, "c_layout_quadrotor"), rust_quadrotor_layout());
}
