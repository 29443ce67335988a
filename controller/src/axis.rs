//! One axis of the controller: DSC filter, sliding surface, barrier and reaching terms,
//! disturbance observer and MRAC layer, discretized as in formulation Section 4.

use crate::config::{Adaptation, BarrierForm, ControllerConfig, Law};
use crate::design::Design;
use crate::AxisDiagnostics;

/// Fraction of j9 at which λ1 is clipped inside the barrier term (formulation Section 4, step 6).
const BARRIER_CLIP: f64 = 1.0 - 1e-3;

/// Constants shared by the three axes, derived once from the configuration.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gains {
    law: Law,
    barrier: BarrierForm,
    /// +1 for the Lyapunov signs, −1 for the paper's, `None` without adaptation.
    adapt_sign: Option<f64>,
    projection: bool,
    a0: f64,
    a1: f64,
    p_bar2: [f64; 2],
    zeta: f64,
    j1: f64,
    theta: f64,
    j2: f64,
    j4: f64,
    j10: f64,
    j11: f64,
    j8: f64,
    j12: f64,
    j13: f64,
    kb: f64,
    epsilon: f64,
    gx: [[f64; 2]; 2],
    g1: f64,
    g2: f64,
    gxi: [[f64; 2]; 2],
    h1_bounds: [f64; 2],
    h2_bounds: [f64; 2],
}

impl Gains {
    pub(crate) fn new(c: &ControllerConfig, d: &Design) -> Gains {
        Gains {
            law: c.law,
            barrier: c.barrier,
            adapt_sign: match c.adapt {
                Adaptation::Lyapunov => Some(1.0),
                Adaptation::Paper => Some(-1.0),
                Adaptation::Off => None,
            },
            projection: c.projection,
            a0: d.a0,
            a1: d.a1,
            p_bar2: d.p_bar2,
            zeta: c.zeta,
            j1: c.j1,
            theta: c.theta,
            j2: c.j2,
            j4: 1.0 / c.j3,
            j10: c.j5 / (c.j3 * c.j6),
            j11: (c.j5 - c.j6) / c.j6,
            j8: c.j8,
            j12: c.j12,
            j13: c.j13,
            kb: c.kb,
            epsilon: c.epsilon,
            gx: c.gx,
            g1: c.g1,
            g2: c.g2,
            gxi: c.gxi,
            h1_bounds: c.h1_bounds,
            h2_bounds: c.h2_bounds,
        }
    }

    /// Dynamic-surface filter decay exp(−dt/Θ) over one period.
    pub(crate) fn dsc_decay(&self, dt: f64) -> f64 {
        (-dt / self.theta).exp()
    }
}

/// Constants of one axis.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisConstants {
    /// Barrier width j9 [rad].
    pub j9: f64,
    /// Nominal torque-to-acceleration gain v_in.
    pub input_gain: f64,
    /// Largest torque magnitude the actuator applies [N·m] (infinite: unsaturated).
    pub torque_limit: f64,
}

/// Measured quantities of one axis at a sample.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisMeasurement {
    /// Angle x1 [rad].
    pub angle: f64,
    /// Rate x2 [rad/s].
    pub rate: f64,
    /// Nominal drift ξ(x) [rad/s²] from the measured rates.
    pub drift: f64,
    /// Reference-model state ψ = [ψ1 (rad), ψ2 (rad/s)] at this sample.
    pub psi: [f64; 2],
    /// Command r of the set-point.
    pub command: f64,
}

/// The evolving state of one axis controller.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisController {
    started: bool,
    filtered: f64,
    integral: f64,
    z: f64,
    d_hat: f64,
    h: [f64; 2],
    h1: f64,
    h2: f64,
    xi_hat: [f64; 2],
}

