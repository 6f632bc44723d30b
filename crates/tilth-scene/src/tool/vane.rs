//! `type = "vane"`: the vane of the Chapter 6 vane shear test (studies.md §5.4): `blades`
//! flat blades (default 4 at 90°), each `blade_width` radially from the axis (10 mm),
//! `blade_height` tall (29 mm) and `blade_thickness` thick (1.5 mm), with no shaft (the
//! thesis "simplified as four vanes"). The tool frame's origin is on the axis at the level
//! of the blades' top edges, the axis is +z, and the blades hang below the origin, so
//! `position` is where the top edges' centre goes and the axis passes through it.

use super::kinds::{PoseKeys, VaneKeys};
use super::Placed;
use crate::resolve::{Ctx, R};
use crate::scenario::ToolShapeDef;
use crate::schema::RawTool;
use glam::DVec3;
use tilth_geometry::TriMesh;

pub const DEFAULT_BLADES: u32 = 4;
pub const DEFAULT_WIDTH: f64 = 0.010;
pub const DEFAULT_HEIGHT: f64 = 0.029;
pub const DEFAULT_THICKNESS: f64 = 0.0015;

/// The vane mesh: blade k a closed plate (12 triangles) along the radial direction at
/// angle 2πk/n, from the axis out to `width`, from z = −`height` to 0, centred on its
/// radial line in thickness. Blades meet (and overlap by half a thickness) at the axis.
pub fn vane_mesh(blades: u32, width: f64, height: f64, thickness: f64) -> TriMesh {
    let mut mesh = TriMesh { vertices: Vec::new(), triangles: Vec::new() };
    for k in 0..blades {
        let a = std::f64::consts::TAU * k as f64 / blades as f64;
        let radial = DVec3::new(a.cos(), a.sin(), 0.0);
        let centre = radial * (0.5 * width) - DVec3::Z * (0.5 * height);
        let blade = tilth_geometry::plate(centre, radial, DVec3::Z, width, height, thickness)
            .expect("positive sizes and perpendicular axes");
        mesh.merge(&blade);
    }
    mesh
}

impl Ctx<'_> {
    pub(super) fn vane(&self, t: &RawTool, v: &VaneKeys, p: &PoseKeys, i: usize) -> R<Placed> {
        let get = |q: &Option<toml::Spanned<crate::units::PositiveLength>>, d: f64| {
            q.as_ref().map_or(d, |q| q.get_ref().si)
        };
        let blades = v.blades.as_ref().map_or(DEFAULT_BLADES, |b| *b.get_ref());
        if !(2..=16).contains(&blades) {
            let span = v.blades.as_ref().expect("given").span();
            return Err(self.at(
                span,
                format!("tool[{i}].blades"),
                format!("a vane has 2 to 16 blades, got {blades}"),
            ));
        }
        let width = get(&v.blade_width, DEFAULT_WIDTH);
        let height = get(&v.blade_height, DEFAULT_HEIGHT);
        let thickness = get(&v.blade_thickness, DEFAULT_THICKNESS);
        if !(thickness < width) {
            let span =
                v.blade_thickness.as_ref().or(v.blade_width.as_ref()).map_or(t.kind.span(), |q| q.span());
            return Err(self.at(
                span,
                format!("tool[{i}].blade_thickness"),
                format!("a blade ({thickness} m thick) must be thinner than it is wide ({width} m)"),
            ));
        }
        let mesh = vane_mesh(blades, width, height, thickness);
        let target_torque = v.target_torque.as_ref().map(|q| q.get_ref().si);
        let shape = ToolShapeDef::Vane {
            blades,
            blade_width: width,
            blade_height: height,
            blade_thickness: thickness,
            target_torque,
        };
        let (rotation, position, axis) = self.rigid_pose(t, p, i)?;
        // the vane turns about its own axis unless told otherwise
        let axis = axis.or(Some(rotation * DVec3::Z));
        Ok(Placed::rigid(shape, mesh, Vec::new(), (rotation, position, axis)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four 10 × 29 × 1.5 mm blades at 90°: the mesh spans ±10 mm in x and y and 29 mm
    /// below the origin; each blade is closed (volume 10 × 29 × 1.5 mm³) and its mid-plane
    /// holds the axis; the blade k's radial end sits at 10 mm along angle 90°·k.
    #[test]
    fn four_blades_at_ninety_degrees_with_the_real_dimensions() {
        let m = vane_mesh(4, 0.010, 0.029, 0.0015);
        assert_eq!(m.triangles.len(), 48);
        let (lo, hi) = m.aabb();
        assert!((hi.x - 0.010).abs() < 1e-12 && (lo.x + 0.010).abs() < 1e-12, "{lo} {hi}");
        assert!((hi.y - 0.010).abs() < 1e-12 && (lo.y + 0.010).abs() < 1e-12);
        assert!(hi.z.abs() < 1e-12 && (lo.z + 0.029).abs() < 1e-12);
        // each blade's 8 vertices: volume by the divergence theorem over its 12 triangles
        for k in 0..4 {
            let tris = &m.triangles[12 * k..12 * (k + 1)];
            let vol: f64 = tris
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| m.vertices[i as usize]);
                    a.dot(b.cross(c)) / 6.0
                })
                .sum();
            assert!((vol - 0.010 * 0.029 * 0.0015).abs() < 1e-15, "blade {k}: {vol}");
            let far = m.vertices[8 * k..8 * (k + 1)]
                .iter()
                .map(|v| DVec3::new(v.x, v.y, 0.0))
                .max_by(|a, b| a.length().partial_cmp(&b.length()).unwrap())
                .unwrap();
            let a = std::f64::consts::FRAC_PI_2 * k as f64;
            let along = far.dot(DVec3::new(a.cos(), a.sin(), 0.0));
            assert!((along - 0.010).abs() < 1e-12, "blade {k} reaches {along}");
        }
    }
}
