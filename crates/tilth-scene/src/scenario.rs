//! The resolved scenario: SI units, defaults filled in, cross-checked. It serializes to the
//! `resolved_scenario.json` of a run, so a run records exactly what it simulated.

use crate::error::{line_col, Located, SceneError};
use serde::Serialize;
use tilth_engine::MaterialId;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    /// The file as given (used in messages).
    pub source_path: String,
    /// The file's text (used in messages; not serialized).
    #[serde(skip)]
    pub text: String,
    pub simulation: Simulation,
    pub materials: Vec<MaterialDef>,
    pub contacts: Vec<ContactDef>,
    pub walls: Vec<WallDef>,
    /// Moving tools (`[[tool]]`); each is one engine wall after the `walls`.
    pub tools: Vec<ToolDef>,
    pub spheres: Vec<SphereGen>,
    pub stages: Vec<Stage>,
    /// Residue layers (`[[residue]]`), laid out at the start of their stage.
    pub residue: Vec<ResidueDef>,
    /// Residue tracers (`[tracers]`), laid out with their residue.
    pub tracers: Option<TracerDef>,
    /// Plan area and floor of the soil domain V_d (bulk density, bin report): the box of
    /// the first `bulk_density`, else the only box wall, else the spheres' extent.
    pub bin: BinAreaDef,
    pub output: Output,
    /// Rows of breakable bonded-sphere stalks (`[[stalk]]`), laid out at their stage.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stalks: Vec<crate::stalk::StalkDef>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Simulation {
    pub name: String,
    pub seed: u64,
    pub timestep: TimestepDef,
    /// Magnitude [m/s²]; gravity acts along −z.
    pub gravity: f64,
    /// Verlet skin [m]; `None`: the engine's default.
    pub skin: Option<f64>,
    /// Blow-up guard speed [m/s]; `None`: the engine's default.
    pub max_speed: Option<f64>,
    pub reorder_every: u32,
    /// PFC property inheritance (PHYSICS.md §1.6): contacts combine the materials' surface
    /// properties (series stiffness, smaller friction). Off by default.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub property_inheritance: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TimestepDef {
    /// Automatic estimate times `safety`.
    Auto { safety: f64 },
    /// Fixed step [s].
    Fixed { dt: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MaterialDef {
    pub name: String,
    /// [kg/m³]; required for materials of spheres.
    pub density: Option<f64>,
    /// Local damping α.
    pub damp: f64,
    /// PFC surface properties for property inheritance: kn, ks [N/m], fric.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kn: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ks: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fric: Option<f64>,
    #[serde(skip)]
    pub line: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    Linear,
    Linearpbond,
    #[serde(rename = "hertz_mindlin")]
    HertzMindlin,
}

/// Hertz–Mindlin (no slip) parameters of a pair; both bodies take the pair's G and ν.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HertzMindlinDef {
    /// Shear modulus G [Pa].
    pub shear_modulus: f64,
    /// Poisson's ratio ν, in (−1, 0.5).
    pub poisson: f64,
    /// Coefficient of restitution e, in (0, 1].
    pub restitution: f64,
}

/// The linear springs of a pair: the engine's type (`Fixed { kn, ks }` [N/m] or
/// `Deformability { emod, kratio }`), recorded as `{ "method": "fixed", "kn": …, "ks": … }`.
pub type LinearStiffnessDef = tilth_engine::LinearStiffness;

/// The parallel-bond springs: the engine's type (`Fixed { pb_kn, pb_ks }` [Pa/m] or
/// `Deformability { pb_emod, pb_kratio }`), recorded like [`LinearStiffnessDef`].
pub type BondStiffnessDef = tilth_engine::BondStiffness;

