//! Where a quadrotor's rotors sit and which way they spin (quadrotor-model.md §3): what the
//! plant's allocation and the flight stack's mixer share.

use serde::{Deserialize, Serialize};

/// The rotors' layout, numbered 1 → 4 clockwise seen from above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// '+': rotor 1 on +x_B (Luukkonen's).
    #[default]
    Plus,
    /// 'x': '+' turned 45° counter-clockwise, rotor 1 front-left.
    X,
}

/// The four rotors of an airframe in the body frame (FLU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotors {
    /// x_i of each rotor [m].
    pub x: [f64; 4],
    /// y_i of each rotor [m].
    pub y: [f64; 4],
    /// s_i of each rotor: +1 counter-clockwise seen from above.
    pub spin: [f64; 4],
}

impl Rotors {
    /// The rotors of `layout` at `l` from the centre of mass, spinning as `spin` says.
    pub fn new(layout: Layout, l: f64, spin: [f64; 4]) -> Rotors {
        let a = l * 0.5f64.sqrt();
        let (x, y) = match layout {
            Layout::Plus => ([l, 0.0, -l, 0.0], [0.0, -l, 0.0, l]),
            Layout::X => ([a, a, -a, -a], [a, -a, -a, a]),
        };
        Rotors { x, y, spin }
    }

    /// Thrust and body torques (T, τx, τy, τz) of squared rotor speeds `w2` in steady spin
    /// (k ω² of thrust, b ω² of reaction per rotor), summed in quadrotor-model.md §7's order.
    pub fn wrench(&self, k: f64, b: f64, w2: &[f64; 4]) -> [f64; 4] {
        let mut out = [0.0; 4];
        for (((&x, &y), &spin), &w2) in self.x.iter().zip(&self.y).zip(&self.spin).zip(w2) {
            let t_i = k * w2;
            out[0] += t_i;
            out[1] += y * t_i;
            out[2] -= x * t_i;
            out[3] -= spin * (b * w2);
        }
        out
    }
}
