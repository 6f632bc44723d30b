//! `type = "notched_blade"`: the blade of the Chapter 4 cutting calibration (studies.md
//! §3.3, §3.9). The thesis gives no dimensions (Igathinathane et al. 2010 built it in
//! SolidWorks), so it is parametric: a flat blade in the x–z plane, `thickness` along y,
//! whose straight bottom edge has a symmetric V-notch `notch_width` wide at the edge and
//! `notch_depth` deep, wider than the stalk so that the stalk sits in the V and both
//! flanks cut it. It moves straight down (−z) at `speed` onto a stalk lying along y.
//!
//! Defaults (chosen, flagged in docs/studies/ch4.md): 100 mm wide, 60 mm high, 2 mm thick,
//! notch 30 mm wide (> the 22.8 mm stalk) and 15 mm deep (a 90° V, 45° flanks).

use super::kinds::{BladeKeys, PoseKeys};
use super::Placed;
use crate::resolve::{Ctx, R};
use crate::scenario::ToolShapeDef;
use crate::schema::RawTool;
use glam::DVec3;
use tilth_geometry::TriMesh;

pub const DEFAULT_WIDTH: f64 = 0.10;
pub const DEFAULT_HEIGHT: f64 = 0.06;
pub const DEFAULT_THICKNESS: f64 = 0.002;
pub const DEFAULT_NOTCH_WIDTH: f64 = 0.03;
pub const DEFAULT_NOTCH_DEPTH: f64 = 0.015;

/// The blade's outline in its own x–z plane (origin: the middle of the straight bottom
/// edge), counter-clockwise seen from −y: bottom edge, V-notch, bottom edge, top.
fn outline(width: f64, height: f64, notch_width: f64, notch_depth: f64) -> [[f64; 2]; 8] {
    let (w, n) = (0.5 * width, 0.5 * notch_width);
    [[-w, 0.0], [-n, 0.0], [0.0, notch_depth], [n, 0.0], [w, 0.0], [w, height], [0.0, height], [-w, height]]
}

/// A closed mesh of the blade: the outline at y = ±thickness/2, its two faces fanned as
/// two convex halves (left: 0 1 2 6 7, right: 2 3 4 5 6), and the rim of side quads;
/// every triangle faces outward.
pub fn blade_mesh(width: f64, height: f64, thickness: f64, notch_width: f64, notch_depth: f64) -> TriMesh {
    let o = outline(width, height, notch_width, notch_depth);
    let h = 0.5 * thickness;
    let mut vertices: Vec<DVec3> = o.iter().map(|p| DVec3::new(p[0], -h, p[1])).collect();
    vertices.extend(o.iter().map(|p| DVec3::new(p[0], h, p[1])));
    let centre = DVec3::new(0.0, 0.0, 0.5 * height);
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut push = |t: [u32; 3], out: DVec3, v: &[DVec3]| {
        let n = (v[t[1] as usize] - v[t[0] as usize]).cross(v[t[2] as usize] - v[t[0] as usize]);
        triangles.push(if n.dot(out) >= 0.0 { t } else { [t[0], t[2], t[1]] });
    };
    let halves: [&[u32]; 2] = [&[0, 1, 2, 6, 7], &[4, 5, 6, 2, 3]];
    for (side, out) in [(0u32, -DVec3::Y), (8u32, DVec3::Y)] {
        for poly in halves {
            for k in 1..poly.len() - 1 {
                push([poly[0] + side, poly[k] + side, poly[k + 1] + side], out, &vertices);
            }
        }
    }
    for a in 0..8u32 {
        let b = (a + 1) % 8;
        let (pa, pb) = (vertices[a as usize], vertices[b as usize]);
        // outward in the x–z plane: away from the outline's inside (the edge normal
        // turned from the inside point for the notch flanks, which face down-outward)
        let edge = pb - pa;
        let mut out = DVec3::new(edge.z, 0.0, -edge.x);
        let mid = 0.5 * (pa + pb);
        let inside = if mid.z < 1e-12 || (a == 1 || a == 2) { mid + DVec3::Z * 1e-6 } else { centre };
        if out.dot(inside - mid) > 0.0 {
            out = -out;
        }
        push([a, b, b + 8], out, &vertices);
        push([a, b + 8, a + 8], out, &vertices);
    }
    TriMesh { vertices, triangles }
}

impl Ctx<'_> {
    pub(super) fn notched_blade(&self, t: &RawTool, b: &BladeKeys, p: &PoseKeys, i: usize) -> R<Placed> {
        let get = |v: &Option<toml::Spanned<crate::units::PositiveLength>>, d: f64| {
            v.as_ref().map_or(d, |q| q.get_ref().si)
        };
        let width = get(&b.width, DEFAULT_WIDTH);
        let height = get(&b.height, DEFAULT_HEIGHT);
        let thickness = get(&b.thickness, DEFAULT_THICKNESS);
        let notch_width = get(&b.notch_width, DEFAULT_NOTCH_WIDTH);
        let notch_depth = get(&b.notch_depth, DEFAULT_NOTCH_DEPTH);
        let key = |k: &str| format!("tool[{i}].{k}");
        if !(notch_width < width) {
            let span = b.notch_width.as_ref().or(b.width.as_ref()).map_or(t.kind.span(), |q| q.span());
            return Err(self.at(
                span,
                key("notch_width"),
                format!("the notch ({notch_width} m) must be narrower than the blade ({width} m)"),
            ));
        }
        if !(notch_depth < height) {
            let span = b.notch_depth.as_ref().or(b.height.as_ref()).map_or(t.kind.span(), |q| q.span());
            return Err(self.at(
                span,
                key("notch_depth"),
                format!("the notch ({notch_depth} m) must be shallower than the blade is high ({height} m)"),
            ));
        }
        let mesh = blade_mesh(width, height, thickness, notch_width, notch_depth);
        let shape = ToolShapeDef::NotchedBlade { width, height, thickness, notch_width, notch_depth };
        Ok(Placed::rigid(shape, mesh, Vec::new(), self.rigid_pose(t, p, i)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed and consistently outward: every edge used twice in opposite directions, and
    /// the enclosed volume (divergence theorem) equals the outline's area × thickness.
    #[test]
    fn the_blade_is_a_closed_outward_solid() {
        let (w, h, t, nw, nd) = (0.1, 0.06, 0.002, 0.03, 0.015);
        let m = blade_mesh(w, h, t, nw, nd);
        let mut edges = std::collections::HashMap::new();
        for tri in &m.triangles {
            for k in 0..3 {
                *edges.entry((tri[k], tri[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} unmatched");
        }
        let volume: f64 = m
            .triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = tri.map(|k| m.vertices[k as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        let area = w * h - 0.5 * nw * nd;
        assert!((volume - area * t).abs() < 1e-12, "volume {volume} vs {}", area * t);
    }
}