/// `{ "method": "fixed" | "deformability", <the two values> }`: the record of a pair of
/// springs (resolved_scenario.json, and the bin hash).
fn serialize_springs<S: serde::Serializer>(
    method: &'static str,
    fields: [(&'static str, f64); 2],
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeStruct;
    let mut m = s.serialize_struct("Springs", 3)?;
    m.serialize_field("method", method)?;
    for (k, v) in fields {
        m.serialize_field(k, &v)?;
    }
    m.end()
}

fn serialize_linear<S: serde::Serializer>(k: &LinearStiffnessDef, s: S) -> Result<S::Ok, S::Error> {
    match *k {
        LinearStiffnessDef::Fixed { kn, ks } => serialize_springs("fixed", [("kn", kn), ("ks", ks)], s),
        LinearStiffnessDef::Deformability { emod, kratio } => {
            serialize_springs("deformability", [("emod", emod), ("kratio", kratio)], s)
        }
        LinearStiffnessDef::DeformabilityEq63 { emod, kratio } => {
            serialize_springs("deformability_eq6.3", [("emod", emod), ("kratio", kratio)], s)
        }
    }
}

fn serialize_bond<S: serde::Serializer>(k: &BondStiffnessDef, s: S) -> Result<S::Ok, S::Error> {
    match *k {
        BondStiffnessDef::Fixed { pb_kn, pb_ks } => {
            serialize_springs("fixed", [("pb_kn", pb_kn), ("pb_ks", pb_ks)], s)
        }
        BondStiffnessDef::Deformability { pb_emod, pb_kratio } => {
            serialize_springs("deformability", [("pb_emod", pb_emod), ("pb_kratio", pb_kratio)], s)
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BondDef {
    #[serde(serialize_with = "serialize_bond")]
    pub stiffness: BondStiffnessDef,
    pub pb_rmul: f64,
    pub pb_mcf: f64,
    /// [Pa].
    pub pb_ten: f64,
    /// [Pa].
    pub pb_coh: f64,
    /// [rad].
    pub pb_fa: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactDef {
    pub materials: [String; 2],
    /// The two materials' ids (their places in `Scenario::materials` and the world's table).
    #[serde(skip)]
    pub material_ids: [MaterialId; 2],
    pub model: ModelKind,
    #[serde(serialize_with = "serialize_linear")]
    pub stiffness: LinearStiffnessDef,
    pub fric: f64,
    /// [m].
    pub rgap: f64,
    /// 0 absolute, 1 incremental.
    pub lin_mode: u8,
    pub dp_nratio: f64,
    pub dp_sratio: f64,
    pub dp_mode: u8,
    /// Present exactly for `linearpbond`.
    pub bond: Option<BondDef>,
    /// Present exactly for `hertz_mindlin` (the linear fields are then unused, except
    /// `fric`). Not serialized when absent, so saved-bin keys of other models keep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hertz_mindlin: Option<HertzMindlinDef>,
    #[serde(skip)]
    pub line: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum WallShapeDef {
    /// Axis-aligned box of inward-facing planes `name.xmin`, `name.xmax`, … (`name.zmax`
    /// only when closed).
    Box { min: [f64; 3], max: [f64; 3], open_top: bool },
    /// One-sided plane; spheres live on the side `normal` (unit) points to.
    Plane { point: [f64; 3], normal: [f64; 3] },
    /// Finite two-sided rectangle; `u`, `v` orthonormal, `size` the full lengths along them.
    Rect { center: [f64; 3], u: [f64; 3], v: [f64; 3], size: [f64; 2] },
    /// A rigid cylindrical container (studies.md §5.4): a vertical side of `segments` flat
    /// facets and a floor disc, open at the top, two-sided; `center` is the floor's centre.
    Cylinder { center: [f64; 3], radius: f64, height: f64, segments: u32 },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WallDef {
    pub name: String,
    pub material: String,
    #[serde(skip)]
    pub material_id: MaterialId,
    pub shape: WallShapeDef,
    /// [m/s].
    pub velocity: [f64; 3],
    #[serde(skip)]
    pub line: usize,
}

impl WallDef {
    /// Names of the engine walls this wall becomes (a box is several planes).
    pub fn engine_names(&self) -> Vec<String> {
        match &self.shape {
            WallShapeDef::Box { open_top, .. } => {
                let sides: &[&str] = if *open_top {
                    &["xmin", "xmax", "ymin", "ymax", "zmin"]
                } else {
                    &["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]
                };
                sides.iter().map(|s| format!("{}.{}", self.name, s)).collect()
            }
            _ => vec![self.name.clone()],
        }
    }
}

/// A tool's geometry as resolved (SI). The mesh itself is in [`ToolDef::mesh`].
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ToolShapeDef {
    ConcaveDisc(DiscGeometryDef),
    /// The Chapter 4 calibration blade (tool/blade.rs) [m].
    /// The Chapter 6 vane (tool/vane.rs): `blades` plates from the axis out [m].
    Vane {
        blades: u32,
        blade_width: f64,
        blade_height: f64,
        blade_thickness: f64,
        /// T_M [N·m] for the RE of T_S (Eq. 6.5).
        target_torque: Option<f64>,
    },
    /// The Chapter 6 subsoiler (tool/subsoiler.rs) [m, rad]; `depth` to its lowest point.
    Subsoiler {
        share_length: f64,
        share_angle: f64,
        share_width: f64,
        share_thickness: f64,
        shank_chord: f64,
        shank_height: f64,
        shank_width: f64,
        depth: f64,
        soil_surface: f64,
    },
    NotchedBlade {
        width: f64,
        height: f64,
        thickness: f64,
        notch_width: f64,
        notch_depth: f64,
        /// Single-bevel edge angle [rad]; 0: a square edge.
        bevel: f64,
    },
    NotchedDisc {
        #[serde(flatten)]
        disc: DiscGeometryDef,
        notches: usize,
        notch_chord: f64,
        notch_depth: f64,
        /// `"chord"` or `"rim"`: what `notch_depth` is measured from.
        notch_depth_from: String,
        /// `"arc"`, `"v"` or `"trapezoid"`.
        notch_profile: String,
        /// Trapezoid only.
        notch_bottom_width: Option<f64>,
        /// Angle of the first notch's centre line from the disc frame's +x [rad].
        notch_phase: f64,
        /// Distance of a notch's deepest point from the axis [m].
        notch_min_radius: f64,
    },
    Mesh {
        /// As written in the scenario.
        file: String,
        /// Where it was read from (relative to the scenario file's folder).
        path: String,
        /// File units → m.
        scale: f64,
        /// A closed solid with outward normals whose triangles act only on their outer
        /// side (`one_sided = true`; PHYSICS.md §6.3).
        #[serde(skip_serializing_if = "std::ops::Not::not")]
        one_sided: bool,
    },
    Plate {
        /// Full sides along u and v [m] (u horizontal in the plate, v = n × u).
        size: [f64; 2],
        thickness: f64,
        /// Plate normal in the tool's own frame (before `rotation`).
        normal: [f64; 3],
    },
}

/// A concave disc (studies.md §2.6) in SI.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiscGeometryDef {
    pub diameter: f64,
    /// The sphere radius used (given, or solved from `concavity`).
    pub sphere_radius: f64,
    pub thickness: f64,
    pub flat_centre_diameter: f64,
    /// The concavity asked for, if any.
    pub concavity: Option<f64>,
    /// Depth from the flat centre to the rim plane that the geometry has.
    pub depth_of_dish: f64,
    pub segments: usize,
    pub rings: usize,
}

/// What a disc's working depth is measured to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthReference {
    /// The lowest point of the concave face's rim circle (studies.md §1.5).
    Rim,
    /// The lowest vertex of the disc mesh (for a tilted disc the rim's back edge, lower by
    /// the rim band height × sin α).
    LowestPoint,
}

/// How a disc is placed (studies.md §1.5), in SI and radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DiscPoseDef {
    /// Tilt α as written.
    pub tilt_angle: f64,
    /// Disc angle β as written.
    pub disc_angle: f64,
    pub tilt_sign: f64,
    pub disc_angle_sign: f64,
    /// Working depth D below `soil_surface` of the point `depth_reference` names.
    pub depth: f64,
    /// `"rim"`: the lowest point of the concave face's rim circle (studies.md §1.5,
    /// z_centre = z_s − D + R cos α); `"lowest_point"`: the lowest vertex of the mesh.
    pub depth_reference: DepthReference,
    pub soil_surface: f64,
    /// x, y of the rim-circle centre at the start.
    pub start: [f64; 2],
}

/// A tool's spin rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RollingDef {
    /// |ω| = V/R about the disc axis, lowest rim point moving backward (PHYSICS.md §7.3).
    Free,
    /// V·cos β/R, same sense.
    FreeCos,
    None,
    /// A given angular velocity about the tool axis [rad/s], signed.
    Fixed {
        omega: f64,
    },
}

/// One phase of a tool's prescribed motion: from the start of stage `stage_index` until
/// the next phase's stage, the tool translates with `velocity` and spins with `spin` about
/// its centre of rotation; with `until_top_at_surface` it stops (velocity and spin zero)
/// once its highest point is at the bed surface measured when the phase began.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MotionPhaseDef {
    pub stage: String,
    pub stage_index: usize,
    /// [m/s].
    pub velocity: [f64; 3],
    /// [rad/s], a vector along the tool's axis.
    pub spin: [f64; 3],
    pub until_top_at_surface: bool,
    #[serde(skip)]
    pub line: usize,
}

/// Lifting a tool clear after its pass (`lift = { stage, height, speed }`): from the start
/// of stage `stage_index` the tool stops travelling and spinning and rises straight up at
/// `speed` until its centre of rotation is at `to_z` (its working height + `height`; the
/// last step may overshoot by `speed` × Δt), then rests there for the rest of the run.
/// With a lift the residue's "after" measurements are taken at the end of this stage.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LiftDef {
    pub stage: String,
    pub stage_index: usize,
    /// Rise of the centre of rotation above its working height [m].
    pub height: f64,
    /// [m/s], upward.
    pub speed: f64,
    /// Height of the centre of rotation at the end of the rise [m].
    pub to_z: f64,
    #[serde(skip)]
    pub line: usize,
}

impl LiftDef {
    /// The time the rise takes [s].
    pub fn rise_time(&self) -> f64 {
        self.height / self.speed
    }
}

/// A resolved `[[tool]]`: one engine wall `WallShape::Mesh`, named `name`, at index
/// `wall_index` of `World::walls`. It rests at its start pose until stage `stage_index`
/// begins, then moves with `velocity` and `spin` (about `center`, which moves with it).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ToolDef {
    pub name: String,
    pub material: String,
    #[serde(skip)]
    pub material_id: MaterialId,
    pub shape: ToolShapeDef,
    /// Disc placement (discs only).
    pub disc: Option<DiscPoseDef>,
    /// Pose of the mesh: world = rotation · local + translation; rotation as a unit
    /// quaternion [x, y, z, w].
    pub rotation: [f64; 4],
    pub translation: [f64; 3],
    /// Centre of rotation at the start (a disc's axle: the rim-circle centre) [m].
    pub center: [f64; 3],
    /// Index of the tool's wall in `World::walls`.
    pub wall_index: usize,
    /// Travel speed V [m/s] along `travel_direction`.
    pub speed: f64,
    /// Unit travel direction (+x).
    pub travel_direction: [f64; 3],
    /// Translation velocity once moving [m/s].
    pub velocity: [f64; 3],
    /// Unit axle direction in the world (a disc: its concave-face normal); constant during
    /// the run since the spin is about it. `None` for a mesh or plate without `axis`.
    pub axis: Option<[f64; 3]>,
    /// Rim radius R of a disc [m].
    pub radius: Option<f64>,
    pub rolling: RollingDef,
    /// Signed angular speed about `axis` [rad/s] (0 without spin).
    pub angular_speed: f64,
    /// Spin vector once moving [rad/s].
    pub spin: [f64; 3],
    /// `"at_depth"`: placed at its start pose before the run; `"ramp"`: a disc starts with
    /// its lowest rim point at the soil surface and descends to the working depth over
    /// `ramp_length` of travel.
    pub enter: String,
    /// With `enter = "ramp"`: (travel length, drop) of the descent [m].
    pub ramp: Option<(f64, f64)>,
    /// The stage at whose start the tool begins to move (index into `stages`).
    pub stage: String,
    pub stage_index: usize,
    /// Prescribed motion phases (`motion = [...]`), in stage order; empty: the tool moves
    /// with `velocity` and `spin` from `stage` on.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub motion: Vec<MotionPhaseDef>,
    /// Lifted clear after the pass (`lift`); `None`: the tool keeps moving to the run's end.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lift: Option<LiftDef>,
    /// Triangle-grid cell for contact detection [m].
    pub mesh_cell: f64,
    pub vertices: usize,
    pub triangles: usize,
    /// Warnings from loading a mesh file (open boundaries, dropped degenerate triangles, …).
    pub mesh_warnings: Vec<String>,
    /// The triangles in the tool's own frame [m] (not serialized).
    #[serde(skip)]
    pub mesh: std::sync::Arc<tilth_geometry::TriMesh>,
    #[serde(skip)]
    pub line: usize,
    /// The implement this tool is one disc of (a `type = "harrow"` tool's name), with the
    /// gang it sits in (0 front, 1 rear); `None` for a tool of its own.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub implement: Option<ImplementPart>,
    /// Index of the `[[tool]]` table it came from (a harrow gives several tools).
    #[serde(skip)]
    pub source: usize,
}

/// Where a disc of an implement sits in it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImplementPart {
    pub name: String,
    /// 0: front gang, 1: rear gang.
    pub gang: usize,
    /// 1-based order of engagement over the whole implement (D1 leads).
    pub number: usize,
    /// Discs per gang and their lateral spacing [m]: the working width is their product.
    pub per_gang: usize,
    pub spacing: f64,
}

impl ToolDef {
    /// The tool's triangles act only on their outer side (a one-sided CAD solid).
    pub fn one_sided(&self) -> bool {
        matches!(self.shape, ToolShapeDef::Mesh { one_sided: true, .. })
    }

    /// The axle direction as a vector (see [`ToolDef::axis`]).
    pub fn axis_vec(&self) -> Option<glam::DVec3> {
        self.axis.map(glam::DVec3::from_array)
    }

    /// The tool's world rotation.
    pub fn rotation_quat(&self) -> glam::DQuat {
        glam::DQuat::from_array(self.rotation)
    }

    /// Mesh vertices in the world at the start pose.
    pub fn world_vertices(&self) -> Vec<glam::DVec3> {
        let (q, t) = (self.rotation_quat(), glam::DVec3::from_array(self.translation));
        self.mesh.vertices.iter().map(|v| q * *v + t).collect()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RadiusDef {
    Fixed {
        radius: f64,
    },
    /// Uniform in radius over `[min, max]`.
    Uniform {
        min: f64,
        max: f64,
    },
}

impl RadiusDef {
    pub fn max(&self) -> f64 {
        match *self {
            RadiusDef::Fixed { radius } => radius,
            RadiusDef::Uniform { max, .. } => max,
        }
    }

    pub fn min(&self) -> f64 {
        match *self {
            RadiusDef::Fixed { radius } => radius,
            RadiusDef::Uniform { min, .. } => min,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ArrangementDef {
    /// Cubic grid of pitch `spacing`; sites filled bottom layer first, up to `count`.
    /// Each coordinate is displaced by up to ±`jitter`/2 of the gap `spacing − 2 r_max`.
    Lattice { spacing: f64, jitter: f64, count: Option<u64> },
    /// Non-overlapping random sequential insertion of `count` spheres.
    Random { count: u64 },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SphereGen {
    pub material: String,
    #[serde(skip)]
    pub material_id: MaterialId,
    pub radius: RadiusDef,
    pub arrangement: ArrangementDef,
    /// Region box [m]; centres stay at least one radius inside.
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// [m/s].
    pub velocity: [f64; 3],
    /// Spheres only inside the vertical cylinder inscribed in the region box.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub cylinder: bool,
    /// A box of finer spheres inside the region (`zone = { ... }`, a zoned bin).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zone: Option<SphereZone>,
    #[serde(skip)]
    pub line: usize,
}

/// `zone = { min, max, radius }` of a lattice generator: spheres of `radius` (smaller than
/// the generator's) fill the box `min`–`max`; the generator's own spheres fill the rest of
/// its region. Lattice sites of the coarse spheres whose centre lies within one coarse
/// radius of the box are left out, and fine sites are also tried in a band one coarse
/// lattice spacing wide around the box (clear of the coarse spheres), so that the two
/// lattices meet without a gap. Within the box every sphere is fine; every coarse centre
/// lies at least one coarse radius outside it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SphereZone {
    /// [m].
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// Radius of the fine spheres [m].
    pub radius: f64,
    /// Their lattice pitch [m] (2 × radius × 1.02, as a generator's default spacing).
    pub spacing: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StageEnd {
    /// Simulated seconds.
    Duration(f64),
    Steps(u64),
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BondInstall {
    /// `None`: no lower limit (any overlap).
    pub gap_min: Option<f64>,
    pub gap_max: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WallVelocity {
    /// A wall name, or `box.side` for one plane of a box.
    pub wall: String,
    /// The engine walls it names (a box: all its planes), as indices into `World::walls`.
    #[serde(skip)]
    pub wall_indices: Vec<usize>,
    pub velocity: [f64; 3],
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DampChange {
    pub material: String,
    #[serde(skip)]
    pub material_id: MaterialId,
    pub damp: f64,
    #[serde(skip)]
    pub line: usize,
}

/// One depth layer: spheres whose centre is above `above` [m] (and below the layers
/// listed before it) take `material`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LayerDef {
    pub material: String,
    #[serde(skip)]
    pub material_id: MaterialId,
    /// Absolute layers: the height [m]; depth layers: −∞ (unused).
    #[serde(skip_serializing_if = "is_unset_height")]
    pub above: f64,
    /// Depth layers: [from, to] below the surface [m] (the trim height in force, else the
    /// measured bed surface when the layers are laid).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth: Option<[f64; 2]>,
}

fn is_unset_height(a: &f64) -> bool {
    a.is_infinite()
}

impl LayerDef {
    /// The material of the layer holding height `z` among `layers` (all absolute or all
    /// by depth below `surface`): absolute, the first whose `above` lies below z; by
    /// depth, the first whose range reaches below z (the top layer takes anything above
    /// the surface, the bottom one anything deeper).
    pub fn material_at(layers: &[LayerDef], z: f64, surface: f64) -> Option<MaterialId> {
        Self::index_at(layers, z, surface).map(|k| layers[k].material_id)
    }

    /// The index of the layer holding height `z` (see [`LayerDef::material_at`]).
    pub fn index_at(layers: &[LayerDef], z: f64, surface: f64) -> Option<usize> {
        match layers.first()?.depth {
            None => layers.iter().position(|l| z > l.above),
            Some(_) => {
                let d = surface - z;
                let last = layers.len() - 1;
                layers
                    .iter()
                    .enumerate()
                    .position(|(k, l)| k == last || d < l.depth.map_or(f64::INFINITY, |r| r[1]))
            }
        }
    }
}

/// The bin's plan area and floor for the soil-domain volume V_d.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "from", rename_all = "snake_case")]
pub enum BinAreaDef {
    /// The inside of a `box` wall: x–y extent and floor from `min`/`max`.
    Box { wall: String, min: [f64; 3], max: [f64; 3] },
    /// The spheres' own x–y extent (centres ± radius) and lowest point.
    Spheres,
    /// The inside of a `cylinder` wall: plan area πR², floor at its centre's z.
    Cylinder { wall: String, center: [f64; 3], radius: f64 },
}

/// `fix_outside`: at the start of the stage the spheres of `material` whose centre lies
/// farther than `radius` from the vertical axis through `center` are held (translation and
/// rotation fixed, velocity and spin zeroed) for the rest of the run: a rough, rigid
/// container wall of the bed's own spheres (the vane model's cup, docs/studies/ch6.md).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FixOutsideDef {
    pub material: String,
    #[serde(skip)]
    pub material_id: MaterialId,
    pub radius: f64,
    pub center: [f64; 2],
}

/// Eq. 6.2: set the particle density of `materials` so that their spheres' mass over the
/// soil domain V_d is `target`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BulkDensityDef {
    pub materials: Vec<String>,
    #[serde(skip)]
    pub material_ids: Vec<MaterialId>,
    /// Target dry bulk density [kg/m³].
    pub target: f64,
    pub area: BinAreaDef,
    /// The trim height (top of V_d) [m]: this stage's or the latest earlier `delete_above`;
    /// `None` (a cylinder bin without trim): the settled bed surface measured then.
    pub height: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stage {
    pub name: String,
    pub end: StageEnd,
    /// `travel = …`: the stage lasts while its tools cover this distance (the duration is
    /// travel / speed of the tools that start moving at it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub travel: Option<f64>,
    pub until_ratio_average: Option<f64>,
    pub delete_above: Option<f64>,
    /// Depth layers, highest first (empty: none).
    pub layers: Vec<LayerDef>,
    pub bulk_density: Option<BulkDensityDef>,
    pub install_bonds: Option<BondInstall>,
    pub reset_linear_force: bool,
    /// `fix_outside`: spheres held from this stage on (see [`FixOutsideDef`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fix_outside: Option<FixOutsideDef>,
    pub wall_velocity: Vec<WallVelocity>,
    pub damp: Vec<DampChange>,
    /// Builds the soil bin: the world after the last such stage is saved and reused by any
    /// scenario with the same bin (see `bin_hash`).
    pub bin: bool,
    #[serde(skip)]
    pub line: usize,
}

/// The springs that tie a standing piece's base (the lower end of its axis segment) to
/// its `spheres` nearest soil spheres (engine `anchors.rs`): each spring takes an equal
/// share of the stiffness and strength; its dashpot is `damping` × 2√(k m_eff).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AnchorSpringDef {
    /// Total stiffness [N/m].
    pub stiffness: f64,
    /// Total strength [N] (infinite: never breaks).
    pub strength: f64,
    pub spheres: usize,
    pub damping: f64,
}

/// A layer of rigid residue pieces (crop residue segments, PHYSICS.md §6.2).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResidueDef {
    pub name: String,
    pub material: String,
    #[serde(skip)]
    pub material_id: MaterialId,
    /// Piece radius r = D/2 [m].
    pub radius: f64,
    /// Overall piece length L [m].
    pub length: f64,
    /// Pieces laid out: as given, or derived from `requested_mass`.
    pub count: u64,
    /// Total mass asked for [kg] (with `mass = …`).
    pub requested_mass: Option<f64>,
    /// Mass of one piece [kg] and of the layer (`count` pieces).
    pub piece_mass: f64,
    pub total_mass: f64,
    /// Plan area [x, y] corners [m]; whole pieces lie inside it.
    pub min: [f64; 2],
    pub max: [f64; 2],
    /// Gap between the soil top and the pieces' undersides when laid out [m].
    pub drop_gap: f64,
    /// Heading of the axis from +x [rad]; `None`: random.
    pub heading: Option<f64>,
    /// "cylinder" (default: the thesis's rigid cylinders) or "capsule".
    pub mass_model: String,
    pub stage: String,
    pub stage_index: usize,
    #[serde(skip)]
    pub line: usize,
    /// Stood upright with the base `embed` below the local soil top (standing stubble).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub standing: bool,
    pub embed: f64,
    /// Anchoring of standing pieces by the soil alone (no bond or spring): with `socket`
    /// the soil spheres that overlap a piece's embedded part are removed when it is laid
    /// out, so it starts in a socket held by the spheres around it; `false` leaves the
    /// overlaps (the soil pushes the base out).
    pub socket: bool,
    /// Standing pieces also tied to the soil by springs (`anchor = "spring"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spring: Option<AnchorSpringDef>,
    /// Lying pieces stack in further layers (2r apart) once a layer has no room.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub stack: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<RowsDef>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracer_line: Option<TracerLineDef>,
}

/// Rows of residue, centred in the layer's area (SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RowsDef {
    pub count: u64,
    pub spacing: f64,
    /// true: rows across travel (row lines x = const); false: along travel (y = const).
    pub lateral: bool,
    pub width: f64,
}

impl RowsDef {
    /// The row lines' coordinates (x for lateral rows, y for rows along travel) about `centre`.
    pub fn lines(&self, centre: f64) -> Vec<f64> {
        let n = self.count as f64;
        (0..self.count).map(|k| centre + (k as f64 - 0.5 * (n - 1.0)) * self.spacing).collect()
    }
}

/// Standing tracers T0 … T(n−1) of a standing layer: plan positions start + k·spacing·side.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TracerLineDef {
    pub start: [f64; 2],
    pub count: u64,
    pub spacing: f64,
    /// +1: toward +y (left), −1: toward −y (right).
    pub side: f64,
}

impl TracerLineDef {
    pub fn positions(&self) -> Vec<[f64; 2]> {
        (0..self.count)
            .map(|k| [self.start[0], self.start[1] + self.side * self.spacing * k as f64])
            .collect()
    }
}

/// Residue tracers (studies.md §2.8): pieces like `residue`'s, laid out with it, at
/// `distances` from the front point A of `tool`'s contact contour with the soil surface.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TracerDef {
    pub residue: String,
    pub tool: String,
    /// `residue` and `tool` as indices into `Scenario::residue` and `Scenario::tools`.
    #[serde(skip)]
    pub residue_index: usize,
    #[serde(skip)]
    pub tool_index: usize,
    pub distances: Vec<f64>,
    /// "throw" (the disc's concave side), "left" (+y) or "right" (−y).
    pub side: String,
    /// Axis heading from +x [rad] (0: along travel).
    pub heading: f64,
    /// Disc travel from its start at which the contour is taken [m].
    pub at_travel: f64,
    #[serde(skip)]
    pub line: usize,
}

/// The orthographic top view for residue cover and incorporation (studies.md §2.9).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopViewDef {
    /// Pixel size [m].
    pub pixel: f64,
    pub min: [f64; 2],
    pub max: [f64; 2],
}

/// A kind of particle-field picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PictureMap {
    /// Stalk particles coloured by speed.
    StalkSpeed,
    /// Soil particles coloured by their contact-force sum, the highest highlighted.
    SoilForce,
}

/// Orthographic directions of the pictures (`"top"`, `"side"`, `"front"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PictureView {
    Top,
    Side,
    Front,
}

