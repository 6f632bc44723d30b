//! Residue tracers (studies.md §2.8): the trajectory of each tracer against tool travel,
//! its final displacement, and plots of both.
//!
//! `tracers.csv` is in long format, one row per tracer and sample, so R (`read.csv`) and
//! pandas read it straight into a data frame grouped by `name`:
//!
//! ```text
//! tracer_id,name,time_s,travel_m,x_m,y_m,z_m
//! 17,D0,1e-1,0e0,6.012e-1,2.008e-1,1.596e-1
//! ```
//!
//! Numbers are written as the shortest text that reads back to the same `f64`.
//!
//! Rows of one sample are written together, tracers in their given order. Like the other
//! histories the file grows as the run goes (it survives a run that dies); a resumed run
//! drops what was written after its checkpoint, and any sample a crash cut short, and
//! appends from there.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::fsutil::write_atomic_with;
use crate::{line_plot, MeasureError, Series};

/// The header of `tracers.csv`.
pub const TRACER_HEADER: &str = "tracer_id,name,time_s,travel_m,x_m,y_m,z_m";

/// One tracer: the body's stable id and a name such as `D0`, `D60`, …
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tracer {
    pub id: u32,
    pub name: String,
}

impl Tracer {
    pub fn new(id: u32, name: impl Into<String>) -> Self {
        Tracer { id, name: name.into() }
    }
}

/// One sample of one tracer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracerSample {
    /// Simulated time, s.
    pub time: f64,
    /// Tool travel since the reference the caller chose (the tracers' original location), m.
    pub travel: f64,
    /// Centroid, m.
    pub position: [f64; 3],
}

/// Where a tracer ended up relative to where it started (its first and last samples).
#[derive(Clone, Debug, PartialEq)]
pub struct TracerDisplacement {
    pub id: u32,
    pub name: String,
    pub initial: [f64; 3],
    pub last: [f64; 3],
    /// Forward Δx, lateral Δy, vertical Δz (after minus before), m.
    pub dx: f64,
    pub dy: f64,
    pub dz: f64,
}

/// Records tracer positions at a fixed interval of simulated time into `tracers.csv`.
#[derive(Debug)]
pub struct TracerLog {
    path: PathBuf,
    tracers: Vec<Tracer>,
    interval: f64,
    next: f64,
    samples: Vec<Vec<TracerSample>>,
    w: BufWriter<File>,
    line: String,
}

impl TracerLog {
    /// Creates (or truncates) `path` and writes the header. `interval` (s, positive) is the
    /// spacing [`TracerLog::due`] keeps between samples. Names must be non-empty and free of
    /// commas, quotes and control characters (they are written unquoted).
    pub fn create(path: impl AsRef<Path>, tracers: Vec<Tracer>, interval: f64) -> Result<Self, MeasureError> {
        let path = path.as_ref().to_path_buf();
        check(&tracers, interval)?;
        let file = File::create(&path).map_err(|e| MeasureError::io(&path, e))?;
        let mut w = BufWriter::with_capacity(1 << 16, file);
        writeln!(w, "{TRACER_HEADER}").map_err(|e| MeasureError::io(&path, e))?;
        let n = tracers.len();
        Ok(TracerLog {
            path,
            tracers,
            interval,
            next: f64::NEG_INFINITY,
            samples: vec![Vec::new(); n],
            w,
            line: String::new(),
        })
    }

