//! Contact laws as small stateless kernels: inputs are one contact's increments and
//! parameters, the history is passed in and updated in place. Geometry lives in
//! `contact/narrow`, the shared increments → law → history step in `contact/resolve.rs`;
//! the laws know nothing about bodies. A law is chosen per material pair by
//! `material::ContactLaw`.

pub mod hertz_mindlin;
pub mod linear;
pub mod parallel_bond;

use glam::DVec3;

/// Carries a vector stored in the contact plane along with the plane (PHYSICS.md §1.3,
/// exact variant): rotate `n_old → n_new`, spin about `n_new` by `spin_angle`, drop any
/// normal residue. Magnitude-preserving; no trigonometry for the small angles of a step.
/// Always inlined: it runs once or three times per contact and step.
#[inline(always)]
pub fn carry_with_plane(v: DVec3, n_old: DVec3, n_new: DVec3, spin_angle: f64) -> DVec3 {
    if v == DVec3::ZERO {
        return v;
    }
    // rotation taking n_old to n_new: R v = v d + c × v + c (c·v)/(1 + d), c = n_old × n_new,
    // d = n_old·n_new, with c and d rescaled by 1/(|n_old||n_new|) (to first order in the
    // normals' round-off) so that |R v| = |v| does not drift
    let s = 2.0 - 0.5 * (n_old.length_squared() + n_new.length_squared());
    let c = n_old.cross(n_new) * s;
    let d = n_old.dot(n_new) * s;
    let mut r = if d > -0.999_999 { v * d + c.cross(v) + c * (c.dot(v) / (1.0 + d)) } else { -v };
    if spin_angle != 0.0 {
        let (s, co) = small_sin_cos(spin_angle);
        r = r * co + n_new.cross(r) * s;
    }
    // the rotations are exact for unit normals: only round-off leaves the plane
    r - n_new * r.dot(n_new)
}

/// sin and cos, by series for the tiny angles of one step (error below 1e-19 for
/// |x| < 1e-3), by the library otherwise. The series multiplies by the reciprocal
/// factorials (a division costs as much as ten multiplications here).
#[inline(always)]
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < 1e-3 {
        let x2 = x * x;
        const SIXTH: f64 = 1.0 / 6.0;
        const TWENTIETH: f64 = 1.0 / 20.0;
        const TWELFTH: f64 = 1.0 / 12.0;
        (x * (1.0 - x2 * SIXTH * (1.0 - x2 * TWENTIETH)), 1.0 - x2 * 0.5 * (1.0 - x2 * TWELFTH))
    } else {
        x.sin_cos()
    }
}

/// The Coulomb limit on a trial shear force: scaled back onto |F_s| = `limit` (and
/// reported as slipping) when it exceeds it, unchanged otherwise. Shared by every law.
#[inline(always)]
pub fn coulomb_cap(trial: DVec3, limit: f64) -> (DVec3, bool) {
    let t2 = trial.length_squared();
    if t2 > limit * limit {
        let t = t2.sqrt();
        (if t > 0.0 { trial * (limit / t) } else { trial }, true)
    } else {
        (trial, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;

    #[test]
    fn carrying_matches_the_quaternion_rotation() {
        let n_old = DVec3::new(1.0, 0.2, -0.1).normalize();
        let n_new = DVec3::new(0.9, 0.3, 0.05).normalize();
        let v0 = DVec3::new(0.3, -1.0, 1.0);
        let v = v0 - n_old * v0.dot(n_old);
        for spin in [0.0, 1e-5, 0.3] {
            let want = DQuat::from_axis_angle(n_new, spin) * (DQuat::from_rotation_arc(n_old, n_new) * v);
            let got = carry_with_plane(v, n_old, n_new, spin);
            assert!((got - want).length() < 1e-14, "spin {spin}: {got:?} vs {want:?}");
        }
    }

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
            let n_new = (DQuat::from_axis_angle(axis, w * dt) * n).normalize();
            fs = carry_with_plane(fs, n, n_new, 0.0);
            n = n_new;
        }
        assert!((fs.length() - 1.0).abs() < 1e-9, "{}", fs.length());
        let angle = fs0.angle_between(fs);
        assert!((angle - 1.0).abs() < 1e-6, "angle {angle}");
        assert!(fs.dot(n).abs() < 1e-12);
    }
}
