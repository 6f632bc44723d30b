//! The resolved scenario: SI units, defaults filled in, cross-checked. It serializes to the
//! `resolved_scenario.json` of a run, so a run records exactly what it simulated.

use crate::error::{line_col, Located, SceneError};
use serde::Serialize;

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
    pub spheres: Vec<SphereGen>,
    pub stages: Vec<Stage>,
    pub output: Output,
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
    #[serde(skip)]
    pub line: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    Linear,
    Linearpbond,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum LinearStiffnessDef {
    /// [N/m].
    Fixed { kn: f64, ks: f64 },
    /// Deformability method: emod [Pa], kratio.
    Deformability { emod: f64, kratio: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum BondStiffnessDef {
    /// [Pa/m].
    Fixed { pb_kn: f64, pb_ks: f64 },
    /// pb_emod [Pa], pb_kratio.
    Deformability { pb_emod: f64, pb_kratio: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BondDef {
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
    pub model: ModelKind,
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
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WallDef {
    pub name: String,
    pub material: String,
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
    pub radius: RadiusDef,
    pub arrangement: ArrangementDef,
    /// Region box [m]; centres stay at least one radius inside.
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// [m/s].
    pub velocity: [f64; 3],
    #[serde(skip)]
    pub line: usize,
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
    pub velocity: [f64; 3],
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DampChange {
    pub material: String,
    pub damp: f64,
    #[serde(skip)]
    pub line: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stage {
    pub name: String,
    pub end: StageEnd,
    pub until_ratio_average: Option<f64>,
    pub delete_above: Option<f64>,
    pub install_bonds: Option<BondInstall>,
    pub reset_linear_force: bool,
    pub wall_velocity: Vec<WallVelocity>,
    pub damp: Vec<DampChange>,
    #[serde(skip)]
    pub line: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Output {
    /// Sampling interval [s]; `None`: 1/200 of the run's planned duration.
    pub interval: Option<f64>,
}

impl Scenario {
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
        self.stages
            .iter()
            .map(|st| match (st.end, self.simulation.timestep) {
                (StageEnd::Duration(t), _) => t,
                (StageEnd::Steps(n), TimestepDef::Fixed { dt }) => n as f64 * dt,
                (StageEnd::Steps(_), TimestepDef::Auto { .. }) => 0.0,
            })
            .sum()
    }

    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }

    pub fn has_contact(&self, a: &str, b: &str) -> bool {
        self.contacts.iter().any(|c| {
            (c.materials[0] == a && c.materials[1] == b) || (c.materials[0] == b && c.materials[1] == a)
        })
    }
}
