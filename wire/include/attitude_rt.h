/*
 * attitude_rt.h: the attitude-rt wire format, version 3, for C and C++ peers.
 *
 * Layout-compatible with the Rust types in wire/src/samples.rs (a test compiles this header and
 * compares every size and offset). Documented field by field in docs/wire-format.md.
 * Transport: iceoryx2 0.10.0, service type ipc, publish-subscribe with the settings below; the
 * state and torque services each have an event service of the same name for wake-ups.
 */
#ifndef ATTITUDE_RT_H
#define ATTITUDE_RT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Wire layout version carried in every sample's `version` field. */
#define ATTITUDE_RT_WIRE_VERSION 3u

/* iceoryx2 type names: a peer must register its payload under exactly these names. */
#define ATTITUDE_RT_STATE_TYPE_NAME "attitude_rt::StateSample.v3"
#define ATTITUDE_RT_TORQUE_TYPE_NAME "attitude_rt::TorqueSample.v3"
#define ATTITUDE_RT_DIAGNOSTICS_TYPE_NAME "attitude_rt::DiagnosticsSample.v3"
#define ATTITUDE_RT_IDENTITY_TYPE_NAME "attitude_rt::IdentitySample.v3"

/* Service names are "<prefix>/state", "<prefix>/torque", "<prefix>/diagnostics" and
 * "<prefix>/identity"; the default prefix: */
#define ATTITUDE_RT_DEFAULT_PREFIX "attitude-rt"
#define ATTITUDE_RT_STATE_SERVICE_SUFFIX "/state"
#define ATTITUDE_RT_TORQUE_SERVICE_SUFFIX "/torque"
#define ATTITUDE_RT_DIAGNOSTICS_SERVICE_SUFFIX "/diagnostics"
#define ATTITUDE_RT_IDENTITY_SERVICE_SUFFIX "/identity"

/* Publish-subscribe settings every opener must use (state, torque, identity). */
#define ATTITUDE_RT_MAX_PUBLISHERS 1u
#define ATTITUDE_RT_MAX_SUBSCRIBERS 8u
#define ATTITUDE_RT_SUBSCRIBER_BUFFER 4u
#define ATTITUDE_RT_HISTORY_SIZE 0u
#define ATTITUDE_RT_SAFE_OVERFLOW 1
/* The diagnostics service: the same, with this subscriber buffer. */
#define ATTITUDE_RT_DIAGNOSTICS_BUFFER 1024u

/* StateSample.flags bits. */
#define ATTITUDE_RT_STATE_FLAG_LAST 1u    /* the run's last sample: answer it, then stop */
#define ATTITUDE_RT_STATE_FLAG_APPLIED 2u /* applied_torque is valid */
#define ATTITUDE_RT_STATE_FLAG_PACED 4u   /* published on a wall-clock schedule: a late state is a miss */

/* TorqueSample.status values. */
#define ATTITUDE_RT_TORQUE_STATUS_OK 0u
#define ATTITUDE_RT_TORQUE_STATUS_STATE_REJECTED 1u /* state refused; torque zero */
#define ATTITUDE_RT_TORQUE_STATUS_DIVERGED 2u       /* controller diverged; the run ends */

/* Measured attitude, plant -> controller, once per control period, with the reference the plant
 * judges against and the judge's limits (the same in every sample of a run). 288 bytes, align 8. */
typedef struct attitude_rt_state_sample {
    uint32_t version;          /* ATTITUDE_RT_WIRE_VERSION */
    uint32_t flags;            /* ATTITUDE_RT_STATE_FLAG_* */
    uint64_t seq;              /* sample index k, +1 per period from 0 */
    uint64_t t_sim_ns;         /* simulation (rig) time k*dt [ns] */
    uint64_t t_pub_ns;         /* CLOCK_MONOTONIC at publish [ns] */
    uint64_t period_ns;        /* control period dt [ns] */
    double angle[3];           /* roll, pitch, yaw [rad] */
    double rate[3];            /* roll, pitch, yaw rates [rad/s] */
    double applied_torque[3];  /* torque held over the period that ended here [N m] */
    double setpoint[3];        /* commanded roll, pitch, yaw at this sample [rad] */
    double reference_angle[3]; /* the plant's reference psi1 [rad]; judged: angle - psi1 */
    double reference_rate[3];  /* the plant's reference psi2 = d(psi1)/dt [rad/s] */
    double barrier[3];         /* judged: |angle - psi1| < barrier at every sample [rad] */
    double angle_limit[3];     /* judged: |angle| < angle_limit at every sample [rad] */
    double torque_limit[3];    /* a torque above it is refused [N m] */
    double inertia[3];         /* nominal Ix, Iy, Iz [kg m^2] */
    double arm_length;         /* nominal arm length l [m]: acceleration per torque is l/I */
} attitude_rt_state_sample;

