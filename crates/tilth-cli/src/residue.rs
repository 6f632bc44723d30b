//! Residue outputs of a run (studies.md §2.8–§2.9): tracer trajectories (`tracers.csv`,
//! `plots/tracers_*.png`), top views before and after the tool's pass
//! (`images/topview_{before,after}{,_binary}.png`), the residue incorporation rate R_I and
//! the tracer displacements for `summary.json`.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::{Path, PathBuf};
use tilth_engine::{DVec3, World};
use tilth_measure::topview::{
    Class, ColourStyle, PixelCounts, TopCapsule, TopSphere, TopView, ViewArea, TRACER_BLUE,
};
use tilth_measure::tracers::{Tracer, TracerLog};
use tilth_measure::BodyRef;
use tilth_scene::Scenario;

/// Counts of one top view, kept on disk so a resumed run still knows its "before".
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ViewSummary {
    pub time_s: f64,
    pub residue_pixels: u64,
    pub soil_pixels: u64,
    pub background_pixels: u64,
    pub total_pixels: u64,
    /// Residue pixels / total pixels.
    pub residue_cover: f64,
}

impl ViewSummary {
    fn of(v: &TopView, time: f64) -> Self {
        let c: PixelCounts = v.counts();
        Self {
            time_s: time,
            residue_pixels: c.residue,
            soil_pixels: c.soil,
            background_pixels: c.background,
            total_pixels: c.total(),
            residue_cover: v.cover(),
        }
    }
}

/// One tracer's final displacement (after − before, centroid).
#[derive(Clone, Debug, Serialize)]
pub struct TracerResult {
    pub name: String,
    /// Lateral distance from the contour's front point A [m].
    pub distance_m: f64,
    pub initial_m: [f64; 3],
    pub final_m: [f64; 3],
    pub forward_m: f64,
    pub lateral_m: f64,
    pub vertical_m: f64,
}

/// The residue section of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ResidueSummary {
    pub pieces: usize,
    pub tracers: usize,
    pub mass_kg: f64,
    pub topview_pixel_m: Option<f64>,
    pub before: Option<ViewSummary>,
    pub after: Option<ViewSummary>,
    /// R_I = (N_residue,before − N_residue,after) / N_total × 100 % (§2.9).
    pub incorporation_rate_percent: Option<f64>,
    pub tracer_displacements: Vec<TracerResult>,
    /// Steps in which a residue axis crossed a tool triangle (should be 0).
    pub axis_piercings: u64,
}

/// Watches the residue of a run during the tool's stage.
pub struct ResidueProbe {
    dir: PathBuf,
    /// The tool stage (tracers are sampled, views taken around it).
    stage: usize,
    tool_wall: usize,
    tool_start_x: DVec3,
    travel: DVec3,
    at_travel: f64,
    distances: Vec<f64>,
    /// Samples on the grid of the sampling interval (the stage calls back at each grid
    /// point), so a resumed run samples at the same times.
    tracers: Option<TracerLog>,
    before: Option<ViewSummary>,
    before_view: Option<TopView>,
    after: Option<ViewSummary>,
    rate: Option<f64>,
}

fn view_of(w: &World, sc: &Scenario) -> Result<Option<TopView>> {
    let Some(tv) = &sc.output.topview else { return Ok(None) };
    let s = &w.spheres;
    let spheres: Vec<TopSphere> = (0..s.len())
        .map(|k| TopSphere { centre: s.position[k].to_array(), radius: s.radius[k], class: Class::Soil })
        .collect();
    let c = &w.capsules;
    let capsules: Vec<TopCapsule> = (0..c.len())
        .map(|k| {
            let (p, q) = c.ends(k);
            TopCapsule { p: p.to_array(), q: q.to_array(), radius: c.radius[k], class: Class::Residue }
        })
        .collect();
    let area = ViewArea::new(tv.min[0], tv.max[0], tv.min[1], tv.max[1]);
    Ok(Some(TopView::render(area, tv.pixel, &spheres, &capsules)?))
}

