//! Tool forces (PHYSICS.md §7.2, studies.md §1.6): draft, lateral and vertical force,
//! axle torque and power of each tool, sampled at a fixed rate of simulated time into
//! `forces.csv`, with steady-state statistics over the middle of the travel and PNG plots.
//!
//! Signs: travel direction t̂, vertical ẑ, lateral l̂ = ẑ × t̂ (left of travel);
//! draft `F_D = −F·t̂` (positive when the soil resists the motion), `F_V = F·ẑ` (positive
//! upward on the tool), `F_L = F·l̂`, torque `T = M·â` about the axle, power
//! `P = −(F·v_w + M·ω_w)` (positive when the tool does work on the soil).

use crate::{CsvWriter, MeasureError};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tilth_engine::{Wall, World};

/// Which wall is a tool, and its directions.
#[derive(Clone, Debug)]
pub struct ToolSpec {
    pub name: String,
    /// Index into `World::walls`.
    pub wall: usize,
    /// Unit travel direction (horizontal).
    pub travel: DVec3,
    /// Unit axle direction (for the torque); zero for tools without an axle.
    pub axis: DVec3,
    /// Centre of rotation at the start of the pass: travel is measured from here.
    pub origin: DVec3,
}

/// One sample of one tool.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ToolSample {
    pub time: f64,
    /// Distance travelled along `travel` since the first sample [m].
    pub travel: f64,
    pub draft: f64,
    pub lateral: f64,
    pub vertical: f64,
    pub torque: f64,
    pub power: f64,
}

/// Draft, lateral, vertical, torque and power of a wall (PHYSICS.md §7.2).
pub fn components(w: &Wall, travel: DVec3, axis: DVec3) -> [f64; 5] {
    let z = DVec3::Z;
    let lateral = z.cross(travel);
    let f = w.force;
    [
        -f.dot(travel),
        f.dot(lateral),
        f.dot(z),
        w.moment.dot(axis),
        -(f.dot(w.velocity) + w.moment.dot(w.spin)),
    ]
}

/// Mean and standard deviation of one quantity over the steady window.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Steady {
    pub mean: f64,
    pub std: f64,
}

/// Steady-state figures of one tool.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ToolSummary {
    pub name: String,
    /// Travel window [m] the means are taken over.
    pub window_m: (f64, f64),
    pub samples: usize,
    pub draft_n: Option<Steady>,
    pub lateral_n: Option<Steady>,
    pub vertical_n: Option<Steady>,
    pub torque_nm: Option<Steady>,
    pub power_w: Option<Steady>,
    pub total_travel_m: f64,
}

/// Records tool forces at a fixed interval of simulated time.
pub struct ToolForceRecorder {
    tools: Vec<ToolSpec>,
    interval: f64,
    next: f64,
    series: Vec<Vec<ToolSample>>,
    csv: CsvWriter,
}

impl ToolForceRecorder {
    /// Creates `path` (forces.csv). `interval` is the sampling interval of simulated time
    /// (1 ms = 1 kHz by default in scenarios; at most 1/65 s).
    pub fn create(path: impl AsRef<Path>, tools: Vec<ToolSpec>, interval: f64) -> Result<Self, MeasureError> {
        if !(interval > 0.0 && interval <= 1.0 / 65.0) {
            return Err(MeasureError::Invalid(format!(
                "tool force sampling interval {interval} s: must be positive and at most 1/65 s (65 Hz)"
            )));
        }
        let mut header = vec!["time_s".to_string()];
        for t in &tools {
            for q in ["travel_m", "draft_N", "lateral_N", "vertical_N", "torque_Nm", "power_W"] {
                header.push(format!("{}_{q}", t.name));
            }
        }
        let csv = CsvWriter::create(path, &header)?;
        let n = tools.len();
        Ok(Self { tools, interval, next: f64::NEG_INFINITY, series: vec![Vec::new(); n], csv })
    }

    /// Continues a recording after a restart: reads the rows already in `path` (so the
    /// steady-state figures cover the whole pass) and appends from there.
    pub fn resume(path: impl AsRef<Path>, tools: Vec<ToolSpec>, interval: f64) -> Result<Self, MeasureError> {
        let fresh = Self::create(path.as_ref().with_extension("csv.probe"), tools, interval)?;
        let _ = std::fs::remove_file(path.as_ref().with_extension("csv.probe"));
        let header = fresh.header();
        let (csv, rows) = CsvWriter::append(path, &header)?;
        let mut r = Self { csv, ..fresh };
        for row in &rows {
            for k in 0..r.tools.len() {
                let c = &row[1 + 6 * k..7 + 6 * k];
                r.series[k].push(ToolSample {
                    time: row[0],
                    travel: c[0],
                    draft: c[1],
                    lateral: c[2],
                    vertical: c[3],
                    torque: c[4],
                    power: c[5],
                });
            }
        }
        if let Some(last) = rows.last() {
            r.next = crate::next_on_grid(last[0], interval);
        }
        Ok(r)
    }

