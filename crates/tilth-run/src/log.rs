//! `log.txt` of a run, and the caller's view of the run ([`Observer`]): log lines as they
//! are written and the progress of each stage (the command line draws its bar from it).

use crate::error::{io, Result};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use tilth_scene::StageProgress;

/// What the caller of a run sees while it runs. Every method has a silent default.
pub trait Observer {
    /// A line just written to `log.txt`.
    fn line(&mut self, _msg: &str) {}
    /// Stage `name` starts (or continues, after a resume).
    fn stage_started(&mut self, _name: &str) {}
    /// A progress report of the running stage: `steps` and `secs` since it (re)started,
    /// `spheres` in the world.
    fn progress(&mut self, _p: &StageProgress, _steps: u64, _secs: f64, _spheres: usize) {}
    /// The running stage stopped stepping.
    fn stage_ended(&mut self) {}
}

/// An observer that shows nothing (studies, tests).
pub struct Silent;
impl Observer for Silent {}

/// Lines to `log.txt`, each also handed to the observer.
pub(crate) struct Log {
    path: PathBuf,
    file: BufWriter<File>,
}

impl Log {
    /// Opens `path`: a fresh file, or appended to when a run resumes.
    pub(crate) fn open(path: &Path, append: bool) -> Result<Self> {
        let f = OpenOptions::new()
            .create(true)
            .append(append)
            .write(true)
            .truncate(!append)
            .open(path)
            .map_err(io(path))?;
        Ok(Self { path: path.to_path_buf(), file: BufWriter::new(f) })
    }

    pub(crate) fn line(&mut self, obs: &mut dyn Observer, msg: &str) -> Result<()> {
        writeln!(self.file, "{msg}").map_err(io(&self.path))?;
        self.file.flush().map_err(io(&self.path))?;
        obs.line(msg);
        Ok(())
    }
}
