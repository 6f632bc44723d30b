//! Concave and notched discs (tilth-geometry): geometry from the `[[tool]]` keys, and the
//! placement by tilt α, disc angle β and working depth (studies.md §1.5).

use super::kinds::{type_name, DiscKeys, NotchKeys};
use super::{Placed, DEFAULT_RINGS, DEFAULT_SEGMENTS};
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;
use glam::DVec3;
use std::ops::Range;
use tilth_geometry::pose::{disc_centre_z, disc_orientation};
use tilth_geometry::{ConcaveDisc, NotchDepthFrom, NotchProfile, NotchedDisc, TriMesh};

fn span<T>(v: &Option<toml::Spanned<T>>) -> Option<Range<usize>> {
    v.as_ref().map(|s| s.span())
}

impl Ctx<'_> {
    /// A concave disc, or with `notch` a notched one, with its mesh and start pose.
    pub(super) fn disc(&self, t: &RawTool, dk: &DiscKeys, notch: Option<&NotchKeys>, i: usize) -> R<Placed> {
        let (mesh, shape, r) = self.disc_mesh(t, dk, notch, i)?;
        self.place_disc(t, dk, i, mesh, shape, r)
    }

    /// The disc's mesh and resolved shape, and its rim radius.
    fn disc_mesh(
        &self,
        t: &RawTool,
        dk: &DiscKeys,
        notch: Option<&NotchKeys>,
        i: usize,
    ) -> R<(TriMesh, ToolShapeDef, f64)> {
        let key = |k: &str| format!("tool[{i}].{k}");
        let mut base = ConcaveDisc::thesis_508();
        if let Some(v) = &dk.diameter {
            base.diameter = v.get_ref().si;
        }
        if let Some(v) = &dk.sphere_radius {
            base.sphere_radius = v.get_ref().si;
        }
        if let Some(v) = &dk.thickness {
            base.thickness = v.get_ref().si;
        }
        if let Some(v) = &dk.flat_centre_diameter {
            base.flat_centre_diameter = v.get_ref().si;
        }
        if let (Some(c), Some(rs)) = (&dk.concavity, &dk.sphere_radius) {
            return Err(self.at(
                c.span(),
                key("concavity"),
                format!(
                    "give either sphere_radius (line {}) or concavity, not both: concavity solves the sphere \
                     radius",
                    self.line(&rs.span())
                ),
            ));
        }
        base.concavity = dk.concavity.as_ref().map(|c| c.get_ref().si);
        let count = |v: &Option<toml::Spanned<u32>>,
                     k: &str,
                     what: &str,
                     range: std::ops::RangeInclusive<u32>,
                     default| match v {
            Some(s) if !range.contains(s.get_ref()) => Err(self.at(
                s.span(),
                key(k),
                format!("{k} ({what}) must lie in {} ..= {}", range.start(), range.end()),
            )),
            Some(s) => Ok(*s.get_ref()),
            None => Ok(default),
        };
        let segments = count(&dk.segments, "segments", "around the rim", 8..=65536, DEFAULT_SEGMENTS)?;
        let rings = count(&dk.rings, "rings", "radial divisions", 1..=4096, DEFAULT_RINGS)?;
        base.segments_around = segments as usize;
        base.rings = rings as usize;
        // the key a geometry message is about, most specific first
        let geometry_keys: Vec<(&str, Option<Range<usize>>)> = vec![
            ("concavity", span(&dk.concavity)),
            ("sphere_radius", span(&dk.sphere_radius)),
            ("flat_centre_diameter", span(&dk.flat_centre_diameter)),
            ("thickness", span(&dk.thickness)),
            ("notch_bottom_width", notch.and_then(|n| span(&n.notch_bottom_width))),
            ("bottom_width", notch.and_then(|n| span(&n.notch_bottom_width))),
            ("notch_chord", notch.and_then(|n| span(&n.notch_chord))),
            ("notch_depth", notch.and_then(|n| span(&n.notch_depth))),
            ("notches", notch.and_then(|n| span(&n.notches))),
            ("notch", notch.and_then(|n| span(&n.notch_depth))),
            ("diameter", span(&dk.diameter)),
        ];
        let geometry_error = |e: tilth_geometry::GeometryError| {
            let msg = e.to_string();
            for (k, sp) in &geometry_keys {
                if let Some(sp) = sp {
                    if msg.contains(k) {
                        let k = if *k == "bottom_width" { "notch_bottom_width" } else { k };
                        let k = if k == "notch" { "notch_depth" } else { k };
                        return self.at(sp.clone(), key(k), msg);
                    }
                }
            }
            self.near(t.kind.span(), format!("tool[{i}]"), msg)
        };
        let profile = base.profile().map_err(geometry_error)?;
        let geometry = DiscGeometryDef {
            diameter: base.diameter,
            sphere_radius: profile.sphere_radius,
            thickness: profile.thickness,
            flat_centre_diameter: base.flat_centre_diameter,
            concavity: base.concavity,
            depth_of_dish: profile.depth,
            segments: base.segments_around,
            rings: base.rings,
        };
        let (mesh, shape) = match notch {
            Some(n) => self.notched(base, geometry, n, i, &geometry_error)?,
            None => (base.mesh().map_err(geometry_error)?, ToolShapeDef::ConcaveDisc(geometry)),
        };
        Ok((mesh, shape, profile.rim_radius))
    }

    /// The notches cut into `base`.
    fn notched(
        &self,
        base: ConcaveDisc,
        geometry: DiscGeometryDef,
        n: &NotchKeys,
        i: usize,
        geometry_error: &dyn Fn(tilth_geometry::GeometryError) -> crate::SceneError,
    ) -> R<(TriMesh, ToolShapeDef)> {
        let key = |k: &str| format!("tool[{i}].{k}");
        let mut nd = NotchedDisc::thesis_508();
        nd.base = base;
        if let Some(v) = &n.notches {
            nd.notches = *v.get_ref() as usize;
        }
        if let Some(v) = &n.notch_chord {
            nd.notch_chord = v.get_ref().si;
        }
        if let Some(v) = &n.notch_depth {
            nd.notch_depth = v.get_ref().si;
        }
        if let Some(v) = &n.notch_depth_from {
            nd.depth_from = match v.get_ref() {
                RawNotchDepthFrom::Chord => NotchDepthFrom::Chord,
                RawNotchDepthFrom::Rim => NotchDepthFrom::Rim,
            };
        }
        if let Some(v) = &n.notch_phase {
            nd.phase = v.get_ref().si;
        }
        let profile_kind = n.notch_profile.as_ref().map(|p| *p.get_ref()).unwrap_or(RawNotchProfile::Arc);
        nd.profile = match (profile_kind, &n.notch_bottom_width) {
            (RawNotchProfile::Trapezoid, Some(w)) => NotchProfile::Trapezoid { bottom_width: w.get_ref().si },
            (RawNotchProfile::Trapezoid, None) => {
                let p = n.notch_profile.as_ref().expect("given");
                return Err(self.at(
                    p.span(),
                    key("notch_profile"),
                    "a trapezoid notch needs notch_bottom_width = \"20 mm\" (or similar): the width of its flat bottom",
                ));
            }
            (_, Some(w)) => {
                return Err(self.at(
                    w.span(),
                    key("notch_bottom_width"),
                    "notch_bottom_width only applies to notch_profile = \"trapezoid\"",
                ))
            }
            (RawNotchProfile::Arc, None) => NotchProfile::Arc,
            (RawNotchProfile::V, None) => NotchProfile::VShape,
        };
        let g = nd.notch_geometry().map_err(geometry_error)?;
        let mesh = nd.mesh().map_err(geometry_error)?;
        let shape = ToolShapeDef::NotchedDisc {
            disc: geometry,
            notches: nd.notches,
            notch_chord: nd.notch_chord,
            notch_depth: nd.notch_depth,
            notch_depth_from: match nd.depth_from {
                NotchDepthFrom::Chord => "chord",
                NotchDepthFrom::Rim => "rim",
            }
            .to_string(),
            notch_profile: match profile_kind {
                RawNotchProfile::Arc => "arc",
                RawNotchProfile::V => "v",
                RawNotchProfile::Trapezoid => "trapezoid",
            }
            .to_string(),
            notch_bottom_width: n.notch_bottom_width.as_ref().map(|w| w.get_ref().si),
            notch_phase: nd.phase,
            notch_min_radius: g.min_radius,
        };
        Ok((mesh, shape))
    }

    /// The disc's start pose (studies.md §1.5) from tilt, disc angle, depth and start.
    fn place_disc(
        &self,
        t: &RawTool,
        dk: &DiscKeys,
        i: usize,
        mesh: TriMesh,
        shape: ToolShapeDef,
        r: f64,
    ) -> R<Placed> {
        let key = |k: &str| format!("tool[{i}].{k}");
        let kind = *t.kind.get_ref();
        let need = |k: &str, example: &str| {
            self.near(
                t.kind.span(),
                format!("tool[{i}]"),
                format!("a tool of type \"{}\" needs '{k}', such as {k} = {example}", type_name(kind)),
            )
        };
        // pose (studies.md §1.5)
        let right_angle = std::f64::consts::FRAC_PI_2;
        let tilt = dk.tilt_angle.as_ref().ok_or_else(|| need("tilt_angle", "\"20 deg\""))?;
        let beta = dk.disc_angle.as_ref().ok_or_else(|| need("disc_angle", "\"17 deg\""))?;
        for (k, a, what) in [
            ("tilt_angle", tilt, "the tilt angle α (between the rim plane and the vertical)"),
            ("disc_angle", beta, "the disc angle β (between the rim plane and the direction of travel)"),
        ] {
            if !(a.get_ref().si.abs() < right_angle) {
                return Err(self.at(
                    a.span(),
                    key(k),
                    format!("{what} must lie strictly between -90 deg and 90 deg"),
                ));
            }
        }
        let depth = dk.depth.as_ref().ok_or_else(|| need("depth", "\"80 mm\""))?;
        let surface = dk.soil_surface.as_ref().ok_or_else(|| need("soil_surface", "\"160 mm\""))?;
        let start = dk
            .start
            .as_ref()
            .ok_or_else(|| need("start", "[\"0.15 m\", \"0.55 m\"] (x, y of the disc centre)"))?;
        let d = depth.get_ref().si;
        if d < 0.0 {
            return Err(self.at(
                depth.span(),
                key("depth"),
                "the working depth must not be negative: it is measured downward from soil_surface to the \
                 lowest rim point (0 mm: the rim just touches the surface)",
            ));
        }
        let sa = dk.tilt_sign.as_ref().map(|s| s.get_ref().value()).unwrap_or(1.0);
        let sb = dk.disc_angle_sign.as_ref().map(|s| s.get_ref().value()).unwrap_or(1.0);
        let alpha = sa * tilt.get_ref().si;
        let beta_applied = sb * beta.get_ref().si;
        let reach = 2.0 * r * alpha.cos();
        if d >= reach {
            return Err(self.at(
                depth.span(),
                key("depth"),
                format!(
                    "the whole disc would be below the soil surface: the rim circle spans {reach:.4} m vertically \
                     (diameter × cos α), so the depth must be less than that"
                ),
            ));
        }
        let z_s = surface.get_ref().si;
        let [x, y] = start.get_ref().si;
        let rotation = disc_orientation(alpha, beta_applied);
        let reference = dk.depth_reference.as_ref().map(|r| *r.get_ref()).unwrap_or(RawDepthReference::Rim);
        let z_centre = match reference {
            RawDepthReference::Rim => disc_centre_z(z_s, d, r, alpha),
            RawDepthReference::LowestPoint => {
                let lowest = mesh.vertices.iter().map(|v| (rotation * *v).z).fold(f64::INFINITY, f64::min);
                z_s - d - lowest
            }
        };
        let center = DVec3::new(x, y, z_centre);
        let axis = (rotation * DVec3::Z).normalize();
        Ok(Placed {
            shape,
            disc: Some(DiscPoseDef {
                tilt_angle: tilt.get_ref().si,
                disc_angle: beta.get_ref().si,
                tilt_sign: sa,
                disc_angle_sign: sb,
                depth: d,
                depth_reference: match reference {
                    RawDepthReference::Rim => DepthReference::Rim,
                    RawDepthReference::LowestPoint => DepthReference::LowestPoint,
                },
                soil_surface: z_s,
                start: [x, y],
            }),
            mesh,
            warnings: Vec::new(),
            rotation,
            translation: center,
            center,
            axis: Some(axis),
            radius: Some(r),
            beta: beta_applied,
        })
    }
}
