//! `[[tool]]`: moving rigid tools — parametric concave and notched discs (tilth-geometry),
//! mesh files (STL/OBJ) and plates — resolved into a [`ToolDef`] with its mesh, start pose
//! and motion. Discs are placed by tilt α, disc angle β and working depth as in studies.md
//! §1.5 and roll freely by PHYSICS.md §7.3.

use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;
use glam::{DQuat, DVec3};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tilth_geometry::pose::{disc_centre_z, disc_orientation, rolling_angular_velocity};
use tilth_geometry::{ConcaveDisc, NotchDepthFrom, NotchProfile, NotchedDisc, TriMesh};

/// Keys every tool takes.
pub const COMMON_KEYS: &[&str] =
    &["name", "material", "type", "speed", "rolling", "enter", "ramp_length", "stage", "mesh_cell"];
const DISC_KEYS: &[&str] = &[
    "diameter",
    "sphere_radius",
    "thickness",
    "flat_centre_diameter",
    "concavity",
    "segments",
    "rings",
    "tilt_angle",
    "disc_angle",
    "depth",
    "depth_reference",
    "soil_surface",
    "start",
    "tilt_sign",
    "disc_angle_sign",
];
const NOTCH_KEYS: &[&str] = &[
    "notches",
    "notch_chord",
    "notch_depth",
    "notch_profile",
    "notch_bottom_width",
    "notch_depth_from",
    "notch_phase",
];
const MESH_KEYS: &[&str] = &["file", "scale", "position", "rotation", "axis"];
const PLATE_KEYS: &[&str] = &["size", "thickness", "normal", "position", "rotation", "axis"];

/// Default resolution of a scenario disc: segments around the rim and rings of the dish.
pub const DEFAULT_SEGMENTS: u32 = 128;
pub const DEFAULT_RINGS: u32 = 16;

/// The only entry mode so far.
pub const ENTER_AT_DEPTH: &str = "at_depth";
/// Entry mode: descend to the working depth while travelling.
pub const ENTER_RAMP: &str = "ramp";

fn type_name(kind: RawToolType) -> &'static str {
    match kind {
        RawToolType::ConcaveDisc => "concave_disc",
        RawToolType::NotchedDisc => "notched_disc",
        RawToolType::Mesh => "mesh",
        RawToolType::Plate => "plate",
    }
}

fn keys_of(kind: RawToolType) -> Vec<&'static str> {
    match kind {
        RawToolType::ConcaveDisc => DISC_KEYS.to_vec(),
        RawToolType::NotchedDisc => DISC_KEYS.iter().chain(NOTCH_KEYS).copied().collect(),
        RawToolType::Mesh => MESH_KEYS.to_vec(),
        RawToolType::Plate => PLATE_KEYS.to_vec(),
    }
}

fn span<T>(v: &Option<toml::Spanned<T>>) -> Option<Range<usize>> {
    v.as_ref().map(|s| s.span())
}

/// The type-specific keys given in a raw tool, with their places.
fn given_keys(t: &RawTool) -> Vec<(&'static str, Option<Range<usize>>)> {
    vec![
        ("diameter", span(&t.diameter)),
        ("sphere_radius", span(&t.sphere_radius)),
        ("thickness", span(&t.thickness)),
        ("flat_centre_diameter", span(&t.flat_centre_diameter)),
        ("concavity", span(&t.concavity)),
        ("segments", span(&t.segments)),
        ("rings", span(&t.rings)),
        ("notches", span(&t.notches)),
        ("notch_chord", span(&t.notch_chord)),
        ("notch_depth", span(&t.notch_depth)),
        ("notch_profile", span(&t.notch_profile)),
        ("notch_bottom_width", span(&t.notch_bottom_width)),
        ("notch_depth_from", span(&t.notch_depth_from)),
        ("notch_phase", span(&t.notch_phase)),
        ("file", span(&t.file)),
        ("scale", span(&t.scale)),
        ("size", span(&t.size)),
        ("normal", span(&t.normal)),
        ("tilt_angle", span(&t.tilt_angle)),
        ("disc_angle", span(&t.disc_angle)),
        ("depth", span(&t.depth)),
        ("depth_reference", span(&t.depth_reference)),
        ("soil_surface", span(&t.soil_surface)),
        ("start", span(&t.start)),
        ("tilt_sign", span(&t.tilt_sign)),
        ("disc_angle_sign", span(&t.disc_angle_sign)),
        ("position", span(&t.position)),
        ("rotation", span(&t.rotation)),
        ("axis", span(&t.axis)),
    ]
}

