//! Triangle-mesh walls (tools): triangles live in the tool's own frame, a pose maps them to
//! the world, and a uniform grid over the triangles answers "which triangles are near this
//! point" in the tool frame. Closest points carry their feature (face, edge, vertex) so
//! that a sphere keeps one contact per smooth surface (PHYSICS.md §6.4).

use glam::{DQuat, DVec3};
use std::sync::Arc;

/// Which part of a triangle a closest point lies on (local vertex indices 0..3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    Face,
    Edge(u8, u8),
    Vertex(u8),
}

/// Closest point of triangle `abc` to `p`, with its feature (Ericson, *Real-Time Collision
/// Detection* §5.1.5, Voronoi regions).
#[inline]
pub fn closest_point_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge(0, 1));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge(0, 2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1, 2));
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
}

/// Mesh-wide identity of a feature: the same edge or vertex seen from two triangles has
/// the same key (global vertex ids), so duplicates can be merged.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub struct FeatureKey(pub u64);

impl FeatureKey {
    const FACE: u64 = 1 << 62;
    const VERTEX: u64 = 2 << 62;
    const EDGE: u64 = 3 << 62;

    pub fn of(feature: Feature, tri: u32, verts: [u32; 3]) -> Self {
        match feature {
            Feature::Face => Self(Self::FACE | tri as u64),
            Feature::Vertex(i) => Self(Self::VERTEX | verts[i as usize] as u64),
            Feature::Edge(i, j) => {
                let (a, b) = (verts[i as usize], verts[j as usize]);
                let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                Self(Self::EDGE | (lo as u64) << 31 | hi as u64)
            }
        }
    }

    pub fn is_face(self) -> bool {
        self.0 >> 62 == 1
    }

    /// True when `other` is a higher-order feature that contains this one (an edge of a
    /// face, a vertex of a face or an edge): a contact on `other` already covers it.
    pub fn covered_by(self, other: FeatureKey, verts_of_face: impl Fn(u32) -> [u32; 3]) -> bool {
        let (ids, m) = self.vertex_ids(&verts_of_face);
        let (oids, om) = other.vertex_ids(&verts_of_face);
        om > m && ids[..m].iter().all(|v| oids[..om].contains(v))
    }

    /// Vertex ids the feature touches (face: its three; edge: two; vertex: one).
    fn vertex_ids(self, verts_of_face: impl Fn(u32) -> [u32; 3]) -> ([u32; 3], usize) {
        let payload = self.0 & ((1 << 62) - 1);
        match self.0 >> 62 {
            1 => (verts_of_face(payload as u32), 3),
            2 => ([payload as u32, 0, 0], 1),
            _ => ([(payload >> 31) as u32, (payload & 0x7fff_ffff) as u32, 0], 2),
        }
    }
}

/// One candidate contact of a sphere with a mesh.
#[derive(Clone, Copy, Debug)]
pub struct MeshHit {
    pub key: FeatureKey,
    pub triangle: u32,
    /// Closest point in the tool frame.
    pub point: DVec3,
    pub distance: f64,
}

/// Most candidate hits kept per sphere and mesh in one step (nearest first beyond that).
pub const MAX_HITS: usize = 16;

/// Merges hits with the same feature, drops lower-order features covered by a face or
/// edge hit (an edge of a hit face, a vertex of a hit face or edge) and edges and vertices
/// that a triangle containing them beats (a closer hit on that triangle), so a sphere has
/// one contact on flat or convex regions and 2–3 only in concave valleys and corners
/// (PHYSICS.md §6.4). Compacts `hits` in place, keeping the order; returns the new count.
pub fn suppress_duplicates(hits: &mut [MeshHit], triangles: &[[u32; 3]]) -> usize {
    let face = |t: u32| triangles[t as usize];
    let n = hits.len().min(MAX_HITS);
    let mut keep = [true; MAX_HITS];
    for k in 0..n {
        // identical keys: keep the first (lowest triangle index)
        if hits[..k].iter().any(|h| h.key == hits[k].key) {
            keep[k] = false;
            continue;
        }
        if hits[k].key.is_face() {
            continue;
        }
        let (ids, m) = hits[k].key.vertex_ids(face);
        keep[k] = !hits[..n].iter().any(|o| {
            let (oids, om) = o.key.vertex_ids(face);
            om > m && ids[..m].iter().all(|v| oids[..om].contains(v))
        });
        // an edge or vertex is a contact only where the distance has a local minimum: not
        // when a triangle that contains it comes closer elsewhere (on a convex rim of
        // segments shorter than the sphere's footprint the vertices beside the nearest
        // one are each the closest point of their own triangle, but not of the surface)
        keep[k] = keep[k]
            && !hits[..n].iter().any(|o| {
                let t = face(o.triangle);
                o.distance < hits[k].distance && ids[..m].iter().all(|v| t.contains(v))
            });
    }
    let mut out = 0;
    for k in 0..n {
        if keep[k] {
            hits[out] = hits[k];
            out += 1;
        }
    }
    out
}

