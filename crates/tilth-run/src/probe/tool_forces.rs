//! `forces.csv` (every `[output] force_interval`, each row the average over the interval
//! since the previous one), `plots/forces_*.png` and the steady-state
//! tool forces of `summary.json` (`tools`), for scenarios with tools.

use super::{At, Finished, Probe, Section, Setup};
use crate::checkpoint::Header;
use crate::error::{io, Result};
use std::path::PathBuf;
use tilth_engine::{DVec3, World};
use tilth_measure::tool_forces::Steady;
use tilth_measure::{ToolForceRecorder, ToolSpec};

pub struct ToolForces {
    recorder: ToolForceRecorder,
    dir: PathBuf,
    steady_window: (f64, f64),
}

impl ToolForces {
    /// `None` for a scenario without tools.
    pub fn new(s: &Setup) -> Result<Option<Self>> {
        let specs: Vec<ToolSpec> =
            s.sc.tools
                .iter()
                .map(|t| ToolSpec {
                    name: t.name.clone(),
                    wall: t.wall_index,
                    travel: DVec3::from_array(t.travel_direction),
                    axis: t.axis.map_or(DVec3::ZERO, DVec3::from_array),
                    origin: DVec3::from_array(t.center),
                })
                .collect();
        if specs.is_empty() {
            return Ok(None);
        }
        let path = s.dir.join("forces.csv");
        let interval = s.sc.output.force_interval;
        let recorder = match s.resumed {
            Some(h) if path.exists() => {
                ToolForceRecorder::resume(path, specs, interval, s.world.time, &h.tool_marks)?
            }
            _ => {
                let mut r = ToolForceRecorder::create(path, specs, interval)?;
                r.mark(s.world);
                r
            }
        };
        Ok(Some(Self { recorder, dir: s.dir.to_path_buf(), steady_window: s.sc.output.steady_window }))
    }
}

fn show(s: &Option<Steady>) -> String {
    s.map_or("n/a".to_string(), |s| format!("{:.2} ± {:.2}", s.mean, s.std))
}

impl Probe for ToolForces {
    fn sample(&mut self, at: &At) -> Result<()> {
        self.recorder.sample(at.world)?;
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        Ok(self.recorder.flush()?)
    }

    fn save(&self, header: &mut Header) {
        header.tool_marks = self.recorder.marks().to_vec();
    }

    fn finish(&mut self, _: &World) -> Result<Finished> {
        self.recorder.flush()?;
        let tools = self.recorder.summary(self.steady_window);
        let plots = self.dir.join("plots");
        std::fs::create_dir_all(&plots).map_err(io(&plots))?;
        let mut lines = vec![match self.recorder.plot(&plots) {
            Ok(files) => format!(
                "force plots: {}",
                files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            ),
            Err(e) => format!("warning: no force plot ({e})"),
        }];
        for t in &tools {
            lines.push(format!(
                "tool '{}': steady over travel {:.3}–{:.3} m: draft {} N, lateral {} N, vertical {} N",
                t.name,
                t.window_m.0,
                t.window_m.1,
                show(&t.draft_n),
                show(&t.lateral_n),
                show(&t.vertical_n)
            ));
        }
        Ok(Finished { section: Some(Section::Tools(tools)), lines })
    }
}
