//! The quadrotor's equations of motion and their integration (quadrotor-model.md §4, §5, §7):
//! the right-hand side in the specified operation order, classical RK4 sub-steps under a
//! zero-order-hold rotor-speed command, and the quaternion renormalised after each sub-step.

use super::Airframe;

/// Numbers in the state vector X = (ξ, v, q, ν, ω1..ω4).
pub const STATE_LEN: usize = 17;
/// Where the parts of X start.
pub const POS: usize = 0;
/// Velocity in W.
pub const VEL: usize = 3;
/// The quaternion (w, x, y, z).
pub const QUAT: usize = 6;
/// Body rates (p, q, r).
pub const RATE: usize = 10;
/// Rotor speeds ω1..ω4.
pub const ROTOR: usize = 13;

/// Thrust and body torques of rotor speeds `omega` with spin-up accelerations `spin_up`:
/// (T, τ, h_r), summed rotor by rotor in the order of §7.2.
#[inline(always)]
pub fn forces(a: &Airframe, omega: &[f64], spin_up: &[f64; 4]) -> (f64, [f64; 3], f64) {
    let (mut thrust, mut tx, mut ty, mut tz, mut s) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..4 {
        let w2 = omega[i] * omega[i];
        let t_i = a.k * w2;
        let q_i = a.b * w2 + a.i_m * spin_up[i];
        thrust += t_i;
        tx += a.rotors.y[i] * t_i;
        ty -= a.rotors.x[i] * t_i;
        tz -= a.rotors.spin[i] * q_i;
        s += a.rotors.spin[i] * omega[i];
    }
    let h_r = if a.gyro { a.i_m * s } else { 0.0 };
    (thrust, [tx, ty, tz], h_r)
}

/// A wrench from outside the airframe, held over one interval: a force in W and a torque in B.
/// The spec has none; a closed-loop scenario's disturbance is one.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct External {
    /// Force on the centre of mass, world frame [N].
    pub force: [f64; 3],
    /// Torque about the centre of mass, body frame [N·m].
    pub torque: [f64; 3],
}

/// dX/dt at `x` under the clipped command `command` (§7); `instant`: τ_m = 0, the rotors hold
/// their speeds. An `external` wrench is added after §7's terms, so that without one the
/// operation order is the spec's.
///
/// Inlined into [`rk4_step`]: called, it copied its 17 values in and out 40 times a period, and
/// the period took 1.5× as long (`cargo bench --bench steps`). Inlining changes no operation.
#[inline(always)]
pub fn derivative(a: &Airframe, x: &[f64; STATE_LEN], command: &[f64; 4], instant: bool, external: Option<&External>) -> [f64; STATE_LEN] {
    let omega = &x[ROTOR..ROTOR + 4];
    let mut omega_dot = [0.0; 4];
    if !instant {
        for i in 0..4 {
            omega_dot[i] = (command[i] - omega[i]) / a.tau_m;
        }
    }
    let spin_up = if a.spinup { omega_dot } else { [0.0; 4] };
    let (thrust, [tx, ty, tz], h_r) = forces(a, omega, &spin_up);
    let [w, qx, qy, qz] = [x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]];
    let [vx, vy, vz] = [x[VEL], x[VEL + 1], x[VEL + 2]];
    let r13 = 2.0 * (qx * qz + w * qy);
    let r23 = 2.0 * (qy * qz - w * qx);
    let r33 = 1.0 - 2.0 * (qx * qx + qy * qy);
    let [p, q, r] = [x[RATE], x[RATE + 1], x[RATE + 2]];
    let mut d = [0.0; STATE_LEN];
    d[POS..POS + 3].copy_from_slice(&x[VEL..VEL + 3]);
    d[VEL] = (thrust * r13 - a.drag[0] * vx) / a.m;
    d[VEL + 1] = (thrust * r23 - a.drag[1] * vy) / a.m;
    d[VEL + 2] = (thrust * r33 - a.drag[2] * vz) / a.m - a.g;
    d[QUAT] = -0.5 * (qx * p + qy * q + qz * r);
    d[QUAT + 1] = 0.5 * (w * p + qy * r - qz * q);
    d[QUAT + 2] = 0.5 * (w * q + qz * p - qx * r);
    d[QUAT + 3] = 0.5 * (w * r + qx * q - qy * p);
    d[RATE] = ((a.inertia[1] - a.inertia[2]) * q * r - h_r * q + tx) / a.inertia[0];
    d[RATE + 1] = ((a.inertia[2] - a.inertia[0]) * p * r + h_r * p + ty) / a.inertia[1];
    d[RATE + 2] = ((a.inertia[0] - a.inertia[1]) * p * q + tz) / a.inertia[2];
    d[ROTOR..ROTOR + 4].copy_from_slice(&omega_dot);
    if let Some(e) = external {
        for i in 0..3 {
            d[VEL + i] += e.force[i] / a.m;
            d[RATE + i] += e.torque[i] / a.inertia[i];
        }
    }
    d
}

/// `x + step·k`, element by element.
#[inline(always)]
fn offset(x: &[f64; STATE_LEN], step: f64, k: &[f64; STATE_LEN]) -> [f64; STATE_LEN] {
    core::array::from_fn(|i| x[i] + step * k[i])
}

/// One classical RK4 step of `h` (with h/2 and h/6 given) under `command` and an `external`
/// wrench, then the quaternion renormalised (§5).
pub fn rk4_step(a: &Airframe, x: &[f64; STATE_LEN], command: &[f64; 4], instant: bool, h: [f64; 3], external: Option<&External>) -> [f64; STATE_LEN] {
    let [h, half, sixth] = h;
    let k1 = derivative(a, x, command, instant, external);
    let k2 = derivative(a, &offset(x, half, &k1), command, instant, external);
    let k3 = derivative(a, &offset(x, half, &k2), command, instant, external);
    let k4 = derivative(a, &offset(x, h, &k3), command, instant, external);
    let mut next: [f64; STATE_LEN] = core::array::from_fn(|i| x[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    let q = &mut next[QUAT..QUAT + 4];
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    for c in q.iter_mut() {
        *c /= n;
    }
    next
}
