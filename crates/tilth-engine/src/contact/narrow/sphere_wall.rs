//! Sphere–wall geometry: planes and rectangles (one contact), meshes (closest points per
//! listed triangle, classified by feature and suppressed to one contact per smooth
//! surface, PHYSICS.md §6.4).

use crate::body::mesh::{closest_point_triangle, suppress_duplicates, FeatureKey, MeshHit, MAX_HITS};
use crate::body::{Wall, WallShape};
use crate::contact::MAX_WALL_CONTACTS;
use glam::DVec3;

/// One geometric contact of a sphere with a wall, in world coordinates.
#[derive(Clone, Copy, Default)]
pub struct WallHit {
    pub key: FeatureKey,
    /// Contact normal, sphere → wall.
    pub normal: DVec3,
    /// Centre-to-surface distance.
    pub distance: f64,
}

/// The contacts of sphere `(x, r)` with wall `wl` whose gap is at most `rgap`: one for a
/// plane or rectangle; for a mesh, the feature-suppressed set over the listed triangles.
/// Returns the count written to `out`.
#[inline]
pub fn hits(
    wl: &Wall,
    x: DVec3,
    r: f64,
    rgap: f64,
    tris: &[u32],
    out: &mut [WallHit; MAX_WALL_CONTACTS],
) -> usize {
    match &wl.shape {
        WallShape::Mesh(m) => {
            let p = m.to_local(x);
            let mut hits =
                [MeshHit { key: FeatureKey(0), triangle: 0, point: DVec3::ZERO, distance: 0.0 }; MAX_HITS];
            let mut n = 0;
            for &t in tris {
                if m.behind(t, p) {
                    continue;
                }
                let [a, b, c] = m.data.triangle(t);
                let (q, f) = closest_point_triangle(p, a, b, c);
                let d = (q - p).length();
                if d - r > rgap {
                    continue;
                }
                let hit = MeshHit {
                    key: FeatureKey::of(f, t, m.data.triangles[t as usize]),
                    triangle: t,
                    point: q,
                    distance: d,
                };
                if n < MAX_HITS {
                    hits[n] = hit;
                    n += 1;
                } else if let Some(far) =
                    (0..n).max_by(|&i, &j| hits[i].distance.total_cmp(&hits[j].distance))
                {
                    if d < hits[far].distance {
                        hits[far] = hit;
                    }
                }
            }
            let n = suppress_duplicates(&mut hits[..n], &m.data.triangles).min(MAX_WALL_CONTACTS);
            for k in 0..n {
                let h = hits[k];
                let q = m.to_world(h.point);
                let normal = if h.distance > 1e-12 * r {
                    (q - x) / h.distance
                } else {
                    // centre on the surface: push out along the face normal (outward when
                    // one-sided)
                    let [a, b, c] = m.data.triangle(h.triangle);
                    -(m.rotation * (b - a).cross(c - a)).normalize()
                };
                out[k] = WallHit { key: h.key, normal, distance: h.distance };
            }
            n
        }
        shape => {
            let (normal, distance) = shape.normal_and_distance(x);
            if distance - r > rgap {
                return 0;
            }
            out[0] = WallHit { key: FeatureKey(0), normal, distance };
            1
        }
    }
}
