//! `[[tool]]`: moving rigid tools — parametric concave and notched discs (tilth-geometry),
//! mesh files (STL/OBJ) and plates — resolved into a [`ToolDef`] with its mesh, start pose
//! and motion. Discs are placed by tilt α, disc angle β and working depth as in studies.md
//! §1.5 and roll freely by PHYSICS.md §7.3.

mod blade;
mod disc;
mod harrow;
pub mod kinds;
pub mod subsoiler;
pub mod vane;

use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;
use glam::{DQuat, DVec3};
use kinds::{type_name, KindError, MeshKeys, PlateKeys, PoseKeys, RawToolKind};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tilth_geometry::pose::rolling_angular_velocity;
use tilth_geometry::TriMesh;

/// Default resolution of a scenario disc: segments around the rim and rings of the dish.
pub const DEFAULT_SEGMENTS: u32 = 128;
pub const DEFAULT_RINGS: u32 = 16;

/// The only entry mode so far.
pub const ENTER_AT_DEPTH: &str = "at_depth";
/// Entry mode: descend to the working depth while travelling.
pub const ENTER_RAMP: &str = "ramp";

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

impl Placed {
    /// A mesh or plate: posed by `rotation` and `position` (also its centre of rotation).
    fn rigid(
        shape: ToolShapeDef,
        mesh: TriMesh,
        warnings: Vec<String>,
        pose: (DQuat, DVec3, Option<DVec3>),
    ) -> Self {
        let (rotation, position, axis) = pose;
        Placed {
            shape,
            disc: None,
            mesh,
            warnings,
            rotation,
            translation: position,
            center: position,
            axis,
            radius: None,
            beta: 0.0,
        }
    }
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
            let name = self.tool_name(t, i, &out, walls)?;
            if !names.contains(&t.material.get_ref().as_str()) {
                return Err(self.unknown_material(&t.material, format!("tool[{i}].material"), names));
            }
            let kind = self.tool_kind(t, i)?;
            let ramping = self.ramping(t, i, &kind)?;
            // a harrow is several discs on one carriage: one engine wall (tool) per disc
            let parts: Vec<(String, Option<ImplementPart>, Placed)> = match &kind {
                RawToolKind::ConcaveDisc(d) => vec![(name, None, self.disc(t, d, None, i)?)],
                RawToolKind::NotchedDisc(d, n) => vec![(name, None, self.disc(t, d, Some(n), i)?)],
                RawToolKind::Mesh(m, p) => vec![(name, None, self.mesh_file(t, m, p, i)?)],
                RawToolKind::Plate(pl, p) => vec![(name, None, self.plate(t, pl, p, i)?)],
                RawToolKind::NotchedBlade(b, p) => vec![(name, None, self.notched_blade(t, b, p, i)?)],
                RawToolKind::Vane(v, p) => vec![(name, None, self.vane(t, v, p, i)?)],
                RawToolKind::Subsoiler(k) => vec![(name, None, self.subsoiler(t, k, i, walls)?)],
                RawToolKind::Harrow(h) => {
                    let discs = self.harrow(t, h, i, walls)?;
                    let mut parts = Vec::with_capacity(discs.len());
                    for d in discs {
                        self.part_name_free(t, i, &d.0, &out, walls)?;
                        parts.push((d.0, Some(d.1), d.2));
                    }
                    parts
                }
            };
            for (name, implement, placed) in parts {
                let def =
                    self.tool_def(t, i, &kind, ramping, name, implement, placed, names, largest_radius)?;
                out.push(ToolDef { wall_index: first_index + out.len(), ..def });
            }
        }
        Ok(out)
    }

    /// The resolved tool of one placed mesh (a whole tool, or one disc of a harrow).
    #[allow(clippy::too_many_arguments)]
    fn tool_def(
        &self,
        t: &RawTool,
        i: usize,
        kind: &RawToolKind,
        ramping: bool,
        name: String,
        implement: Option<ImplementPart>,
        placed: Placed,
        names: &[&str],
        largest_radius: f64,
    ) -> R<ToolDef> {
        let speed = t.speed.as_ref().map(|s| s.get_ref().si).unwrap_or(0.0);
        let motion = self.motion(t, i, placed.axis)?;
        // the calibration blade is pressed down onto the stalk; a tool with motion phases
        // travels along its first phase's velocity; everything else along +x
        let first_move = motion.iter().map(|p| DVec3::from_array(p.velocity)).find(|v| v.length() > 0.0);
        let travel = match first_move {
            Some(v) => v.normalize(),
            None if matches!(kind, RawToolKind::NotchedBlade(..) | RawToolKind::Vane(..)) => -DVec3::Z,
            None => DVec3::X,
        };
        let (rolling, spin) = self.spin(t, i, &placed, speed)?;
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
        // the lift's end height: its working height (the pose before a ramp's raise) + height
        let rise = t.lift.as_ref().map(|l| {
            let r = l.get_ref();
            let height = r.height.get_ref().si;
            LiftDef {
                stage: r.stage.get_ref().trim().to_string(),
                stage_index: 0,
                height,
                speed: r.speed.get_ref().si,
                to_z: placed.center.z + height,
                line: self.line(&l.span()),
            }
        });
        let lift = DVec3::new(0.0, 0.0, ramp.map_or(0.0, |r| r.1));
        let placed =
            Placed { translation: placed.translation + lift, center: placed.center + lift, ..placed };
        Ok(ToolDef {
            name,
            material_id: crate::resolve::material_id(names, t.material.get_ref()),
            material: t.material.get_ref().clone(),
            shape: placed.shape,
            disc: placed.disc,
            rotation: placed.rotation.to_array(),
            translation: placed.translation.to_array(),
            center: placed.center.to_array(),
            wall_index: 0,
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
            motion,
            lift: rise,
            mesh_cell,
            vertices: placed.mesh.vertices.len(),
            triangles: placed.mesh.triangles.len(),
            mesh_warnings: placed.warnings,
            mesh: Arc::new(placed.mesh),
            line: self.line(&t.name.span()),
            implement,
            source: i,
        })
    }

    /// A harrow disc's name must be free too (of earlier tools and of walls).
    fn part_name_free(
        &self,
        t: &RawTool,
        i: usize,
        name: &str,
        earlier: &[ToolDef],
        walls: &[WallDef],
    ) -> R<()> {
        let taken =
            earlier.iter().map(|p| (p.name.as_str(), p.line)).find(|p| p.0 == name).map(|p| p.1).or_else(
                || {
                    walls
                        .iter()
                        .find(|w| w.name == name || w.engine_names().iter().any(|n| n == name))
                        .map(|w| w.line)
                },
            );
        match taken {
            Some(line) => Err(self.at(
                t.name.span(),
                format!("tool[{i}].name"),
                format!(
                    "the harrow's disc '{name}' would take a name already used at line {line}; set disc_prefix \
                     (e.g. disc_prefix = \"H\") so its discs are named H1, H2, …"
                ),
            )),
            None => Ok(()),
        }
    }

    /// The tool's name, checked to be given and free (of earlier tools and of walls).
    fn tool_name(&self, t: &RawTool, i: usize, earlier: &[ToolDef], walls: &[WallDef]) -> R<String> {
        let key = format!("tool[{i}].name");
        let name = t.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(self.at(t.name.span(), key, "a tool needs a name"));
        }
        if let Some(prev) = earlier.iter().find(|p| p.name == name) {
            return Err(self.at(
                t.name.span(),
                key,
                format!("tool '{name}' is already defined at line {}; names must be unique", prev.line),
            ));
        }
        if let Some(w) = walls.iter().find(|w| w.name == name || w.engine_names().contains(&name)) {
            return Err(self.at(
                t.name.span(),
                key,
                format!(
                    "the name '{name}' is already taken by wall '{}' (line {}); tools and walls share \
                     one set of names",
                    w.name, w.line
                ),
            ));
        }
        Ok(name)
    }

    /// Sorts the tool's kind-specific keys into its kind, refusing keys it does not take.
    fn tool_kind(&self, t: &RawTool, i: usize) -> R<RawToolKind> {
        let kind = *t.kind.get_ref();
        RawToolKind::from_entries(kind, &t.entries).map_err(|e| match e {
            KindError::NotHere { key, span } => {
                let wanted = kinds::keys_of(kind);
                let elsewhere = kinds::ALL_TYPES.iter().any(|&k| kinds::keys_of(k).contains(&key.as_str()));
                if elsewhere {
                    self.at(
                        span,
                        format!("tool[{i}].{key}"),
                        format!(
                            "'{key}' does not apply to a tool of type \"{}\", which takes: {} \
                             (and, as every tool: {})",
                            type_name(kind),
                            wanted.join(", "),
                            TOOL_COMMON_KEYS.join(", ")
                        ),
                    )
                } else {
                    let allowed: Vec<&str> = TOOL_COMMON_KEYS.iter().copied().chain(wanted).collect();
                    self.near(
                        span,
                        format!("tool[{i}]"),
                        format!("unknown key '{key}'; allowed keys: {}", allowed.join(", ")),
                    )
                }
            }
            KindError::Value { key, span, error } => {
                let key = match error.path.as_str() {
                    "" => format!("tool[{i}].{key}"),
                    sub => format!("tool[{i}].{key}.{sub}"),
                };
                self.value_error(span, key, &error.message)
            }
        })
    }

    /// Whether the tool ramps down into the soil (`enter = "ramp"`), with its keys checked.
    fn ramping(&self, t: &RawTool, i: usize, kind: &RawToolKind) -> R<bool> {
        let key = |k: &str| format!("tool[{i}].{k}");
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
        if let (true, Some(e)) = (ramping, &t.enter) {
            if kind.disc().is_none() {
                return Err(self.at(
                    e.span(),
                    key("enter"),
                    "\"ramp\" applies to discs only (their drop is the working depth)",
                ));
            }
            if t.ramp_length.is_none() {
                return Err(self.at(
                    e.span(),
                    key("enter"),
                    "\"ramp\" needs ramp_length, e.g. ramp_length = \"300 mm\"",
                ));
            }
        }
        if let (false, Some(r)) = (ramping, &t.ramp_length) {
            return Err(self.at(
                r.span(),
                key("ramp_length"),
                "ramp_length only applies with enter = \"ramp\"",
            ));
        }
        Ok(ramping)
    }

    /// The tool's motion phases (`motion = [...]`), stage indices resolved later by
    /// `tool_stages`. A tool with phases takes no `speed`, `stage` or `rolling`.
    fn motion(&self, t: &RawTool, i: usize, axis: Option<DVec3>) -> R<Vec<MotionPhaseDef>> {
        let Some(raw) = &t.motion else { return Ok(Vec::new()) };
        let key = |k: &str| format!("tool[{i}].{k}");
        let clash = [
            ("speed", t.speed.as_ref().map(|s| s.span())),
            ("stage", t.stage.as_ref().map(|s| s.span())),
            ("rolling", t.rolling.as_ref().map(|s| s.span())),
            ("enter", t.enter.as_ref().map(|s| s.span())),
            ("lift", t.lift.as_ref().map(|s| s.span())),
        ];
        if let Some((k, Some(span))) = clash.iter().find(|(_, s)| s.is_some()) {
            return Err(self.at(
                span.clone(),
                key(k),
                format!(
                    "'{k}' does not go with 'motion': a tool with motion phases moves only as they say; \
                     give each phase's velocity and spin instead"
                ),
            ));
        }
        if raw.get_ref().is_empty() {
            return Err(self.at(
                raw.span(),
                key("motion"),
                "give at least one phase: motion = [{ stage = \"push\", velocity = [\"0 m/s\", \"0 m/s\", \
                 \"-0.25 m/s\"] }, …]",
            ));
        }
        let mut out = Vec::new();
        for (k, p) in raw.get_ref().iter().enumerate() {
            let pkey = |f: &str| format!("tool[{i}].motion[{k}].{f}");
            let spin = match &p.spin {
                None => DVec3::ZERO,
                Some(w) => {
                    let Some(a) = axis else {
                        return Err(self.at(
                            w.span(),
                            pkey("spin"),
                            "a spin needs the tool's axis: add axis = [0, 0, 1] (through `position`)",
                        ));
                    };
                    a * w.get_ref().si
                }
            };
            let until_top_at_surface = match &p.until {
                None => false,
                Some(u) if u.get_ref().trim() == "top_at_surface" => true,
                Some(u) => {
                    return Err(self.at(
                        u.span(),
                        pkey("until"),
                        format!(
                            "unknown stop '{}'; allowed: \"top_at_surface\" (stop when the tool's highest \
                             point reaches the bed surface measured at the start of the phase)",
                            u.get_ref()
                        ),
                    ))
                }
            };
            let velocity = p.velocity.map(|v| v.si).unwrap_or([0.0; 3]);
            if until_top_at_surface && !(velocity[2] < 0.0) {
                return Err(self.at(
                    p.stage.span(),
                    pkey("until"),
                    "\"top_at_surface\" needs a downward velocity (a negative z component)",
                ));
            }
            out.push(MotionPhaseDef {
                stage: p.stage.get_ref().trim().to_string(),
                stage_index: 0,
                velocity,
                spin: spin.to_array(),
                until_top_at_surface,
                line: self.line(&p.stage.span()),
            });
        }
        Ok(out)
    }

    /// The tool's spin rule and its spin vector once moving.
    fn spin(&self, t: &RawTool, i: usize, placed: &Placed, speed: f64) -> R<(RollingDef, DVec3)> {
        let key = format!("tool[{i}].rolling");
        let rolling = match t.rolling.as_ref().map(|r| *r.get_ref()) {
            Some(RawRolling::Free) => RollingDef::Free,
            Some(RawRolling::FreeCos) => RollingDef::FreeCos,
            Some(RawRolling::None) => RollingDef::None,
            Some(RawRolling::Fixed(omega)) => RollingDef::Fixed { omega },
            None if placed.radius.is_some() => RollingDef::Free,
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
                    key,
                    format!(
                        "free rolling needs a disc radius: it applies to tools of type \"concave_disc\" \
                         and \"notched_disc\"; for a \"{}\" give \"none\" or an angular velocity such as \
                         \"8.75 rad/s\" (with axis = [x, y, z])",
                        type_name(*t.kind.get_ref())
                    ),
                ));
            }
            (RollingDef::Fixed { .. }, None, _) => {
                let r = t.rolling.as_ref().expect("given");
                return Err(self.at(
                    r.span(),
                    key,
                    "an angular velocity needs the spin axis: add axis = [0, 1, 0] (a direction, \
                     through `position`)",
                ));
            }
        };
        Ok((rolling, spin))
    }

    /// `position`, `rotation` and `axis` of a mesh or plate tool.
    fn rigid_pose(&self, t: &RawTool, p: &PoseKeys, i: usize) -> R<(DQuat, DVec3, Option<DVec3>)> {
        let kind = *t.kind.get_ref();
        let position = p.position.as_ref().ok_or_else(|| {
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
        let rotation = match &p.rotation {
            Some(r) => {
                let r = r.get_ref();
                DQuat::from_axis_angle(DVec3::from_array(r.axis.0), r.angle.si)
            }
            None => DQuat::IDENTITY,
        };
        Ok((
            rotation,
            DVec3::from_array(position.get_ref().si),
            p.axis.as_ref().map(|a| DVec3::from_array(a.get_ref().0)),
        ))
    }

    fn mesh_file(&self, t: &RawTool, m: &MeshKeys, p: &PoseKeys, i: usize) -> R<Placed> {
        let key = |k: &str| format!("tool[{i}].{k}");
        let file = m.file.as_ref().ok_or_else(|| {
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
        let scale = m.scale.as_ref().map(|s| s.get_ref().value).unwrap_or(1.0);
        let (mesh, report) = tilth_geometry::load_scaled(&path, scale)
            .map_err(|e| self.at(file.span(), key("file"), format!("cannot use the mesh: {e}")))?;
        let one_sided = m.one_sided.as_ref().map_or(false, |o| *o.get_ref());
        if one_sided {
            let r = tilth_geometry::validate(&mesh)
                .map_err(|e| self.at(file.span(), key("file"), format!("cannot use the mesh: {e}")))?;
            if !r.is_clean_solid() {
                let span = m.one_sided.as_ref().expect("set").span();
                return Err(self.at(
                    span,
                    key("one_sided"),
                    format!(
                        "a one-sided tool must be a closed solid with outward normals, but '{written}' is not \
                         (closed: {}, inconsistently oriented edges: {}, inside-out pieces: {}, volume {:.3e} m³); \
                         fix the mesh or remove one_sided",
                        r.closed, r.inconsistent_edges, r.inside_out_pieces, r.volume
                    ),
                ));
            }
        }
        let shape = ToolShapeDef::Mesh {
            file: written.to_string(),
            path: path.display().to_string(),
            scale,
            one_sided,
        };
        Ok(Placed::rigid(shape, mesh, report.warnings, self.rigid_pose(t, p, i)?))
    }

    fn plate(&self, t: &RawTool, pl: &PlateKeys, p: &PoseKeys, i: usize) -> R<Placed> {
        let need = |k: &str, example: &str| {
            self.near(
                t.kind.span(),
                format!("tool[{i}]"),
                format!("a tool of type \"plate\" needs '{k}', such as {k} = {example}"),
            )
        };
        let size = pl.size.as_ref().ok_or_else(|| need("size", "[\"200 mm\", \"200 mm\"]"))?.get_ref().0;
        let thickness = pl.thickness.as_ref().ok_or_else(|| need("thickness", "\"10 mm\""))?.get_ref().si;
        let n = pl.normal.as_ref().map(|d| DVec3::from_array(d.get_ref().0)).unwrap_or(DVec3::X);
        let (u, v) = plate_axes(n);
        let mesh = tilth_geometry::plate(DVec3::ZERO, u, v, size[0], size[1], thickness)
            .map_err(|e| self.near(t.kind.span(), format!("tool[{i}]"), e.to_string()))?;
        let shape = ToolShapeDef::Plate { size, thickness, normal: n.to_array() };
        Ok(Placed::rigid(shape, mesh, Vec::new(), self.rigid_pose(t, p, i)?))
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
                if !crate::resolve::pair_has_model(contacts, a, b) {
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
        for def in tools.iter_mut() {
            let (i, t) = (def.source, &raw[def.source]);
            if let Some(phases) = t.motion.as_ref().map(|m| m.get_ref()) {
                let mut last: Option<usize> = None;
                for (k, (p, d)) in phases.iter().zip(def.motion.iter_mut()).enumerate() {
                    let n = p.stage.get_ref().trim();
                    let key = format!("tool[{i}].motion[{k}].stage");
                    let Some(index) = stages.iter().position(|s| s.name == n) else {
                        let list: Vec<&str> = stages.iter().map(|s| s.name.as_str()).collect();
                        return Err(self.at(
                            p.stage.span(),
                            key,
                            format!("no stage named '{n}'; stages: {}", list.join(", ")),
                        ));
                    };
                    if last.is_some_and(|l| index <= l) {
                        return Err(self.at(
                            p.stage.span(),
                            key,
                            "motion phases must follow the stage order, one phase per stage",
                        ));
                    }
                    last = Some(index);
                    d.stage_index = index;
                }
                def.stage_index = def.motion[0].stage_index;
                def.stage = def.motion[0].stage.clone();
                def.velocity = def.motion[0].velocity;
                def.spin = def.motion[0].spin;
                continue;
            }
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
            if let (Some(l), Some(raw_lift)) = (def.lift.as_mut(), &t.lift) {
                let span = raw_lift.get_ref().stage.span();
                let key = format!("tool[{i}].lift.stage");
                let list: Vec<&str> = stages.iter().map(|s| s.name.as_str()).collect();
                let Some(k) = stages.iter().position(|s| s.name == l.stage) else {
                    return Err(self.at(
                        span,
                        key,
                        format!(
                            "no stage named '{}'; stages: {} (the tool stops and rises when that stage begins)",
                            l.stage,
                            list.join(", ")
                        ),
                    ));
                };
                if k <= index {
                    return Err(self.at(
                        span,
                        key,
                        format!(
                            "the tool lifts after its pass, so its lift stage must come after the stage it \
                             starts moving at ('{}', stage {} of {}); allowed: {}",
                            stages[index].name,
                            index + 1,
                            stages.len(),
                            if index + 1 < stages.len() {
                                list[index + 1..].join(", ")
                            } else {
                                "none: add a stage after it".to_string()
                            }
                        ),
                    ));
                }
                l.stage_index = k;
            }
        }
        Ok(())
    }

    /// A lift's stage must last until the tool is clear: a duration (or, with a fixed
    /// timestep, a step count) of at least height / speed, and no `until_ratio_average`
    /// that could end it sooner. Checked once stage durations are known (`travel` too).
    pub(crate) fn lift_stages(
        &self,
        raw: &[RawTool],
        tools: &[ToolDef],
        stages: &[Stage],
        dt: Option<f64>,
    ) -> R<()> {
        for def in tools {
            let (Some(l), Some(raw_lift)) = (&def.lift, &raw[def.source].lift) else { continue };
            let i = def.source;
            let st = &stages[l.stage_index];
            let span = raw_lift.get_ref().stage.span();
            if st.until_ratio_average.is_some() {
                return Err(self.at(
                    span,
                    format!("tool[{i}].lift.stage"),
                    format!(
                        "stage '{}' may end early (until_ratio_average), before tool '{}' is clear and the residue \
                         has settled; the stage a tool lifts in must end by its duration or steps",
                        st.name, def.name
                    ),
                ));
            }
            let lasts = match st.end {
                StageEnd::Duration(d) => Some(d),
                StageEnd::Steps(n) => dt.map(|dt| n as f64 * dt),
            };
            if let Some(d) = lasts.filter(|&d| d < l.rise_time()) {
                return Err(self.at(
                    raw_lift.get_ref().height.span(),
                    format!("tool[{i}].lift.height"),
                    format!(
                        "rising {:.1} mm at {} m/s takes {:.4} s but stage '{}' lasts {d:.4} s: the residue would be \
                         measured with the tool still rising; lengthen the stage to at least {:.4} s, lift less or \
                         faster",
                        l.height * 1e3,
                        l.speed,
                        l.rise_time(),
                        st.name,
                        l.rise_time()
                    ),
                ));
            }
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