/* Torque command, controller -> plant, answering one state sample. 56 bytes, align 8. */
typedef struct attitude_rt_torque_sample {
    uint32_t version;        /* ATTITUDE_RT_WIRE_VERSION */
    uint32_t status;         /* ATTITUDE_RT_TORQUE_STATUS_* */
    uint64_t seq;            /* echo of the state's seq */
    uint64_t state_t_pub_ns; /* echo of the state's t_pub_ns [ns] */
    uint64_t t_pub_ns;       /* CLOCK_MONOTONIC at publish [ns] */
    double torque[3];        /* roll, pitch, yaw torque to hold [N m] */
} attitude_rt_torque_sample;

/* What one controller axis computed for the answered state. 120 bytes, align 8. */
typedef struct attitude_rt_axis_diagnostics {
    double lambda1;              /* tracking error x1 - psi1 [rad] */
    double lambda2;              /* second backstepping error [rad/s] */
    double psi[2];               /* reference model psi1 [rad], psi2 [rad/s] */
    double sliding;              /* sliding variable Y */
    double robust_input;         /* robust input u_bar [rad/s^2] */
    double mrac_input;           /* MRAC input u [rad/s^2] */
    double disturbance_estimate; /* observer estimate d_hat [rad/s^2] */
    double h[2];                 /* adaptive gains H1, H2 */
    double h1;                   /* adaptive gain h1 */
    double h2;                   /* adaptive gain h2 */
    double xi_hat[2];            /* uncertainty estimate Xi1, Xi2 */
    uint32_t projection_hit;     /* 1 if this update clamped h1 or h2 */
    uint32_t reserved;           /* 0 */
} attitude_rt_axis_diagnostics;

/* Controller telemetry, controller -> observers (and the plant), after each torque. Optional
 * for a foreign controller. 384 bytes, align 8. */
typedef struct attitude_rt_diagnostics_sample {
    uint32_t version;                     /* ATTITUDE_RT_WIRE_VERSION */
    uint32_t flags;                       /* 0 */
    uint64_t seq;                         /* seq of the state these belong to */
    uint64_t t_pub_ns;                    /* CLOCK_MONOTONIC at publish [ns] */
    attitude_rt_axis_diagnostics axes[3]; /* roll, pitch, yaw */
} attitude_rt_diagnostics_sample;

/* Who the controller is, controller -> plant on <prefix>/identity, before its first answer to a
 * plant and again after it found a new plant. Texts are UTF-8, NUL-padded (a full field has no
 * NUL). 360 bytes, align 4. */
#define ATTITUDE_RT_IDENTITY_FIELD_BYTES 32u
#define ATTITUDE_RT_IDENTITY_SUMMARY_BYTES 256u
typedef struct attitude_rt_identity_sample {
    uint32_t version;                                 /* ATTITUDE_RT_WIRE_VERSION */
    uint32_t flags;                                   /* 0 */
    char name[ATTITUDE_RT_IDENTITY_FIELD_BYTES];      /* e.g. "attitude-rt", "pd_controller.c" */
    char law[ATTITUDE_RT_IDENTITY_FIELD_BYTES];       /* e.g. "pbntsmc", "pd" */
    char software[ATTITUDE_RT_IDENTITY_FIELD_BYTES];  /* software version */
    char summary[ATTITUDE_RT_IDENTITY_SUMMARY_BYTES]; /* gains or settings, one line */
} attitude_rt_identity_sample;

/* Live statistics on <prefix>/stats, published by the plant and the controller about ten times
 * a second (docs/wire-format.md, "Statistics"). A layout of its own, version 1; service settings:
 * 2 publishers, 8 subscribers, subscriber buffer 64, history 1, safe overflow. */
#define ATTITUDE_RT_STATS_VERSION 1u
#define ATTITUDE_RT_STATS_TYPE_NAME "attitude_rt::StatsSample.v1"
#define ATTITUDE_RT_STATS_SERVICE_SUFFIX "/stats"
#define ATTITUDE_RT_STATS_ROLE_PLANT 1u
#define ATTITUDE_RT_STATS_ROLE_CONTROLLER 2u
#define ATTITUDE_RT_STATS_FLAG_ENDED 1u     /* the process's last snapshot */
#define ATTITUDE_RT_STATS_FLAG_PACED 2u     /* the plant paces in real time */
#define ATTITUDE_RT_STATS_FLAG_FIFO 4u      /* the loop thread runs under SCHED_FIFO */
#define ATTITUDE_RT_STATS_FLAG_MLOCKED 8u   /* memory locked */
#define ATTITUDE_RT_STATS_FLAG_TRACKING 16u /* tracking is valid */

