//! Capsule–wall geometry (PHYSICS.md §6.3): each end sphere as a sphere against the wall,
//! plus on meshes and rectangles one interior contact of the open axis segment with an
//! edge or vertex, and the deep-penetration case where the axis pierces a triangle.

use super::sphere_wall::{self, WallHit};
use crate::body::mesh::{Feature, FeatureKey};
use crate::body::segment::{closest_segment_triangle, closest_segments};
use crate::body::{Wall, WallShape};
use crate::contact::capsule::{END_P, END_Q, INTERIOR, MAX_CAPSULE_WALL_CONTACTS};
use crate::contact::MAX_WALL_CONTACTS;
use glam::DVec3;

/// One contact of a capsule with a wall: the capsule part, the wall feature, the normal
/// (capsule → wall), the distance from the axis point to the surface (negative when the
/// axis pierces a triangle), the axis point.
#[derive(Clone, Copy, Default)]
pub struct CapsuleWallHit {
    pub part: u8,
    pub key: FeatureKey,
    pub normal: DVec3,
    pub distance: f64,
    pub axis_point: DVec3,
}

impl CapsuleWallHit {
    /// The contact point for a capsule of radius `r`: mid-overlap, `axis point + (r +
    /// g_c/2) n̂` (PHYSICS.md §6.3); when the axis pierces a triangle, the crossing point
    /// itself, the closest point of the triangle (§6.3 step 1; mid-overlap would sit up to
    /// r/2 off the triangle, in front of it).
    #[inline]
    pub fn contact_point(&self, r: f64) -> DVec3 {
        if self.distance < 0.0 {
            self.axis_point
        } else {
            let gap = self.distance - r;
            self.axis_point + self.normal * (r + 0.5 * gap)
        }
    }
}

/// The interior contact of the open segment `pq` with the nearest edge of a rectangle
/// within `r + rgap` (PHYSICS.md §6.3's interior rule on the rectangle's four edges): a
/// piece lying across an edge is held there. `None` where the nearest point is an end of
/// the segment (the end spheres cover it) or where an end sphere's closest point already
/// lies on that edge (a piece lying along the edge keeps its two end contacts).
fn rect_edge_hit(shape: &WallShape, p: DVec3, q: DVec3, r: f64, rgap: f64) -> Option<CapsuleWallHit> {
    let WallShape::Rect { center, u, v, half_u, half_v } = *shape else {
        return None;
    };
    let (a, b) = (u * half_u, v * half_v);
    let corners = [center - a - b, center + a - b, center + a + b, center - a + b];
    let on_edge = |x: DVec3, k: usize| {
        let c = shape.closest_point(x) - center;
        let (cu, cv) = (c.dot(u), c.dot(v));
        let tol = 1e-9 * (half_u + half_v);
        match k {
            0 => (cv + half_v).abs() <= tol,
            1 => (cu - half_u).abs() <= tol,
            2 => (cv - half_v).abs() <= tol,
            _ => (cu + half_u).abs() <= tol,
        }
    };
    let mut best: Option<CapsuleWallHit> = None;
    for k in 0..4 {
        let (e0, e1) = (corners[k], corners[(k + 1) % 4]);
        let (s, _, x, y) = closest_segments(p, q, e0, e1);
        let d = (y - x).length();
        if s <= 1e-9 || s >= 1.0 - 1e-9 || d - r > rgap || d <= 1e-12 * r {
            continue;
        }
        let along = |end: DVec3| (end - shape.closest_point(end)).length() - r <= rgap && on_edge(end, k);
        if along(p) || along(q) {
            continue;
        }
        if best.map_or(true, |h| d < h.distance) {
            let (i, j) = (k as u32, ((k + 1) % 4) as u32);
            best = Some(CapsuleWallHit {
                part: INTERIOR,
                key: FeatureKey::of(Feature::Edge(0, 1), 0, [i, j, 0]),
                normal: (y - x) / d,
                distance: d,
                axis_point: x,
            });
        }
    }
    best
}

/// Edges whose faces meet at more than this angle are a tool's rim (cos 30°); flatter
/// ones are the surface continuing (a curved disc face: 2–6° between its triangles).
const SHARP_EDGE_COS: f64 = 0.866;

/// The nearest point the crossing point `x` (local) can leave a thin surface by: the
/// closest point on a rim among the listed triangles `tris` — an edge that is a mesh
/// boundary within the list, or a sharp edge whose other face (matched by vertex
/// positions) turns by more than 30° — with its distance. Coplanar or gently curved
/// neighbours do not count: a piece crossing there is still inside the surface. Looking
/// at every listed triangle, not only the pierced one, keeps the way out the same while
/// the crossing point moves from triangle to triangle (a straw sliding through a disc
/// keeps being pushed toward the rim it came over). `None` without such an edge.
fn escape_over_edge(m: &crate::body::MeshShape, tris: &[u32], x: DVec3) -> Option<(DVec3, f64)> {
    let same = |u: DVec3, v: DVec3| (u - v).length_squared() <= 1e-24 * (1.0 + u.length_squared());
    let mut best: Option<(DVec3, f64)> = None;
    for &t in tris {
        let [a, b, c] = m.data.triangle(t);
        let nt = (b - a).cross(c - a).normalize();
        for (e0, e1) in [(a, b), (b, c), (c, a)] {
            let (_, y) = crate::body::segment::closest_on_segment(x, e0, e1);
            let d = (y - x).length();
            if best.is_some_and(|(_, bd)| d >= bd) {
                continue;
            }
            let continues = tris.iter().any(|&o| {
                if o == t {
                    return false;
                }
                let v = m.data.triangle(o);
                let shares = v.iter().any(|&w| same(w, e0)) && v.iter().any(|&w| same(w, e1));
                shares && {
                    let no = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
                    no.dot(nt).abs() > SHARP_EDGE_COS
                }
            });
            if !continues {
                best = Some((y, d));
            }
        }
    }
    best
}

