//! `history.csv`: one row per `[output] sample_interval` of simulated time (and one at the
//! end of each stage): time, stage, step, kinetic energy, ratio-average, contacts, bonds,
//! and the force on every wall.

use super::{At, Finished, Probe, Setup};
use crate::checkpoint::Header;
use crate::error::{io, Result};
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use tilth_engine::World;
use tilth_scene::StageReport;

pub struct History {
    path: PathBuf,
    out: BufWriter<File>,
    interval: f64,
    /// Simulated time of the next row (carried by checkpoints).
    next: f64,
}

fn header(world: &World) -> String {
    let mut h = String::from(
        "time_s,stage,step,kinetic_energy_J,ratio_average,contacts,wall_contacts,bonds_intact,bonds_broken",
    );
    for w in &world.walls {
        h.push_str(&format!(",{0}_fx_N,{0}_fy_N,{0}_fz_N", w.name));
    }
    h
}

/// Keeps the rows of `path` up to the checkpoint time `t` (a resumed run writes the rest).
fn truncate_after(path: &Path, world: &World) -> Result<()> {
    let text = fs::read_to_string(path).map_err(io(path))?;
    let columns = header(world).split(',').count();
    let mut keep = String::new();
    for (k, line) in text.lines().enumerate() {
        let t: f64 = line.split(',').next().and_then(|x| x.parse().ok()).unwrap_or(f64::NAN);
        if k == 0 || (t <= world.time && line.split(',').count() == columns) {
            keep.push_str(line);
            keep.push('\n');
        }
    }
    fs::write(path, keep).map_err(io(path))
}

impl History {
    /// A fresh `history.csv`, or the existing one continued after a resume.
    pub fn new(s: &Setup) -> Result<Self> {
        let path = s.dir.join("history.csv");
        let interval = tilth_scene::sample_interval(s.sc);
        match s.resumed {
            Some(h) if path.exists() => {
                truncate_after(&path, s.world)?;
                let f = OpenOptions::new().append(true).open(&path).map_err(io(&path))?;
                Ok(Self { out: BufWriter::new(f), path, interval, next: h.next_history_sample })
            }
            _ => {
                let f = File::create(&path).map_err(io(&path))?;
                let mut out = BufWriter::new(f);
                writeln!(out, "{}", header(s.world)).map_err(io(&path))?;
                Ok(Self { out, path, interval, next: 0.0 })
            }
        }
    }

    fn row(&mut self, w: &World, stage: &str, ratio: Option<f64>, force: bool) -> std::io::Result<()> {
        if !force && w.time + 1e-12 < self.next {
            return Ok(());
        }
        self.next = tilth_measure::next_on_grid(w.time, self.interval);
        let (pairs, walls) = w.active_contacts();
        let intact = w.bonds.intact();
        write!(
            self.out,
            "{:.9e},{stage},{},{:.6e},{},{pairs},{walls},{intact},{}",
            w.time,
            w.steps,
            w.kinetic_energy(),
            ratio.map_or(String::new(), |r| format!("{r:.4e}")),
            w.bonds.len() - intact
        )?;
        for wall in &w.walls {
            write!(self.out, ",{:.6e},{:.6e},{:.6e}", wall.force.x, wall.force.y, wall.force.z)?;
        }
        writeln!(self.out)
    }
}

impl Probe for History {
    fn sample(&mut self, at: &At) -> Result<()> {
        self.row(at.world, at.stage_name, at.ratio, false).map_err(io(&self.path))
    }

    fn stage_ends(&mut self, w: &World, _: usize, r: &StageReport) -> Result<()> {
        self.row(w, &r.name, r.ratio_average, true).map_err(io(&self.path))
    }

    fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(io(&self.path))
    }

    fn save(&self, header: &mut Header) {
        header.next_history_sample = self.next;
    }

    fn finish(&mut self, _: &World) -> Result<Finished> {
        self.flush()?;
        Ok(Finished::default())
    }
}
