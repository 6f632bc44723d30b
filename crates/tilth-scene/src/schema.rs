//! The scenario file as written: raw serde structs, strict (unknown keys are errors), with
//! units and ranges checked while deserializing. Fields needed by the cross-checks of
//! `resolve` keep their place in the file (`Spanned`).

use crate::units::*;
use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;
use std::fmt;
use toml::Spanned;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    pub simulation: Option<RawSimulation>,
    #[serde(default)]
    pub material: Vec<RawMaterial>,
    #[serde(default)]
    pub contact: Vec<RawContact>,
    #[serde(default)]
    pub wall: Vec<RawWall>,
    #[serde(default)]
    pub tool: Vec<RawTool>,
    #[serde(default)]
    pub spheres: Vec<RawSpheres>,
    #[serde(default)]
    pub stage: Vec<RawStage>,
    #[serde(default)]
    pub residue: Vec<RawResidue>,
    pub tracers: Option<Spanned<RawTracers>>,
    pub output: Option<RawOutput>,
    #[serde(default)]
    pub stalk: Vec<RawStalk>,
}

/// A row of breakable stalks of bonded spheres (`[[stalk]]`, studies.md §3.5).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStalk {
    pub name: Spanned<String>,
    /// The stalk spheres' material: its own, used by no other body.
    pub material: Spanned<String>,
    pub diameter: Spanned<PositiveLength>,
    pub length: Spanned<PositiveLength>,
    pub sphere_diameter: Spanned<PositiveLength>,
    /// Spheres per stalk.
    pub spheres: Spanned<u64>,
    /// Stalks in the row (default 1).
    pub count: Option<Spanned<u64>>,
    /// Distance between neighbouring stalks' centres along +x (default 50 mm).
    pub spacing: Option<Spanned<PositiveLength>>,
    /// Plan position [x, y] of the first stalk's centre.
    pub start: Spanned<Vec2Q<Length>>,
    /// "lateral" (along y, default), "travel" (along x) or a heading angle from +x.
    pub axis: Option<Spanned<String>>,
    /// Height of the surface the stalks rest on; default the top of the spheres below.
    pub rest_on: Option<Spanned<LengthQ>>,
    pub drop_gap: Option<Spanned<NonNegativeLength>>,
    /// Largest contact gap bonded (default 5 % of the sphere diameter).
    pub bond_gap: Option<Spanned<NonNegativeLength>>,
    /// Bound on the largest initial overlap, as a share of the sphere diameter.
    pub max_overlap: Option<Spanned<Fraction>>,
    /// Outcomes: share of the particles each of two pieces must hold for "fully cut".
    pub cut_share: Option<Spanned<Fraction>>,
    /// Outcomes: share of one cross-section's bonds broken for "partially cut".
    pub partial_share: Option<Spanned<Fraction>>,
    /// Outcomes: the stalk-particle speed indicator of a cut (default 2 m/s).
    pub cut_speed: Option<Spanned<PositiveSpeed>>,
    pub stage: Spanned<String>,
}

/// A layer of rigid residue pieces spread over an area (`[[residue]]`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawResidue {
    pub name: Spanned<String>,
    pub material: Spanned<String>,
    pub diameter: Spanned<PositiveLength>,
    pub length: Spanned<PositiveLength>,
    pub count: Option<Spanned<u64>>,
    pub mass: Option<Spanned<PositiveMass>>,
    /// Plan area [x, y] corners.
    pub min: Spanned<Vec2Q<Length>>,
    pub max: Spanned<Vec2Q<Length>>,
    /// Gap between the soil top and the pieces' undersides when they are laid out.
    pub drop_gap: Option<Spanned<NonNegativeLength>>,
    /// "random" (horizontal, random heading) or a heading angle from +x.
    pub orientation: Option<Spanned<String>>,
    pub mass_model: Option<Spanned<String>>,
    pub stage: Spanned<String>,
    /// Stood upright (standing stubble, studies.md §4.4) instead of lying.
    pub standing: Option<Spanned<bool>>,
    /// How deep a standing piece's base goes below the local soil top (default 10 mm).
    pub embed: Option<Spanned<NonNegativeLength>>,
    /// How a standing piece is held: "socket" (default: soil spheres overlapping its
    /// embedded part are removed, the rest hold it), "spring" (a socket, and the base tied
    /// to its nearest soil spheres by `spring`) or "none" (left overlapping).
    pub anchor: Option<Spanned<String>>,
    /// With `anchor = "spring"`: the spring of each standing piece.
    pub spring: Option<Spanned<RawAnchorSpring>>,
    /// Lying pieces that find no room in one layer start another on top (default false).
    pub stack: Option<Spanned<bool>>,
    /// Pieces placed along rows instead of anywhere in the area.
    pub rows: Option<Spanned<RawRows>>,
    /// Standing tracers T0, T1, … in a line across travel (studies.md §4.7).
    pub tracer_line: Option<Spanned<RawTracerLine>>,
}

