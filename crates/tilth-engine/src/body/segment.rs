//! Closest points between segments, points and triangles: the geometry of capsule
//! contacts (PHYSICS.md §6.3). A capsule is a segment swept by a sphere, so every capsule
//! distance question is a segment distance question.

use super::mesh::{closest_point_triangle, Feature};
use glam::DVec3;

/// Relative tolerance for degenerate (zero-length, parallel) cases.
const EPS: f64 = 1e-12;

#[inline]
fn clamp01(x: f64) -> f64 {
    x.clamp(0.0, 1.0)
}

/// Parameter `t ∈ [0, 1]` and point of segment `pq` closest to `c`.
#[inline]
pub fn closest_on_segment(c: DVec3, p: DVec3, q: DVec3) -> (f64, DVec3) {
    let d = q - p;
    let dd = d.length_squared();
    let t = if dd > 0.0 { clamp01((c - p).dot(d) / dd) } else { 0.0 };
    (t, p + d * t)
}

/// Closest points of segments `p1q1` and `p2q2`: parameters `(s, t)` and points `(c1, c2)`.
/// Parallel segments take the middle of the overlap of their projections, so a residue
/// piece lying on another gets its contact mid-overlap rather than at an end (which would
/// add a spurious torque) — Ericson §5.1.9 with that change.
#[inline]
pub fn closest_segments(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> (f64, f64, DVec3, DVec3) {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let f = d2.dot(r);
    let scale = a.max(e).max(r.length_squared()).max(1e-300);
    let tiny = EPS * scale;
    let (s, t);
    if a <= tiny && e <= tiny {
        s = 0.0;
        t = 0.0;
    } else if a <= tiny {
        s = 0.0;
        t = clamp01(f / e);
    } else {
        let c = d1.dot(r);
        if e <= tiny {
            t = 0.0;
            s = clamp01(-c / a);
        } else {
            let b = d1.dot(d2);
            let den = a * e - b * b;
            let mut ss = if den > 1e-10 * a * e {
                clamp01((b * f - c * e) / den)
            } else {
                let s0 = clamp01(-c / a);
                let s1 = clamp01((b - c) / a);
                0.5 * (s0 + s1)
            };
            let mut tt = (b * ss + f) / e;
            if tt < 0.0 {
                tt = 0.0;
                ss = clamp01(-c / a);
            } else if tt > 1.0 {
                tt = 1.0;
                ss = clamp01((b - c) / a);
            }
            s = ss;
            t = tt;
        }
    }
    (s, t, p1 + d1 * s, p2 + d2 * t)
}

/// Closest approach of segment `pq` to triangle `abc`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentTriangle {
    /// Parameter along the segment (0 at p, 1 at q).
    pub t: f64,
    /// Closest point on the segment.
    pub on_segment: DVec3,
    /// Closest point on the triangle.
    pub on_triangle: DVec3,
    /// Triangle feature that the closest point lies on.
    pub feature: Feature,
    pub distance: f64,
    /// The segment passes through the triangle (distance 0): the capsule's axis has
    /// crossed the surface.
    pub pierces: bool,
}

/// Closest points of segment `pq` and triangle `abc` with the triangle feature (§6.3):
/// the best of the two end points against the triangle and the segment against each edge;
/// a segment through the triangle is reported as piercing.
pub fn closest_segment_triangle(p: DVec3, q: DVec3, a: DVec3, b: DVec3, c: DVec3) -> SegmentTriangle {
    let n = (b - a).cross(c - a);
    let nn = n.length();
    if nn > 0.0 {
        let n = n / nn;
        let (sp, sq) = (n.dot(p - a), n.dot(q - a));
        if sp * sq < 0.0 {
            let t = sp / (sp - sq);
            let x = p + (q - p) * t;
            let (y, f) = closest_point_triangle(x, a, b, c);
            if f == Feature::Face && (y - x).length_squared() <= EPS * (q - p).length_squared() {
                return SegmentTriangle {
                    t,
                    on_segment: x,
                    on_triangle: x,
                    feature: Feature::Face,
                    distance: 0.0,
                    pierces: true,
                };
            }
        }
    }
    let mut best = {
        let (y, f) = closest_point_triangle(p, a, b, c);
        SegmentTriangle {
            t: 0.0,
            on_segment: p,
            on_triangle: y,
            feature: f,
            distance: (y - p).length(),
            pierces: false,
        }
    };
    let (y, f) = closest_point_triangle(q, a, b, c);
    let d = (y - q).length();
    if d < best.distance {
        best = SegmentTriangle {
            t: 1.0,
            on_segment: q,
            on_triangle: y,
            feature: f,
            distance: d,
            pierces: false,
        };
    }
    let verts = [a, b, c];
    for (i, j) in [(0u8, 1u8), (1, 2), (0, 2)] {
        let (u, v) = (verts[i as usize], verts[j as usize]);
        let (s, e, x, y) = closest_segments(p, q, u, v);
        let d = (y - x).length();
        if d < best.distance {
            let feature = if e <= 0.0 {
                Feature::Vertex(i)
            } else if e >= 1.0 {
                Feature::Vertex(j)
            } else {
                Feature::Edge(i, j)
            };
            best =
                SegmentTriangle { t: s, on_segment: x, on_triangle: y, feature, distance: d, pierces: false };
        }
    }
    best
}

/// A unit vector perpendicular to `v` (for degenerate contact normals).
pub fn any_perpendicular(v: DVec3) -> DVec3 {
    let a = if v.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let p = v.cross(a);
    let l = p.length();
    if l > 0.0 {
        p / l
    } else {
        DVec3::Z
    }
}