/// Pictures drawn through `tilth_measure::render` at chosen instants (`[output.pictures]`;
/// on by default with stalks: both maps, top and side, at every cut and at the end).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PicturesDef {
    /// At the first force sample where each stalk is fully cut.
    pub at_cuts: bool,
    /// Of the final state, at the end of the run.
    pub at_end: bool,
    /// Simulated times [s], increasing: drawn at the first progress report at or after each.
    pub times: Vec<f64>,
    pub maps: Vec<PictureMap>,
    pub views: Vec<PictureView>,
    /// Pixel size [m]; `None`: `width` pixels across the plot.
    pub pixel: Option<f64>,
    pub width: u32,
    /// Share of soil particles with the largest contact-force sum drawn highlighted.
    pub high_force_share: f64,
    /// Side and front views are sections of this thickness [m] through the first tool's
    /// centre (the bodies' centre without tools).
    pub section_thickness: f64,
    /// Tool triangles drawn (in a section, those whose centroid lies in it).
    pub tools: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Output {
    /// Top view before and after the tool's pass (default: over the first residue layer's
    /// area at 1 mm; `None` without residue).
    pub topview: Option<TopViewDef>,
    /// Particle-field pictures (`None`: none; default with stalks, see [`PicturesDef`]).
    pub pictures: Option<PicturesDef>,
    /// Sampling interval of history.csv [s]; `None`: 1/200 of the run's planned duration.
    pub interval: Option<f64>,
    /// Sampling interval of the tool forces in forces.csv [s] (default 1 ms, at most 1/65 s).
    pub force_interval: f64,
    /// Simulated time between VTK frames [s]; `None`: 1/50 of the run's planned duration.
    pub frame_interval: Option<f64>,
    /// Wall-clock time between checkpoints [s] (default 10 min; also at each stage end and
    /// on Ctrl-C).
    pub checkpoint_every: f64,
    /// Part of each tool's travel the steady-state forces are averaged over, as fractions
    /// (from, to) of the distance covered; default the middle half (0.25, 0.75).
    pub steady_window: (f64, f64),
    /// The cross-section and cover behind a harrow (present when a `type = "harrow"` tool is).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub harrow: Option<HarrowOutputDef>,
}

