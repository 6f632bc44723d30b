//! Capsule–sphere geometry (PHYSICS.md §6.3): the sphere against the closest point of
//! the capsule's axis segment.

use super::Touch;
use crate::body::segment::{any_perpendicular, closest_on_segment};
use glam::DVec3;

/// Geometry of capsule `(p, q, r)` = end 1 against sphere `(x, rs)` = end 2.
#[inline]
pub fn touch(p: DVec3, q: DVec3, r: f64, x: DVec3, rs: f64) -> Touch {
    let (_, on) = closest_on_segment(x, p, q);
    let d = x - on;
    let dist = d.length();
    let normal = if dist > 1e-12 * r { d / dist } else { any_perpendicular(q - p) };
    let gap = dist - r - rs;
    Touch { normal, gap, point: on + normal * (r + 0.5 * gap) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_beside_the_middle_touches_the_axis() {
        let t = touch(
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            0.1,
            DVec3::new(0.2, 0.0, 0.25),
            0.2,
        );
        assert!((t.normal - DVec3::Z).length() < 1e-15);
        assert!((t.gap + 0.05).abs() < 1e-15);
    }
}