/// Static part of a mesh: triangles in the tool frame and a grid over them.
#[derive(Debug, PartialEq)]
pub struct MeshData {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, its centroid and the largest distance from it to a vertex: a sphere
    /// that holds the triangle, for cheap rejections before exact distance tests.
    bounds: Vec<(DVec3, f64)>,
    origin: DVec3,
    cell: f64,
    dims: [i64; 3],
    cell_start: Vec<u32>,
    cell_tris: Vec<u32>,
}

impl MeshData {
    /// Builds the triangle grid. `cell` ≈ the size of the spheres that will touch it.
    pub fn new(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>, cell: f64) -> Result<Self, String> {
        if triangles.is_empty() {
            return Err("mesh has no triangles".into());
        }
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v as usize >= vertices.len() {
                    return Err(format!(
                        "triangle {t} uses vertex {v}, but the mesh has {} vertices",
                        vertices.len()
                    ));
                }
            }
        }
        if let Some(v) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(format!("vertex {v} has a non-finite coordinate"));
        }
        let (lo, hi) = vertices
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        let mut cell = cell.max(1e-9);
        let ext = hi - lo;
        while ((ext / cell).ceil() + DVec3::ONE).element_product()
            > (64.0 * triangles.len() as f64).max(4096.0)
        {
            cell *= 1.5;
        }
        let dims_f = (ext / cell).floor() + DVec3::ONE;
        let dims = [dims_f.x as i64, dims_f.y as i64, dims_f.z as i64];
        let ncell = (dims[0] * dims[1] * dims[2]) as usize;
        let coords = |p: DVec3| -> [i64; 3] {
            let r = (p - lo) / cell;
            [
                (r.x.floor() as i64).clamp(0, dims[0] - 1),
                (r.y.floor() as i64).clamp(0, dims[1] - 1),
                (r.z.floor() as i64).clamp(0, dims[2] - 1),
            ]
        };
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); ncell];
        for (t, tri) in triangles.iter().enumerate() {
            let p = tri.map(|v| vertices[v as usize]);
            let a = coords(p[0].min(p[1]).min(p[2]));
            let b = coords(p[0].max(p[1]).max(p[2]));
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        buckets[((z * dims[1] + y) * dims[0] + x) as usize].push(t as u32);
                    }
                }
            }
        }
        let mut cell_start = Vec::with_capacity(ncell + 1);
        let mut cell_tris = Vec::new();
        cell_start.push(0);
        for b in buckets {
            cell_tris.extend(b);
            cell_start.push(cell_tris.len() as u32);
        }
        let bounds = triangles
            .iter()
            .map(|tri| {
                let p = tri.map(|v| vertices[v as usize]);
                let c = (p[0] + p[1] + p[2]) / 3.0;
                (c, p.iter().map(|&v| (v - c).length()).fold(0.0, f64::max))
            })
            .collect();
        Ok(Self { vertices, triangles, bounds, origin: lo, cell, dims, cell_start, cell_tris })
    }

    pub fn triangle(&self, t: u32) -> [DVec3; 3] {
        self.triangles[t as usize].map(|v| self.vertices[v as usize])
    }

    /// False only when segment `pq` (tool frame) is certainly farther than `reach` from
    /// triangle `t`: its distance to the triangle's bounding sphere exceeds `reach`. A
    /// filter before [`crate::body::segment::closest_segment_triangle`] (which costs
    /// about twenty times as much); it never drops a triangle within `reach`, so results
    /// do not depend on it.
    #[inline]
    pub fn segment_may_reach(&self, t: u32, p: DVec3, q: DVec3, reach: f64) -> bool {
        let (c, radius) = self.bounds[t as usize];
        let (_, x) = crate::body::segment::closest_on_segment(c, p, q);
        let lower = (x - c).length() - radius;
        // rounding slack: the bound is computed, the exact distance is computed differently
        lower <= reach + 1e-9 * (radius + reach) + 1e-15
    }

    /// Calls `f` for each triangle (once) whose grid cells meet the box `p ± reach`, in
    /// ascending triangle order. `seen` is scratch space.
    pub fn near(&self, p: DVec3, reach: f64, seen: &mut Vec<u32>, f: impl FnMut(u32)) {
        self.near_box(p - DVec3::splat(reach), p + DVec3::splat(reach), seen, f);
    }

    /// As [`MeshData::near`] for the box `lo`–`hi` (a capsule's segment box grown by its
    /// reach, far smaller than a cube around its centre for a long straw).
    pub fn near_box(&self, lo: DVec3, hi: DVec3, seen: &mut Vec<u32>, mut f: impl FnMut(u32)) {
        let lo = ((lo - self.origin) / self.cell).floor();
        let hi = ((hi - self.origin) / self.cell).floor();
        let clamp = |v: f64, d: i64| (v as i64).clamp(0, d - 1);
        if hi.x < 0.0 || hi.y < 0.0 || hi.z < 0.0 {
            return;
        }
        if lo.x >= self.dims[0] as f64 || lo.y >= self.dims[1] as f64 || lo.z >= self.dims[2] as f64 {
            return;
        }
        seen.clear();
        for z in clamp(lo.z, self.dims[2])..=clamp(hi.z, self.dims[2]) {
            for y in clamp(lo.y, self.dims[1])..=clamp(hi.y, self.dims[1]) {
                for x in clamp(lo.x, self.dims[0])..=clamp(hi.x, self.dims[0]) {
                    let c = ((z * self.dims[1] + y) * self.dims[0] + x) as usize;
                    seen.extend_from_slice(
                        &self.cell_tris[self.cell_start[c] as usize..self.cell_start[c + 1] as usize],
                    );
                }
            }
        }
        seen.sort_unstable();
        seen.dedup();
        for &t in seen.iter() {
            f(t);
        }
    }
}