impl ResidueProbe {
    /// A probe for scenarios with residue and a tool; `None` otherwise. `resumed_at`: the
    /// checkpoint time of a resumed run (the tracer log continues, the "before" view is
    /// read back).
    pub fn new(dir: &Path, sc: &Scenario, resumed_at: Option<f64>) -> Result<Option<Self>> {
        if sc.residue.is_empty() {
            return Ok(None);
        }
        let tool = match &sc.tracers {
            Some(t) => sc.tool(&t.tool),
            None => sc.tools.first(),
        };
        let Some(tool) = tool else { return Ok(None) };
        let distances = sc.tracers.as_ref().map_or_else(Vec::new, |t| t.distances.clone());
        let names: Vec<Tracer> = distances
            .iter()
            .enumerate()
            .map(|(k, d)| Tracer::new(k as u32 + 1, format!("D{}", (d * 1e3).round() as i64)))
            .collect();
        let interval = tilth_scene::sample_interval(sc);
        let path = dir.join("tracers.csv");
        let tracers = if names.is_empty() {
            None
        } else {
            Some(match resumed_at {
                Some(t) if path.exists() => TracerLog::resume(&path, names, interval, t)?,
                _ => TracerLog::create(&path, names, interval)?,
            })
        };
        let before = match resumed_at {
            Some(_) => fs::read_to_string(dir.join("topview_before.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok()),
            None => None,
        };
        Ok(Some(Self {
            dir: dir.to_path_buf(),
            stage: tool.stage_index,
            tool_wall: tool.wall_index,
            tool_start_x: DVec3::from_array(tool.center),
            travel: DVec3::from_array(tool.travel_direction),
            at_travel: sc.tracers.as_ref().map_or(0.0, |t| t.at_travel),
            distances,
            tracers,
            before,
            before_view: None,
            after: None,
            rate: None,
        }))
    }

    /// The stage during which the tool passes.
    pub fn stage(&self) -> usize {
        self.stage
    }

    /// Tool travel measured from the tracers' original location [m].
    fn travel(&self, w: &World) -> f64 {
        (w.walls[self.tool_wall].center_of_rotation - self.tool_start_x).dot(self.travel) - self.at_travel
    }

    fn tracer_positions(w: &World, n: usize) -> Vec<[f64; 3]> {
        let c = &w.capsules;
        let mut v = vec![[f64::NAN; 3]; n];
        for k in 0..c.len() {
            let t = c.tag[k] as usize;
            if t >= 1 && t <= n {
                v[t - 1] = c.position[k].to_array();
            }
        }
        v
    }

    /// Samples the tracers (during the tool's stage).
    pub fn sample(&mut self, w: &World, stage: usize, force: bool) -> Result<()> {
        if stage != self.stage {
            return Ok(());
        }
        let travel = self.travel(w);
        if let Some(t) = self.tracers.as_mut() {
            let n = t.tracers().len();
            if force {
                t.record(w.time, travel, &Self::tracer_positions(w, n))?;
            } else {
                t.sample(w.time, travel, || Self::tracer_positions(w, n))?;
            }
        }
        Ok(())
    }

    fn style(w: &World, range: Option<(f64, f64)>) -> ColourStyle {
        ColourStyle {
            soil_heights: range,
            highlight: (0..w.capsules.len())
                .filter(|&k| w.capsules.tag[k] > 0)
                .map(|k| (BodyRef::Capsule(k), TRACER_BLUE))
                .collect(),
            ..ColourStyle::default()
        }
    }

    fn write_view(&self, v: &TopView, w: &World, which: &str, range: Option<(f64, f64)>) -> Result<()> {
        let images = self.dir.join("images");
        fs::create_dir_all(&images)?;
        v.write_colour_png(images.join(format!("topview_{which}.png")), &Self::style(w, range))?;
        v.write_binary_png(images.join(format!("topview_{which}_binary.png")))?;
        Ok(())
    }

    /// The "before" view, just before the tool's stage starts (tracers' first sample too).
    pub fn before_stage(&mut self, w: &World, sc: &Scenario, stage: usize) -> Result<()> {
        if stage != self.stage || self.before.is_some() {
            return Ok(());
        }
        if let Some(v) = view_of(w, sc)? {
            let summary = ViewSummary::of(&v, w.time);
            self.write_view(&v, w, "before", v.soil_height_range())?;
            fs::write(self.dir.join("topview_before.json"), serde_json::to_string_pretty(&summary)?)?;
            self.before = Some(summary);
            self.before_view = Some(v);
        }
        self.sample(w, stage, true)
    }

    /// The "after" view and R_I, when the tool's stage has ended.
    pub fn after_stage(&mut self, w: &World, sc: &Scenario, stage: usize) -> Result<()> {
        if stage != self.stage {
            return Ok(());
        }
        self.sample(w, stage, true)?;
        if let Some(v) = view_of(w, sc)? {
            let range =
                self.before_view.as_ref().and_then(|b| b.soil_height_range()).or(v.soil_height_range());
            self.write_view(&v, w, "after", range)?;
            let after = ViewSummary::of(&v, w.time);
            if let Some(b) = &self.before {
                // R_I = (N_before − N_after) / N_total × 100 % (the same grid before and after)
                self.rate = Some(
                    (b.residue_pixels as f64 - after.residue_pixels as f64) / after.total_pixels as f64
                        * 100.0,
                );
            }
            self.after = Some(after);
        }
        Ok(())
    }

    pub fn flush(&mut self) -> Result<()> {
        if let Some(t) = self.tracers.as_mut() {
            t.flush()?;
        }
        Ok(())
    }

    /// Plots and the summary section.
    pub fn finish(&mut self, w: &World, sc: &Scenario) -> Result<(ResidueSummary, Vec<PathBuf>)> {
        let mut plots = Vec::new();
        let mut displacements = Vec::new();
        if let Some(t) = self.tracers.as_mut() {
            t.flush()?;
            let dir = self.dir.join("plots");
            fs::create_dir_all(&dir)?;
            plots = t.plot(&dir).context("plotting the tracer trajectories")?;
            for (k, d) in t.displacements().into_iter().enumerate() {
                displacements.push(TracerResult {
                    name: d.name,
                    distance_m: self.distances.get(k).copied().unwrap_or(f64::NAN),
                    initial_m: d.initial,
                    final_m: d.last,
                    forward_m: d.dx,
                    lateral_m: d.dy,
                    vertical_m: d.dz,
                });
            }
        }
        let c = &w.capsules;
        let summary = ResidueSummary {
            pieces: c.len(),
            tracers: c.tag.iter().filter(|&&t| t > 0).count(),
            mass_kg: c.mass.iter().sum(),
            topview_pixel_m: sc.output.topview.as_ref().map(|t| t.pixel),
            before: self.before,
            after: self.after,
            incorporation_rate_percent: self.rate,
            tracer_displacements: displacements,
            axis_piercings: w.capsule_piercings(),
        };
        Ok((summary, plots))
    }
}
