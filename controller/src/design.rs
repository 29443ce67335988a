//! Quantities the paper derives from the gains: reference-model matrices, the ideal matching
//! gains (Eq. 35) and the Lyapunov matrix P (Eq. 39), computed rather than hard-coded.

use crate::config::{config_error, ConfigError, ControllerConfig};
use nalgebra::{Matrix2, Matrix4, RowVector2, Vector2, Vector4};

/// Largest residual of A + B·H* − Ar or of the Lyapunov equation accepted as exact.
const EXACTNESS: f64 = 1e-9;

/// The derived design of one controller configuration (the same on every axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Design {
    /// Reference-model stiffness a0 = w².
    pub a0: f64,
    /// Reference-model damping a1 = 2·ζr·w.
    pub a1: f64,
    /// Ideal feedback gain H* with A + B·H* = Ar (paper Eq. 35); [−15, −1] by default.
    pub h_star: [f64; 2],
    /// Ideal command gain h1* with B·h1* = Br (paper Eq. 35); 2 by default.
    pub h1_star: f64,
    /// Ideal gain h2* on the robust input ū; −1.
    pub h2_star: f64,
    /// Solution of Arᵀ·P + P·Ar = −Q (paper Eq. 39); [[900, 50], [50, 50]] by default.
    pub p: [[f64; 2]; 2],
    /// P̄2 = P·B, the weights of the adaptation error s = eᵀ·P̄2; [50, 50] by default.
    pub p_bar2: [f64; 2],
}

impl Design {
    /// Derives the design from a configuration, refusing one whose reference model or Q
    /// admits no positive-definite P.
    pub fn new(config: &ControllerConfig) -> Result<Design, ConfigError> {
        let reference = config.reference;
        let (a0, a1) = (reference.a0(), reference.a1());
        // Feedback-linearized plant x2' = −x1 − x2 + u (formulation D8) and the reference model.
        let a = Matrix2::new(0.0, 1.0, -1.0, -1.0);
        let b = Vector2::new(0.0, 1.0);
        let ar = Matrix2::new(0.0, 1.0, -a0, -a1);
        let br = Vector2::new(0.0, reference.input_gain);

        let b_pinv: RowVector2<f64> = b.transpose() / b.norm_squared();
        let h_star = b_pinv * (ar - a);
        let h1_star = (b_pinv * br)[0];
        let h2_star = -(b_pinv * b)[0];
        if (a + b * h_star - ar).amax() > EXACTNESS {
            return Err(config_error("reference", "cannot be matched by the plant model (A + B·H* != Ar)", reference));
        }

        let q = Matrix2::from_fn(|r, c| config.q[r][c]);
        if !q.iter().all(|v| v.is_finite()) || (q - q.transpose()).amax() > 0.0 || q.cholesky().is_none() {
            return Err(config_error("q", "must be a symmetric positive-definite 2x2 matrix", config.q));
        }
        let p = solve_lyapunov(&ar, &q)
            .ok_or_else(|| config_error("reference", "must give a Hurwitz Ar (the Lyapunov equation has no solution)", reference))?;
        if p.cholesky().is_none() {
            return Err(config_error("reference", "must give a Hurwitz Ar (P is not positive definite)", reference));
        }
        let p_bar2 = p * b;

        config.validate_bounds(h1_star, h2_star)?;
        Ok(Design {
            a0,
            a1,
            h_star: [h_star[0], h_star[1]],
            h1_star,
            h2_star,
            p: [[p[(0, 0)], p[(0, 1)]], [p[(1, 0)], p[(1, 1)]]],
            p_bar2: [p_bar2[0], p_bar2[1]],
        })
    }
}

/// Solves Arᵀ·P + P·Ar = −Q for P through the Kronecker form (I ⊗ Arᵀ + Arᵀ ⊗ I)·vec(P) = −vec(Q).
fn solve_lyapunov(ar: &Matrix2<f64>, q: &Matrix2<f64>) -> Option<Matrix2<f64>> {
    let art = ar.transpose();
    let m: Matrix4<f64> = Matrix2::identity().kronecker(&art) + art.kronecker(&Matrix2::identity());
    let rhs = Vector4::from_column_slice(q.as_slice()) * -1.0;
    let vec_p = m.lu().solve(&rhs)?;
    let p = Matrix2::from_column_slice(vec_p.as_slice());
    let residual = art * p + p * ar + q;
    (residual.amax() <= EXACTNESS * q.amax()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use attitude_model::ReferenceModel;

    #[test]
    fn default_design_matches_the_paper_table_2() {
        let d = Design::new(&ControllerConfig::default()).unwrap();
        assert_eq!((d.a0, d.a1), (16.0, 2.0));
        assert_eq!(d.h_star, [-15.0, -1.0]);
        assert_eq!((d.h1_star, d.h2_star), (2.0, -1.0));
        let expected_p = [[900.0, 50.0], [50.0, 50.0]];
        for (r, (row, expected)) in d.p.iter().zip(&expected_p).enumerate() {
            for (c, (p, e)) in row.iter().zip(expected).enumerate() {
                assert!((p - e).abs() < 1e-9, "P[{r}][{c}] = {p}");
            }
        }
        assert!((d.p_bar2[0] - 50.0).abs() < 1e-9 && (d.p_bar2[1] - 50.0).abs() < 1e-9);
    }

    #[test]
    fn p_follows_a_different_q_and_reference() {
        let config = ControllerConfig {
            q: [[10.0, 1.0], [1.0, 3.0]],
            reference: ReferenceModel { natural_frequency: 3.0, damping: 0.7, input_gain: 1.0 },
            ..ControllerConfig::default()
        };
        let d = Design::new(&config).unwrap();
        let ar = Matrix2::new(0.0, 1.0, -d.a0, -d.a1);
        let p = Matrix2::from_fn(|r, c| d.p[r][c]);
        let q = Matrix2::from_fn(|r, c| config.q[r][c]);
        assert!((ar.transpose() * p + p * ar + q).amax() < 1e-9);
        assert!((d.h_star[0] + 8.0).abs() < 1e-12 && (d.h_star[1] + 3.2).abs() < 1e-12);
    }

    #[test]
    fn indefinite_q_is_refused() {
        let config = ControllerConfig { q: [[1.0, 0.0], [0.0, -1.0]], ..ControllerConfig::default() };
        let err = Design::new(&config).unwrap_err();
        assert_eq!(err.field, "controller.q");
        let asymmetric = ControllerConfig { q: [[1.0, 0.5], [0.0, 1.0]], ..ControllerConfig::default() };
        assert_eq!(Design::new(&asymmetric).unwrap_err().field, "controller.q");
    }

    #[test]
    fn projection_bounds_must_contain_the_ideal_gains() {
        let config = ControllerConfig { h1_bounds: [2.5, 4.0], ..ControllerConfig::default() };
        let err = Design::new(&config).unwrap_err();
        assert_eq!(err.field, "controller.h1_bounds");
        assert!(err.requirement.contains("ideal gain 2"), "{err}");
    }
}