/// A mesh placed in the world: shared static data plus a pose
/// (`world = rotation · local + translation`).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshShape {
    pub data: Arc<MeshData>,
    pub rotation: DQuat,
    pub translation: DVec3,
    /// One-sided (a closed CAD solid with outward normals, PHYSICS.md §6.3): a triangle
    /// acts only on bodies in front of it, `(b − a) × (c − a)` pointing to them; contacts
    /// from behind are rejected. Two-sided (the default, PFC's walls) acts on both sides.
    pub one_sided: bool,
}

impl MeshShape {
    /// A mesh at the identity pose; `cell` sets the triangle-grid spacing (about the size
    /// of the spheres that will touch it).
    pub fn new(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>, cell: f64) -> Result<Self, String> {
        Ok(Self {
            data: Arc::new(MeshData::new(vertices, triangles, cell)?),
            rotation: DQuat::IDENTITY,
            translation: DVec3::ZERO,
            one_sided: false,
        })
    }

    /// True when the tool-frame point `p` is behind triangle `t` of a one-sided mesh
    /// (always false for a two-sided one): a contact from there is rejected.
    #[inline]
    pub fn behind(&self, t: u32, p: DVec3) -> bool {
        if !self.one_sided {
            return false;
        }
        let [a, b, c] = self.data.triangle(t);
        (b - a).cross(c - a).dot(p - a) < 0.0
    }

    pub fn to_local(&self, x: DVec3) -> DVec3 {
        self.rotation.inverse() * (x - self.translation)
    }

    pub fn to_world(&self, x: DVec3) -> DVec3 {
        self.rotation * x + self.translation
    }

    /// Vertices in world coordinates (for output).
    pub fn world_vertices(&self) -> Vec<DVec3> {
        self.data.vertices.iter().map(|v| self.to_world(*v)).collect()
    }