/// `spring = { stiffness = "200 N/m", strength = "2 N", spheres = 3, damping = 0.2 }`:
/// the base of a standing piece tied to its `spheres` nearest soil spheres, the totals
/// shared equally among them; `damping` is a share of the critical dashpot.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAnchorSpring {
    pub stiffness: Spanned<PositiveStiffness>,
    pub strength: Option<Spanned<PositiveForce>>,
    pub spheres: Option<Spanned<u64>>,
    pub damping: Option<Spanned<NonNegativeNum>>,
}

/// `rows = { count = 5, spacing = "285 mm", along = "lateral", width = "0 mm" }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRows {
    pub count: Spanned<u64>,
    pub spacing: Spanned<PositiveLength>,
    /// "lateral": rows across travel (lines of constant x); "travel": along it (constant y).
    pub along: Spanned<String>,
    /// Band around each row line that piece centres fall in (default 0: on the line).
    pub width: Option<Spanned<NonNegativeLength>>,
}

/// `tracer_line = { start = ["x", "y"], count = 8, spacing = "95 mm", toward = "right" }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTracerLine {
    pub start: Spanned<Vec2Q<Length>>,
    pub count: Spanned<u64>,
    pub spacing: Option<Spanned<PositiveLength>>,
    /// "right" (−y, default) or "left" (+y).
    pub toward: Option<Spanned<String>>,
}

/// Residue tracers placed relative to a disc's contact contour (`[tracers]`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTracers {
    /// The `[[residue]]` whose pieces the tracers copy (material, diameter, length).
    pub residue: Spanned<String>,
    pub tool: Spanned<String>,
    pub distances: Spanned<Vec<Spanned<NonNegativeLength>>>,
    /// "throw" (the concave side, default), "left" (+y) or "right" (−y).
    pub side: Option<Spanned<String>>,
    /// "travel" (axis along x, default), "lateral" (along y) or a heading angle.
    pub orientation: Option<Spanned<String>>,
    /// Disc travel from its start at which the contour is taken (default 0.6 m).
    pub at_travel: Option<Spanned<NonNegativeLength>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSimulation {
    pub name: Option<Spanned<String>>,
    pub seed: Option<u64>,
    pub timestep: Option<Spanned<RawTimestep>>,
    pub timestep_safety: Option<Spanned<Num<UnitOpenClosed>>>,
    pub gravity: Option<NonNegativeAcceleration>,
    pub skin: Option<PositiveLength>,
    pub max_speed: Option<PositiveSpeed>,
    pub reorder_every: Option<u32>,
    /// PFC property inheritance from `[[material]]` surface properties (PHYSICS.md §1.6).
    pub property_inheritance: Option<Spanned<bool>>,
}

/// `"auto"` or a positive time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RawTimestep {
    Auto,
    Fixed(f64),
}

struct TimestepVisitor;

