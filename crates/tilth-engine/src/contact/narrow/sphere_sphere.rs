//! Sphere–sphere geometry.

use super::Touch;
use glam::DVec3;

/// Geometry of spheres `(xa, ra)` = end 1 and `(xb, rb)` = end 2.
#[inline]
pub fn touch(xa: DVec3, ra: f64, xb: DVec3, rb: f64) -> Touch {
    let d = xb - xa;
    let dist = d.length();
    let normal = if dist > 0.0 { d * (1.0 / dist) } else { DVec3::Z };
    let gap = dist - ra - rb;
    Touch { normal, gap, point: xa + normal * (ra + 0.5 * gap) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_sits_mid_overlap() {
        let t = touch(DVec3::ZERO, 1.0, DVec3::new(1.5, 0.0, 0.0), 1.0);
        assert_eq!(t.normal, DVec3::X);
        assert_eq!(t.gap, -0.5);
        assert_eq!(t.point, DVec3::new(0.75, 0.0, 0.0));
    }
}
