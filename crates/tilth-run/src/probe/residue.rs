//! Residue outputs of a run (studies.md §2.8–§2.9): tracer trajectories (`tracers.csv`,
//! `plots/tracers_*.png`), top views before and after the tool's pass
//! (`images/topview_{before,after}{,_binary}.png`), the residue incorporation rate R_I and
//! the tracer displacements for `summary.json` (`residue`).
//!
//! "After" is the end of the tool's stage, or, when the tool has a `lift`, the end of the
//! lift stage (the tool clear, the residue settled); the state at the end of the pass is
//! then kept as well (`pass_end`, `images/topview_pass_end*.png`), and `after_motion` says
//! how still the residue and soil are when "after" is taken.

use super::{At, Finished, Probe, Section, Setup};
use crate::error::{io, Result};
use crate::summary::{nan3_if_null, nan_if_null};
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::PathBuf;
use tilth_engine::{DVec3, World};
use tilth_measure::topview::{
    Class, ColourStyle, PixelCounts, TopCapsule, TopSphere, TopView, ViewArea, TRACER_BLUE,
};
use tilth_measure::tracers::{Tracer, TracerLog};
use tilth_measure::BodyRef;
use tilth_scene::{StageReport, TopViewDef};

/// Counts of one top view, kept on disk so a resumed run still knows its "before".
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ViewSummary {
    pub time_s: f64,
    pub residue_pixels: u64,
    pub soil_pixels: u64,
    pub background_pixels: u64,
    pub total_pixels: u64,
    /// Residue pixels / total pixels.
    #[serde(deserialize_with = "nan_if_null")]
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
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TracerResult {
    /// `D<distance in mm>`.
    pub name: String,
    /// Lateral distance from the contour's front point A [m].
    #[serde(deserialize_with = "nan_if_null")]
    pub distance_m: f64,
    /// Centroid at the first sample [m].
    #[serde(deserialize_with = "nan3_if_null")]
    pub initial_m: [f64; 3],
    /// Centroid at the last sample [m].
    #[serde(deserialize_with = "nan3_if_null")]
    pub final_m: [f64; 3],
    /// Displacement along the tool's travel [m].
    #[serde(deserialize_with = "nan_if_null")]
    pub forward_m: f64,
    /// Displacement across the travel, horizontal [m].
    #[serde(deserialize_with = "nan_if_null")]
    pub lateral_m: f64,
    /// Vertical displacement [m].
    #[serde(deserialize_with = "nan_if_null")]
    pub vertical_m: f64,
}

/// The residue at the end of the tool's pass, when the "after" measurements wait for a
/// lift stage (the same quantities as `after`, R_I and the tracer displacements).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PassEnd {
    /// The stage whose end this is (the tool's).
    pub stage: String,
    pub time_s: f64,
    /// The top view then (`None` without `[output.topview]`).
    pub view: Option<ViewSummary>,
    /// R_I with this view as "after" [%].
    pub incorporation_rate_percent: Option<f64>,
    /// Tracer displacements from the first sample to this one.
    pub tracer_displacements: Vec<TracerResult>,
    /// How fast things move then.
    pub motion: BodyMotion,
}

/// How fast the residue and the soil move at one instant: the centroid speeds of the
/// residue pieces (tracers included) and of the tracers alone, and the soil sphere speeds
/// [m/s]; `None` where there is no such body.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct BodyMotion {
    pub time_s: f64,
    pub residue_max_speed_m_s: Option<f64>,
    pub residue_mean_speed_m_s: Option<f64>,
    pub tracer_max_speed_m_s: Option<f64>,
    pub soil_max_speed_m_s: Option<f64>,
    pub soil_mean_speed_m_s: Option<f64>,
}

