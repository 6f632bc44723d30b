//! Probes: what watches a run and writes its outputs. Each probe is one file here; the run
//! calls every probe at the same points (stage start, each progress report of a stage,
//! stage end, before a checkpoint, the end of the run) and gathers the sections they return
//! into `summary.json`.
//!
//! Adding a probe (a stalk cut, a soil profile, a vane torque, …): write a type that
//! implements [`Probe`] in a new file of this folder, and add it to [`standard`] (built from
//! the scenario; `None` when the scenario does not need it). Its summary section is a
//! [`Section::Other`] under its own name, so `summary.json` gains one key and nothing else
//! changes. Sample on the fixed grid of [`tilth_measure::next_on_grid`], so a resumed run
//! samples at the same times as an uninterrupted one.

pub mod bond_breaks;
pub mod checkpoint;
pub mod frames;
pub mod harrow;
pub mod history;
pub mod pictures;
pub mod residue;
pub mod sections;
pub mod stalks;
pub mod tool_forces;
pub mod vane;

use crate::checkpoint::Header;
use crate::error::Result;
use std::path::Path;
use tilth_engine::World;
use tilth_measure::ToolSummary;
use tilth_scene::{Scenario, StageReport};

/// The run at one progress report of a stage.
pub struct At<'a> {
    pub world: &'a World,
    /// Index of the running stage.
    pub stage: usize,
    pub stage_name: &'a str,
    /// The stage's last ratio-average so far.
    pub ratio: Option<f64>,
    /// Steps of the stage so far (counted from the stage's start, also after a resume).
    pub steps: u64,
}

/// A probe's part of `summary.json`.
#[derive(Clone, Debug)]
pub enum Section {
    /// `tools`: steady-state tool forces.
    Tools(Vec<ToolSummary>),
    /// `vtk_frames`: frames written.
    VtkFrames(usize),
    /// `residue`: pieces, top views, R_I, tracers.
    Residue(residue::ResidueSummary),
    /// Any further probe's section, under its name.
    Other { name: String, value: serde_json::Value },
}

/// What a probe leaves at the end of the run.
#[derive(Default)]
pub struct Finished {
    pub section: Option<Section>,
    /// Lines for `log.txt` (plots written, steady values, warnings).
    pub lines: Vec<String>,
}

/// Where a probe starts: the scenario, the run directory, the world as the run begins, and
/// the checkpoint header when the run resumes (a probe then continues its files).
pub struct Setup<'a> {
    pub sc: &'a Scenario,
    pub dir: &'a Path,
    pub world: &'a World,
    pub resumed: Option<&'a Header>,
}

/// One watcher of a run. Only [`Probe::sample`] and [`Probe::finish`] are required.
pub trait Probe {
    /// Stage `stage` starts from its beginning (not called when the run resumes inside it).
    fn stage_begins(&mut self, _w: &World, _stage: usize) -> Result<()> {
        Ok(())
    }
    /// A progress report of the running stage: sample when the next grid time is reached.
    fn sample(&mut self, at: &At) -> Result<()>;
    /// Stage `stage` has ended: a last sample of its final state.
    fn stage_ends(&mut self, _w: &World, _stage: usize, _report: &StageReport) -> Result<()> {
        Ok(())
    }
    /// Buffered rows to disk (before each checkpoint and at the end of each stage).
    fn flush(&mut self) -> Result<()> {
        Ok(())
    }
    /// Whether a checkpoint is due (only the checkpoint probe asks).
    fn wants_checkpoint(&self) -> bool {
        false
    }
    /// What a checkpoint must carry for this probe to continue after a resume.
    fn save(&self, _header: &mut Header) {}
    /// A checkpoint has just been written.
    fn checkpointed(&mut self) {}
    /// The run has ended: plots, log lines and the summary section.
    fn finish(&mut self, w: &World) -> Result<Finished>;
}

/// The probes of every run, in the order they are called: history, tool forces, VTK
/// frames, residue (top views and tracers), harrow (after the tool forces, whose file it
/// reads), stalks, pictures, bond breaks, checkpoints.
pub fn standard(s: &Setup) -> Result<Vec<Box<dyn Probe>>> {
    let mut probes: Vec<Box<dyn Probe>> = vec![Box::new(history::History::new(s)?)];
    if let Some(p) = tool_forces::ToolForces::new(s)? {
        probes.push(Box::new(p));
    }
    probes.push(Box::new(frames::Frames::new(s)?));
    if let Some(p) = residue::ResidueProbe::new(s)? {
        probes.push(Box::new(p));
    }
    if let Some(p) = harrow::HarrowProbe::new(s)? {
        probes.push(Box::new(p));
    }
    if let Some(p) = stalks::Stalks::new(s)? {
        probes.push(Box::new(p));
    }
    if let Some(p) = vane::Vane::new(s)? {
        probes.push(Box::new(p));
    }
    if let Some(p) = sections::Sections::new(s)? {
        probes.push(Box::new(p));
    }
    if let Some(p) = pictures::Pictures::new(s)? {
        probes.push(Box::new(p));
    }
    probes.push(Box::new(bond_breaks::BondBreaks::new(s)));
    probes.push(Box::new(checkpoint::Checkpoints::new(s)));
    Ok(probes)
}