impl<'de> Visitor<'de> for TimestepVisitor {
    type Value = RawTimestep;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "\"auto\" or {}", expectation::<Time>())
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<RawTimestep, E> {
        if s.trim() == "auto" {
            return Ok(RawTimestep::Auto);
        }
        match parse_quantity::<Time>(s) {
            Ok(dt) if dt > 0.0 => Ok(RawTimestep::Fixed(dt)),
            Ok(_) => Err(E::custom(format!(
                "must be positive (\"auto\" or {}), got \"{s}\"",
                expectation::<Time>()
            ))),
            Err(_) => Err(E::custom(format!("expected \"auto\" or {}, got \"{s}\"", expectation::<Time>()))),
        }
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawTimestep, E> {
        Err(E::custom(format!(
            "expected \"auto\" or {}, got {v} (a plain number: write it with a unit, as a string)",
            expectation::<Time>()
        )))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawTimestep, E> {
        self.visit_f64(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawTimestep, E> {
        self.visit_f64(v as f64)
    }
}

impl<'de> Deserialize<'de> for RawTimestep {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(TimestepVisitor)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMaterial {
    pub name: Spanned<String>,
    pub density: Option<PositiveDensity>,
    pub damp: Option<Fraction>,
    /// PFC surface properties (ball/wall `kn`, `ks`, `fric`), only with
    /// `[simulation] property_inheritance = true`.
    pub kn: Option<Spanned<NonNegativeStiffness>>,
    pub ks: Option<Spanned<NonNegativeStiffness>>,
    pub fric: Option<Spanned<NonNegativeNum>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawModel {
    #[serde(rename = "linear")]
    Linear,
    #[serde(rename = "linearpbond")]
    LinearPbond,
    #[serde(rename = "hertz_mindlin")]
    HertzMindlin,
}

/// `pb_from = { file = "calibrated_sigma.toml", layers = ["L1", "L2"], weighted = false }`:
/// the bond strength σ = τ of a contact taken from a calibrated-parameters file (its
/// `[[layer]]` tables with `name`, `depth = [from, to]` and `sigma`), the mean over
/// `layers` (arithmetic, or weighted by layer thickness).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStrengthFrom {
    pub file: String,
    pub layers: Vec<String>,
    #[serde(default)]
    pub weighted: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawContact {
    pub materials: Spanned<Vec<Spanned<String>>>,
    pub model: Spanned<RawModel>,
    pub kn: Option<Spanned<NonNegativeStiffness>>,
    pub ks: Option<Spanned<NonNegativeStiffness>>,
    pub emod: Option<Spanned<PositivePressure>>,
    pub kratio: Option<Spanned<PositiveNum>>,
    /// Which modulus-to-stiffness form `emod` goes through: "pfc" (default) or "eq6.3".
    pub deformability: Option<Spanned<String>>,
    pub fric: Option<NonNegativeNum>,
    pub rgap: Option<LengthQ>,
    pub lin_mode: Option<IntIn<0, 1>>,
    pub dp_nratio: Option<NonNegativeNum>,
    pub dp_sratio: Option<NonNegativeNum>,
    pub dp_mode: Option<IntIn<0, 3>>,
    pub pb_kn: Option<Spanned<NonNegativeStiffnessPerArea>>,
    pub pb_ks: Option<Spanned<NonNegativeStiffnessPerArea>>,
    pub pb_emod: Option<Spanned<PositivePressure>>,
    pub pb_kratio: Option<Spanned<PositiveNum>>,
    pub pb_rmul: Option<Spanned<PositiveNum>>,
    pub pb_mcf: Option<Spanned<Num<UnitClosed>>>,
    pub pb_ten: Option<Spanned<NonNegativePressure>>,
    pub pb_coh: Option<Spanned<NonNegativePressure>>,
    /// σ = τ from a calibrated-parameters file (instead of pb_ten and pb_coh).
    pub pb_from: Option<Spanned<RawStrengthFrom>>,
    pub pb_fa: Option<Spanned<NonNegativeAngle>>,
    pub shear_modulus: Option<Spanned<PositivePressure>>,
    pub poisson: Option<Spanned<Num>>,
    pub restitution: Option<Spanned<Num<UnitOpenClosed>>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawWallType {
    #[serde(rename = "box")]
    Box,
    #[serde(rename = "plane")]
    Plane,
    #[serde(rename = "rect")]
    Rect,
    #[serde(rename = "cylinder")]
    Cylinder,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWall {
    pub name: Spanned<String>,
    pub material: Spanned<String>,
    #[serde(rename = "type")]
    pub kind: Spanned<RawWallType>,
    pub min: Option<Spanned<Vec3Q<Length>>>,
    pub max: Option<Spanned<Vec3Q<Length>>>,
    pub open_top: Option<Spanned<bool>>,
    pub point: Option<Spanned<Vec3Q<Length>>>,
    pub normal: Option<Spanned<Direction>>,
    pub center: Option<Spanned<Vec3Q<Length>>>,
    pub u: Option<Spanned<Direction>>,
    pub v: Option<Spanned<Direction>>,
    pub size: Option<Spanned<Size2>>,
    pub radius: Option<Spanned<PositiveLength>>,
    pub height: Option<Spanned<PositiveLength>>,
    pub segments: Option<Spanned<u32>>,
    pub velocity: Option<Vec3Q<Speed>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawToolType {
    #[serde(rename = "concave_disc")]
    ConcaveDisc,
    #[serde(rename = "notched_disc")]
    NotchedDisc,
    #[serde(rename = "mesh")]
    Mesh,
    #[serde(rename = "plate")]
    Plate,
    #[serde(rename = "notched_blade")]
    NotchedBlade,
    /// A tandem disc harrow (one or two gangs of discs on one carriage; tool/harrow.rs).
    #[serde(rename = "harrow")]
    Harrow,
    #[serde(rename = "vane")]
    Vane,
    #[serde(rename = "subsoiler")]
    Subsoiler,
}

/// The edge of a harrow disc: plain or notched (studies.md §4.6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawDiscEdge {
    #[serde(rename = "plain")]
    Plain,
    #[serde(rename = "notched")]
    Notched,
}

/// A lateral side: +y (`left` of +x travel) or −y (`right`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawSide {
    #[serde(rename = "left")]
    Left,
    #[serde(rename = "right")]
    Right,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawNotchProfile {
    #[serde(rename = "arc")]
    Arc,
    #[serde(rename = "v")]
    V,
    #[serde(rename = "trapezoid")]
    Trapezoid,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawNotchDepthFrom {
    #[serde(rename = "chord")]
    Chord,
    #[serde(rename = "rim")]
    Rim,
}

/// What a disc's working depth is measured to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawDepthReference {
    /// The lowest point of the concave face's rim circle (studies.md §1.5).
    #[serde(rename = "rim")]
    Rim,
    /// The lowest vertex of the disc mesh (the rim's back edge included).
    #[serde(rename = "lowest_point")]
    LowestPoint,
}

/// `{ axis = [0, 0, 1], angle = "30 deg" }`: a rotation of the tool's own frame.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRotation {
    pub axis: Direction,
    pub angle: AngleQ,
}

/// How a tool spins: `"free"`, `"free_cos"`, `"none"` or an angular velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RawRolling {
    Free,
    FreeCos,
    None,
    /// Signed, about the tool's axis [rad/s].
    Fixed(f64),
}

const ROLLING_ALLOWED: &str = "\"free\" (|ω| = V/R), \"free_cos\" (V·cos β/R), \"none\" or";

struct RollingVisitor;

impl<'de> Visitor<'de> for RollingVisitor {
    type Value = RawRolling;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{ROLLING_ALLOWED} {}", expectation::<AngularVelocity>())
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<RawRolling, E> {
        match s.trim() {
            "free" => return Ok(RawRolling::Free),
            "free_cos" => return Ok(RawRolling::FreeCos),
            "none" => return Ok(RawRolling::None),
            _ => {}
        }
        match parse_quantity::<AngularVelocity>(s) {
            Ok(w) => Ok(RawRolling::Fixed(w)),
            Err(_) => Err(E::custom(format!(
                "expected {ROLLING_ALLOWED} {}, got \"{s}\"",
                expectation::<AngularVelocity>()
            ))),
        }
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawRolling, E> {
        Err(E::custom(format!(
            "expected {ROLLING_ALLOWED} {}, got {v} (a plain number: write it with a unit, as a string)",
            expectation::<AngularVelocity>()
        )))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawRolling, E> {
        self.visit_f64(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawRolling, E> {
        self.visit_f64(v as f64)
    }
}

impl<'de> Deserialize<'de> for RawRolling {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(RollingVisitor)
    }
}

/// A `[[tool]]`: a moving rigid tool (disc, mesh file or plate). The keys every tool takes
/// are read here; the others are kept with their places in `entries` until `resolve` sorts
/// them into the key groups of the tool's kind (`tool::kinds::RawToolKind`), which refuses
/// a key the kind does not take.
#[derive(Debug)]
pub struct RawTool {
    pub name: Spanned<String>,
    pub material: Spanned<String>,
    pub kind: Spanned<RawToolType>,
    pub speed: Option<Spanned<NonNegativeSpeed>>,
    pub rolling: Option<Spanned<RawRolling>>,
    pub enter: Option<Spanned<String>>,
    pub ramp_length: Option<Spanned<PositiveLength>>,
    pub stage: Option<Spanned<String>>,
    pub mesh_cell: Option<Spanned<PositiveLength>>,
    /// Motion phases (instead of `speed`/`stage`/`rolling`): each from its stage on.
    pub motion: Option<Spanned<Vec<RawMotionPhase>>>,
    /// Lifting the tool clear after its pass (`lift = { stage, height, speed }`).
    pub lift: Option<Spanned<RawLift>>,
    /// The kind-specific keys as written, in file order.
    pub entries: Vec<crate::tool::kinds::Entry>,
}

/// Keys every tool takes, whatever its kind.
pub const TOOL_COMMON_KEYS: &[&str] = &[
    "name",
    "material",
    "type",
    "speed",
    "rolling",
    "enter",
    "ramp_length",
    "stage",
    "mesh_cell",
    "motion",
    "lift",
];

/// `{ stage = "rest", height = "200 mm", speed = "1 m/s" }`: from the start of `stage` the
/// tool stops travelling and spinning and rises straight up at `speed` until its centre of
/// rotation is `height` above its working height, then rests there.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLift {
    pub stage: Spanned<String>,
    pub height: Spanned<PositiveLength>,
    pub speed: Spanned<PositiveSpeed>,
}

/// `{ stage = "insert", velocity = [..], spin = "0.5 rpm", until = "top_at_surface" }`: one
/// phase of a tool's prescribed motion, from the start of `stage` to the next phase.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMotionPhase {
    pub stage: Spanned<String>,
    pub velocity: Option<Vec3Q<Speed>>,
    /// Angular velocity about the tool's `axis` (through its centre of rotation).
    pub spin: Option<Spanned<AngularVelocityQ>>,
    /// `"top_at_surface"`: the tool stops when its highest point reaches the bed surface.
    pub until: Option<Spanned<String>>,
}

struct ToolVisitor;

impl<'de> Visitor<'de> for ToolVisitor {
    type Value = RawTool;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a [[tool]] table")
    }

    fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<RawTool, A::Error> {
        let (mut name, mut material, mut kind) = (None, None, None);
        let mut t = RawTool {
            name: Spanned::new(0..0, String::new()),
            material: Spanned::new(0..0, String::new()),
            kind: Spanned::new(0..0, RawToolType::Mesh),
            speed: None,
            rolling: None,
            enter: None,
            ramp_length: None,
            stage: None,
            mesh_cell: None,
            motion: None,
            lift: None,
            entries: Vec::new(),
        };
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "name" => name = Some(map.next_value()?),
                "material" => material = Some(map.next_value()?),
                "type" => kind = Some(map.next_value()?),
                "speed" => t.speed = Some(map.next_value()?),
                "rolling" => t.rolling = Some(map.next_value()?),
                "enter" => t.enter = Some(map.next_value()?),
                "ramp_length" => t.ramp_length = Some(map.next_value()?),
                "stage" => t.stage = Some(map.next_value()?),
                "mesh_cell" => t.mesh_cell = Some(map.next_value()?),
                "motion" => t.motion = Some(map.next_value()?),
                "lift" => t.lift = Some(map.next_value()?),
                _ => {
                    let value = map.next_value()?;
                    t.entries.push((key, value));
                }
            }
        }
        t.name = name.ok_or_else(|| de::Error::missing_field("name"))?;
        t.material = material.ok_or_else(|| de::Error::missing_field("material"))?;
        t.kind = kind.ok_or_else(|| de::Error::missing_field("type"))?;
        Ok(t)
    }
}

impl<'de> Deserialize<'de> for RawTool {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(ToolVisitor)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum RawArrangement {
    #[serde(rename = "lattice")]
    Lattice,
    #[serde(rename = "random")]
    Random,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpheres {
    pub material: Spanned<String>,
    pub radius: Option<Spanned<PositiveLength>>,
    pub radius_min: Option<Spanned<PositiveLength>>,
    pub radius_max: Option<Spanned<PositiveLength>>,
    pub arrangement: Spanned<RawArrangement>,
    pub min: Spanned<Vec3Q<Length>>,
    pub max: Spanned<Vec3Q<Length>>,
    pub count: Option<Spanned<u64>>,
    pub spacing: Option<Spanned<PositiveLength>>,
    pub jitter: Option<Spanned<Fraction>>,
    pub velocity: Option<Vec3Q<Speed>>,
    /// `"box"` (default) or `"cylinder"`: centres also inside the vertical cylinder
    /// inscribed in the box (axis at its x–y centre, radius the smaller half-side).
    pub region: Option<Spanned<String>>,
    /// `{ min = [x, y, z], max = [x, y, z], radius = "5 mm" }`: finer spheres in a box.
    pub zone: Option<Spanned<RawSphereZone>>,
}

/// `zone = { min = ["0.2 m", "0.1 m", "40 mm"], max = [...], radius = "5 mm" }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSphereZone {
    pub min: Spanned<Vec3Q<Length>>,
    pub max: Spanned<Vec3Q<Length>>,
    pub radius: Spanned<PositiveLength>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStage {
    pub name: Option<Spanned<String>>,
    pub duration: Option<Spanned<PositiveTime>>,
    pub steps: Option<Spanned<u64>>,
    pub until_ratio_average: Option<Spanned<PositiveNum>>,
    /// Instead of a duration: the distance the tools that start moving at this stage cover.
    pub travel: Option<Spanned<PositiveLength>>,
    pub delete_above: Option<LengthQ>,
    pub layers: Option<Spanned<Vec<RawLayer>>>,
    pub bulk_density: Option<Spanned<RawBulkDensity>>,
    pub install_bonds: Option<Spanned<RawInstallBonds>>,
    pub reset_linear_force: Option<Spanned<bool>>,
    pub fix_outside: Option<Spanned<RawFixOutside>>,
    pub wall_velocity: Option<Vec<RawWallVelocity>>,
    pub damp: Option<Vec<RawDamp>>,
    pub bin: Option<Spanned<bool>>,
}

/// `{ material = "topsoil", above = "100 mm" }`: one depth layer.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLayer {
    pub material: Spanned<String>,
    /// Absolute: spheres whose centre is above this height.
    pub above: Option<Spanned<LengthQ>>,
    /// By depth below the bed surface: `["0 mm", "50 mm"]` (from, to).
    pub depth: Option<Spanned<Vec2Q<Length>>>,
}

/// `{ material = "soil", radius = "10 mm", center = ["0 m", "0 m"] }`: hold the spheres
/// whose centre lies farther than `radius` from the vertical axis through `center`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFixOutside {
    pub material: Spanned<String>,
    pub radius: Spanned<PositiveLength>,
    pub center: Option<Spanned<Vec2Q<Length>>>,
}

/// `{ material = "soil", target = "1458 kg/m3" }` (Eq. 6.2).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBulkDensity {
    pub material: Option<Spanned<String>>,
    pub materials: Option<Spanned<Vec<Spanned<String>>>>,
    pub target: Spanned<PositiveDensity>,
    pub wall: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInstallBonds {
    pub gap: Option<Spanned<LengthQ>>,
    pub gap_min: Option<Spanned<LengthQ>>,
    pub gap_max: Option<Spanned<LengthQ>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWallVelocity {
    pub wall: Spanned<String>,
    pub velocity: Vec3Q<Speed>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDamp {
    pub material: Spanned<String>,
    pub damp: Spanned<Fraction>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    pub topview: Option<Spanned<RawTopView>>,
    pub pictures: Option<Spanned<RawPictures>>,
    pub interval: Option<PositiveTime>,
    pub force_interval: Option<PositiveTime>,
    pub frame_interval: Option<PositiveTime>,
    pub checkpoint_every: Option<PositiveTime>,
    pub steady_window: Option<[f64; 2]>,
    pub harrow: Option<Spanned<RawHarrowOutput>>,
}

/// The soil-profile cross-section behind a harrow (`[output] harrow = { … }`, studies.md §4.8).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHarrowOutput {
    pub section_behind: Option<Spanned<PositiveLength>>,
    pub slice: Option<Spanned<PositiveLength>>,
    pub bin: Option<Spanned<PositiveLength>>,
    pub displacement: Option<Spanned<PositiveLength>>,
    pub speed: Option<Spanned<PositiveSpeed>>,
    pub window: Option<Spanned<PositiveLength>>,
    pub pixel: Option<Spanned<PositiveLength>>,
}

/// Pictures of particle fields at chosen instants (`[output.pictures]`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPictures {
    pub at_cuts: Option<Spanned<bool>>,
    pub at_end: Option<bool>,
    pub times: Option<Spanned<Vec<PositiveTime>>>,
    pub maps: Option<Spanned<Vec<Spanned<String>>>>,
    pub views: Option<Spanned<Vec<Spanned<String>>>>,
    pub pixel: Option<Spanned<PositiveLength>>,
    pub width: Option<Spanned<u32>>,
    pub high_force_share: Option<Spanned<Fraction>>,
    pub section_thickness: Option<Spanned<PositiveLength>>,
    pub tools: Option<bool>,
}

/// The top view for residue incorporation (`[output] topview = { … }`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTopView {
    pub pixel: Option<Spanned<PositiveLength>>,
    pub min: Option<Spanned<Vec2Q<Length>>>,
    pub max: Option<Spanned<Vec2Q<Length>>>,
}
