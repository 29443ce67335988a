//! Attitude in the quadrotor's frames (quadrotor-model.md §1): the unit quaternion body → world,
//! scalar first, its rotation matrix, and the intrinsic ZYX Euler angles.

/// A quaternion (w, x, y, z), scalar first.
pub type Quaternion = [f64; 4];

/// R(q): v_W = R v_B, rows first (§1).
pub fn rotation(q: &Quaternion) -> [[f64; 3]; 3] {
    let [w, x, y, z] = *q;
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// q = qz(ψ) ⊗ qy(θ) ⊗ qx(φ) of the Euler angles (φ, θ, ψ), from half angles (§1).
pub fn quaternion_of_euler(euler: &[f64; 3]) -> Quaternion {
    let [phi, theta, psi] = *euler;
    let (sf, cf) = (phi / 2.0).sin_cos();
    let (st, ct) = (theta / 2.0).sin_cos();
    let (sp, cp) = (psi / 2.0).sin_cos();
    [cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp, cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp]
}

/// Roll, pitch, yaw (φ, θ, ψ) of q: atan2 ranges, θ from a clamped asin, no unwrapping (§1).
pub fn euler_of_quaternion(q: &Quaternion) -> [f64; 3] {
    let [w, x, y, z] = *q;
    let phi = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let theta = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let psi = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [phi, theta, psi]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_angles_survive_the_quaternion_and_name_the_documented_senses() {
        let euler = [0.3, -0.25, 2.0];
        let back = euler_of_quaternion(&quaternion_of_euler(&euler));
        for (a, b) in euler.iter().zip(back) {
            assert!((a - b).abs() < 1e-15, "{euler:?} -> {back:?}");
        }
        // φ > 0 lowers the right side: the body's left axis y_B points up in the world.
        let r = rotation(&quaternion_of_euler(&[0.1, 0.0, 0.0]));
        assert!(r[2][1] > 0.0, "{r:?}");
        // θ > 0 lowers the nose: thrust (z_B) tilts towards +x_W.
        let r = rotation(&quaternion_of_euler(&[0.0, 0.1, 0.0]));
        assert!(r[0][2] > 0.0, "{r:?}");
        // ψ > 0 turns the nose left: x_B gains +y_W.
        let r = rotation(&quaternion_of_euler(&[0.0, 0.0, 0.1]));
        assert!(r[1][0] > 0.0, "{r:?}");
    }
}