    /// Continues `path` after a restart from a checkpoint taken at `up_to_time`: reads back
    /// the samples up to that time (so displacements and plots cover the whole pass), drops
    /// later ones and any sample a crash cut short, and appends from there. The file must
    /// hold the same tracers, in the same order.
    pub fn resume(
        path: impl AsRef<Path>,
        tracers: Vec<Tracer>,
        interval: f64,
        up_to_time: f64,
    ) -> Result<Self, MeasureError> {
        let path = path.as_ref().to_path_buf();
        check(&tracers, interval)?;
        if !up_to_time.is_finite() {
            return Err(MeasureError::Invalid(format!(
                "tracer log resume time {up_to_time} s is not finite"
            )));
        }
        let text = std::fs::read_to_string(&path).map_err(|e| MeasureError::io(&path, e))?;
        let bad = |what: String| MeasureError::Invalid(format!("{}: {what}", path.display()));
        let mut lines = text.split_inclusive('\n');
        if lines.next().map(|l| l.trim_end_matches(['\n', '\r'])) != Some(TRACER_HEADER) {
            return Err(bad("its header is not the tracer log's, so rows cannot be appended".into()));
        }
        // a last line without its newline was cut short by a crash
        let complete: Vec<&str> =
            lines.filter(|l| l.ends_with('\n')).map(|l| l.trim_end_matches(['\n', '\r'])).collect();
        let n = tracers.len();
        let tol = 1e-9 * up_to_time.abs().max(interval);
        let mut samples = vec![Vec::new(); n];
        let mut kept = 0usize;
        for (g, group) in complete.chunks(n).enumerate() {
            if group.len() < n {
                break; // the last sample, cut short
            }
            let mut time = None;
            let mut row = Vec::with_capacity(n);
            for (k, l) in group.iter().enumerate() {
                let line_no = 2 + g * n + k;
                let f: Vec<&str> = l.split(',').collect();
                let parsed = (f.len() == 7)
                    .then(|| {
                        let nums: Option<Vec<f64>> = f[2..].iter().map(|v| v.parse().ok()).collect();
                        Some((f[0].parse::<u32>().ok()?, f[1], nums?))
                    })
                    .flatten();
                let Some((id, name, v)) = parsed else {
                    return Err(bad(format!("line {line_no} is unreadable")));
                };
                if id != tracers[k].id || name != tracers[k].name {
                    return Err(bad(format!(
                        "line {line_no} is tracer {id} `{name}` where this run has {} `{}`",
                        tracers[k].id, tracers[k].name
                    )));
                }
                if *time.get_or_insert(v[0]) != v[0] {
                    return Err(bad(format!("line {line_no}: the rows of one sample have different times")));
                }
                row.push(TracerSample { time: v[0], travel: v[1], position: [v[2], v[3], v[4]] });
            }
            if row[0].time > up_to_time + tol {
                break;
            }
            for (s, r) in samples.iter_mut().zip(row) {
                s.push(r);
            }
            kept += n;
        }
        let mut keep = String::with_capacity(text.len());
        keep.push_str(TRACER_HEADER);
        keep.push('\n');
        for l in &complete[..kept] {
            keep.push_str(l);
            keep.push('\n');
        }
        write_atomic_with(&path, true, |w| w.write_all(keep.as_bytes()))?;
        let file =
            std::fs::OpenOptions::new().append(true).open(&path).map_err(|e| MeasureError::io(&path, e))?;
        let next = samples[0]
            .last()
            .map_or(f64::NEG_INFINITY, |s: &TracerSample| crate::next_on_grid(s.time, interval));
        Ok(TracerLog {
            path,
            tracers,
            interval,
            next,
            samples,
            w: BufWriter::with_capacity(1 << 16, file),
            line: String::new(),
        })
    }

    /// Whether a sample is due at `time` (the first always is).
    pub fn due(&self, time: f64) -> bool {
        time + 1e-12 * self.interval >= self.next
    }

    /// Records one sample: `positions` holds one centroid per tracer, in the tracers' order;
    /// `travel` is the tool travel from the tracers' original location. The next sample is
    /// due an interval later.
    pub fn record(&mut self, time: f64, travel: f64, positions: &[[f64; 3]]) -> Result<(), MeasureError> {
        if positions.len() != self.tracers.len() {
            return Err(MeasureError::LengthMismatch {
                name: "tracer positions".into(),
                got: positions.len(),
                expected: self.tracers.len(),
                per: "tracer",
            });
        }
        if !time.is_finite() {
            return Err(MeasureError::Invalid(format!("{}: sample time {time} s", self.path.display())));
        }
        self.line.clear();
        for (t, p) in self.tracers.iter().zip(positions) {
            let _ = write!(self.line, "{},{},", t.id, t.name);
            for (i, v) in [time, travel, p[0], p[1], p[2]].iter().enumerate() {
                if i > 0 {
                    self.line.push(',');
                }
                // shortest text that reads back to the same f64: a resumed run's
                // displacements are those of an uninterrupted one
                if v.is_finite() {
                    let _ = write!(self.line, "{v:e}");
                } else {
                    let _ = write!(self.line, "{v}");
                }
            }
            self.line.push('\n');
        }
        self.w.write_all(self.line.as_bytes()).map_err(|e| MeasureError::io(&self.path, e))?;
        for (s, p) in self.samples.iter_mut().zip(positions) {
            s.push(TracerSample { time, travel, position: *p });
        }
        self.next = crate::next_on_grid(time, self.interval);
        Ok(())
    }