/// `[output] harrow`: where and how the soil profiles behind a harrow are taken (SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HarrowOutputDef {
    /// Distance of the cross-section behind the rear gang's centre at the end (default 300 mm).
    pub section_behind: f64,
    /// Thickness of the slice along travel (default one coarse sphere diameter).
    pub slice: f64,
    /// Width of the lateral bins (default 10 mm).
    pub bin: f64,
    /// Disturbed: moved more than this since the harrow's stage began (default 5 mm) ...
    pub displacement: f64,
    /// ... or, the other rule, faster than this (default 0.01 m/s).
    pub speed: f64,
    /// Side of the square residue-cover window (default 600 mm).
    pub window: f64,
    /// Pixel of the cover top views (default 1 mm).
    pub pixel: f64,
}

impl Scenario {
    /// Number of leading stages that build the soil bin (`bin = true`).
    pub fn bin_stages(&self) -> usize {
        self.stages.iter().take_while(|s| s.bin).count()
    }

    /// Identity of the soil bin this scenario builds: a hash of everything the bin stages
    /// depend on (simulation settings, materials, contacts, walls, sphere generators, the
    /// bin stages, and how many tools there are), not of the tools' geometry or motion or
    /// of later stages, nor of bond parameters when no bin stage installs bonds. `None`
    /// without bin stages.
    pub fn bin_hash(&self) -> Option<String> {
        let n = self.bin_stages();
        if n == 0 {
            return None;
        }
        let sim = &self.simulation;
        // only what the soil and the walls are made of matters to the bin (not residue)
        let used: Vec<&str> = self
            .spheres
            .iter()
            .map(|g| g.material.as_str())
            .chain(self.stages[..n].iter().flat_map(|st| st.layers.iter().map(|l| l.material.as_str())))
            .chain(self.walls.iter().map(|w| w.material.as_str()))
            .chain(self.tools.iter().map(|t| t.material.as_str()))
            .collect();
        let materials: Vec<&MaterialDef> =
            self.materials.iter().filter(|m| used.contains(&m.name.as_str())).collect();
        let contacts: Vec<&ContactDef> =
            self.contacts.iter().filter(|c| c.materials.iter().all(|m| used.contains(&m.as_str()))).collect();
        // one bin serves every bond strength (a σ sweep) when no bin stage installs bonds;
        // the key of a bin whose stages do install bonds is unchanged
        let contacts = contacts_key(&contacts, self.bonds_before(n));
        let key = serde_json::json!({
            "format": 1,
            "simulation": [sim.seed, serde_json::to_value(&sim.timestep).ok(), sim.gravity, sim.skin, sim.max_speed, sim.reorder_every],
            "materials": materials,
            "contacts": contacts,
            "walls": &self.walls,
            "spheres": &self.spheres,
            "stages": &self.stages[..n],
            "tools": self.tools.len(),
        });
        let text = key.to_string();
        Some(format!("{:016x}", tilth_engine::hash::fnv1a64(text.as_bytes())))
    }

