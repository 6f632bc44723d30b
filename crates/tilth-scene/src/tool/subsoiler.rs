//! `type = "subsoiler"`: the Chapter 6 shank-and-share subsoiler (studies.md §5.3, with its
//! [A] interpretation): a straight vertical shank, `shank_chord` fore–aft (t_s = 101 mm),
//! `shank_width` laterally (w_s = 20 mm), `shank_height` tall (h_s = 520 mm), and a flat
//! share plate `share_length` long (L_b = 306 mm), `share_width` wide (w_b = 68 mm) and
//! `share_thickness` thick (20 mm, not given: square tip), inclined at `share_angle`
//! (α_b = 22.5°) to the horizontal, running forward and down from the shank's front lower
//! edge. Both are closed plates; the shank's front face stands on the share's top rear
//! corner so the two solids overlap and leave no slot between them.
//!
//! Tool frame: x forward (travel), y lateral, z up, origin at the share tip's lowest point,
//! the lowest point of the tool. `depth` (350 mm) is measured from `soil_surface` down to
//! it, `start` is its x–y position at the start.

use super::kinds::SubsoilerKeys;
use super::Placed;
use crate::resolve::{Ctx, R};
use crate::scenario::{ToolShapeDef, WallDef, WallShapeDef};
use crate::schema::RawTool;
use glam::{DQuat, DVec3};
use tilth_geometry::TriMesh;

pub const DEFAULT_SHARE_LENGTH: f64 = 0.306;
pub const DEFAULT_SHARE_ANGLE_DEG: f64 = 22.5;
pub const DEFAULT_SHARE_WIDTH: f64 = 0.068;
pub const DEFAULT_SHARE_THICKNESS: f64 = 0.020;
pub const DEFAULT_SHANK_CHORD: f64 = 0.101;
pub const DEFAULT_SHANK_HEIGHT: f64 = 0.520;
pub const DEFAULT_SHANK_WIDTH: f64 = 0.020;

/// The subsoiler's dimensions [m, rad].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubsoilerGeometry {
    pub share_length: f64,
    pub share_angle: f64,
    pub share_width: f64,
    pub share_thickness: f64,
    pub shank_chord: f64,
    pub shank_height: f64,
    pub shank_width: f64,
}

impl Default for SubsoilerGeometry {
    fn default() -> Self {
        Self {
            share_length: DEFAULT_SHARE_LENGTH,
            share_angle: DEFAULT_SHARE_ANGLE_DEG.to_radians(),
            share_width: DEFAULT_SHARE_WIDTH,
            share_thickness: DEFAULT_SHARE_THICKNESS,
            shank_chord: DEFAULT_SHANK_CHORD,
            shank_height: DEFAULT_SHANK_HEIGHT,
            shank_width: DEFAULT_SHANK_WIDTH,
        }
    }
}

impl SubsoilerGeometry {
    /// The share plate's rear-upward direction and its upper-face normal in the x–z plane.
    fn share_axes(&self) -> (DVec3, DVec3) {
        let (s, c) = self.share_angle.sin_cos();
        (DVec3::new(-c, 0.0, s), DVec3::new(s, 0.0, c))
    }

    /// Shank front face x and bottom z in the tool frame: the share's top rear corner's x,
    /// the share's lower rear edge's z.
    pub fn shank_front_bottom(&self) -> (f64, f64) {
        let (d, n) = self.share_axes();
        let corner = d * self.share_length + n * self.share_thickness;
        (corner.x, (d * self.share_length).z)
    }

    /// The closed share plate and shank box, merged.
    pub fn mesh(&self) -> TriMesh {
        let (d, n) = self.share_axes();
        let centre = d * (0.5 * self.share_length) + n * (0.5 * self.share_thickness);
        // plate(u = along the share, v = lateral): its thickness is along u × v = −n·… ; the
        // box is symmetric, so the sign does not matter
        let mut mesh = tilth_geometry::plate(
            centre,
            d,
            DVec3::Y,
            self.share_length,
            self.share_width,
            self.share_thickness,
        )
        .expect("positive sizes");
        let (front, bottom) = self.shank_front_bottom();
        let shank_centre = DVec3::new(front - 0.5 * self.shank_chord, 0.0, bottom + 0.5 * self.shank_height);
        let shank = tilth_geometry::plate(
            shank_centre,
            DVec3::X,
            DVec3::Z,
            self.shank_chord,
            self.shank_height,
            self.shank_width,
        )
        .expect("positive sizes");
        mesh.merge(&shank);
        mesh
    }
}

/// The floor of the box wall under (x, y), if one is: a subsoiler must not reach it.
fn floor_under(walls: &[WallDef], x: f64, y: f64) -> Option<(f64, &str)> {
    walls.iter().find_map(|w| match &w.shape {
        WallShapeDef::Box { min, max, .. } if x >= min[0] && x <= max[0] && y >= min[1] && y <= max[1] => {
            Some((min[2], w.name.as_str()))
        }
        _ => None,
    })
}