    /// [`TracerLog::record`] if a sample is due; returns whether it recorded. `positions`
    /// is only called then (reading positions out of a world costs something).
    pub fn sample(
        &mut self,
        time: f64,
        travel: f64,
        positions: impl FnOnce() -> Vec<[f64; 3]>,
    ) -> Result<bool, MeasureError> {
        if !self.due(time) {
            return Ok(false);
        }
        self.record(time, travel, &positions())?;
        Ok(true)
    }

    pub fn tracers(&self) -> &[Tracer] {
        &self.tracers
    }

    /// The samples of tracer `k` (in the order given at creation).
    pub fn samples(&self, k: usize) -> &[TracerSample] {
        &self.samples[k]
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Final displacement of each tracer: last sample minus first; tracers without samples
    /// are left out.
    pub fn displacements(&self) -> Vec<TracerDisplacement> {
        self.tracers
            .iter()
            .zip(&self.samples)
            .filter_map(|(t, s)| {
                let (a, b) = (s.first()?.position, s.last()?.position);
                Some(TracerDisplacement {
                    id: t.id,
                    name: t.name.clone(),
                    initial: a,
                    last: b,
                    dx: b[0] - a[0],
                    dy: b[1] - a[1],
                    dz: b[2] - a[2],
                })
            })
            .collect()
    }

    /// Three PNGs in `dir`: `tracers_dx.png`, `tracers_dy.png`, `tracers_dz.png` — forward,
    /// lateral and vertical displacement from the first sample (mm) against travel (m), one
    /// line per tracer. Returns their paths.
    pub fn plot(&self, dir: impl AsRef<Path>) -> Result<Vec<PathBuf>, MeasureError> {
        let mut files = Vec::new();
        for (c, (file, what)) in [
            ("tracers_dx.png", "forward Δx"),
            ("tracers_dy.png", "lateral Δy"),
            ("tracers_dz.png", "vertical Δz"),
        ]
        .iter()
        .enumerate()
        {
            let series: Vec<Series> = self
                .tracers
                .iter()
                .zip(&self.samples)
                .map(|(t, s)| {
                    let x0 = s.first().map_or(0.0, |f| f.position[c]);
                    Series::new(
                        t.name.clone(),
                        s.iter().map(|v| v.travel).collect(),
                        s.iter().map(|v| (v.position[c] - x0) * 1e3).collect(),
                    )
                })
                .collect();
            let path = dir.as_ref().join(file);
            line_plot(
                &path,
                &format!("Tracers: {what} displacement"),
                "tool travel (m)",
                &format!("{what} (mm)"),
                &series,
            )?;
            files.push(path);
        }
        Ok(files)
    }

    pub fn flush(&mut self) -> Result<(), MeasureError> {
        self.w.flush().map_err(|e| MeasureError::io(&self.path, e))
    }

    /// Flushes and closes the file, reporting any write error.
    pub fn finish(mut self) -> Result<(), MeasureError> {
        self.flush()
    }
}

fn check(tracers: &[Tracer], interval: f64) -> Result<(), MeasureError> {
    if tracers.is_empty() {
        return Err(MeasureError::Invalid("a tracer log needs at least one tracer".into()));
    }
    if !(interval.is_finite() && interval > 0.0) {
        return Err(MeasureError::Invalid(format!("tracer sampling interval {interval} s must be positive")));
    }
    for (k, t) in tracers.iter().enumerate() {
        if t.name.is_empty() || t.name.contains([',', '"']) || t.name.chars().any(char::is_control) {
            return Err(MeasureError::BadName(t.name.clone()));
        }
        if tracers[..k].iter().any(|o| o.name == t.name) {
            return Err(MeasureError::DuplicateName(t.name.clone()));
        }
    }
    Ok(())
}