/* Percentiles of one histogram [ns]. 56 bytes. */
typedef struct attitude_rt_latency_stats {
    uint64_t count;
    uint64_t p50_ns;
    uint64_t p90_ns;
    uint64_t p99_ns;
    uint64_t p99_9_ns;
    uint64_t p99_99_ns;
    uint64_t max_ns;
} attitude_rt_latency_stats;

/* One named histogram. 128 bytes. */
typedef struct attitude_rt_histogram_stats {
    char name[16];                          /* ASCII, zero-padded; empty: unused slot */
    attitude_rt_latency_stats total;        /* since the loop's first cycle */
    attitude_rt_latency_stats last_second;  /* over the last whole second */
} attitude_rt_histogram_stats;

/* The plant's latest sample. 136 bytes. */
typedef struct attitude_rt_tracking_stats {
    double t;              /* simulation time [s] */
    double angle[3];       /* x1 [rad] */
    double setpoint[3];    /* theta_d [rad] */
    double reference[3];   /* the plant's psi1 [rad] */
    double torque[3];      /* applied [N m] */
    double angle_limit[3]; /* kc [rad] */
    double torque_limit;   /* [N m] */
} attitude_rt_tracking_stats;

/* One process's snapshot. 624 bytes, align 8. */
typedef struct attitude_rt_stats_sample {
    uint32_t version;       /* ATTITUDE_RT_STATS_VERSION */
    uint32_t role;          /* ATTITUDE_RT_STATS_ROLE_* */
    uint64_t seq;           /* snapshot index from 0 */
    uint64_t t_pub_ns;      /* CLOCK_MONOTONIC at publish [ns] */
    uint64_t period_ns;     /* control period [ns] */
    uint64_t cycles;        /* states published (plant) or received (controller) */
    uint32_t flags;         /* ATTITUDE_RT_STATS_FLAG_* */
    uint32_t fifo_priority; /* 0: none */
    int32_t cpu;            /* pinned CPU, -1: none */
    uint32_t silent_cycles; /* plant: consecutive states without a fresh torque */
    double cpu_percent;     /* process CPU since the start, % of a core */
    attitude_rt_histogram_stats histograms[3];
    uint64_t misses[4];     /* own_overrun, preempted, machine_stall, peer_late */
    uint64_t outages;       /* plant: outages; controller: plants lost */
    attitude_rt_tracking_stats tracking;
} attitude_rt_stats_sample;

/* ---- The full quadrotor's samples (docs/wire-format.md, "The quadrotor's samples") ----
 * The same services, header layout, flags and statuses; other payloads under their own wire
 * version and type names. World frame z up, body frame FLU (docs/quadrotor.md, "Frames"). */
#define ATTITUDE_RT_QUADROTOR_WIRE_VERSION 4u
#define ATTITUDE_RT_QUADROTOR_STATE_TYPE_NAME "attitude_rt::QuadrotorStateSample.v4"
#define ATTITUDE_RT_ROTOR_TYPE_NAME "attitude_rt::RotorSample.v4"
#define ATTITUDE_RT_FLIGHT_DIAGNOSTICS_TYPE_NAME "attitude_rt::FlightDiagnosticsSample.v4"

/* attitude_rt_quadrotor_state_sample.flags bits, besides ATTITUDE_RT_STATE_FLAG_*. */
#define ATTITUDE_RT_QUAD_FLAG_IMU 8u       /* gyro and accel hold the IMU sample k */
#define ATTITUDE_RT_QUAD_FLAG_ATTITUDE 16u /* reference_attitude holds inner-loop set-points */
#define ATTITUDE_RT_QUAD_FLAG_FIX 32u      /* fix_seq..fix_yaw hold the latest pose fix */

/* attitude_rt_quadrotor_state_sample.layout values. */
#define ATTITUDE_RT_LAYOUT_PLUS 0u /* rotor 1 on +x_B */
#define ATTITUDE_RT_LAYOUT_X 1u    /* rotor 1 front-left */

/* attitude_rt_flight_diagnostics_sample.mixer bits. */
#define ATTITUDE_RT_MIXER_ROLL_PITCH 1u     /* roll and pitch scaled down, yaw dropped */
#define ATTITUDE_RT_MIXER_YAW 2u            /* yaw scaled down */
#define ATTITUDE_RT_MIXER_COLLECTIVE 4u     /* collective thrust moved */
#define ATTITUDE_RT_MIXER_ROTOR1_AT_LIMIT 8u /* rotor i at a limit: this << (i - 1) */