impl BodyMotion {
    pub fn of(w: &World) -> Self {
        let c = &w.capsules;
        let max_mean = |v: &mut dyn Iterator<Item = f64>| {
            let (mut n, mut sum, mut max) = (0usize, 0.0, 0.0f64);
            for x in v {
                n += 1;
                sum += x;
                max = max.max(x);
            }
            (n > 0).then(|| (max, sum / n as f64))
        };
        let residue = max_mean(&mut (0..c.len()).map(|k| c.velocity[k].length()));
        let tracers = max_mean(&mut (0..c.len()).filter(|&k| c.tag[k] > 0).map(|k| c.velocity[k].length()));
        let s = &w.spheres;
        let soil = max_mean(&mut (0..s.len()).map(|k| s.velocity[k].length()));
        Self {
            time_s: w.time,
            residue_max_speed_m_s: residue.map(|r| r.0),
            residue_mean_speed_m_s: residue.map(|r| r.1),
            tracer_max_speed_m_s: tracers.map(|r| r.0),
            soil_max_speed_m_s: soil.map(|r| r.0),
            soil_mean_speed_m_s: soil.map(|r| r.1),
        }
    }
}

/// The residue section of `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ResidueSummary {
    /// Residue pieces (capsules) at the end.
    pub pieces: usize,
    /// Of which tracers.
    pub tracers: usize,
    /// Total residue mass [kg].
    pub mass_kg: f64,
    /// Pixel size of the top views [m] (`None` without `[output.topview]`).
    pub topview_pixel_m: Option<f64>,
    /// The top view just before the tool's stage.
    pub before: Option<ViewSummary>,
    /// The top view at the end of the tool's stage, or of its lift stage (`after_stage`).
    pub after: Option<ViewSummary>,
    /// The stage at whose end `after`, R_I and the tracers' final positions are taken.
    #[serde(default)]
    pub after_stage: String,
    /// How fast the residue and soil move when `after` is taken.
    #[serde(default)]
    pub after_motion: Option<BodyMotion>,
    /// With a lift: the same measurements at the end of the pass (the tool's stage).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pass_end: Option<PassEnd>,
    /// R_I = (N_residue,before − N_residue,after) / N_total × 100 % (§2.9).
    pub incorporation_rate_percent: Option<f64>,
    pub tracer_displacements: Vec<TracerResult>,
    /// Steps in which a residue axis crossed a tool triangle (should be 0).
    pub axis_piercings: u64,
    /// Springs tying standing pieces to the soil (`anchor = "spring"`): installed, and
    /// of them broken by the end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anchors: Option<AnchorCount>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnchorCount {
    pub installed: usize,
    pub broken: usize,
}

/// Watches the residue of a run during the tool's stage.
pub struct ResidueProbe {
    dir: PathBuf,
    /// The tool stage (the "before" view is taken as it begins).
    stage: usize,
    /// The stage at whose end "after" is taken: the tool's, or its lift stage. Tracers
    /// are sampled from `stage` to here.
    after_stage: usize,
    after_stage_name: String,
    /// The tool stage's name (for `pass_end`).
    stage_name: String,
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
    after_motion: Option<BodyMotion>,
    rate: Option<f64>,
    pass_end: Option<PassEnd>,
    topview: Option<TopViewDef>,
}