impl Ctx<'_> {
    pub(super) fn subsoiler(&self, t: &RawTool, k: &SubsoilerKeys, i: usize, walls: &[WallDef]) -> R<Placed> {
        let key = |f: &str| format!("tool[{i}].{f}");
        let len = |q: &Option<toml::Spanned<crate::units::PositiveLength>>, d: f64| {
            q.as_ref().map_or(d, |q| q.get_ref().si)
        };
        let defaults = SubsoilerGeometry::default();
        let angle = k.share_angle.as_ref().map_or(defaults.share_angle, |a| a.get_ref().si);
        if !(angle > 0.0 && angle < std::f64::consts::FRAC_PI_2) {
            let span = k.share_angle.as_ref().expect("given").span();
            return Err(self.at(span, key("share_angle"), "the share angle must lie between 0° and 90°"));
        }
        let g = SubsoilerGeometry {
            share_length: len(&k.share_length, defaults.share_length),
            share_angle: angle,
            share_width: len(&k.share_width, defaults.share_width),
            share_thickness: len(&k.share_thickness, defaults.share_thickness),
            shank_chord: len(&k.shank_chord, defaults.shank_chord),
            shank_height: len(&k.shank_height, defaults.shank_height),
            shank_width: len(&k.shank_width, defaults.shank_width),
        };
        let need = |f: &str, example: &str| {
            self.near(
                t.kind.span(),
                format!("tool[{i}]"),
                format!("a tool of type \"subsoiler\" needs '{f}', such as {f} = {example}"),
            )
        };
        let depth_q = k.depth.as_ref().ok_or_else(|| need("depth", "\"350 mm\" (to its lowest point)"))?;
        let surface = k.soil_surface.as_ref().ok_or_else(|| need("soil_surface", "\"450 mm\""))?.get_ref().si;
        let start = k.start.as_ref().ok_or_else(|| need("start", "[\"0.1 m\", \"0.3 m\"]"))?.get_ref().si;
        let depth = depth_q.get_ref().si;
        if !(depth > 0.0) {
            return Err(self.at(
                depth_q.span(),
                key("depth"),
                "the working depth must be positive: it is measured down from soil_surface to the share tip",
            ));
        }
        if let Some((floor, wall)) = floor_under(walls, start[0], start[1]) {
            if surface - depth <= floor {
                return Err(self.at(
                    depth_q.span(),
                    key("depth"),
                    format!(
                        "the subsoiler is deeper than the bin: its tip would be at z = {:.4} m, at or below the \
                         floor of wall '{wall}' (z = {floor:.4} m); the soil is {:.4} m deep there",
                        surface - depth,
                        surface - floor
                    ),
                ));
            }
        }
        let (_, bottom) = g.shank_front_bottom();
        if bottom + g.shank_height <= depth {
            let span = k.shank_height.as_ref().map_or(depth_q.span(), |q| q.span());
            return Err(self.at(
                span,
                key("shank_height"),
                format!(
                    "the shank top ({:.3} m above the tip) would be below the soil surface at depth {depth} m",
                    bottom + g.shank_height
                ),
            ));
        }
        let mesh = g.mesh();
        let shape = ToolShapeDef::Subsoiler {
            share_length: g.share_length,
            share_angle: g.share_angle,
            share_width: g.share_width,
            share_thickness: g.share_thickness,
            shank_chord: g.shank_chord,
            shank_height: g.shank_height,
            shank_width: g.shank_width,
            depth,
            soil_surface: surface,
        };
        let position = DVec3::new(start[0], start[1], surface - depth);
        Ok(Placed::rigid(shape, mesh, Vec::new(), (DQuat::IDENTITY, position, None)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default (Table 5.3) geometry: the tip is the lowest point (z = 0, the origin);
    /// the share rises L_b·sin α_b = 117.1 mm over L_b·cos α_b = 282.7 mm; the shank stands
    /// 520 mm from there, 101 mm fore–aft and 20 mm wide; the share is 68 mm wide.
    #[test]
    fn the_default_subsoiler_has_the_table_dimensions() {
        let g = SubsoilerGeometry::default();
        let m = g.mesh();
        let (lo, hi) = m.aabb();
        assert!(lo.z.abs() < 1e-12, "lowest point {lo}");
        let rise = 0.306 * 22.5f64.to_radians().sin();
        assert!((rise - 0.11710).abs() < 1e-4);
        assert!((hi.z - (rise + 0.520)).abs() < 1e-12, "top {}", hi.z);
        assert!((hi.y - 0.034).abs() < 1e-12 && (lo.y + 0.034).abs() < 1e-12, "share width");
        // the tip's front-bottom corner is at the origin; the front-most point is the tip's
        // upper edge, thickness·sin α ahead
        assert!((hi.x - 0.020 * 22.5f64.to_radians().sin()).abs() < 1e-12, "front {}", hi.x);
        let (front, bottom) = g.shank_front_bottom();
        assert!((bottom - rise).abs() < 1e-12);
        let run = 0.306 * 22.5f64.to_radians().cos();
        assert!((front - (-run + 0.020 * 22.5f64.to_radians().sin())).abs() < 1e-12);
        assert!((lo.x - (front - 0.101)).abs() < 1e-12, "rear {}", lo.x);
        // the shank box alone: 101 × 20 × 520 mm
        let shank: Vec<DVec3> = m.vertices[8..].to_vec();
        let w = shank.iter().map(|v| v.y).fold(f64::MIN, f64::max)
            - shank.iter().map(|v| v.y).fold(f64::MAX, f64::min);
        assert!((w - 0.020).abs() < 1e-12);
        assert!(
            (m.volume() - (0.306 * 0.068 * 0.020 + 0.101 * 0.020 * 0.520)).abs() < 1e-9,
            "{}",
            m.volume()
        );
    }
}
