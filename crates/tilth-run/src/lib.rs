//! tilth runs as a library: a scenario (or a checkpoint) in, a run directory out.
//!
//! - [`run`]: [`Run`] with its start [`Mode`] (fresh, from a saved bin, resumed), the stage
//!   loop, stop requests (a flag the caller sets, e.g. on Ctrl-C) and `stop_at`.
//! - [`probe`]: what watches a run and writes its files, one [`Probe`] per file
//!   (history, tool forces, VTK frames, residue, bond breaks, checkpoints).
//! - [`summary`]: the typed `summary.json` ([`Summary`]).
//! - [`checkpoint`]: the checkpoint container; [`bin`]: saved soil bins.
//! - [`estimate`]: `tilth check` and the expected-runtime estimate.
//! - [`report`]: `tilth report`, a finished harrow run against calibration_targets.md §3.
//!
//! Progress and log lines reach the caller through an [`Observer`]; this crate prints
//! nothing. Run it inside the rayon pool that should step it ([`with_threads`]).

pub mod bin;
pub mod checkpoint;
pub mod error;
pub mod estimate;
mod log;
pub mod probe;
pub mod report;
pub mod run;
pub mod sanity;
pub mod summary;

pub use bin::{bin_path, build_bin, save_bin};
pub use error::RunError;
pub use estimate::{check, expected_runtime, CheckReport};
pub use log::{Observer, Silent};
pub use probe::Probe;
pub use run::{run, with_threads, Existing, Mode, Outcome, Run, RunOptions, Start};
pub use summary::Summary;