/// sign with sign(0) = 0.
fn sign(z: f64) -> f64 {
    if z > 0.0 {
        1.0
    } else if z < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl AxisController {
    pub(crate) fn new(design: &Design) -> AxisController {
        AxisController {
            started: false,
            filtered: 0.0,
            integral: 0.0,
            z: 0.0,
            d_hat: 0.0,
            h: design.h_star,
            h1: design.h1_star,
            h2: design.h2_star,
            xi_hat: [0.0, 0.0],
        }
    }

    /// Computes the torque of this sample, saturated at the axis' limit (and whether it was), and
    /// advances the controller state by `dt`.
    pub(crate) fn step(&mut self, g: &Gains, axis: &AxisConstants, m: AxisMeasurement, dt: f64, dsc_decay: f64) -> (f64, bool, AxisDiagnostics) {
        let (x1, x2) = (m.angle, m.rate);
        let r = m.command;
        if !self.started {
            self.z = -g.zeta * x2;
        }

        // Steps 1–2: errors and the dynamic surface.
        let e1 = x1 - m.psi[0];
        let e2 = x2 - m.psi[1];
        let lambda1 = e1;
        let virtual_control = -g.j1 * lambda1;
        if !self.started {
            self.filtered = virtual_control;
            self.started = true;
        }
        let varpi = self.filtered - virtual_control;
        let lambda2 = e2 - self.filtered;

        // Step 3: sliding surface Y, its λ2' factor β and the rest F of Y'.
        // One power serves both terms: j11 = j7 − 1, so sig^j7(λ2) = λ2·|λ2|^j11.
        let terminal = || {
            let p = lambda2.abs().powf(g.j11);
            (lambda2 * p, 1.0 + g.j10 * p)
        };
        let (y, beta, f) = match g.law {
            Law::Pbntsmc => {
                let (sig_j7, beta) = terminal();
                (g.j2 * lambda1 + g.j2 * self.integral + lambda2 + g.j4 * sig_j7, beta, g.j2 * (e2 + lambda1))
            }
            Law::Bntsmc => {
                let (sig_j7, beta) = terminal();
                (g.j2 * lambda1 + lambda2 + g.j4 * sig_j7, beta, g.j2 * e2)
            }
            Law::Bsmc => (g.j2 * lambda1 + g.kb * lambda2, g.kb, g.j2 * e2),
        };

        // Steps 4–8: observer estimate, barrier and reaching terms, robust input ū.
        let d_hat = self.z + g.zeta * x2;
        self.d_hat = d_hat;
        let sigma = (y / g.epsilon).clamp(-1.0, 1.0);
        let clip = BARRIER_CLIP * axis.j9;
        let l1 = if lambda1.abs() < clip { lambda1 } else { clip * sign(lambda1) };
        let barrier = match g.barrier {
            BarrierForm::Cross => g.j8 * l1 / (axis.j9 * axis.j9 - l1 * l1),
            BarrierForm::Sgn => g.j12 * l1 / (axis.j9 * axis.j9 - l1 * l1).sqrt() * sigma,
            BarrierForm::None => 0.0,
        };
        let reaching = (g.j12 * (2.0 * y.abs()).sqrt() + g.j13) * sigma;
        let u_bar = g.a0 * e1 + g.a1 * e2 - d_hat - varpi / g.theta - (f + barrier + reaching) / beta;

        // Steps 9–10: MRAC law (Eq. 10) and feedback linearization (Eq. 6).
        let xi_term = self.xi_hat[0] * x1 + self.xi_hat[1] * x2;
        let u = self.h[0] * x1 + self.h[1] * x2 + self.h1 * r - self.h2 * u_bar - xi_term;
        let command = (u - x1 - x2 - m.drift) / axis.input_gain;
        let torque = command.clamp(-axis.torque_limit, axis.torque_limit);
        // The observer integrates the MRAC input the saturated torque actually produces.
        let u_applied = if torque == command { u } else { torque * axis.input_gain + x1 + x2 + m.drift };

        let diagnostics = AxisDiagnostics {
            lambda1,
            lambda2,
            psi: m.psi,
            sliding: y,
            robust_input: u_bar,
            mrac_input: u,
            disturbance_estimate: d_hat,
            h: self.h,
            h1: self.h1,
            h2: self.h2,
            xi_hat: self.xi_hat,
            projection_hit: false,
        };

        // Step 11: forward-Euler updates from the step-k values.
        let s = g.p_bar2[0] * e1 + g.p_bar2[1] * e2;
        let mut projection_hit = false;
        if let Some(sg) = g.adapt_sign {
            let gx = g.gx;
            let gxi = g.gxi;
            self.h[0] -= sg * dt * (gx[0][0] * x1 + gx[0][1] * x2) * s;
            self.h[1] -= sg * dt * (gx[1][0] * x1 + gx[1][1] * x2) * s;
            self.h1 -= sg * dt * g.g1 * r * s;
            self.h2 += sg * dt * g.g2 * u_bar * s;
            if g.projection {
                let h1 = self.h1.clamp(g.h1_bounds[0], g.h1_bounds[1]);
                let h2 = self.h2.clamp(g.h2_bounds[0], g.h2_bounds[1]);
                projection_hit = h1 != self.h1 || h2 != self.h2;
                self.h1 = h1;
                self.h2 = h2;
            }
            self.xi_hat[0] += sg * dt * (gxi[0][0] * x1 + gxi[0][1] * x2) * s;
            self.xi_hat[1] += sg * dt * (gxi[1][0] * x1 + gxi[1][1] * x2) * s;
        }
        self.z += dt * (-g.zeta * self.z - g.zeta * (g.zeta * x2 - x1 - x2 + u_applied + xi_term));
        self.integral += dt * lambda1;
        self.filtered = virtual_control + (self.filtered - virtual_control) * dsc_decay;

        (torque, torque != command, AxisDiagnostics { projection_hit, ..diagnostics })
    }

    /// Replaces the MRAC input of the last observer update by one differing by `delta_u`
    /// [rad/s²] over `dt`: the update is linear in u.
    pub(crate) fn correct_observer(&mut self, g: &Gains, dt: f64, delta_u: f64) {
        self.z += -dt * g.zeta * delta_u;
    }

    /// Bridges a gap in the samples: the observer restarts from its last estimate at the
    /// measured rate `x2`. Its state z integrated one period, not the gap, so its estimate would
    /// jump by ζ times the rate change it did not see.
    pub(crate) fn bridge_gap(&mut self, g: &Gains, x2: f64) {
        self.z = self.d_hat - g.zeta * x2;
    }

    /// All evolving values are finite and within `limit` in magnitude.
    pub(crate) fn is_bounded_by(&self, limit: f64) -> bool {
        [self.filtered, self.integral, self.z, self.h[0], self.h[1], self.h1, self.h2, self.xi_hat[0], self.xi_hat[1]]
            .iter()
            .all(|v| v.is_finite() && v.abs() <= limit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_and_the_terminal_power_follow_the_notation() {
        assert_eq!(sign(0.0), 0.0);
        // sig^1.4(z) = |z|^1.4·sign(z) = z·|z|^0.4, the form the step uses.
        for z in [-2.0f64, -1e-7, 0.0, 3e-4, 0.7] {
            let sig = z.abs().powf(1.4) * sign(z);
            assert!((z * z.abs().powf(0.4) - sig).abs() <= 1e-14 * sig.abs(), "{z}");
        }
    }
}
