//! `summary.json`: what a run did, as one typed, documented record. The study reads it
//! back with [`Summary::read`]; docs/outputs.md lists the fields.

use crate::error::{io, Result, RunError};
use crate::probe::residue::ResidueSummary;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use tilth_measure::ToolSummary;
use tilth_scene::StageReport;

/// The final force and moment on one wall.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct WallSummary {
    /// The wall's name (`bin.zmin`, a tool's name, …).
    pub name: String,
    /// Force of the particles on the wall at the end [N].
    pub force_n: [f64; 3],
    /// Moment about the wall's centre of rotation at the end [N·m].
    pub moment_nm: [f64; 3],
}

/// The bonds of the run at its end.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BondSummary {
    /// Bonds installed over the whole run.
    pub installed: usize,
    /// Bonds still intact at the end.
    pub intact: usize,
    /// Bonds broken in tension.
    pub broken_tension: usize,
    /// Bonds broken in shear.
    pub broken_shear: usize,
}

/// The contents of `summary.json`. Keys are stable: new fields may be added, none renamed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// Version of tilth that wrote the summary.
    pub tilth_version: String,
    /// `[simulation] name` of the scenario.
    pub scenario: String,
    /// `[simulation] seed`.
    pub seed: u64,
    /// Worker threads of this run (results do not depend on it).
    pub threads: usize,
    /// Spheres at the end (after trims).
    pub spheres: usize,
    /// Walls (bin faces and tools).
    pub walls: usize,
    /// Steps since t = 0 (including those of a reused bin or before a resume).
    pub steps: u64,
    /// Simulated time at the end [s].
    pub simulated_time_s: f64,
    /// The timestep at the end [s].
    pub timestep_s: f64,
    /// Wall-clock time of this run [s] (of the resumed part only after a resume).
    pub wall_time_s: f64,
    /// Spheres × steps of this run per wall-clock second.
    pub particle_steps_per_s: f64,
    /// Kinetic energy at the end [J].
    pub kinetic_energy_j: f64,
    /// Active sphere–sphere contacts at the end.
    pub contacts: usize,
    /// Active sphere–wall contacts at the end.
    pub wall_contacts: usize,
    /// Bond counts at the end.
    pub bonds: BondSummary,
    /// What each stage of this run did (stages of a reused bin, or finished before a
    /// resume, are not listed).
    pub stages: Vec<StageReport>,
    /// Steady-state tool forces over `[output] steady_window` of each tool's travel.
    pub tools: Vec<ToolSummary>,
    /// Force and moment on every wall at the end.
    pub final_walls: Vec<WallSummary>,
    /// Neighbour-list rebuilds over the run.
    pub neighbour_rebuilds: u64,
    /// VTK frames written (`frames.pvd`).
    pub vtk_frames: usize,
    /// The saved soil bin this run started from (its bin stages were skipped).
    pub reused_bin: Option<String>,
    /// Resumed from a checkpoint (wall time and speed then cover the resumed part only).
    pub resumed: bool,
    /// Residue pieces, top views before and after the pass, R_I, tracer displacements.
    pub residue: Option<ResidueSummary>,
    /// Sections of further probes, under their names (see docs/architecture.md).
    #[serde(flatten)]
    pub sections: BTreeMap<String, serde_json::Value>,
    /// FNV-1a hash of the final state (positions, velocities, contacts, bonds): equal
    /// for any thread count and across checkpoint restarts.
    pub state_hash: String,
}

impl Summary {
    /// The file name in a run directory.
    pub const FILE: &'static str = "summary.json";

    /// Reads `summary.json` of the run directory `dir`.
    pub fn read(dir: &Path) -> Result<Summary> {
        let path = dir.join(Self::FILE);
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        serde_json::from_str(&text).map_err(|error| RunError::Json { path, error })
    }

    /// Writes it into the run directory `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(Self::FILE);
        let text = serde_json::to_string_pretty(self).expect("a summary always serialises");
        std::fs::write(&path, text).map_err(io(&path))
    }
}

/// JSON writes NaN as `null`; this reads it back as NaN (for values that may be undefined).
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// [`nan_if_null`] for points.
pub(crate) fn nan3_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = <[Option<f64>; 3]>::deserialize(d)?;
    Ok(v.map(|x| x.unwrap_or(f64::NAN)))
}