/// A tool's mesh and placement before motion is worked out.
struct Placed {
    shape: ToolShapeDef,
    disc: Option<DiscPoseDef>,
    mesh: TriMesh,
    warnings: Vec<String>,
    rotation: DQuat,
    translation: DVec3,
    center: DVec3,
    /// Axle direction in the world and rim radius (discs).
    axis: Option<DVec3>,
    radius: Option<f64>,
    /// The applied disc angle (for `free_cos`).
    beta: f64,
}

impl Ctx<'_> {
    pub(crate) fn tools(
        &self,
        raw: &[RawTool],
        names: &[&str],
        walls: &[WallDef],
        spheres: &[SphereGen],
    ) -> R<Vec<ToolDef>> {
        let first_index: usize = walls.iter().map(|w| w.engine_names().len()).sum();
        let largest_radius = spheres.iter().map(|g| g.radius.max()).fold(0.0, f64::max);
        let mut out: Vec<ToolDef> = Vec::new();
        for (i, t) in raw.iter().enumerate() {
            let key = |k: &str| format!("tool[{i}].{k}");
            let name = t.name.get_ref().trim().to_string();
            if name.is_empty() {
                return Err(self.at(t.name.span(), key("name"), "a tool needs a name"));
            }
            if let Some(prev) = out.iter().find(|p| p.name == name) {
                return Err(self.at(
                    t.name.span(),
                    key("name"),
                    format!("tool '{name}' is already defined at line {}; names must be unique", prev.line),
                ));
            }
            if let Some(w) = walls.iter().find(|w| w.name == name || w.engine_names().contains(&name)) {
                return Err(self.at(
                    t.name.span(),
                    key("name"),
                    format!(
                        "the name '{name}' is already taken by wall '{}' (line {}); tools and walls share \
                         one set of names",
                        w.name, w.line
                    ),
                ));
            }
            if !names.contains(&t.material.get_ref().as_str()) {
                return Err(self.unknown_material(&t.material, key("material"), names));
            }
            let kind = *t.kind.get_ref();
            let wanted = keys_of(kind);
            for (k, sp) in given_keys(t) {
                if let Some(sp) = sp {
                    if !wanted.contains(&k) {
                        return Err(self.at(
                            sp,
                            key(k),
                            format!(
                                "'{k}' does not apply to a tool of type \"{}\", which takes: {} \
                                 (and, as every tool: {})",
                                type_name(kind),
                                wanted.join(", "),
                                COMMON_KEYS.join(", ")
                            ),
                        ));
                    }
                }
            }
            let ramping = match &t.enter {
                None => false,
                Some(e) if e.get_ref().trim() == ENTER_AT_DEPTH => false,
                Some(e) if e.get_ref().trim() == ENTER_RAMP => true,
                Some(e) => {
                    return Err(self.at(
                        e.span(),
                        key("enter"),
                        format!(
                            "unknown entry mode; allowed: \"{ENTER_AT_DEPTH}\" (the tool is placed at its start \
                             pose — a disc at working depth at `start` — before the run) or \"{ENTER_RAMP}\" (a \
                             disc starts at the soil surface and descends to its depth over `ramp_length` of travel)"
                        ),
                    ));
                }
            };
            if ramping && !matches!(kind, RawToolType::ConcaveDisc | RawToolType::NotchedDisc) {
                let e = t.enter.as_ref().expect("ramping has an enter key");
                return Err(self.at(
                    e.span(),
                    key("enter"),
                    "\"ramp\" applies to discs only (their drop is the working depth)",
                ));
            }
            if ramping && t.ramp_length.is_none() {
                let e = t.enter.as_ref().expect("ramping has an enter key");
                return Err(self.at(
                    e.span(),
                    key("enter"),
                    "\"ramp\" needs ramp_length, e.g. ramp_length = \"300 mm\"",
                ));
            }
            if let (false, Some(r)) = (ramping, &t.ramp_length) {
                return Err(self.at(
                    r.span(),
                    key("ramp_length"),
                    "ramp_length only applies with enter = \"ramp\"",
                ));
            }
            let placed = match kind {
                RawToolType::ConcaveDisc | RawToolType::NotchedDisc => self.disc(t, i)?,
                RawToolType::Mesh => self.mesh_file(t, i)?,
                RawToolType::Plate => self.plate(t, i)?,
            };
            let speed = t.speed.as_ref().map(|s| s.get_ref().si).unwrap_or(0.0);
            let travel = DVec3::X;
            let is_disc = placed.radius.is_some();
            let rolling = match t.rolling.as_ref().map(|r| *r.get_ref()) {
                Some(RawRolling::Free) => RollingDef::Free,
                Some(RawRolling::FreeCos) => RollingDef::FreeCos,
                Some(RawRolling::None) => RollingDef::None,
                Some(RawRolling::Fixed(omega)) => RollingDef::Fixed { omega },
                None if is_disc => RollingDef::Free,
                None => RollingDef::None,
            };
            let spin = match (rolling, placed.axis, placed.radius) {
                (RollingDef::None, _, _) => DVec3::ZERO,
                (RollingDef::Free, Some(n), Some(r)) => rolling_angular_velocity(n, speed, r),
                (RollingDef::FreeCos, Some(n), Some(r)) => {
                    rolling_angular_velocity(n, speed, r) * placed.beta.cos()
                }
                (RollingDef::Fixed { omega }, Some(n), _) => n * omega,
                (RollingDef::Free | RollingDef::FreeCos, _, _) => {
                    let r = t.rolling.as_ref().expect("given");
                    return Err(self.at(
                        r.span(),
                        key("rolling"),
                        format!(
                            "free rolling needs a disc radius: it applies to tools of type \"concave_disc\" \
                             and \"notched_disc\"; for a \"{}\" give \"none\" or an angular velocity such as \
                             \"8.75 rad/s\" (with axis = [x, y, z])",
                            type_name(kind)
                        ),
                    ));
                }
                (RollingDef::Fixed { .. }, None, _) => {
                    let r = t.rolling.as_ref().expect("given");
                    return Err(self.at(
                        r.span(),
                        key("rolling"),
                        "an angular velocity needs the spin axis: add axis = [0, 1, 0] (a direction, \
                         through `position`)",
                    ));
                }
            };
            let mesh_cell = match &t.mesh_cell {
                Some(c) => c.get_ref().si,
                None if largest_radius > 0.0 => 4.0 * largest_radius,
                None => {
                    let (lo, hi) = placed.mesh.aabb();
                    ((hi - lo).length() / 20.0).max(1e-3)
                }
            };
            // a ramping disc starts raised by its working depth (lowest rim point at the surface)
            let ramp = match (&t.ramp_length, &placed.disc) {
                (Some(r), Some(d)) if ramping => Some((r.get_ref().si, d.depth)),
                _ => None,
            };
            let lift = DVec3::new(0.0, 0.0, ramp.map_or(0.0, |r| r.1));
            let placed =
                Placed { translation: placed.translation + lift, center: placed.center + lift, ..placed };
            out.push(ToolDef {
                name,
                material: t.material.get_ref().clone(),
                shape: placed.shape,
                disc: placed.disc,
                rotation: placed.rotation.to_array(),
                translation: placed.translation.to_array(),
                center: placed.center.to_array(),
                wall_index: first_index + i,
                speed,
                travel_direction: travel.to_array(),
                velocity: (travel * speed).to_array(),
                axis: placed.axis.map(|a| a.to_array()),
                radius: placed.radius,
                rolling,
                angular_speed: placed.axis.map(|a| spin.dot(a)).unwrap_or(0.0),
                spin: spin.to_array(),
                enter: if ramping { ENTER_RAMP } else { ENTER_AT_DEPTH }.to_string(),
                ramp,
                stage: String::new(),
                stage_index: 0,
                mesh_cell,
                vertices: placed.mesh.vertices.len(),
                triangles: placed.mesh.triangles.len(),
                mesh_warnings: placed.warnings,
                mesh: Arc::new(placed.mesh),
                line: self.line(&t.name.span()),
            });
        }
        Ok(out)
    }

    fn disc(&self, t: &RawTool, i: usize) -> R<Placed> {
        let key = |k: &str| format!("tool[{i}].{k}");
        let kind = *t.kind.get_ref();
        let need = |k: &str, example: &str| {
            self.near(
                t.kind.span(),
                format!("tool[{i}]"),
                format!("a tool of type \"{}\" needs '{k}', such as {k} = {example}", type_name(kind)),
            )
        };
        let mut base = ConcaveDisc::thesis_508();
        if let Some(v) = &t.diameter {
            base.diameter = v.get_ref().si;
        }
        if let Some(v) = &t.sphere_radius {
            base.sphere_radius = v.get_ref().si;
        }
        if let Some(v) = &t.thickness {
            base.thickness = v.get_ref().si;
        }
        if let Some(v) = &t.flat_centre_diameter {
            base.flat_centre_diameter = v.get_ref().si;
        }
        if let (Some(c), Some(rs)) = (&t.concavity, &t.sphere_radius) {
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
        base.concavity = t.concavity.as_ref().map(|c| c.get_ref().si);
        let segments = match &t.segments {
            Some(s) if !(8..=65536).contains(s.get_ref()) => {
                return Err(self.at(
                    s.span(),
                    key("segments"),
                    "segments (around the rim) must lie in 8 ..= 65536",
                ))
            }
            Some(s) => *s.get_ref(),
            None => DEFAULT_SEGMENTS,
        };
        let rings = match &t.rings {
            Some(s) if !(1..=4096).contains(s.get_ref()) => {
                return Err(self.at(
                    s.span(),
                    key("rings"),
                    "rings (radial divisions) must lie in 1 ..= 4096",
                ))
            }
            Some(s) => *s.get_ref(),
            None => DEFAULT_RINGS,
        };
        base.segments_around = segments as usize;
        base.rings = rings as usize;
        // the key a geometry message is about, most specific first
        let geometry_keys: Vec<(&str, Option<Range<usize>>)> = vec![
            ("concavity", span(&t.concavity)),
            ("sphere_radius", span(&t.sphere_radius)),
            ("flat_centre_diameter", span(&t.flat_centre_diameter)),
            ("thickness", span(&t.thickness)),
            ("notch_bottom_width", span(&t.notch_bottom_width)),
            ("bottom_width", span(&t.notch_bottom_width)),
            ("notch_chord", span(&t.notch_chord)),
            ("notch_depth", span(&t.notch_depth)),
            ("notches", span(&t.notches)),
            ("notch", span(&t.notch_depth)),
            ("diameter", span(&t.diameter)),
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
        let (mesh, shape) = if kind == RawToolType::NotchedDisc {
            let mut nd = NotchedDisc::thesis_508();
            nd.base = base;
            if let Some(v) = &t.notches {
                nd.notches = *v.get_ref() as usize;
            }
            if let Some(v) = &t.notch_chord {
                nd.notch_chord = v.get_ref().si;
            }
            if let Some(v) = &t.notch_depth {
                nd.notch_depth = v.get_ref().si;
            }
            if let Some(v) = &t.notch_depth_from {
                nd.depth_from = match v.get_ref() {
                    RawNotchDepthFrom::Chord => NotchDepthFrom::Chord,
                    RawNotchDepthFrom::Rim => NotchDepthFrom::Rim,
                };
            }
            if let Some(v) = &t.notch_phase {
                nd.phase = v.get_ref().si;
            }
            let profile_kind = t.notch_profile.as_ref().map(|p| *p.get_ref()).unwrap_or(RawNotchProfile::Arc);
            nd.profile = match (profile_kind, &t.notch_bottom_width) {
                (RawNotchProfile::Trapezoid, Some(w)) => {
                    NotchProfile::Trapezoid { bottom_width: w.get_ref().si }
                }
                (RawNotchProfile::Trapezoid, None) => {
                    let p = t.notch_profile.as_ref().expect("given");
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
                notch_bottom_width: t.notch_bottom_width.as_ref().map(|w| w.get_ref().si),
                notch_phase: nd.phase,
                notch_min_radius: g.min_radius,
            };
            (mesh, shape)
        } else {
            (base.mesh().map_err(geometry_error)?, ToolShapeDef::ConcaveDisc(geometry))
        };

        // pose (studies.md §1.5)
        let right_angle = std::f64::consts::FRAC_PI_2;
        let tilt = t.tilt_angle.as_ref().ok_or_else(|| need("tilt_angle", "\"20 deg\""))?;
        let beta = t.disc_angle.as_ref().ok_or_else(|| need("disc_angle", "\"17 deg\""))?;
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
        let depth = t.depth.as_ref().ok_or_else(|| need("depth", "\"80 mm\""))?;
        let surface = t.soil_surface.as_ref().ok_or_else(|| need("soil_surface", "\"160 mm\""))?;
        let start = t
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
        let sa = t.tilt_sign.as_ref().map(|s| s.get_ref().value()).unwrap_or(1.0);
        let sb = t.disc_angle_sign.as_ref().map(|s| s.get_ref().value()).unwrap_or(1.0);
        let alpha = sa * tilt.get_ref().si;
        let beta_applied = sb * beta.get_ref().si;
        let r = profile.rim_radius;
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
        let reference = t.depth_reference.as_ref().map(|r| *r.get_ref()).unwrap_or(RawDepthReference::Rim);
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

    /// `position`, `rotation` and `axis` of a mesh or plate tool.
    fn rigid_pose(&self, t: &RawTool, i: usize) -> R<(DQuat, DVec3, Option<DVec3>)> {
        let kind = *t.kind.get_ref();
        let position = t.position.as_ref().ok_or_else(|| {
            self.near(
                t.kind.span(),
                format!("tool[{i}]"),
                format!(
                    "a tool of type \"{}\" needs 'position', such as position = [\"0 m\", \"0.5 m\", \"0.1 m\"] \
                     (where its own origin goes; also its centre of rotation)",
                    type_name(kind)
                ),
            )
        })?;
        let rotation = match &t.rotation {
            Some(r) => {
                let r = r.get_ref();
                DQuat::from_axis_angle(DVec3::from_array(r.axis.0), r.angle.si)
            }
            None => DQuat::IDENTITY,
        };
        Ok((
            rotation,
            DVec3::from_array(position.get_ref().si),
            t.axis.as_ref().map(|a| DVec3::from_array(a.get_ref().0)),
        ))
    }

    fn mesh_file(&self, t: &RawTool, i: usize) -> R<Placed> {
        let key = |k: &str| format!("tool[{i}].{k}");
        let file = t.file.as_ref().ok_or_else(|| {
            self.near(
                t.kind.span(),
                format!("tool[{i}]"),
                "a tool of type \"mesh\" needs 'file', such as file = \"tools/blade.stl\" (STL or OBJ, relative \
                 to the scenario file's folder)",
            )
        })?;
        let written = file.get_ref().trim();
        let path = resolve_path(self.file, written);
        if !path.is_file() {
            let why = if path.exists() { "is not a file" } else { "does not exist" };
            return Err(self.at(
                file.span(),
                key("file"),
                format!(
                    "mesh file '{written}' not found: {} {why} (paths are relative to the folder of the scenario \
                     file {})",
                    path.display(),
                    self.file
                ),
            ));
        }
        let scale = t.scale.as_ref().map(|s| s.get_ref().value).unwrap_or(1.0);
        let (mesh, report) = tilth_geometry::load_scaled(&path, scale)
            .map_err(|e| self.at(file.span(), key("file"), format!("cannot use the mesh: {e}")))?;
        let (rotation, position, axis) = self.rigid_pose(t, i)?;
        Ok(Placed {
            shape: ToolShapeDef::Mesh { file: written.to_string(), path: path.display().to_string(), scale },
            disc: None,
            mesh,
            warnings: report.warnings,
            rotation,
            translation: position,
            center: position,
            axis,
            radius: None,
            beta: 0.0,
        })
    }

    fn plate(&self, t: &RawTool, i: usize) -> R<Placed> {
        let need = |k: &str, example: &str| {
            self.near(
                t.kind.span(),
                format!("tool[{i}]"),
                format!("a tool of type \"plate\" needs '{k}', such as {k} = {example}"),
            )
        };
        let size = t.size.as_ref().ok_or_else(|| need("size", "[\"200 mm\", \"200 mm\"]"))?.get_ref().0;
        let thickness = t.thickness.as_ref().ok_or_else(|| need("thickness", "\"10 mm\""))?.get_ref().si;
        let n = t.normal.as_ref().map(|d| DVec3::from_array(d.get_ref().0)).unwrap_or(DVec3::X);
        let (u, v) = plate_axes(n);
        let mesh = tilth_geometry::plate(DVec3::ZERO, u, v, size[0], size[1], thickness)
            .map_err(|e| self.near(t.kind.span(), format!("tool[{i}]"), e.to_string()))?;
        let (rotation, position, axis) = self.rigid_pose(t, i)?;
        Ok(Placed {
            shape: ToolShapeDef::Plate { size, thickness, normal: n.to_array() },
            disc: None,
            mesh,
            warnings: Vec::new(),
            rotation,
            translation: position,
            center: position,
            axis,
            radius: None,
            beta: 0.0,
        })
    }

    /// Every sphere material must have a model with every tool material.
    pub(crate) fn tools_have_models(
        &self,
        spheres: &[RawSpheres],
        tools: &[RawTool],
        contacts: &[ContactDef],
    ) -> R<()> {
        for (k, t) in tools.iter().enumerate() {
            let b = t.material.get_ref().as_str();
            for (i, g) in spheres.iter().enumerate() {
                let a = g.material.get_ref().as_str();
                let has = contacts.iter().any(|c| {
                    (c.materials[0] == a && c.materials[1] == b)
                        || (c.materials[0] == b && c.materials[1] == a)
                });
                if !has {
                    return Err(self.at(
                        t.material.span(),
                        format!("tool[{k}].material"),
                        format!(
                            "materials '{a}' and '{b}' meet (spheres[{i}] and tool '{}') but no [[contact]] gives \
                             their model; add [[contact]] with materials = [\"{a}\", \"{b}\"] (pair properties \
                             are never combined from per-material values)",
                            t.name.get_ref()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Links each tool to the stage at which it starts moving (default: the last).
    pub(crate) fn tool_stages(&self, raw: &[RawTool], tools: &mut [ToolDef], stages: &[Stage]) -> R<()> {
        for (i, (t, def)) in raw.iter().zip(tools.iter_mut()).enumerate() {
            let index = match &t.stage {
                None => stages.len() - 1,
                Some(name) => {
                    let n = name.get_ref().trim();
                    match stages.iter().position(|s| s.name == n) {
                        Some(k) => k,
                        None => {
                            let list: Vec<&str> = stages.iter().map(|s| s.name.as_str()).collect();
                            return Err(self.at(
                                name.span(),
                                format!("tool[{i}].stage"),
                                format!(
                                    "no stage named '{n}'; stages: {} (the tool starts moving when that stage \
                                     begins)",
                                    list.join(", ")
                                ),
                            ));
                        }
                    }
                }
            };
            def.stage_index = index;
            def.stage = stages[index].name.clone();
        }
        Ok(())
    }
}

/// In-plane axes of a plate with normal `n`: u horizontal (ẑ × n, or x̂ for a horizontal
/// plate), v = n × u (upward for a vertical plate), so that u × v = n.
pub fn plate_axes(n: DVec3) -> (DVec3, DVec3) {
    let n = n.normalize();
    let h = DVec3::Z.cross(n);
    let u = if h.length() > 1e-9 { h.normalize() } else { DVec3::X };
    (u, n.cross(u))
}

/// `written` relative to the folder of the scenario file `scenario` (absolute paths as
/// they are).
pub fn resolve_path(scenario: &str, written: &str) -> PathBuf {
    let p = Path::new(written);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    match Path::new(scenario).parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(p),
        _ => p.to_path_buf(),
    }
}
