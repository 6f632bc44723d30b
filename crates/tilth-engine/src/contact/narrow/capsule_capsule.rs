//! Capsule–capsule geometry (PHYSICS.md §6.3): closest points of the two axis segments.

use super::Touch;
use crate::body::segment::{any_perpendicular, closest_segments};
use glam::DVec3;

/// One capsule: axis ends, radius, centre.
#[derive(Clone, Copy, Debug)]
pub struct Capsule {
    pub p: DVec3,
    pub q: DVec3,
    pub radius: f64,
    pub centre: DVec3,
}

/// Geometry of capsule `a` = end 1 against capsule `b` = end 2.
#[inline]
pub fn touch(a: &Capsule, b: &Capsule) -> Touch {
    let (pa, qa, ra, ca) = (a.p, a.q, a.radius, a.centre);
    let (pb, qb, rb, cb) = (b.p, b.q, b.radius, b.centre);
    let (_, _, x, y) = closest_segments(pa, qa, pb, qb);
    let d = y - x;
    let dist = d.length();
    let normal = if dist > 1e-12 * ra.min(rb) {
        d / dist
    } else {
        // axes cross: the normal of both axes, towards b
        let n = (qa - pa).cross(qb - pb);
        let n = if n.length_squared() > 0.0 { n.normalize() } else { any_perpendicular(qa - pa) };
        if n.dot(cb - ca) < 0.0 {
            -n
        } else {
            n
        }
    };
    let gap = dist - ra - rb;
    Touch { normal, gap, point: x + normal * (ra + 0.5 * gap) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_axes_push_towards_the_second_centre() {
        let a = Capsule { p: -DVec3::X, q: DVec3::X, radius: 0.1, centre: DVec3::ZERO };
        let b = Capsule { p: -DVec3::Y, q: DVec3::Y, radius: 0.1, centre: DVec3::new(0.0, 0.0, 1e-3) };
        let t = touch(&a, &b);
        assert!((t.normal - DVec3::Z).length() < 1e-15);
        assert!((t.gap + 0.2).abs() < 1e-15);
    }
}
