//! tilth studies: one base scenario, factors that set scenario keys, a design that picks
//! the cases, many runs, and what is made of their results.
//!
//! - [`spec`]: the study file (strict TOML), checked as a whole.
//! - [`design`]: full factorial, OFAT, list, orthogonal arrays (L25), Latin hypercube.
//! - [`keypath`]: the key-path syntax of factor keys and output paths
//!   (`contact[materials=residue,soil].kn`, `tools[name=disc].draft_n.mean`).
//! - [`cases`]: each case's scenario and run directory, its `status.json`, the
//!   `manifest.json`, resumable execution (local jobs; the CLI adds Slurm and MPI).
//! - [`results`]: outputs picked from each case's `summary.json` into `results.csv/json`.
//! - [`fit`], [`inverse`], [`optimise`], [`trend`]: the maths of the analyses;
//!   [`calibrate`] picks the best case per group and writes a calibrated-parameters file;
//!   [`analysis`] runs them as the study file says, [`report`] and [`plot`] write them.
//!
//! Cases run through a [`cases::CaseRunner`]: [`cases::Simulator`] calls the run library
//! (tilth-run) directly; tests use stand-in runners (closures).

pub mod analysis;
pub mod calibrate;
pub mod cases;
pub mod design;
pub mod fit;
pub mod inverse;
pub mod keypath;
pub mod linalg;
pub mod optimise;
pub mod plot;
pub mod report;
pub mod results;
pub mod slurm;
pub mod spec;
pub mod trend;

pub use cases::{CaseError, CaseJob, CasePlan, CaseRunner, CaseStatus, Simulator, Status};
pub use spec::Study;

use std::path::{Path, PathBuf};

/// Errors of this crate; messages name the file, the key and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("{0}")]
    Invalid(String),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// A case (or several) failed; the study is otherwise intact.
    #[error("{0}")]
    Cases(String),
    /// Writing an output through tilth-measure failed.
    #[error(transparent)]
    Output(#[from] tilth_measure::MeasureError),
}

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io { path: path.display().to_string(), source }
}

/// `written` relative to the folder of `file` (absolute paths as they are).
pub fn resolve_relative(file: &Path, written: &str) -> PathBuf {
    let p = Path::new(written);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.join(p),
        _ => p.to_path_buf(),
    }
}

/// Writes a file whole and durably through [`tilth_measure::fsutil::write_atomic`], creating
/// its folder first, so readers (other processes of a Slurm array or MPI job) never see
/// half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(io(d))?;
    }
    tilth_measure::fsutil::write_atomic(path, bytes).map_err(StudyError::from)
}

/// Min and max of the finite values (for plot ranges).
pub(crate) fn plot_span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
}