    /// Whether bonds can exist before stage `n` begins: a stage before it installs them, or
    /// the scenario lays out bonded stalks (their bonds come with their stage).
    fn bonds_before(&self, n: usize) -> bool {
        !self.stalks.is_empty() || self.stages[..n].iter().any(|st| st.install_bonds.is_some())
    }

    /// Identity of everything the first `n` stages of a run depend on, so a run can start
    /// from another scenario's checkpoint taken when stage `n` was about to begin (a
    /// sweep forked from one settled or inserted bed) only when both agree on it: the
    /// whole scenario but its name, its outputs, the stages from `n` on, the tools' motion
    /// from stage `n` on and (when no bonds exist before stage `n`) the bond parameters.
    pub fn fork_key(&self, n: usize) -> String {
        let n = n.min(self.stages.len());
        let mut simulation = serde_json::to_value(&self.simulation).unwrap_or_default();
        simulation["name"] = serde_json::Value::Null;
        let contacts: Vec<&ContactDef> = self.contacts.iter().collect();
        let tools: Vec<serde_json::Value> = self
            .tools
            .iter()
            .map(|t| {
                let mut v = serde_json::to_value(t).unwrap_or_default();
                let later = |x: &serde_json::Value| {
                    x.get("stage_index").and_then(|i| i.as_u64()).is_some_and(|i| i as usize >= n)
                };
                if let Some(m) = v.get_mut("motion").and_then(|m| m.as_array_mut()) {
                    m.retain(|p| !later(p));
                }
                if v.get("lift").is_some_and(later) {
                    v["lift"] = serde_json::Value::Null;
                }
                if t.stage_index >= n {
                    for k in ["velocity", "spin", "angular_speed", "speed", "stage", "stage_index"] {
                        v[k] = serde_json::Value::Null;
                    }
                }
                v
            })
            .collect();
        let key = serde_json::json!({
            "format": 1,
            "simulation": simulation,
            "materials": &self.materials,
            "contacts": contacts_key(&contacts, self.bonds_before(n)),
            "walls": &self.walls,
            "tools": tools,
            "spheres": &self.spheres,
            "stages": &self.stages[..n],
            "residue": &self.residue,
            "tracers": &self.tracers,
            "stalks": &self.stalks,
            "bin": &self.bin,
        });
        format!("{:016x}", tilth_engine::hash::fnv1a64(key.to_string().as_bytes()))
    }

