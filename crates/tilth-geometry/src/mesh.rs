//! The triangle mesh: an indexed triangle list in SI metres.

use std::collections::HashMap;

use glam::{DQuat, DVec3};

/// An indexed triangle mesh. Coordinates are in metres. A triangle's corners are listed
/// counter-clockwise seen from the side its normal points to (right-hand rule), so for a
/// closed, outward-oriented shell every normal points out of the solid and
/// [`TriMesh::volume`] is positive.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// One use of an edge by a triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EdgeUse {
    /// The triangle's index.
    pub triangle: u32,
    /// `true` when the triangle runs from `Edge::vertices[0]` to `Edge::vertices[1]`
    /// (the lower vertex index to the higher one).
    pub forward: bool,
}

/// A unique (undirected) edge and the triangles that use it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Edge {
    /// The two vertex indices, lower first.
    pub vertices: [u32; 2],
    /// The triangles using the edge, in ascending triangle order.
    pub uses: Vec<EdgeUse>,
}

impl Edge {
    /// Used by exactly one triangle: an open boundary.
    pub fn is_boundary(&self) -> bool {
        self.uses.len() == 1
    }
    /// Used by more than two triangles.
    pub fn is_non_manifold(&self) -> bool {
        self.uses.len() > 2
    }
    /// Two triangles that traverse the edge in the same direction: their orientations disagree.
    pub fn is_inconsistent(&self) -> bool {
        self.uses.len() == 2 && self.uses[0].forward == self.uses[1].forward
    }
}

impl TriMesh {
    pub fn new(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Self {
        TriMesh { vertices, triangles }
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The three corners of triangle `i`. Panics if `i` or its indices are out of range
    /// (use [`crate::validate()`] on untrusted meshes first).
    pub fn triangle(&self, i: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[i];
        [self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]]
    }

    /// Twice the area times the unit normal: (b − a) × (c − a).
    pub fn area_vector(&self, i: usize) -> DVec3 {
        let [a, b, c] = self.triangle(i);
        (b - a).cross(c - a)
    }

    /// Unit normal of triangle `i` by the right-hand rule; zero for a degenerate triangle.
    pub fn normal(&self, i: usize) -> DVec3 {
        self.area_vector(i).normalize_or_zero()
    }

    /// Area of triangle `i` in m².
    pub fn area(&self, i: usize) -> f64 {
        0.5 * self.area_vector(i).length()
    }

    /// Centroid of triangle `i`.
    pub fn centroid(&self, i: usize) -> DVec3 {
        let [a, b, c] = self.triangle(i);
        (a + b + c) / 3.0
    }

    /// Axis-aligned bounding box (min, max) of the vertices. An empty mesh gives (0, 0).
    pub fn aabb(&self) -> (DVec3, DVec3) {
        if self.vertices.is_empty() {
            return (DVec3::ZERO, DVec3::ZERO);
        }
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        (lo, hi)
    }

    /// Length of the bounding-box diagonal (the mesh's length scale).
    pub fn diagonal(&self) -> f64 {
        let (lo, hi) = self.aabb();
        (hi - lo).length()
    }

    /// A copy rotated by `rotation` (about the origin) and then moved by `translation`:
    /// `v' = rotation · v + translation`.
    pub fn transformed(&self, rotation: DQuat, translation: DVec3) -> TriMesh {
        TriMesh {
            vertices: self.vertices.iter().map(|v| rotation * *v + translation).collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// Multiplies every coordinate by `factor` (e.g. 1e-3 for a mesh drawn in mm).
    pub fn scale(&mut self, factor: f64) {
        for v in &mut self.vertices {
            *v *= factor;
        }
    }

    /// Appends `other`'s vertices and triangles (indices shifted). Shared positions are not
    /// merged: call [`TriMesh::weld`] afterwards if the parts touch.
    pub fn merge(&mut self, other: &TriMesh) {
        let offset = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + offset, t[1] + offset, t[2] + offset]));
    }

    /// Reverses the orientation of every triangle.
    pub fn flip(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
    }

