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
    /// Doubts about the scenario found before the run (see `tilth check`): the run went
    /// ahead, but its results may not mean what was intended.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Sphere–wall contact-steps in which a sphere centre crossed a thin two-sided shell
    /// (mesh or rectangle) and was pushed out of the far side (should be 0; a one-sided
    /// mesh rejects such contacts instead).
    #[serde(default)]
    pub shell_crossings: u64,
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
        if let Ok(Failed { status, error }) = serde_json::from_str::<Failed>(&text) {
            if status == "failed" {
                return Err(RunError::RunFailed { dir: dir.to_path_buf(), error });
            }
        }
        serde_json::from_str(&text).map_err(|error| RunError::Json { path, error })
    }

    /// Writes the `summary.json` of a run that failed: the scenario name,
    /// `"status": "failed"` and the error (which says where it happened), so the folder never
    /// pairs the scenario with results it did not give. Best effort: the error being reported
    /// matters more than this file.
    pub fn write_failed(dir: &Path, scenario: &str, error: &RunError) {
        let v = serde_json::json!({
            "tilth_version": env!("CARGO_PKG_VERSION"),
            "scenario": scenario,
            "status": "failed",
            "error": error.to_string(),
        });
        let text = serde_json::to_string_pretty(&v).expect("a JSON value serialises");
        let _ = tilth_measure::fsutil::write_atomic(dir.join(Self::FILE), text.as_bytes());
    }

    /// Writes it into the run directory `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(Self::FILE);
        let text = serde_json::to_string_pretty(self).expect("a summary always serialises");
        std::fs::write(&path, text).map_err(io(&path))
    }
}

/// The fields of a failed run's `summary.json` that tell it apart.
#[derive(Deserialize)]
struct Failed {
    status: String,
    error: String,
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

#[cfg(test)]
mod tests {
    use super::*;

    fn summary() -> Summary {
        Summary {
            tilth_version: "0".into(),
            scenario: "s".into(),
            seed: 1,
            threads: 2,
            spheres: 3,
            walls: 4,
            steps: 5,
            simulated_time_s: 0.5,
            timestep_s: 1e-6,
            wall_time_s: 1.0,
            particle_steps_per_s: 15.0,
            kinetic_energy_j: 0.25,
            contacts: 6,
            wall_contacts: 7,
            bonds: BondSummary { installed: 8, intact: 6, broken_tension: 1, broken_shear: 1 },
            stages: Vec::new(),
            tools: Vec::new(),
            final_walls: vec![WallSummary {
                name: "bin.zmin".into(),
                force_n: [0.0, 0.0, 1.5],
                moment_nm: [0.0; 3],
            }],
            neighbour_rebuilds: 9,
            vtk_frames: 10,
            reused_bin: None,
            resumed: false,
            residue: None,
            warnings: vec!["a doubt".into()],
            shell_crossings: 0,
            sections: [("vane".to_string(), serde_json::json!({"torque_nm": 2.0}))].into_iter().collect(),
            state_hash: "00000000000000ff".into(),
        }
    }

    #[test]
    fn summary_reads_back_and_keeps_its_keys_in_order() {
        let dir = std::env::temp_dir().join(format!("tilth-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = summary();
        s.write(&dir).unwrap();
        let back = Summary::read(&dir).unwrap();
        assert_eq!(serde_json::to_value(&back).unwrap(), serde_json::to_value(&s).unwrap());
        let text = std::fs::read_to_string(dir.join(Summary::FILE)).unwrap();
        // a further probe's section is one more key, before state_hash (last, as always)
        let (vane, hash) = (text.find("\"vane\"").unwrap(), text.find("\"state_hash\"").unwrap());
        assert!(text.find("\"residue\"").unwrap() < vane && vane < hash, "{text}");
        assert!(text.trim_end().trim_end_matches('}').trim_end().ends_with("\"00000000000000ff\""));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