    fn header(&self) -> Vec<String> {
        let mut header = vec!["time_s".to_string()];
        for t in &self.tools {
            for q in ["travel_m", "draft_N", "lateral_N", "vertical_N", "torque_Nm", "power_W"] {
                header.push(format!("{}_{q}", t.name));
            }
        }
        header
    }

    pub fn tools(&self) -> &[ToolSpec] {
        &self.tools
    }

    /// Records a row if the sampling time has come; returns whether it did.
    pub fn sample(&mut self, world: &World) -> Result<bool, MeasureError> {
        if world.time + 1e-12 * self.interval < self.next {
            return Ok(false);
        }
        self.next = crate::next_on_grid(world.time, self.interval);
        let mut row = vec![world.time];
        for (k, t) in self.tools.iter().enumerate() {
            let w = &world.walls[t.wall];
            let [draft, lateral, vertical, torque, power] = components(w, t.travel, t.axis);
            let travel = (w.center_of_rotation - t.origin).dot(t.travel);
            let s = ToolSample { time: world.time, travel, draft, lateral, vertical, torque, power };
            row.extend_from_slice(&[travel, draft, lateral, vertical, torque, power]);
            self.series[k].push(s);
        }
        self.csv.row(&row)?;
        Ok(true)
    }

    pub fn series(&self, tool: usize) -> &[ToolSample] {
        &self.series[tool]
    }

    pub fn flush(&mut self) -> Result<(), MeasureError> {
        self.csv.flush()
    }

    /// Steady-state means and deviations over the part `window` = (from, to) of each tool's
    /// travel, as fractions of the distance covered (default (¼, ¾): the middle half).
    pub fn summary(&self, window: (f64, f64)) -> Vec<ToolSummary> {
        self.tools
            .iter()
            .zip(&self.series)
            .map(|(t, s)| {
                let total = s.last().map_or(0.0, |x| x.travel);
                let (lo, hi) = (window.0 * total, window.1 * total);
                let x: Vec<f64> = s.iter().map(|x| x.travel).collect();
                let stat = |f: fn(&ToolSample) -> f64| {
                    let y: Vec<f64> = s.iter().map(f).collect();
                    crate::window_mean_std(&x, &y, lo, hi).map(|(mean, std, _)| Steady { mean, std })
                };
                ToolSummary {
                    name: t.name.clone(),
                    window_m: (lo, hi),
                    samples: x.iter().filter(|&&v| v >= lo && v <= hi).count(),
                    draft_n: stat(|x| x.draft),
                    lateral_n: stat(|x| x.lateral),
                    vertical_n: stat(|x| x.vertical),
                    torque_nm: stat(|x| x.torque),
                    power_w: stat(|x| x.power),
                    total_travel_m: total,
                }
            })
            .collect()
    }

    /// One PNG per tool: draft, lateral and vertical force against travel distance.
    pub fn plot(&self, dir: impl AsRef<Path>) -> Result<Vec<std::path::PathBuf>, MeasureError> {
        let mut files = Vec::new();
        for (t, s) in self.tools.iter().zip(&self.series) {
            let x: Vec<f64> = s.iter().map(|x| x.travel).collect();
            let series = [
                crate::Series::new("draft F_D", x.clone(), s.iter().map(|x| x.draft).collect()),
                crate::Series::new("lateral F_L", x.clone(), s.iter().map(|x| x.lateral).collect()),
                crate::Series::new("vertical F_V", x, s.iter().map(|x| x.vertical).collect()),
            ];
            let path = dir.as_ref().join(format!("forces_{}.png", t.name));
            crate::line_plot(
                &path,
                &format!("{}: forces on the tool", t.name),
                "travel distance (m)",
                "force (N)",
                &series,
            )?;
            files.push(path);
        }
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tilth_engine::WallShape;

    /// PHYSICS.md §7.4 test 3: a tangential force (0, 0, −2) N at 0.3 m along x from the
    /// axle gives M = (0, 0.6, 0) N·m; a force (−5, 0, 0) on the tool with t̂ = x̂ is a
    /// draft of +5 N.
    #[test]
    fn torque_accumulation_and_draft_sign() {
        let mut w = Wall::new("disc", WallShape::Plane { point: DVec3::ZERO, normal: DVec3::Z }, 0);
        let xc = DVec3::new(0.3, 0.0, 0.0);
        let f = DVec3::new(0.0, 0.0, -2.0);
        w.moment = (xc - w.center_of_rotation).cross(f);
        assert!((w.moment - DVec3::new(0.0, 0.6, 0.0)).length() < 1e-15);
        w.force = DVec3::new(-5.0, 0.0, 0.0);
        let [draft, lateral, vertical, torque, _] = components(&w, DVec3::X, DVec3::Y);
        assert_eq!((draft, lateral, vertical), (5.0, 0.0, 0.0));
        assert!((torque - 0.6).abs() < 1e-15);
        // lateral is +y (left of +x travel), vertical +z
        w.force = DVec3::new(0.0, 3.0, -4.0);
        let [_, lateral, vertical, _, _] = components(&w, DVec3::X, DVec3::Y);
        assert_eq!((lateral, vertical), (3.0, -4.0));
    }
}
