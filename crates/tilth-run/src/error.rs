//! The errors of a run. Messages name the file and what is wrong with it; the causes are
//! part of the message (one line), as the command line prints them.

use std::path::{Path, PathBuf};
use tilth_engine::EngineError;
use tilth_measure::MeasureError;
use tilth_scene::SceneError;

/// Everything that can stop a run, a check or a bin build.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario does not load or a stage cannot run its actions.
    #[error("{0}")]
    Scene(#[from] SceneError),
    /// The engine refused the world (a blow-up, a bad state).
    #[error("{0}")]
    Engine(#[from] EngineError),
    /// An output file could not be written.
    #[error("{0}")]
    Measure(#[from] MeasureError),
    /// A file or folder of the run could not be read or written.
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    /// A checkpoint or saved bin that cannot be used (see [`crate::checkpoint`]).
    #[error("{0}")]
    Checkpoint(String),
    /// A checkpoint or bin whose state does not fit the scenario.
    #[error("{what}: {error}")]
    State { what: String, error: EngineError },
    /// A stage failed while stepping.
    #[error("stage '{stage}' failed: {error}")]
    Stage { stage: String, error: SceneError },
    /// A probe failed while the stage ran: the run stops there.
    #[error("writing the run's outputs: {0}")]
    Outputs(Box<RunError>),
    /// A run option that does not fit the scenario (e.g. `--stop-before` an unknown stage).
    #[error("{0}")]
    Invalid(String),
    /// `tilth bin build` of a scenario without bin stages.
    #[error("{}: no stage is marked bin = true, so there is no soil bin to build", .0.display())]
    NoBin(PathBuf),
    /// A summary or other JSON file of the run that does not read back.
    #[error("{}: {error}", path.display())]
    Json { path: PathBuf, error: serde_json::Error },
    /// A fresh run's folder already holds files (see [`crate::Existing`]).
    #[error(
        "{}: the run folder already holds {}; results of two runs are never mixed: choose another \
         --out{}",
        path.display(),
        if *previous_run { "a previous run" } else { "other files" },
        if *previous_run { ", or pass --overwrite to replace that run" } else { " (an empty or new folder)" }
    )]
    DirInUse { path: PathBuf, previous_run: bool },
    /// `--overwrite` of a folder that is not a run's.
    #[error(
        "{}: --overwrite clears only a previous run's folder (one with log.txt or \
         resolved_scenario.json), and this one holds other files: choose an empty or new folder",
        path.display()
    )]
    DirNotARun { path: PathBuf },
    /// The scenario cannot give a meaningful result (see [`crate::sanity`]).
    #[error("{scenario}: the scenario cannot give a meaningful result:\n  - {}", problems.join("\n  - "))]
    Insane { scenario: String, problems: Vec<String> },
    /// The run in `dir` failed (its `summary.json` says so, with the error).
    #[error("{}: the run failed: {error}", dir.display())]
    RunFailed { dir: PathBuf, error: String },
    /// A report cannot be made from a run's folder (`tilth report`).
    #[error("{0}")]
    Report(String),
    /// The thread pool of a run could not start.
    #[error("could not start the thread pool: {0}")]
    Threads(String),
}

/// `map_err` for `std::io` results: the error with the path it concerns.
pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |error| RunError::Io { path: path.to_path_buf(), error }
}

pub type Result<T, E = RunError> = std::result::Result<T, E>;