    /// Closest point of the whole mesh to `x` (world), brute force over the nearby cells,
    /// widening until found. For set-up checks and diagnostics, not the step loop.
    pub fn closest_point(&self, x: DVec3) -> (DVec3, f64) {
        let p = self.to_local(x);
        let mut best = (DVec3::ZERO, f64::INFINITY);
        for t in 0..self.data.triangles.len() as u32 {
            let [a, b, c] = self.data.triangle(t);
            let (q, _) = closest_point_triangle(p, a, b, c);
            let d = (q - p).length();
            if d < best.1 {
                best = (q, d);
            }
        }
        (self.to_world(best.0), best.1)
    }

    /// Largest distance of a vertex from the world point `pivot`.
    pub fn extent_from(&self, pivot: DVec3) -> f64 {
        self.data.vertices.iter().map(|v| (self.to_world(*v) - pivot).length()).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bounding-sphere filter never drops a triangle within reach: over 200,000 random
    /// segment–triangle pairs, every pair it rejects has an exact distance above the
    /// reach, and it rejects most far pairs (so it is a filter, not a pass-through).
    #[test]
    fn the_segment_filter_keeps_every_triangle_within_reach() {
        let mut state = 0x2545f4914f6cdd1du64;
        let mut u = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut rejected, mut far) = (0, 0);
        for k in 0..200_000 {
            let mut v = |s: f64| DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * s;
            let tri = [v(0.05), v(0.05), v(0.05)];
            let mesh = MeshData::new(tri.to_vec(), vec![[0, 1, 2]], 0.01).unwrap();
            // segments from short to long, some through the triangle, some far away
            let (p, q) = (v(0.3), v(0.3) * if k % 3 == 0 { 0.1 } else { 1.0 });
            let reach = v(0.1).x.abs();
            let exact = crate::body::segment::closest_segment_triangle(p, q, tri[0], tri[1], tri[2]).distance;
            let keep = mesh.segment_may_reach(0, p, q, reach);
            if exact > reach {
                far += 1;
            }
            if !keep {
                rejected += 1;
                assert!(exact > reach, "dropped a triangle at {exact} m with reach {reach} m");
            }
        }
        assert!(rejected as f64 > 0.5 * far as f64, "{rejected} rejected of {far} far pairs");
    }

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        let (q, f) = closest_point_triangle(DVec3::new(0.2, 0.2, 1.0), a, b, c);
        assert!((q - DVec3::new(0.2, 0.2, 0.0)).length() < 1e-15);
        assert_eq!(f, Feature::Face);
        let (q, f) = closest_point_triangle(DVec3::new(0.5, -1.0, 0.3), a, b, c);
        assert_eq!((q, f), (DVec3::new(0.5, 0.0, 0.0), Feature::Edge(0, 1)));
        let (q, f) = closest_point_triangle(DVec3::new(-1.0, -1.0, 0.0), a, b, c);
        assert_eq!((q, f), (a, Feature::Vertex(0)));
        let (q, f) = closest_point_triangle(DVec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!((q - DVec3::new(0.5, 0.5, 0.0)).length() < 1e-15);
        assert_eq!(f, Feature::Edge(1, 2));
        let (_, f) = closest_point_triangle(DVec3::new(2.0, -0.5, 0.0), a, b, c);
        assert_eq!(f, Feature::Vertex(1));
    }

    #[test]
    fn shared_edge_merges_and_face_covers_its_edges() {
        // square of two triangles (0,1,2) and (0,2,3) sharing the diagonal 0–2
        let tris = vec![[0, 1, 2], [0, 2, 3]];
        let hit = |key, t| MeshHit { key, triangle: t, point: DVec3::ZERO, distance: 0.1 };
        let edge = FeatureKey::of(Feature::Edge(0, 2), 0, [0, 1, 2]);
        let edge_b = FeatureKey::of(Feature::Edge(0, 1), 1, [0, 2, 3]);
        assert_eq!(edge, edge_b, "the same edge from both triangles has one key");
        let mut hits = vec![hit(edge, 0), hit(edge_b, 1)];
        assert_eq!(suppress_duplicates(&mut hits, &tris), 1);
        // a face of triangle 1 covers the diagonal edge and vertex 0
        let mut hits = vec![
            hit(edge, 0),
            hit(FeatureKey::of(Feature::Face, 1, [0, 2, 3]), 1),
            hit(FeatureKey::of(Feature::Vertex(0), 0, [0, 1, 2]), 0),
        ];
        assert_eq!(suppress_duplicates(&mut hits, &tris), 1);
        assert!(hits[0].key.is_face());
    }
}
