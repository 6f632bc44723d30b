//! Tool forces (PHYSICS.md §7.2, studies.md §1.6): draft, lateral and vertical force,
//! axle torque and power of each tool, at a fixed rate of simulated time into `forces.csv`,
//! with steady-state statistics over the middle of the travel and PNG plots.
//!
//! Each row is the average over the interval since the previous row, `ΔI/Δt` of the
//! impulse integrals the engine sums every step (`Wall::impulse`, `angular_impulse`,
//! `work`), so every step's contact forces count (studies.md §1.6) and standard deviations
//! do not depend on which steps the samples fall on.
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

/// Draft, lateral, vertical, torque and power of a wall in the last step (PHYSICS.md §7.2).
pub fn components(w: &Wall, travel: DVec3, axis: DVec3) -> [f64; 5] {
    let load =
        Load { force: w.force, moment: w.moment, work_rate: w.force.dot(w.velocity) + w.moment.dot(w.spin) };
    load.components(travel, axis)
}

/// A load on a tool: force, moment about its centre of rotation and the rate of work the
/// contacts do on it (`F·v_w + M·ω_w`), in one step or averaged over an interval.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Load {
    pub force: DVec3,
    pub moment: DVec3,
    pub work_rate: f64,
}

impl Load {
    /// Draft, lateral, vertical, torque about `axis` and power drawn (PHYSICS.md §7.2).
    pub fn components(&self, travel: DVec3, axis: DVec3) -> [f64; 5] {
        let z = DVec3::Z;
        let f = self.force;
        [-f.dot(travel), f.dot(z.cross(travel)), f.dot(z), self.moment.dot(axis), -self.work_rate]
    }
}

/// A wall's load integrals at one time: where the next interval average starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LoadMark {
    pub time: f64,
    pub impulse: [f64; 3],
    pub angular_impulse: [f64; 3],
    pub work: f64,
}

impl LoadMark {
    pub fn of(w: &Wall, time: f64) -> Self {
        Self {
            time,
            impulse: w.impulse.to_array(),
            angular_impulse: w.angular_impulse.to_array(),
            work: w.work,
        }
    }

