//! `vane.csv` (every `[output] force_interval`: time, rotation angle, resisting torque
//! about the vane axis, each the average over the interval), `plots/vane_torque.png` and
//! the `vane` section of `summary.json` with T_S, the maximum torque (studies.md §5.4),
//! for scenarios with a `type = "vane"` tool; and two pictures of the broken bonds
//! (`plots/vane_breaks_section.png`, a slab one sphere diameter thick through the axis and
//! a blade, and `plots/vane_breaks_radius.png`, every break at its distance from the axis
//! and its height), each break coloured by the stage it broke in, with the count per stage
//! in the summary (`breaks_by_stage`).

use super::{At, Finished, Probe, Section, Setup};
use crate::error::{io, Result};
use std::path::PathBuf;
use tilth_engine::{DVec3, WallShape, World};
use tilth_measure::tool_forces::LoadMark;
use tilth_measure::vane::DQuat;
use tilth_measure::vane::{angle_about, peak_torque, unwrap_angle, VaneLog};
use tilth_scene::ToolShapeDef;

pub struct Vane {
    log: VaneLog,
    name: String,
    wall: usize,
    axis: DVec3,
    start: DQuat,
    interval: f64,
    next: f64,
    mark: Option<LoadMark>,
    /// Unwrapped angle of the last row [rad].
    angle: f64,
    dir: PathBuf,
    /// T_M [N·m], if given.
    target: Option<f64>,
    /// Start time and name of each stage begun in this run (for the break pictures).
    stages: Vec<(f64, String)>,
    stage_names: Vec<String>,
}

fn orientation(w: &World, wall: usize) -> DQuat {
    match &w.walls[wall].shape {
        WallShape::Mesh(m) => m.rotation,
        _ => DQuat::IDENTITY,
    }
}

impl Vane {
    /// `None` without a vane tool (the first vane is the one recorded).
    pub fn new(s: &Setup) -> Result<Option<Self>> {
        let Some((k, t)) =
            s.sc.tools.iter().enumerate().find(|(_, t)| matches!(t.shape, ToolShapeDef::Vane { .. }))
        else {
            return Ok(None);
        };
        let path = s.dir.join("vane.csv");
        let axis = t.axis_vec().unwrap_or(DVec3::Z);
        let interval = s.sc.output.force_interval;
        let (log, mark, next) = match s.resumed {
            Some(h) if path.exists() => (
                VaneLog::resume(&path, s.world.time)?,
                h.tool_marks.get(k).copied().flatten(),
                tilth_measure::next_on_grid(s.world.time, interval),
            ),
            _ => {
                (VaneLog::create(&path)?, Some(LoadMark::of(&s.world.walls[t.wall_index], s.world.time)), 0.0)
            }
        };
        let angle = log.rows.last().map_or(0.0, |r| r[1].to_radians());
        Ok(Some(Self {
            log,
            name: t.name.clone(),
            wall: t.wall_index,
            axis,
            start: t.rotation_quat(),
            interval,
            next,
            mark,
            angle,
            dir: s.dir.to_path_buf(),
            target: match t.shape {
                ToolShapeDef::Vane { target_torque, .. } => target_torque,
                _ => None,
            },
            stages: Vec::new(),
            stage_names: s.sc.stages.iter().map(|st| st.name.clone()).collect(),
        }))
    }

    fn row(&mut self, w: &World) -> Result<()> {
        let wall = &w.walls[self.wall];
        let load = match self.mark {
            Some(m) => m.average_to(wall, w.time),
            None => LoadMark::of(wall, w.time).average_to(wall, w.time),
        };
        self.mark = Some(LoadMark::of(wall, w.time));
        self.angle = unwrap_angle(self.angle, angle_about(self.start, orientation(w, self.wall), self.axis));
        // resisting torque: against the sense the vane turns in (+axis before it turns)
        let sense = if self.angle < 0.0 { -1.0 } else { 1.0 };
        let torque = -sense * load.moment.dot(self.axis);
        self.log.row(w.time, self.angle.abs().to_degrees(), torque)?;
        Ok(())
    }
}

