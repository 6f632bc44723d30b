//! Contact laws as small stateless kernels: inputs are one contact's increments and
//! parameters, the history is passed in and updated in place. Geometry and kinematics
//! live in `forces.rs`; the laws know nothing about bodies.

pub mod linear;
pub mod parallel_bond;

use glam::{DQuat, DVec3};

/// Carries a vector stored in the contact plane along with the plane (PHYSICS.md §1.3,
/// exact variant): rotate `n_old → n_new`, spin about `n_new` by `spin_angle`, drop any
/// normal residue. Magnitude-preserving.
#[inline]
pub fn carry_with_plane(v: DVec3, n_old: DVec3, n_new: DVec3, spin_angle: f64) -> DVec3 {
    if v == DVec3::ZERO {
        return v;
    }
    let mut r = if n_old == n_new { v } else { DQuat::from_rotation_arc(n_old, n_new) * v };
    if spin_angle != 0.0 {
        r = DQuat::from_axis_angle(n_new, spin_angle) * r;
    }
    r - n_new * r.dot(n_new)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// PHYSICS.md §1.8 test 5: a 1 N shear vector carried by a pair rotating at 10 rad/s
    /// about an axis ⟂ n̂ for 0.1 s (Δt = 1e-6) turns by 1 rad and keeps |F_s| = 1 N to 1e-9.
    #[test]
    fn shear_vector_follows_rotating_plane_exactly() {
        let w = 10.0;
        let dt = 1e-6;
        let axis = DVec3::Z;
        let mut n = DVec3::X;
        let mut fs = DVec3::Y; // in the plane ⟂ x, not along the axis ⟂ n... use y
        let fs0 = fs;
        for _ in 0..100_000 {
            let n_new = DQuat::from_axis_angle(axis, w * dt) * n;
            fs = carry_with_plane(fs, n, n_new, 0.0);
            n = n_new;
        }
        assert!((fs.length() - 1.0).abs() < 1e-9, "{}", fs.length());
        let angle = fs0.angle_between(fs);
        assert!((angle - 1.0).abs() < 1e-6, "angle {angle}");
        assert!(fs.dot(n).abs() < 1e-12);
    }
}