    /// The average load on `w` from this mark to `time` (`ΔI/Δt`); the last step's load
    /// when no time has passed.
    pub fn average_to(&self, w: &Wall, time: f64) -> Load {
        let dt = time - self.time;
        if !(dt > 0.0) {
            let work_rate = w.force.dot(w.velocity) + w.moment.dot(w.spin);
            return Load { force: w.force, moment: w.moment, work_rate };
        }
        Load {
            force: (w.impulse - DVec3::from_array(self.impulse)) / dt,
            moment: (w.angular_impulse - DVec3::from_array(self.angular_impulse)) / dt,
            work_rate: (w.work - self.work) / dt,
        }
    }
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
    /// Per tool, the integrals at the last row (`None` before the first: that row is the
    /// last step's load).
    marks: Vec<Option<LoadMark>>,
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
        let marks = vec![None; n];
        Ok(Self { tools, interval, next: f64::NEG_INFINITY, marks, series: vec![Vec::new(); n], csv })
    }

    /// Starts the first interval at the world's present state (so the first row is an
    /// average too).
    pub fn mark(&mut self, world: &World) {
        for (m, t) in self.marks.iter_mut().zip(&self.tools) {
            *m = Some(LoadMark::of(&world.walls[t.wall], world.time));
        }
    }

    /// The integrals at the last row, one per tool (a checkpoint carries them).
    pub fn marks(&self) -> &[Option<LoadMark>] {
        &self.marks
    }

    /// Continues a recording after a restart from a checkpoint taken at `time`, with the
    /// `marks` that checkpoint carried: keeps the rows up to `time` (so the steady-state
    /// figures cover the whole pass), drops later ones (a resumed run writes them again)
    /// and appends from there.
    pub fn resume(
        path: impl AsRef<Path>,
        tools: Vec<ToolSpec>,
        interval: f64,
        time: f64,
        marks: &[Option<LoadMark>],
    ) -> Result<Self, MeasureError> {
        let fresh = Self::create(path.as_ref().with_extension("csv.probe"), tools, interval)?;
        let _ = std::fs::remove_file(path.as_ref().with_extension("csv.probe"));
        let header = fresh.header();
        truncate_after(path.as_ref(), time)?;
        let (csv, rows) = CsvWriter::append(path, &header)?;
        let mut r = Self { csv, ..fresh };
        if marks.len() == r.marks.len() {
            r.marks.copy_from_slice(marks);
        }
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
            let load = match self.marks[k] {
                Some(m) => m.average_to(w, world.time),
                None => LoadMark::of(w, world.time).average_to(w, world.time),
            };
            self.marks[k] = Some(LoadMark::of(w, world.time));
            let [draft, lateral, vertical, torque, power] = load.components(t.travel, t.axis);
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

/// Keeps the header and the rows of `path` up to time `t` (a torn last line goes too);
/// times are printed to 10 digits, so a row at `t` itself may read up to 5e-10·t later.
pub(crate) fn truncate_after(path: &Path, t: f64) -> Result<(), MeasureError> {
    let text = std::fs::read_to_string(path).map_err(|e| MeasureError::io(path, e))?;
    let mut keep = String::with_capacity(text.len());
    for (k, line) in text.split_inclusive('\n').enumerate() {
        let time: f64 = line.split(',').next().and_then(|x| x.trim().parse().ok()).unwrap_or(f64::NAN);
        if k == 0 || (line.ends_with('\n') && time <= t + 1e-9 * t.abs()) {
            keep.push_str(line);
        }
    }
    std::fs::write(path, keep).map_err(|e| MeasureError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tilth_engine::{
        ContactModel, Fixity, LinearParams, Material, MaterialTable, Settings, SphereInit, Timestep,
        WallShape,
    };

    const DT: f64 = 1e-5;

    /// A world with no gravity, a fixed step, one sphere (radius 10 mm, held at its
    /// velocity `v`, no spin) at `x` and the 0.4 m square `wall` in the plane z = 0.
    fn world(x: DVec3, v: DVec3, p: LinearParams, center_of_rotation: DVec3, wall_velocity: DVec3) -> World {
        let mut t = MaterialTable::new();
        let b =
            t.add_material(Material { name: "ball".into(), density: 2650.0, local_damping: 0.0 }).unwrap();
        let s = t.add_material(Material { name: "steel".into(), density: 0.0, local_damping: 0.0 }).unwrap();
        t.set_model(b, b, ContactModel { linear: p, bond: None });
        t.set_model(b, s, ContactModel { linear: p, bond: None });
        let settings =
            Settings { gravity: DVec3::ZERO, timestep: Timestep::Fixed(DT), ..Settings::default() };
        let mut w = World::new(t, settings);
        let shape = WallShape::Rect {
            center: DVec3::new(0.3, 0.2, 0.0),
            u: DVec3::X,
            v: DVec3::Y,
            half_u: 0.2,
            half_v: 0.2,
        };
        let mut wall = Wall::new("tool", shape, s);
        wall.set_center_of_rotation(center_of_rotation);
        wall.velocity = wall_velocity;
        w.add_wall(wall).unwrap();
        let mut init = SphereInit::at(x, 0.01, b);
        init.velocity = v;
        w.add_sphere(init).unwrap();
        w.spheres.set_fixity(0, Fixity { translation: true, rotation: true });
        w
    }

    fn recorder(name: &str, w: &World) -> ToolForceRecorder {
        let dir = std::env::temp_dir().join(format!("tilth-toolforces-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let spec =
            ToolSpec { name: "tool".into(), wall: 0, travel: DVec3::X, axis: DVec3::Y, origin: DVec3::ZERO };
        let mut r = ToolForceRecorder::create(dir.join("forces.csv"), vec![spec], 1e-3).unwrap();
        r.mark(w);
        r
    }

    /// A constant load: a held sphere 0.1 mm into the wall, k_n = 1e5 N/m, pushes it with
    /// 10 N every step, so every interval average is exactly 10 N down.
    #[test]
    fn a_constant_force_averages_to_itself() {
        let mut w = world(
            DVec3::new(0.3, 0.2, 0.0099),
            DVec3::ZERO,
            LinearParams::stiff(1e5, 1e5),
            DVec3::ZERO,
            DVec3::ZERO,
        );
        let mut r = recorder("constant", &w);
        for _ in 0..3000 {
            w.step().unwrap();
            r.sample(&w).unwrap();
        }
        let s = r.series(0);
        assert!(s.len() >= 3, "{} rows", s.len());
        for x in s {
            assert!((x.vertical + 10.0).abs() < 1e-9, "vertical {} at {}", x.vertical, x.time);
            assert_eq!((x.draft, x.lateral), (0.0, 0.0));
        }
    }

    /// A ramp: the held sphere moves into the wall at 10 mm/s from first touch, so the
    /// force of step n (evaluated at t_n = n Δt) is k_n v t_n. A row at T_j then reads the
    /// interval mean k_n v (T_(j−1) + T_j − Δt)/2, not the last step's k_n v (T_j − Δt),
    /// which lies k_n v ΔT/2 = 0.5 N away.
    #[test]
    fn a_ramp_averages_to_the_interval_mean() {
        let (k, v) = (1e5, 0.01);
        let mut w = world(
            DVec3::new(0.3, 0.2, 0.01),
            DVec3::new(0.0, 0.0, -v),
            LinearParams::stiff(k, k),
            DVec3::ZERO,
            DVec3::ZERO,
        );
        let mut r = recorder("ramp", &w);
        for _ in 0..5000 {
            w.step().unwrap();
            r.sample(&w).unwrap();
        }
        let s = r.series(0);
        assert!(s.len() >= 5, "{} rows", s.len());
        let mut prev = 0.0;
        for x in s {
            let mean = k * v * (prev + x.time - DT) / 2.0;
            let last = k * v * (x.time - DT);
            assert!(
                (-x.vertical - mean).abs() < 1e-6 * (1.0 + mean),
                "row at {}: {} vs mean {mean}",
                x.time,
                -x.vertical
            );
            if x.time - prev > 0.5e-3 {
                assert!((-x.vertical - last).abs() > 0.45, "row at {} reads the last step {last}", x.time);
            }
            prev = x.time;
        }
    }

    /// PHYSICS.md §7.2 through the engine, with the moment worked by hand. A held sphere
    /// (radius 10 mm) at (0.3, 0.2, 0.0099) m is 0.1 mm into a square plate in z = 0 whose
    /// axle is at x_cr = (0, 0, 0.05) m; the plate slides +x at 0.02 m/s under it,
    /// k_n = k_s = 1e5 N/m, sticking. After 1000 steps of 1e-5 s the force on the plate is
    /// F = (−k_s·0.02·0.01, 0, −k_n·1e-4) = (−20, 0, −10) N at the contact point
    /// x_c = (0.3, 0.2, −5e-5) (mid-overlap), and the last evaluation saw the axle at
    /// x = 0.02·999e-5 = 1.998e-4 m, so r = x_c − x_cr = (0.2998002, 0.2, −0.05005) and
    /// M = r × F = (0.2·(−10) − 0, (−0.05005)(−20) − 0.2998002·(−10), 0 − 0.2·(−20))
    ///   = (−2, 3.999002, 4) N·m.
    /// With t̂ = x̂, â = ŷ: draft +20 N, vertical −10 N, torque 3.999002 N·m, power drawn
    /// −F·v_w = 0.4 W.
    #[test]
    fn moment_about_the_axle_of_an_off_axis_contact() {
        let mut p = LinearParams::stiff(1e5, 1e5);
        p.fric = 1e3;
        let x_cr = DVec3::new(0.0, 0.0, 0.05);
        let v_w = DVec3::new(0.02, 0.0, 0.0);
        let mut w = world(DVec3::new(0.3, 0.2, 0.0099), DVec3::ZERO, p, x_cr, v_w);
        w.run_steps(1000).unwrap();
        let wall = &w.walls[0];
        assert!((wall.force - DVec3::new(-20.0, 0.0, -10.0)).length() < 1e-8, "{:?}", wall.force);
        assert!((wall.moment - DVec3::new(-2.0, 3.999002, 4.0)).length() < 1e-8, "{:?}", wall.moment);
        let [draft, lateral, vertical, torque, power] = components(wall, DVec3::X, DVec3::Y);
        assert!((draft - 20.0).abs() < 1e-8 && lateral.abs() < 1e-12 && (vertical + 10.0).abs() < 1e-8);
        assert!((torque - 3.999002).abs() < 1e-8, "torque {torque}");
        assert!((power - 0.4).abs() < 1e-9, "power {power}");
    }

    /// PHYSICS.md §7.4 test 3, the sign half (the moment itself is worked through the
    /// engine above): a force (−5, 0, 0) on the tool with t̂ = x̂ is a draft of +5 N, a
    /// moment (0, 0.6, 0) about â = ŷ a torque of 0.6 N·m; lateral is +y (left of +x
    /// travel), vertical +z.
    #[test]
    fn torque_accumulation_and_draft_sign() {
        let load =
            Load { force: DVec3::new(-5.0, 0.0, 0.0), moment: DVec3::new(0.0, 0.6, 0.0), work_rate: 0.0 };
        let [draft, lateral, vertical, torque, _] = load.components(DVec3::X, DVec3::Y);
        assert_eq!((draft, lateral, vertical, torque), (5.0, 0.0, 0.0, 0.6));
        let load = Load { force: DVec3::new(0.0, 3.0, -4.0), ..load };
        let [_, lateral, vertical, _, _] = load.components(DVec3::X, DVec3::Y);
        assert_eq!((lateral, vertical), (3.0, -4.0));
    }
}