impl Vane {
    /// The break pictures and the count of breaks per stage (stages begun in this run;
    /// breaks before the first of them are "earlier").
    fn breaks(&self, w: &World, plots: &std::path::Path, lines: &mut Vec<String>) -> serde_json::Value {
        use tilth_measure::vane::{breaks_radial_picture, breaks_section_picture, BreakPoint, RadialFrame};
        let mut groups: Vec<String> = Vec::new();
        let earlier = self.stages.first().is_none_or(|s| w.bond_breaks.iter().any(|b| b.time < s.0));
        if earlier {
            groups.push("earlier".into());
        }
        groups.extend(self.stages.iter().map(|s| s.1.clone()));
        let group_of = |t: f64| {
            let k = self.stages.iter().rposition(|s| s.0 <= t);
            match k {
                Some(k) => k + usize::from(earlier),
                None => 0,
            }
        };
        let pts: Vec<BreakPoint> = w
            .bond_breaks
            .iter()
            .map(|b| BreakPoint { at: b.position.to_array(), group: group_of(b.time) })
            .collect();
        let mut counts = serde_json::Map::new();
        for (k, g) in groups.iter().enumerate() {
            counts.insert(g.clone(), pts.iter().filter(|p| p.group == k).count().into());
        }
        let s = &w.spheres;
        let spheres: Vec<([f64; 3], f64)> =
            (0..s.len()).map(|i| (s.position[i].to_array(), s.radius[i])).collect();
        let tris: Vec<[[f64; 3]; 3]> = match w.wall_triangles(self.wall) {
            Some((v, t)) => t.iter().map(|t| t.map(|i| v[i as usize].to_array())).collect(),
            None => Vec::new(),
        };
        if spheres.is_empty() || tris.is_empty() {
            return serde_json::Value::Object(counts);
        }
        let n = (3 * tris.len()) as f64;
        let centre = tris.iter().flatten().fold([0.0, 0.0], |a, c| [a[0] + c[0] / n, a[1] + c[1] / n]);
        let dist = |c: &[f64; 3]| (c[0] - centre[0]).hypot(c[1] - centre[1]);
        let width = tris.iter().flatten().map(dist).fold(0.0, f64::max);
        let vz = tris
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, c| (a.0.min(c[2]), a.1.max(c[2])));
        let r_max = spheres.iter().map(|(c, r)| dist(c) + r).fold(0.0, f64::max);
        let z_top = spheres.iter().map(|(c, r)| c[2] + r).fold(vz.1, f64::max);
        let z_bottom = spheres.iter().map(|(c, r)| c[2] - r).fold(vz.0, f64::min);
        let diameter = 2.0 * spheres.iter().map(|p| p.1).sum::<f64>() / spheres.len() as f64;
        let section = breaks_section_picture(
            &spheres,
            &pts,
            &groups,
            &tris,
            centre,
            diameter,
            &format!("vane '{}': broken bonds in the section through the axis (y = const)", self.name),
        );
        let radial = breaks_radial_picture(
            &pts,
            &groups,
            RadialFrame { axis_at: centre, vane_width: width, vane_z: vz, r_max, z_range: (z_bottom, z_top) },
            &format!("vane '{}': every broken bond at its distance from the axis", self.name),
        );
        for (pic, file) in [(section, "vane_breaks_section.png"), (radial, "vane_breaks_radius.png")] {
            let png = plots.join(file);
            lines.push(match pic.write_png(&png) {
                Ok(_) => format!("vane break picture: {}", png.display()),
                Err(e) => format!("warning: no vane break picture {file} ({e})"),
            });
        }
        serde_json::Value::Object(counts)
    }
}

impl Probe for Vane {
    fn stage_begins(&mut self, w: &World, stage: usize) -> Result<()> {
        let name = self.stage_names.get(stage).cloned().unwrap_or_else(|| format!("stage {stage}"));
        self.stages.push((w.time, name));
        Ok(())
    }

    fn sample(&mut self, at: &At) -> Result<()> {
        if at.world.time + 1e-12 * self.interval < self.next {
            return Ok(());
        }
        self.next = tilth_measure::next_on_grid(at.world.time, self.interval);
        self.row(at.world)
    }

    fn flush(&mut self) -> Result<()> {
        Ok(self.log.flush()?)
    }

    fn finish(&mut self, w: &World) -> Result<Finished> {
        self.log.flush()?;
        let plots = self.dir.join("plots");
        std::fs::create_dir_all(&plots).map_err(io(&plots))?;
        let png = plots.join("vane_torque.png");
        let mut lines =
            vec![match self.log.plot(&png, &format!("vane '{}': torque against rotation", self.name)) {
                Ok(()) => format!("vane plot: {}", png.display()),
                Err(e) => format!("warning: no vane plot ({e})"),
            }];
        let peak = peak_torque(&self.log.rows);
        lines.push(match peak {
            Some((t, a)) => format!("vane '{}': T_S = {t:.4e} N·m (maximum, at {a:.2}°)", self.name),
            None => format!("vane '{}': it never turned, no T_S", self.name),
        });
        // Eq. 6.5: RE = |T_S − T_M| / T_M × 100 %
        let re = match (peak, self.target) {
            (Some((t, _)), Some(m)) => Some(100.0 * (t - m).abs() / m),
            _ => None,
        };
        if let (Some(re), Some(m)) = (re, self.target) {
            lines.push(format!("vane '{}': RE against T_M = {m} N·m: {re:.2} %", self.name));
        }
        let breaks_by_stage = self.breaks(w, &plots, &mut lines);
        let value = serde_json::json!({
            "breaks_by_stage": breaks_by_stage,
            "target_torque_nm": self.target,
            "relative_error_pct": re,
            "tool": self.name,
            "t_s_nm": peak.map(|p| p.0),
            "angle_at_t_s_deg": peak.map(|p| p.1),
            "final_angle_deg": self.angle.abs().to_degrees(),
            "rows": self.log.rows.len(),
        });
        Ok(Finished { section: Some(Section::Other { name: "vane".into(), value }), lines })
    }
}