/* The quadrotor measured, plant -> controller, once per control period. 520 bytes, align 8. */
typedef struct attitude_rt_quadrotor_state_sample {
    uint32_t version;                 /* ATTITUDE_RT_QUADROTOR_WIRE_VERSION */
    uint32_t flags;                   /* ATTITUDE_RT_STATE_FLAG_*, ATTITUDE_RT_QUAD_FLAG_* */
    uint64_t seq;                     /* sample index k */
    uint64_t t_sim_ns;                /* simulation (rig) time k*dt [ns] */
    uint64_t t_pub_ns;                /* CLOCK_MONOTONIC at publish [ns] */
    uint64_t period_ns;               /* control period dt [ns] */
    double position[3];               /* world frame [m] */
    double velocity[3];               /* world frame [m/s] */
    double quaternion[4];             /* (w, x, y, z), body to world */
    double euler[3];                  /* roll, pitch, yaw, intrinsic ZYX [rad] */
    double rates[3];                  /* body rates p, q, r [rad/s] */
    double gyro[3];                   /* IMU gyro [rad/s] (QUAD_FLAG_IMU) */
    double accel[3];                  /* IMU accelerometer [m/s^2] (QUAD_FLAG_IMU) */
    double applied_rotors[4];         /* rotor speeds commanded over the last period [rad/s] (STATE_FLAG_APPLIED) */
    double reference_position[3];     /* [m] */
    double reference_velocity[3];     /* [m/s] */
    double reference_acceleration[3]; /* [m/s^2] */
    double reference_yaw;             /* [rad] */
    double reference_attitude[3];     /* inner-loop set-points [rad] (QUAD_FLAG_ATTITUDE) */
    double angle_limit;               /* judged: |roll|, |pitch| below it [rad] */
    double omega_min;                 /* lowest rotor speed applied [rad/s] */
    double omega_max;                 /* highest rotor speed applied [rad/s] */
    double mass;                      /* m [kg] */
    double gravity;                   /* g [m/s^2] */
    double arm_length;                /* l [m] */
    double thrust_coefficient;        /* k [N/(rad/s)^2] */
    double torque_coefficient;        /* b [N m/(rad/s)^2] */
    double spin[4];                   /* s_i, +1 counter-clockwise seen from above */
    uint32_t layout;                  /* ATTITUDE_RT_LAYOUT_* */
    uint32_t reserved;                /* zero */
    uint64_t fix_seq;                 /* the sample the latest pose fix measured (QUAD_FLAG_FIX) */
    double fix_position[3];           /* the fix's position, world frame [m] */
    double fix_velocity[3];           /* the fix's velocity, world frame [m/s] */
    double fix_yaw;                   /* the fix's yaw [rad] */
} attitude_rt_quadrotor_state_sample;

/* Rotor-speed commands, controller -> plant, answering one quadrotor state. 64 bytes, align 8. */
typedef struct attitude_rt_rotor_sample {
    uint32_t version;        /* ATTITUDE_RT_QUADROTOR_WIRE_VERSION */
    uint32_t status;         /* ATTITUDE_RT_TORQUE_STATUS_* */
    uint64_t seq;            /* echo of the state's seq */
    uint64_t state_t_pub_ns; /* echo of the state's t_pub_ns [ns] */
    uint64_t t_pub_ns;       /* CLOCK_MONOTONIC at publish [ns] */
    double omega[4];         /* rotor-speed commands w1..w4 [rad/s] */
} attitude_rt_rotor_sample;

/* What a flight stack reports of one answered state, on the diagnostics service. 104 bytes. */
typedef struct attitude_rt_flight_diagnostics_sample {
    uint32_t version;   /* ATTITUDE_RT_QUADROTOR_WIRE_VERSION */
    uint32_t mixer;     /* ATTITUDE_RT_MIXER_* */
    uint64_t seq;       /* echo of the state's seq */
    uint64_t t_pub_ns;  /* CLOCK_MONOTONIC at publish [ns] */
    double lambda1[3];  /* the inner law's tracking error [rad] */
    double attitude[3]; /* the attitude the inner loop tracked [rad] */
    double thrust;      /* collective thrust asked of the mixer [N] */
    double estimate[3]; /* roll, pitch, yaw the inner law ran on [rad] */
} attitude_rt_flight_diagnostics_sample;

#ifdef __cplusplus
}
#endif

#endif /* ATTITUDE_RT_H */
