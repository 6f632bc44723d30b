//! Measurements on a mesh, for discs in their own frame (axis +z, concave face toward +z):
//! rim radius, concave-face depth, wall thickness by ray casting, notches.

use std::collections::HashSet;

use glam::{DVec2, DVec3};

use crate::mesh::TriMesh;

/// Largest distance of a vertex from the z axis.
pub fn rim_radius(mesh: &TriMesh) -> f64 {
    mesh.vertices.iter().map(|v| v.truncate().length()).fold(0.0, f64::max)
}

/// Triangles of the concave face: those whose normal has z component above 0.5.
pub fn concave_face_triangles(mesh: &TriMesh) -> Vec<usize> {
    (0..mesh.triangles.len()).filter(|&i| mesh.normal(i).z > 0.5).collect()
}

/// z range (max − min) of the concave face's vertices: the disc's depth (concavity).
pub fn concave_face_depth(mesh: &TriMesh) -> f64 {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for i in concave_face_triangles(mesh) {
        for p in mesh.triangle(i) {
            lo = lo.min(p.z);
            hi = hi.max(p.z);
        }
    }
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

/// Distances along the ray `origin + s·dir` (s ≥ 0, `dir` normalised here) at which it
/// crosses the mesh's triangles, sorted, with hits on shared edges counted once.
pub fn ray_hits(mesh: &TriMesh, origin: DVec3, dir: DVec3) -> Vec<f64> {
    let d = dir.normalize_or_zero();
    if d == DVec3::ZERO {
        return Vec::new();
    }
    let scale = mesh.diagonal().max(f64::MIN_POSITIVE);
    let mut hits = Vec::new();
    for i in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangle(i);
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() <= 1e-14 * e1.length() * e2.length() {
            continue; // parallel to the triangle
        }
        let inv = 1.0 / det;
        let s = origin - a;
        let u = s.dot(p) * inv;
        let q = s.cross(e1);
        let v = d.dot(q) * inv;
        let eps = 1e-12;
        if u < -eps || v < -eps || u + v > 1.0 + eps {
            continue;
        }
        let t = e2.dot(q) * inv;
        if t >= 0.0 {
            hits.push(t);
        }
    }
    hits.sort_by(f64::total_cmp);
    hits.dedup_by(|x, y| (*x - *y).abs() <= 1e-12 * scale);
    hits
}

/// Wall thickness along a line: the distance between the first two crossings of the ray
/// `origin + s·dir`. Start the ray just outside the wall (e.g. 1 mm before the face) and point
/// it along the inward normal. `None` if the ray crosses fewer than two faces.
pub fn thickness_along(mesh: &TriMesh, origin: DVec3, dir: DVec3) -> Option<f64> {
    let h = ray_hits(mesh, origin, dir);
    (h.len() >= 2).then(|| h[1] - h[0])
}

/// One notch as measured on a mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotchMeasure {
    /// Angle (rad, from +x, in (−π, π]) of the deepest point.
    pub angle: f64,
    /// Distance between the two rim corners.
    pub chord: f64,
    /// Rim radius minus the smallest radius in the notch.
    pub depth_from_rim: f64,
    /// Largest distance of the notch outline from its chord.
    pub depth_from_chord: f64,
}

/// Finds the notches of a disc's rim. The outline is taken from the vertices of the axial
/// edge band (triangles whose normal has |z| < 1e-3), projected on the xy plane; points within
/// `rim_tolerance` of the rim radius are on the rim, and each run of points inside it between
/// two rim points is a notch. Returns the notches in increasing angle.
pub fn measure_notches(mesh: &TriMesh, rim_tolerance: f64) -> Vec<NotchMeasure> {
    let mut seen = HashSet::new();
    let mut pts: Vec<DVec2> = Vec::new();
    for i in 0..mesh.triangles.len() {
        if mesh.normal(i).z.abs() >= 1e-3 {
            continue;
        }
        for &v in &mesh.triangles[i] {
            let p = mesh.vertices[v as usize].truncate();
            let key = ((p.x * 1e9).round() as i64, (p.y * 1e9).round() as i64);
            if seen.insert(key) {
                pts.push(p);
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }
    pts.sort_by(|a, b| a.y.atan2(a.x).total_cmp(&b.y.atan2(b.x)));
    let r_max = pts.iter().map(|p| p.length()).fold(0.0, f64::max);
    let on_rim: Vec<bool> = pts.iter().map(|p| p.length() >= r_max - rim_tolerance).collect();
    let Some(start) = on_rim.iter().position(|&b| b) else {
        return Vec::new();
    };
    let n = pts.len();
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        let i = (start + k) % n;
        let next = (i + 1) % n;
        if on_rim[i] && !on_rim[next] {
            // A notch starts after rim point i.
            let a = pts[i];
            let mut run = Vec::new();
            let mut j = next;
            let mut steps = 0;
            while !on_rim[j] && steps < n {
                run.push(pts[j]);
                j = (j + 1) % n;
                steps += 1;
            }
            let b = pts[j];
            let chord = (b - a).length();
            let ab = (b - a).normalize_or_zero();
            let mut deepest = run[0];
            for &p in &run {
                if p.length() < deepest.length() {
                    deepest = p;
                }
            }
            let depth_from_chord = run.iter().map(|&p| (p - a).perp_dot(ab).abs()).fold(0.0, f64::max);
            out.push(NotchMeasure {
                angle: deepest.y.atan2(deepest.x),
                chord,
                depth_from_rim: r_max - deepest.length(),
                depth_from_chord,
            });
            k += steps + 1;
        } else {
            k += 1;
        }
    }
    out.sort_by(|x, y| x.angle.total_cmp(&y.angle));
    out
}
