/*
 * pd_answer.c: the example PD controller's law and answering rules in C, on the types of
 * wire/include/attitude_rt.h alone (docs/outside-controller.md). The same law and rules as
 * examples/python/pd_law.py, operation for operation, so that both give the same torques bit for
 * bit.
 *
 * It does no I/O: a C process opens the services with iceoryx2's C API and calls pd_answer for
 * every state it takes; examples/python/pd_controller.py --c-law LIB drives it from Python's
 * transport instead. Build: cc -std=c11 -O2 -shared -fPIC -I wire/include examples/c/pd_answer.c
 */
#include <math.h>
#include <string.h>

#include "attitude_rt.h"

/* What the controller keeps between states. */
typedef struct pd_controller {
    double kp, kd;                          /* stiffness [1/s^2] and damping [1/s] of the error */
    int have_last;                          /* a state was stepped on */
    attitude_rt_state_sample last;          /* the state last stepped on */
    double last_torque[3];                  /* the torque answering it [N m] */
    unsigned long long answered, answered_again, restarts, refused;
} pd_controller;

/* A controller with gains kp, kd that has seen no state. */
void pd_init(pd_controller *c, double kp, double kd) {
    memset(c, 0, sizeof *c);
    c->kp = kp;
    c->kd = kd;
}

static int same_measurement(const attitude_rt_state_sample *a, const attitude_rt_state_sample *b) {
    for (int i = 0; i < 3; i++) {
        if (a->angle[i] != b->angle[i] || a->rate[i] != b->rate[i] || a->setpoint[i] != b->setpoint[i]) {
            return 0;
        }
    }
    return a->t_sim_ns == b->t_sim_ns;
}

/* Per axis psi2' + kp (psi1 - x1) + kd (psi2 - x2) as a torque through l/I, within the limit;
 * psi2' is the difference of the last two reference rates (zero without a previous state). */
static void pd_torque(const pd_controller *c, const attitude_rt_state_sample *s, int have_previous,
                      const attitude_rt_state_sample *previous, double torque[3]) {
    double dt = (double)s->period_ns * 1e-9;
    for (int i = 0; i < 3; i++) {
        double accel = have_previous ? (s->reference_rate[i] - previous->reference_rate[i]) / dt : 0.0;
        double wanted = accel + c->kp * (s->reference_angle[i] - s->angle[i]) + c->kd * (s->reference_rate[i] - s->rate[i]);
        double u = wanted * s->inertia[i] / s->arm_length;
        double limit = s->torque_limit[i];
        torque[i] = u > limit ? limit : (u < -limit ? -limit : u);
    }
}

/* Roll, pitch and every set-point must lie inside (-pi/2, pi/2) (docs/wire-format.md, R2). */
static const double ANGLE_RANGE = 1.5707963267948966;

/* Rule R2 of docs/wire-format.md ("Answering rules"): this wire version, every value finite,
 * roll, pitch and the set-points inside (-pi/2, pi/2), and a period (this law takes dt from
 * period_ns, so any period above 0 is its own). */
static int usable(const attitude_rt_state_sample *s) {
    if (s->version != ATTITUDE_RT_WIRE_VERSION) {
        return 0;
    }
    for (int i = 0; i < 3; i++) {
        if (!isfinite(s->angle[i]) || !isfinite(s->rate[i]) || !isfinite(s->applied_torque[i]) || !isfinite(s->setpoint[i])) {
            return 0;
        }
        if ((i < 2 && fabs(s->angle[i]) >= ANGLE_RANGE) || fabs(s->setpoint[i]) >= ANGLE_RANGE) {
            return 0;
        }
    }
    return s->period_ns > 0;
}

static void torque_sample(const attitude_rt_state_sample *s, const double torque[3], uint64_t now_ns, uint32_t status,
                          attitude_rt_torque_sample *out) {
    memset(out, 0, sizeof *out);
    out->version = ATTITUDE_RT_WIRE_VERSION;
    out->status = status;
    out->seq = s->seq;
    out->state_t_pub_ns = s->t_pub_ns;
    out->t_pub_ns = now_ns;
    memcpy(out->torque, torque, sizeof out->torque);
}

/* Answers state s at now_ns (CLOCK_MONOTONIC) into *out by the answering rules of
 * docs/wire-format.md (R2 to R7); returns 1 when *out is to be sent, 0 for a state not to answer. */
int pd_answer(pd_controller *c, const attitude_rt_state_sample *s, uint64_t now_ns, attitude_rt_torque_sample *out) {
    if (!usable(s)) {
        static const double zero[3] = {0.0, 0.0, 0.0};
        c->refused++;
        torque_sample(s, zero, now_ns, ATTITUDE_RT_TORQUE_STATUS_STATE_REJECTED, out);
        return 1;
    }
    int again = c->have_last && s->seq == c->last.seq && same_measurement(s, &c->last);
    if (again) {
        if (s->flags & ATTITUDE_RT_STATE_FLAG_PACED) {
            return 0;
        }
        c->answered_again++;
        torque_sample(s, c->last_torque, now_ns, ATTITUDE_RT_TORQUE_STATUS_OK, out);
        return 1;
    }
    int have_previous = c->have_last;
    if (c->have_last && s->seq == 0) {
        c->restarts++;
        have_previous = 0;
    } else if (c->have_last && s->seq <= c->last.seq) {
        return 0;
    }
    pd_torque(c, s, have_previous, &c->last, c->last_torque);
    c->last = *s;
    c->have_last = 1;
    c->answered++;
    torque_sample(s, c->last_torque, now_ns, ATTITUDE_RT_TORQUE_STATUS_OK, out);
    return 1;
}

/* The counts [answered, answered again, restarts, refused]. */
void pd_counts(const pd_controller *c, unsigned long long counts[4]) {
    counts[0] = c->answered;
    counts[1] = c->answered_again;
    counts[2] = c->restarts;
    counts[3] = c->refused;
}

/* Bytes of a pd_controller, for a caller that allocates it. */
unsigned long pd_size(void) { return sizeof(pd_controller); }
