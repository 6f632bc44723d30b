//! `vane.csv` (every `[output] force_interval`: time, rotation angle, resisting torque
//! about the vane axis, each the average over the interval), `plots/vane_torque.png` and
//! the `vane` section of `summary.json` with T_S, the maximum torque (studies.md §5.4),
//! for scenarios with a `type = "vane"` tool.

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

impl Probe for Vane {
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

    fn finish(&mut self, _: &World) -> Result<Finished> {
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
        let value = serde_json::json!({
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