    /// Merges vertices closer than `tolerance` (metres) and returns how many vertices were
    /// removed. Vertices are visited in index order; each joins the first earlier kept vertex
    /// within the tolerance, so the result is deterministic. Triangles are re-indexed, never
    /// removed (a triangle that collapses shows up as degenerate in [`crate::validate()`]).
    /// Vertices no triangle uses are kept. A zero or negative tolerance merges only exact
    /// duplicates. Non-finite vertices are never merged.
    pub fn weld(&mut self, tolerance: f64) -> usize {
        let n = self.vertices.len();
        if n == 0 {
            return 0;
        }
        let tol = if tolerance.is_finite() && tolerance > 0.0 { tolerance } else { 0.0 };
        let cell = if tol > 0.0 { tol } else { 1.0 };
        let key = |p: DVec3| -> Option<(i64, i64, i64)> {
            if !p.is_finite() {
                return None;
            }
            let q = p / cell;
            // Saturating float→int casts keep absurd coordinates harmless.
            Some((q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64))
        };
        let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
        let mut remap = vec![0u32; n];
        let mut kept: Vec<DVec3> = Vec::with_capacity(n);
        let tol2 = tol * tol;
        for (i, &p) in self.vertices.iter().enumerate() {
            let Some(k) = key(p) else {
                remap[i] = kept.len() as u32;
                kept.push(p);
                continue;
            };
            let mut found = None;
            'search: for dx in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dz in -1i64..=1 {
                        let c = (k.0.saturating_add(dx), k.1.saturating_add(dy), k.2.saturating_add(dz));
                        if let Some(list) = grid.get(&c) {
                            for &j in list {
                                let d2 = (kept[j as usize] - p).length_squared();
                                if d2 <= tol2 {
                                    found = Some(j);
                                    break 'search;
                                }
                            }
                        }
                    }
                }
            }
            match found {
                Some(j) => remap[i] = j,
                None => {
                    let j = kept.len() as u32;
                    kept.push(p);
                    grid.entry(k).or_default().push(j);
                    remap[i] = j;
                }
            }
        }
        self.replace_vertices(kept, &remap)
    }

    /// Installs `kept` as the vertex list, renumbering the triangles through `remap` (old
    /// index → new); returns how many vertices went.
    fn replace_vertices(&mut self, kept: Vec<DVec3>, remap: &[u32]) -> usize {
        let removed = self.vertices.len() - kept.len();
        self.vertices = kept;
        for t in &mut self.triangles {
            for v in t.iter_mut() {
                if let Some(&r) = remap.get(*v as usize) {
                    *v = r;
                }
            }
        }
        removed
    }

    /// Removes vertices that no triangle uses; returns how many were removed.
    pub fn remove_unused_vertices(&mut self) -> usize {
        let n = self.vertices.len();
        let mut used = vec![false; n];
        for t in &self.triangles {
            for &v in t {
                if let Some(u) = used.get_mut(v as usize) {
                    *u = true;
                }
            }
        }
        let mut remap = vec![u32::MAX; n];
        let mut kept = Vec::with_capacity(n);
        for i in 0..n {
            if used[i] {
                remap[i] = kept.len() as u32;
                kept.push(self.vertices[i]);
            }
        }
        self.replace_vertices(kept, &remap)
    }

    /// Unique edges, sorted by their vertex pair, each with the triangles using it.
    pub fn edges(&self) -> Vec<Edge> {
        let mut map: HashMap<[u32; 2], Vec<EdgeUse>> = HashMap::with_capacity(self.triangles.len() * 3 / 2);
        for (ti, t) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a == b {
                    continue;
                }
                let key = if a < b { [a, b] } else { [b, a] };
                map.entry(key).or_default().push(EdgeUse { triangle: ti as u32, forward: a < b });
            }
        }
        let mut edges: Vec<Edge> = map.into_iter().map(|(vertices, uses)| Edge { vertices, uses }).collect();
        edges.sort_unstable_by_key(|e| e.vertices);
        edges
    }

    /// Total surface area in m².
    pub fn surface_area(&self) -> f64 {
        (0..self.triangles.len()).map(|i| self.area(i)).sum()
    }

    /// Signed enclosed volume in m³ (divergence theorem). Positive for a closed shell whose
    /// normals point outward; meaningless for an open surface.
    pub fn volume(&self) -> f64 {
        // Sum relative to the bounding-box centre to limit cancellation far from the origin.
        let (lo, hi) = self.aabb();
        let o = 0.5 * (lo + hi);
        let mut v = 0.0;
        for t in &self.triangles {
            let a = self.vertices[t[0] as usize] - o;
            let b = self.vertices[t[1] as usize] - o;
            let c = self.vertices[t[2] as usize] - o;
            v += a.dot(b.cross(c));
        }
        v / 6.0
    }

    /// Makes the orientation consistent across every manifold edge: in each connected piece
    /// (connected through edges used by exactly two triangles) the triangles that disagree with
    /// the majority are flipped; a closed piece with negative volume is then turned inside out
    /// so that its normals point outward. Returns the number of triangles whose orientation
    /// changed. A non-orientable piece (a Möbius-like strip) is made as consistent as a
    /// spanning tree allows.
    pub fn orient_consistently(&mut self) -> usize {
        let before = self.triangles.clone();
        let comps = crate::validate::orientation_components(self);
        for comp in &comps {
            // parity true = disagrees with the piece's seed triangle; flip the minority.
            let n_true = comp.members.iter().filter(|m| m.1).count();
            let flip = n_true * 2 <= comp.members.len();
            for &(t, parity) in &comp.members {
                if parity == flip {
                    self.triangles[t as usize].swap(1, 2);
                }
            }
        }
        let mut open_tri = vec![false; self.triangles.len()];
        for e in self.edges() {
            if e.uses.len() != 2 {
                for u in &e.uses {
                    open_tri[u.triangle as usize] = true;
                }
            }
        }
        for comp in &comps {
            if comp.contradictory || comp.members.iter().any(|m| open_tri[m.0 as usize]) {
                continue;
            }
            let v: f64 = comp
                .members
                .iter()
                .map(|&(t, _)| {
                    let [a, b, c] = self.triangle(t as usize);
                    a.dot(b.cross(c))
                })
                .sum();
            if v < 0.0 {
                for &(t, _) in &comp.members {
                    self.triangles[t as usize].swap(1, 2);
                }
            }
        }
        self.triangles.iter().zip(&before).filter(|(a, b)| a != b).count()
    }
}