/// The contacts of a capsule with a wall (PHYSICS.md §6.3): each end sphere as a sphere
/// (feature-suppressed on meshes), plus for meshes one interior contact where the open
/// segment is closest to an edge or vertex not already touched by an end. Returns the
/// count and whether the axis pierced a triangle.
#[allow(clippy::too_many_arguments)]
pub fn hits(
    wl: &Wall,
    p: DVec3,
    q: DVec3,
    r: f64,
    centre: DVec3,
    rgap: f64,
    tris: &[u32],
    out: &mut [CapsuleWallHit; MAX_CAPSULE_WALL_CONTACTS],
) -> (usize, bool) {
    let mut n = 0;
    /// Adds a hit; beyond the capacity the farthest gives way.
    fn push(out: &mut [CapsuleWallHit; MAX_CAPSULE_WALL_CONTACTS], h: CapsuleWallHit, n: &mut usize) {
        if *n < MAX_CAPSULE_WALL_CONTACTS {
            out[*n] = h;
            *n += 1;
        } else if let Some(far) = (0..*n).max_by(|&i, &j| out[i].distance.total_cmp(&out[j].distance)) {
            if h.distance < out[far].distance {
                out[far] = h;
            }
        }
    }
    let mut ends = [WallHit::default(); MAX_WALL_CONTACTS];
    for (part, x) in [(END_P, p), (END_Q, q)] {
        let k = sphere_wall::hits(wl, x, r, rgap, tris, &mut ends);
        for h in &ends[..k] {
            push(
                out,
                CapsuleWallHit { part, key: h.key, normal: h.normal, distance: h.distance, axis_point: x },
                &mut n,
            );
        }
    }
    let WallShape::Mesh(m) = &wl.shape else {
        if let Some(h) = rect_edge_hit(&wl.shape, p, q, r, rgap) {
            push(out, h, &mut n);
        }
        return (n, false);
    };
    let (pl, ql) = (m.to_local(p), m.to_local(q));
    let mut best: Option<(FeatureKey, crate::body::segment::SegmentTriangle)> = None;
    for &t in tris {
        // a triangle beyond r + rgap can neither be pierced nor give the interior contact
        if !m.data.segment_may_reach(t, pl, ql, (r + rgap).max(0.0)) {
            continue;
        }
        let [a, b, c] = m.data.triangle(t);
        let st = closest_segment_triangle(pl, ql, a, b, c);
        if st.pierces {
            // deep penetration: push the capsule back to the side of its centre
            let nt = (b - a).cross(c - a).normalize();
            // (a centre exactly on the plane counts as in front of it; a one-sided mesh
            // has only its outward side)
            let front = if !m.one_sided && nt.dot(m.to_local(centre) - a) < 0.0 { -1.0 } else { 1.0 };
            let back = if nt.dot(pl - a) * front < 0.0 { pl } else { ql };
            let mut depth = (nt.dot(back - a)).abs();
            let mut normal = -(m.rotation * (nt * front));
            // a thin tool (a disc 5.9 mm thick) pierced near its rim: the way out is over
            // the rim, not the back end's whole distance from the face (up to half a straw)
            if let Some((e, d)) = escape_over_edge(m, tris, st.on_segment) {
                if d < depth && d > 0.0 {
                    depth = d;
                    normal = m.rotation * ((st.on_segment - e) / d);
                }
            }
            let hit = CapsuleWallHit {
                part: INTERIOR,
                key: FeatureKey::of(Feature::Face, t, m.data.triangles[t as usize]),
                normal,
                distance: -depth,
                axis_point: m.to_world(st.on_segment),
            };
            push(out, hit, &mut n);
            return (n, true);
        }
        if st.feature == Feature::Face || st.t <= 1e-9 || st.t >= 1.0 - 1e-9 || st.distance - r > rgap {
            continue;
        }
        if m.behind(t, st.on_segment) {
            continue;
        }
        if best.as_ref().map_or(true, |(_, b)| st.distance < b.distance) {
            best = Some((FeatureKey::of(st.feature, t, m.data.triangles[t as usize]), st));
        }
    }
    if let Some((key, st)) = best {
        let tris_of = |t: u32| m.data.triangles[t as usize];
        let covered = out[..n].iter().any(|h| h.key == key || key.covered_by(h.key, tris_of));
        if !covered && st.distance > 1e-12 * r {
            let a = m.to_world(st.on_segment);
            let b = m.to_world(st.on_triangle);
            push(
                out,
                CapsuleWallHit {
                    part: INTERIOR,
                    key,
                    normal: (b - a) / st.distance,
                    distance: st.distance,
                    axis_point: a,
                },
                &mut n,
            );
        }
    }
    (n, false)
}