    /// An error at `line` of this scenario's file.
    pub fn error_at(&self, line: usize, key: impl Into<String>, message: impl Into<String>) -> SceneError {
        SceneError::Scenario(Box::new(Located {
            file: self.source_path.clone(),
            line,
            column: 1,
            key: key.into(),
            value: None,
            message: message.into(),
        }))
    }

    /// An error at byte offset `at` of the text.
    pub fn error_at_offset(
        &self,
        at: usize,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> SceneError {
        let (line, column) = line_col(&self.text, at);
        SceneError::Scenario(Box::new(Located {
            file: self.source_path.clone(),
            line,
            column,
            key: key.into(),
            value: None,
            message: message.into(),
        }))
    }

    /// Planned simulated duration [s]: the stages given by duration, plus those given in
    /// steps when the timestep is fixed (stages in steps under an automatic timestep have no
    /// known duration and are not counted).
    pub fn planned_duration(&self) -> f64 {
        self.stages.iter().map(|st| self.planned_stage_duration(st)).sum()
    }

    /// Simulated time a stage is planned to take [s]: its duration, or its steps at a fixed
    /// timestep (0 for steps at an automatic one, which are not known in advance).
    pub fn planned_stage_duration(&self, st: &Stage) -> f64 {
        match (st.end, self.simulation.timestep) {
            (StageEnd::Duration(t), _) => t,
            (StageEnd::Steps(n), TimestepDef::Fixed { dt }) => n as f64 * dt,
            (StageEnd::Steps(_), TimestepDef::Auto { .. }) => 0.0,
        }
    }

    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }

    pub fn tool(&self, name: &str) -> Option<&ToolDef> {
        self.tools.iter().find(|t| t.name == name)
    }

    pub fn has_contact(&self, a: &str, b: &str) -> bool {
        crate::resolve::pair_has_model(&self.contacts, a, b)
    }
}

/// The contacts as a key: with `bonds_matter` false every bond's parameters read as one
/// placeholder (bond parameters act only on bonded pairs, so they cannot shape a world
/// without bonds).
fn contacts_key(contacts: &[&ContactDef], bonds_matter: bool) -> serde_json::Value {
    let mut v = serde_json::to_value(contacts).unwrap_or_default();
    if !bonds_matter {
        for c in v.as_array_mut().into_iter().flatten() {
            if let Some(b) = c.get_mut("bond").filter(|b| !b.is_null()) {
                *b = serde_json::Value::Bool(true);
            }
        }
    }
    v
}