fn view_of(w: &World, topview: &Option<TopViewDef>) -> Result<Option<TopView>> {
    let Some(tv) = topview else { return Ok(None) };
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
    /// A probe for scenarios with residue and a tool; `None` otherwise. A resumed run
    /// continues the tracer log and reads the "before" view back.
    pub fn new(s: &Setup) -> Result<Option<Self>> {
        let (dir, sc) = (s.dir, s.sc);
        let resumed_at = s.resumed.map(|_| s.world.time);
        if sc.residue.is_empty() {
            return Ok(None);
        }
        let tool = match &sc.tracers {
            Some(t) => sc.tool(&t.tool),
            None => sc.tools.first(),
        };
        let Some(tool) = tool else { return Ok(None) };
        // disc-contour tracers D<mm> ([tracers]) or a standing tracer line T0, T1, … (§4.7)
        let line = sc.residue.iter().find_map(|r| r.tracer_line.as_ref());
        let (distances, names): (Vec<f64>, Vec<Tracer>) = match (&sc.tracers, line) {
            (Some(t), _) => (
                t.distances.clone(),
                t.distances
                    .iter()
                    .enumerate()
                    .map(|(k, d)| Tracer::new(k as u32 + 1, format!("D{}", (d * 1e3).round() as i64)))
                    .collect(),
            ),
            (None, Some(l)) => (
                (0..l.count).map(|k| k as f64 * l.spacing).collect(),
                (0..l.count).map(|k| Tracer::new(k as u32 + 1, format!("T{k}"))).collect(),
            ),
            (None, None) => (Vec::new(), Vec::new()),
        };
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
        let read_back = |name: &str| match resumed_at {
            Some(_) => fs::read_to_string(dir.join(name)).ok(),
            None => None,
        };
        let before = read_back(BEFORE_JSON).and_then(|t| serde_json::from_str(&t).ok());
        let pass_end = read_back(PASS_END_JSON).and_then(|t| serde_json::from_str(&t).ok());
        let after_stage = tool.lift.as_ref().map_or(tool.stage_index, |l| l.stage_index);
        Ok(Some(Self {
            dir: dir.to_path_buf(),
            stage: tool.stage_index,
            after_stage,
            after_stage_name: sc.stages[after_stage].name.clone(),
            stage_name: sc.stages[tool.stage_index].name.clone(),
            tool_wall: tool.wall_index,
            tool_start_x: DVec3::from_array(tool.center),
            travel: DVec3::from_array(tool.travel_direction),
            at_travel: sc.tracers.as_ref().map_or(0.0, |t| t.at_travel),
            distances,
            tracers,
            before,
            before_view: None,
            after: None,
            after_motion: None,
            rate: None,
            pass_end,
            topview: sc.output.topview.clone(),
        }))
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

    /// Samples the tracers (from the tool's stage to the "after" stage).
    fn sample_tracers(&mut self, w: &World, stage: usize, force: bool) -> Result<()> {
        if stage < self.stage || stage > self.after_stage {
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
        fs::create_dir_all(&images).map_err(io(&images))?;
        v.write_colour_png(images.join(format!("topview_{which}.png")), &Self::style(w, range))?;
        v.write_binary_png(images.join(format!("topview_{which}_binary.png")))?;
        Ok(())
    }

    /// The "before" view, just before the tool's stage starts (tracers' first sample too).
    fn before_stage(&mut self, w: &World, stage: usize) -> Result<()> {
        if stage != self.stage || self.before.is_some() {
            return Ok(());
        }
        if let Some(v) = view_of(w, &self.topview)? {
            let summary = ViewSummary::of(&v, w.time);
            self.write_view(&v, w, "before", v.soil_height_range())?;
            let path = self.dir.join(BEFORE_JSON);
            let text = serde_json::to_string_pretty(&summary).expect("a view summary serialises");
            fs::write(&path, text).map_err(io(&path))?;
            self.before = Some(summary);
            self.before_view = Some(v);
        }
        self.sample_tracers(w, stage, true)
    }

    /// The top view now as `which` (written under `images/`), with R_I against "before".
    fn view_and_rate(&self, w: &World, which: &str) -> Result<(Option<ViewSummary>, Option<f64>)> {
        let Some(v) = view_of(w, &self.topview)? else { return Ok((None, None)) };
        let range = self.before_view.as_ref().and_then(|b| b.soil_height_range()).or(v.soil_height_range());
        self.write_view(&v, w, which, range)?;
        let view = ViewSummary::of(&v, w.time);
        // R_I = (N_before − N_after) / N_total × 100 % (the same grid before and after)
        let rate = self.before.as_ref().map(|b| {
            (b.residue_pixels as f64 - view.residue_pixels as f64) / view.total_pixels as f64 * 100.0
        });
        Ok((Some(view), rate))
    }

    /// At the end of the tool's stage when "after" waits for a lift stage: the pass-end
    /// view, R_I and tracer displacements (kept on disk for a resumed run). At the end of
    /// the "after" stage: the "after" view and R_I.
    fn after_stage(&mut self, w: &World, stage: usize) -> Result<()> {
        if stage == self.stage && self.after_stage > self.stage {
            self.sample_tracers(w, stage, true)?;
            let (view, rate) = self.view_and_rate(w, "pass_end")?;
            let pass_end = PassEnd {
                stage: self.stage_name.clone(),
                time_s: w.time,
                view,
                incorporation_rate_percent: rate,
                tracer_displacements: self.tracer_results(),
                motion: BodyMotion::of(w),
            };
            let path = self.dir.join(PASS_END_JSON);
            let text = serde_json::to_string_pretty(&pass_end).expect("a pass end serialises");
            fs::write(&path, text).map_err(io(&path))?;
            self.pass_end = Some(pass_end);
        }
        if stage != self.after_stage {
            return Ok(());
        }
        self.sample_tracers(w, stage, true)?;
        let (view, rate) = self.view_and_rate(w, "after")?;
        self.after = view;
        self.rate = rate;
        self.after_motion = Some(BodyMotion::of(w));
        Ok(())
    }

    /// Each tracer's displacement from its first sample to its latest.
    fn tracer_results(&self) -> Vec<TracerResult> {
        let Some(t) = self.tracers.as_ref() else { return Vec::new() };
        t.displacements()
            .into_iter()
            .enumerate()
            .map(|(k, d)| TracerResult {
                name: d.name,
                distance_m: self.distances.get(k).copied().unwrap_or(f64::NAN),
                initial_m: d.initial,
                final_m: d.last,
                forward_m: d.dx,
                lateral_m: d.dy,
                vertical_m: d.dz,
            })
            .collect()
    }

    /// Plots and the summary section.
    fn summary(&mut self, w: &World) -> Result<(ResidueSummary, Vec<PathBuf>)> {
        let mut plots = Vec::new();
        if let Some(t) = self.tracers.as_mut() {
            t.flush()?;
            let dir = self.dir.join("plots");
            fs::create_dir_all(&dir).map_err(io(&dir))?;
            plots = t.plot(&dir)?;
        }
        let displacements = self.tracer_results();
        let c = &w.capsules;
        let summary = ResidueSummary {
            pieces: c.len(),
            tracers: c.tag.iter().filter(|&&t| t > 0).count(),
            mass_kg: c.mass.iter().sum(),
            topview_pixel_m: self.topview.as_ref().map(|t| t.pixel),
            before: self.before,
            after: self.after,
            after_stage: self.after_stage_name.clone(),
            after_motion: self.after_motion,
            pass_end: self.pass_end.clone(),
            incorporation_rate_percent: self.rate,
            tracer_displacements: displacements,
            axis_piercings: w.capsule_piercings(),
            anchors: (!w.anchors.is_empty()).then(|| AnchorCount {
                installed: w.anchors.len(),
                broken: w.anchors.len() - w.anchors.intact_count(),
            }),
        };
        Ok((summary, plots))
    }
}

/// Where the "before" view's counts are kept for a resumed run.
const BEFORE_JSON: &str = "topview_before.json";
/// Where the pass-end measurements are kept for a run resumed in the lift stage.
const PASS_END_JSON: &str = "pass_end.json";

/// The log lines of the residue section.
fn lines(summary: &ResidueSummary, plots: &[PathBuf]) -> Vec<String> {
    let mut lines = Vec::new();
    if let Some(p) = &summary.pass_end {
        lines.push(format!(
            "residue at the end of the pass (stage '{}', t = {:.4} s): cover {:.3} %, R_I = {} %; residue \
             speed max {} m/s",
            p.stage,
            p.time_s,
            p.view.map_or(f64::NAN, |v| v.residue_cover * 100.0),
            p.incorporation_rate_percent.map_or("n/a".to_string(), |r| format!("{r:.3}")),
            speed(p.motion.residue_max_speed_m_s)
        ));
        for t in &p.tracer_displacements {
            lines.push(format!(
                "tracer {} at the end of the pass: forward {:+.1} mm, lateral {:+.1} mm, vertical {:+.1} mm",
                t.name,
                t.forward_m * 1e3,
                t.lateral_m * 1e3,
                t.vertical_m * 1e3
            ));
        }
    }
    if let Some(m) = &summary.after_motion {
        lines.push(format!(
            "residue measured at the end of stage '{}' (t = {:.4} s): residue speed max {} m/s, mean {} m/s; \
             tracers max {} m/s; soil max {} m/s, mean {} m/s",
            summary.after_stage,
            m.time_s,
            speed(m.residue_max_speed_m_s),
            speed(m.residue_mean_speed_m_s),
            speed(m.tracer_max_speed_m_s),
            speed(m.soil_max_speed_m_s),
            speed(m.soil_mean_speed_m_s)
        ));
    }
    if let Some(rate) = summary.incorporation_rate_percent {
        lines.push(format!(
            "residue: {} pieces ({} tracers); cover {:.3} % before, {:.3} % after the pass; \
             incorporation R_I = {rate:.3} % (images/topview_*.png)",
            summary.pieces,
            summary.tracers,
            summary.before.map_or(f64::NAN, |b| b.residue_cover * 100.0),
            summary.after.map_or(f64::NAN, |a| a.residue_cover * 100.0),
        ));
    }
    for t in &summary.tracer_displacements {
        lines.push(format!(
            "tracer {}: forward {:+.1} mm, lateral {:+.1} mm, vertical {:+.1} mm",
            t.name,
            t.forward_m * 1e3,
            t.lateral_m * 1e3,
            t.vertical_m * 1e3
        ));
    }
    if !plots.is_empty() {
        lines.push(format!(
            "tracer plots: {}",
            plots.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        ));
    }
    if let Some(a) = summary.anchors {
        lines.push(format!("anchors: {} of {} springs to the soil broke", a.broken, a.installed));
    }
    if summary.axis_piercings > 0 {
        lines.push(format!(
            "warning: a residue axis crossed a tool triangle in {} steps (deep penetration): \
             raise the residue–tool stiffness or lower the timestep",
            summary.axis_piercings
        ));
    }
    lines
}

fn speed(v: Option<f64>) -> String {
    v.map_or("n/a".to_string(), |v| format!("{v:.4}"))
}

impl Probe for ResidueProbe {
    fn stage_begins(&mut self, w: &World, stage: usize) -> Result<()> {
        // the residue as it lies when the tool sets off (the previous stage's end)
        if stage == self.stage && stage > 0 {
            self.before_stage(w, stage)?;
        }
        Ok(())
    }

    fn sample(&mut self, at: &At) -> Result<()> {
        // a tool in the first stage: the "before" view once the stage has begun
        if at.steps > 0 && at.stage == self.stage && at.stage == 0 {
            self.before_stage(at.world, at.stage)?;
        }
        self.sample_tracers(at.world, at.stage, false)
    }

    fn stage_ends(&mut self, w: &World, stage: usize, _: &StageReport) -> Result<()> {
        self.after_stage(w, stage)
    }

    fn flush(&mut self) -> Result<()> {
        if let Some(t) = self.tracers.as_mut() {
            t.flush()?;
        }
        Ok(())
    }

    fn finish(&mut self, w: &World) -> Result<Finished> {
        let (summary, plots) = self.summary(w)?;
        let lines = lines(&summary, &plots);
        Ok(Finished { section: Some(Section::Residue(summary)), lines })
    }
}
