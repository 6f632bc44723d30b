//! Disc-harrow outputs (studies.md §4.8) for scenarios with a `type = "harrow"` tool:
//! * `harrow_forces.csv`: the implement totals per force interval — F_t = Σ F_D, Σ F_L,
//!   Σ F_V, Σ torque — summed from the discs' interval averages in `forces.csv` (a sum of
//!   interval averages is the interval average of the sum);
//! * the steady-window per-disc means, F_t, Σ F_L, the imbalance ratios I (Eq. 5.1 per
//!   disc) and I_b (between discs);
//! * a lateral cross-section `section_behind` the rear gang at the end of the run:
//!   `harrow_section.csv` (its particles, with both disturbance rules) and
//!   `harrow_profile.csv` (surface and furrow-bottom profiles in lateral bins), both
//!   roughness values, A_h and η by each rule;
//! * the residue cover after tillage from the top view (the `window` square centred on
//!   the harrowed width in the middle of the tilled strip, and the whole strip), with
//!   binary images `images/cover_{window,strip}.png`. The strip is the soil every rear disc
//!   has wholly passed (from the leading rear disc's start + R to the trailing rear disc's
//!   present position − R) within the residue zone; a window longer than the strip is cut
//!   to it ([`cover_areas`]; the areas used are in the summary).
//!
//! Displacements are taken from the positions at the start of the harrow's stage, kept in
//! `harrow_reference.bin` (id, x, y, z as little-endian f64) so a resumed run has them.
//! The velocity rule uses each particle's highest speed sampled (every output interval)
//! while it lay under the rear gang's footprint, kept in `harrow_pass_speed.bin` (id,
//! speed) for a resume: at the end of the run the soil behind the gang is at rest.

use super::{Finished, Probe, Section, Setup};
use crate::error::{io, Result};
use serde::Serialize;
use std::path::PathBuf;
use tilth_engine::{DVec3, World};
use tilth_measure::harrow::{
    disturbed_by_displacement, efficiency, imbalance_between, imbalance_per_disc, profiles,
    record_pass_speeds, roughness, Bins, Dlv, Profiles, SectionParticle,
};
use tilth_measure::render::{
    category, ColourMap, Picture, Resolution, Scale, Slab, View, HIGHLIGHT_RED, NO_VALUE,
};
use tilth_measure::topview::{Class, TopCapsule, TopSphere, TopView, ViewArea};
use tilth_measure::CsvWriter;
use tilth_scene::HarrowOutputDef;

const REFERENCE: &str = "harrow_reference.bin";
const PASS_SPEED: &str = "harrow_pass_speed.bin";

struct Disc {
    name: String,
    wall: usize,
    gang: usize,
    start: DVec3,
    radius: f64,
}

pub struct HarrowProbe {
    dir: PathBuf,
    discs: Vec<Disc>,
    stage: usize,
    def: HarrowOutputDef,
    steady_window: (f64, f64),
    /// Working width: lateral centre and width [m].
    lateral: (f64, f64),
    /// Sphere positions by stable id at the start of the harrow's stage.
    reference: Vec<[f64; 3]>,
    /// x range of the residue-bearing soil (the residue zones within the bin) for the cover
    /// views.
    area_x: (f64, f64),
    /// Per sphere id, the highest speed sampled under the rear gang (NaN: never under it).
    pass_speed: Vec<f64>,
    /// Sampling interval of the pass speeds and the next grid time.
    interval: f64,
    next_pass: f64,
    /// Scratch of a pass-speed sample (ids, x, speed), kept to avoid reallocating.
    scratch: (Vec<u32>, Vec<f64>, Vec<f64>),
}

/// forces.csv read back: times, carriage travel, and per disc (travel, [F_D, F_L, F_V], torque).
type ForceRows = (Vec<f64>, Vec<f64>, Vec<Vec<(f64, Dlv, f64)>>);

/// Steady-window mean of one disc.
#[derive(Clone, Debug, Serialize)]
pub struct DiscMean {
    pub name: String,
    pub draft_n: f64,
    pub lateral_n: f64,
    pub vertical_n: f64,
    pub torque_nm: f64,
}

/// One disturbance rule's section results.
#[derive(Clone, Debug, Serialize)]
pub struct SectionResult {
    pub rule: String,
    pub disturbed_particles: usize,
    pub furrow_bottom_roughness_m: Option<f64>,
    pub disturbed_area_m2: f64,
    /// η_raw = A_h[mm²]/F_t[N] (mm³ per N·mm) and η_SI = 1000 η_raw [mm³/J].
    pub efficiency_raw: Option<f64>,
    pub efficiency_si_mm3_per_j: Option<f64>,
}

/// The `harrow` section of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct HarrowSummary {
    pub discs: Vec<DiscMean>,
    pub window_travel_m: (f64, f64),
    pub samples: usize,
    pub total_draft_n: Option<f64>,
    pub total_lateral_n: Option<f64>,
    pub total_vertical_n: Option<f64>,
    pub imbalance_per_disc: Option<f64>,
    pub imbalance_between_discs: Option<f64>,
    pub section_x_m: f64,
    pub section_particles: usize,
    pub surface_roughness_m: Option<f64>,
    pub by_displacement: SectionResult,
    pub by_velocity: SectionResult,
    pub cover_window: Option<f64>,
    pub cover_strip: Option<f64>,
    /// The areas of the two cover views, [x0, x1, y0, y1] [m].
    pub cover_window_area_m: Option<[f64; 4]>,
    pub cover_strip_area_m: Option<[f64; 4]>,
}

/// The two cover views after tillage: the strip that every rear disc has wholly passed
/// (`rear`: each rear disc's centre x at the start, now, and its radius), from the
/// leading disc's start + R to the trailing disc's present position − R, within the
/// residue zone `zone_x` and across the working width (`yc` ± `width`/2); and the window,
/// `window` square centred on the strip, cut to the strip where the strip is shorter.
/// `None` when the rear gang has not yet wholly passed any residue-bearing soil.
pub fn cover_areas(
    rear: &[(f64, f64, f64)],
    zone_x: (f64, f64),
    yc: f64,
    width: f64,
    window: f64,
) -> Option<(ViewArea, ViewArea)> {
    let x0 = rear.iter().map(|d| d.0 + d.2).fold(zone_x.0, f64::max);
    let x1 = rear.iter().map(|d| d.1 - d.2).fold(zone_x.1, f64::min);
    if rear.is_empty() || x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let (xm, h) = (0.5 * (x0 + x1), 0.5 * window);
    let strip = ViewArea::new(x0, x1, yc - 0.5 * width, yc + 0.5 * width);
    let win = ViewArea::new((xm - h).max(x0), (xm + h).min(x1), yc - h, yc + h);
    Some((win, strip))
}

impl HarrowProbe {
    pub fn new(s: &Setup) -> Result<Option<Self>> {
        let Some(def) = s.sc.output.harrow.clone() else { return Ok(None) };
        let mut tools: Vec<_> = s.sc.tools.iter().filter(|t| t.implement.is_some()).collect();
        tools.sort_by_key(|t| t.implement.as_ref().map(|p| p.number));
        let first = tools[0];
        let part = first.implement.as_ref().expect("a harrow disc");
        let mean_y = tools.iter().map(|t| t.center[1]).sum::<f64>() / tools.len() as f64;
        let discs = tools
            .iter()
            .map(|t| Disc {
                name: t.name.clone(),
                wall: t.wall_index,
                gang: t.implement.as_ref().map_or(0, |p| p.gang),
                start: DVec3::from_array(t.center),
                radius: t.radius.unwrap_or(0.0),
            })
            .collect();
        let area_x = match &s.sc.bin {
            tilth_scene::BinAreaDef::Box { min, max, .. } => (min[0], max[0]),
            tilth_scene::BinAreaDef::Cylinder { center, radius, .. } => {
                (center[0] - radius, center[0] + radius)
            }
            tilth_scene::BinAreaDef::Spheres => (f64::NEG_INFINITY, f64::INFINITY),
        };
        // where residue was laid: the cover of soil that never carried any says nothing
        let area_x = match (
            s.sc.residue.iter().map(|r| r.min[0]).reduce(f64::min),
            s.sc.residue.iter().map(|r| r.max[0]).reduce(f64::max),
        ) {
            (Some(lo), Some(hi)) => (area_x.0.max(lo), area_x.1.min(hi)),
            _ => area_x,
        };
        let mut p = Self {
            dir: s.dir.to_path_buf(),
            discs,
            stage: first.stage_index,
            def,
            steady_window: s.sc.output.steady_window,
            lateral: (mean_y, part.per_gang as f64 * part.spacing),
            reference: Vec::new(),
            area_x,
            pass_speed: Vec::new(),
            interval: tilth_scene::sample_interval(s.sc),
            next_pass: 0.0,
            scratch: Default::default(),
        };
        p.next_pass = tilth_measure::next_on_grid(s.world.time, p.interval);
        if s.resumed.is_some() {
            if let Ok(bytes) = std::fs::read(p.dir.join(REFERENCE)) {
                p.reference = decode(&bytes);
            }
            if let Ok(bytes) = std::fs::read(p.dir.join(PASS_SPEED)) {
                p.pass_speed = decode_pairs(&bytes);
            }
        }
        Ok(Some(p))
    }

    /// Walls of the rear gang's discs.
    fn rear_discs(&self) -> impl Iterator<Item = &Disc> {
        let last = self.discs.iter().map(|d| d.gang).max().unwrap_or(0);
        self.discs.iter().filter(move |d| d.gang == last)
    }

    /// One pass-speed sample: the particles under the rear gang's footprint (its discs'
    /// centres ± radius along x) raise their running maximum speed.
    fn sample_pass_speeds(&mut self, w: &World) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for d in self.rear_discs() {
            let x = w.walls[d.wall].center_of_rotation.x;
            lo = lo.min(x - d.radius);
            hi = hi.max(x + d.radius);
        }
        let s = &w.spheres;
        let (ids, x, v) = &mut self.scratch;
        ids.clear();
        x.clear();
        v.clear();
        ids.extend_from_slice(&s.id);
        x.extend(s.position.iter().map(|p| p.x));
        v.extend(s.velocity.iter().map(|u| u.length()));
        let need = ids.iter().map(|&i| i as usize + 1).max().unwrap_or(0);
        if self.pass_speed.len() < need {
            self.pass_speed.resize(need, f64::NAN);
        }
        record_pass_speeds(&mut self.pass_speed, ids, x, v, lo, hi);
    }

    /// Per-disc (travel, [F_D, F_L, F_V], torque) rows read back from forces.csv.
    fn forces(&self) -> Result<ForceRows> {
        let path = self.dir.join("forces.csv");
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let col = |name: &str, q: &str| header.iter().position(|h| *h == format!("{name}_{q}"));
        let cols: Vec<Option<[usize; 5]>> = self
            .discs
            .iter()
            .map(|d| {
                Some([
                    col(&d.name, "travel_m")?,
                    col(&d.name, "draft_N")?,
                    col(&d.name, "lateral_N")?,
                    col(&d.name, "vertical_N")?,
                    col(&d.name, "torque_Nm")?,
                ])
            })
            .collect();
        let mut times = Vec::new();
        let mut travel = Vec::new();
        let mut per: Vec<Vec<(f64, Dlv, f64)>> = vec![Vec::new(); self.discs.len()];
        for line in lines {
            let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap_or(f64::NAN)).collect();
            if v.len() != header.len() {
                continue;
            }
            times.push(v[0]);
            for (k, c) in cols.iter().enumerate() {
                let Some(c) = c else { continue };
                per[k].push((v[c[0]], [v[c[1]], v[c[2]], v[c[3]]], v[c[4]]));
            }
            travel.push(cols[0].map_or(f64::NAN, |c| v[c[0]]));
        }
        Ok((times, travel, per))
    }
}

/// Splits a profile into polylines at its empty bins.
fn runs(points: &[[f64; 3]]) -> Vec<Vec<[f64; 3]>> {
    let mut out = vec![Vec::new()];
    for p in points {
        if p[2].is_finite() {
            out.last_mut().expect("one").push(*p);
        } else if !out.last().expect("one").is_empty() {
            out.push(Vec::new());
        }
    }
    out.into_iter().filter(|r| r.len() > 1).collect()
}

impl HarrowProbe {
    /// The pictures (tilth_measure::render): the cross-section with its profiles, soil speed
    /// and residue displacement from above, the stubble tracers' trajectories.
    fn pictures(
        &self,
        w: &World,
        x_s: f64,
        section: &[SectionParticle],
        surface: &[[f64; 3]],
        bottom: &[[f64; 3]],
    ) -> Result<Vec<String>> {
        let images = self.dir.join("images");
        std::fs::create_dir_all(&images).map_err(io(&images))?;
        let mut warnings = Vec::new();
        let s = &w.spheres;
        // the lateral cross-section seen from the front, disturbed particles red
        let mut pic = Picture::new(View::Front)
            .title(format!("cross-section x = {x_s:.3} m: surface and furrow bottom"));
        pic.slab = Some(Slab::new(tilth_measure::render::Axis::X, x_s, self.def.slice));
        pic.resolution = Resolution::Pixel(1e-3);
        for q in section {
            pic.sphere([x_s, q.y, q.z], q.radius, if q.disturbed { HIGHLIGHT_RED } else { [181, 148, 108] });
        }
        for r in runs(surface) {
            pic.polyline(r, [0, 0, 0]);
        }
        for r in runs(bottom) {
            pic.polyline(r, [30, 60, 200]);
        }
        pic.category(format!("disturbed (moved > {} mm)", self.def.displacement * 1e3), HIGHLIGHT_RED);
        pic.category("surface profile", [0, 0, 0]);
        pic.category("furrow bottom", [30, 60, 200]);
        warnings.extend(pic.write_png(images.join("harrow_profile.png"))?);
        // soil speed from above
        let speeds: Vec<f64> = s.velocity.iter().map(|v| v.length()).collect();
        let scale = Scale::fit(ColourMap::Viridis, speeds.iter().copied(), "soil speed", "m/s");
        let mut pic = Picture::new(View::Top).title(format!("soil velocity, t = {:.3} s", w.time));
        pic.resolution = Resolution::Pixel(2e-3);
        for (k, &v) in speeds.iter().enumerate() {
            pic.sphere(s.position[k].to_array(), s.radius[k], scale.colour(v));
        }
        pic.colour_bar = Some(scale);
        warnings.extend(pic.write_png(images.join("soil_velocity_top.png"))?);
        // residue displacement from where it was laid
        let c = &w.capsules;
        if !c.is_empty() {
            let moved: Vec<f64> =
                (0..c.len()).map(|k| (c.position[k] - c.initial_position[k]).length()).collect();
            let scale = Scale::fit(ColourMap::Viridis, moved.iter().copied(), "residue displacement", "m");
            let mut pic = Picture::new(View::Top).title(format!("residue displacement, t = {:.3} s", w.time));
            pic.resolution = Resolution::Pixel(2e-3);
            for k in 0..s.len() {
                pic.sphere(s.position[k].to_array(), s.radius[k], NO_VALUE);
            }
            for (k, &m) in moved.iter().enumerate() {
                let (p, q) = c.ends(k);
                pic.capsule(p.to_array(), q.to_array(), c.radius[k], scale.colour(m));
            }
            pic.colour_bar = Some(scale);
            warnings.extend(pic.write_png(images.join("residue_displacement_top.png"))?);
        }
        // stubble tracer trajectories (tracers.csv of the residue probe)
        if let Ok(text) = std::fs::read_to_string(self.dir.join("tracers.csv")) {
            let mut paths: Vec<(String, Vec<[f64; 3]>)> = Vec::new();
            for line in text.lines().skip(1) {
                let f: Vec<&str> = line.split(',').collect();
                if f.len() < 7 {
                    continue;
                }
                let p: Vec<f64> = f[4..7].iter().map(|x| x.parse().unwrap_or(f64::NAN)).collect();
                if !p.iter().all(|x| x.is_finite()) {
                    continue;
                }
                match paths.iter_mut().find(|(n, _)| n == f[1]) {
                    Some((_, v)) => v.push([p[0], p[1], p[2]]),
                    None => paths.push((f[1].to_string(), vec![[p[0], p[1], p[2]]])),
                }
            }
            if !paths.is_empty() {
                for view in [View::Top, View::Side] {
                    let mut pic = Picture::new(view).title("stubble tracers: trajectories (centroids)");
                    pic.resolution = Resolution::Width(1000);
                    for (k, (name, v)) in paths.iter().enumerate() {
                        pic.marker(v[0], category(k));
                        pic.polyline(v.clone(), category(k));
                        pic.category(name.clone(), category(k));
                    }
                    warnings.extend(
                        pic.write_png(images.join(format!("stubble_trajectories_{}.png", view.name())))?,
                    );
                }
            }
        }
        Ok(warnings)
    }
}

/// `harrow_reference.bin` (id, x, y, z as little-endian f64) back into a table by id (NaN
/// where absent).
pub(crate) fn decode(bytes: &[u8]) -> Vec<[f64; 3]> {
    let f = |k: usize| f64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().expect("8 bytes"));
    let n = bytes.len() / 32;
    let mut out = Vec::new();
    for r in 0..n {
        let id = f(4 * r) as usize;
        if out.len() <= id {
            out.resize(id + 1, [f64::NAN; 3]);
        }
        out[id] = [f(4 * r + 1), f(4 * r + 2), f(4 * r + 3)];
    }
    out
}

/// (id, value) pairs as little-endian f64 back into a table by id (NaN where absent).
fn decode_pairs(bytes: &[u8]) -> Vec<f64> {
    let f = |k: usize| f64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().expect("8 bytes"));
    let mut out = Vec::new();
    for r in 0..bytes.len() / 16 {
        let id = f(2 * r) as usize;
        if out.len() <= id {
            out.resize(id + 1, f64::NAN);
        }
        out[id] = f(2 * r + 1);
    }
    out
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (n, s) = v.filter(|x| x.is_finite()).fold((0usize, 0.0), |(n, s), x| (n + 1, s + x));
    (n > 0).then(|| s / n as f64)
}

impl Probe for HarrowProbe {
    fn stage_begins(&mut self, w: &World, stage: usize) -> Result<()> {
        if stage != self.stage {
            return Ok(());
        }
        let s = &w.spheres;
        let mut bytes = Vec::with_capacity(32 * s.len());
        let max_id = s.id.iter().copied().max().map_or(0, |m| m as usize + 1);
        self.reference = vec![[f64::NAN; 3]; max_id];
        for k in 0..s.len() {
            let p = s.position[k].to_array();
            self.reference[s.id[k] as usize] = p;
            for x in [s.id[k] as f64, p[0], p[1], p[2]] {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
        tilth_measure::fsutil::write_atomic(self.dir.join(REFERENCE), &bytes)?;
        self.pass_speed = vec![f64::NAN; max_id];
        Ok(())
    }

    fn sample(&mut self, at: &super::At) -> Result<()> {
        if at.stage == self.stage && at.world.time >= self.next_pass {
            self.sample_pass_speeds(at.world);
            self.next_pass = tilth_measure::next_on_grid(at.world.time, self.interval);
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        if self.pass_speed.is_empty() {
            return Ok(());
        }
        let mut bytes = Vec::with_capacity(16 * self.pass_speed.len());
        for (id, v) in self.pass_speed.iter().enumerate() {
            for x in [id as f64, *v] {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
        tilth_measure::fsutil::write_atomic(self.dir.join(PASS_SPEED), &bytes)?;
        Ok(())
    }

    fn finish(&mut self, w: &World) -> Result<Finished> {
        let mut lines = Vec::new();
        // implement totals from the discs' interval averages
        let (times, travel, per) = self.forces()?;
        let path = self.dir.join("harrow_forces.csv");
        let mut csv = CsvWriter::create(
            &path,
            &["time_s", "travel_m", "Ft_N", "sum_lateral_N", "sum_vertical_N", "sum_torque_Nm"],
        )?;
        let mut totals: Vec<[f64; 4]> = Vec::with_capacity(times.len());
        for r in 0..times.len() {
            let mut t = [0.0; 4];
            for d in &per {
                if let Some((_, f, m)) = d.get(r) {
                    t[0] += f[0];
                    t[1] += f[1];
                    t[2] += f[2];
                    t[3] += m;
                }
            }
            csv.row(&[times[r], travel[r], t[0], t[1], t[2], t[3]])?;
            totals.push(t);
        }
        csv.flush()?;
        let total_travel = travel.iter().copied().filter(|x| x.is_finite()).fold(0.0, f64::max);
        let (lo, hi) = (self.steady_window.0 * total_travel, self.steady_window.1 * total_travel);
        let inside: Vec<usize> = (0..travel.len()).filter(|&r| travel[r] >= lo && travel[r] <= hi).collect();
        let steady: Vec<Vec<Dlv>> =
            per.iter().map(|d| inside.iter().filter_map(|&r| d.get(r).map(|x| x.1)).collect()).collect();
        let discs: Vec<DiscMean> = self
            .discs
            .iter()
            .zip(&per)
            .map(|(d, s)| {
                let at = |f: &dyn Fn(&(f64, Dlv, f64)) -> f64| {
                    mean(inside.iter().filter_map(|&r| s.get(r)).map(f)).unwrap_or(f64::NAN)
                };
                DiscMean {
                    name: d.name.clone(),
                    draft_n: at(&|x| x.1[0]),
                    lateral_n: at(&|x| x.1[1]),
                    vertical_n: at(&|x| x.1[2]),
                    torque_nm: at(&|x| x.2),
                }
            })
            .collect();
        let total = |c: usize| mean(inside.iter().map(|&r| totals[r][c]));
        let means: Vec<Dlv> = discs.iter().map(|d| [d.draft_n, d.lateral_n, d.vertical_n]).collect();
        let f_t = total(0);

        // the cross-section behind the rear gang
        let rear_x: Vec<f64> = self.rear_discs().map(|d| w.walls[d.wall].center_of_rotation.x).collect();
        let rear_now = rear_x.iter().sum::<f64>() / rear_x.len().max(1) as f64;
        let x_s = rear_now - self.def.section_behind;
        let (yc, width) = self.lateral;
        let bins = Bins::across(yc - 0.5 * width, yc + 0.5 * width, self.def.bin);
        let s = &w.spheres;
        let mut by_disp = Vec::new();
        let mut by_vel = Vec::new();
        let path = self.dir.join("harrow_section.csv");
        let mut sec = CsvWriter::create(
            &path,
            &[
                "id",
                "x_m",
                "y_m",
                "z_m",
                "radius_m",
                "displacement_m",
                "speed_m_s",
                "pass_speed_m_s",
                "disturbed_displacement",
                "disturbed_velocity",
            ],
        )?;
        for k in 0..s.len() {
            let p = s.position[k];
            if (p.x - x_s).abs() > 0.5 * self.def.slice {
                continue;
            }
            let from = self.reference.get(s.id[k] as usize).copied().unwrap_or([f64::NAN; 3]);
            let dd =
                from[0].is_finite() && disturbed_by_displacement(from, p.to_array(), self.def.displacement);
            // the highest speed sampled while the rear gang passed (NaN: it never did)
            let pass = self.pass_speed.get(s.id[k] as usize).copied().unwrap_or(f64::NAN);
            let dv = pass > self.def.speed;
            let disp = (p - DVec3::from_array(from)).length();
            sec.row(&[
                s.id[k] as f64,
                p.x,
                p.y,
                p.z,
                s.radius[k],
                disp,
                s.velocity[k].length(),
                pass,
                dd as u8 as f64,
                dv as u8 as f64,
            ])?;
            by_disp.push(SectionParticle { y: p.y, z: p.z, radius: s.radius[k], disturbed: dd });
            by_vel.push(SectionParticle { y: p.y, z: p.z, radius: s.radius[k], disturbed: dv });
        }
        sec.flush()?;
        let pd = profiles(&by_disp, bins);
        let pv = profiles(&by_vel, bins);
        let path = self.dir.join("harrow_profile.csv");
        let mut prof = CsvWriter::create(
            &path,
            &["y_m", "surface_m", "furrow_bottom_displacement_m", "furrow_bottom_velocity_m"],
        )?;
        for k in 0..bins.count {
            prof.row(&[bins.centre(k), pd.surface[k], pd.bottom[k], pv.bottom[k]])?;
        }
        prof.flush()?;
        let result = |rule: &str, p: &Profiles, set: &[SectionParticle]| {
            let a = p.disturbed_area();
            let eta = f_t.and_then(|f| efficiency(a, f));
            SectionResult {
                rule: rule.to_string(),
                disturbed_particles: set.iter().filter(|q| q.disturbed).count(),
                furrow_bottom_roughness_m: roughness(&p.bottom),
                disturbed_area_m2: a,
                efficiency_raw: eta.map(|e| e.0),
                efficiency_si_mm3_per_j: eta.map(|e| e.1),
            }
        };
        let by_displacement = result(&format!("displacement > {} m", self.def.displacement), &pd, &by_disp);
        let by_velocity =
            result(&format!("speed > {} m/s while the rear gang passed", self.def.speed), &pv, &by_vel);

        // residue cover after tillage (top view)
        let (mut cover_window, mut cover_strip) = (None, None);
        let (mut window_area, mut strip_area) = (None, None);
        let rear: Vec<(f64, f64, f64)> =
            self.rear_discs().map(|d| (d.start.x, w.walls[d.wall].center_of_rotation.x, d.radius)).collect();
        if !w.capsules.is_empty() {
            if let Some((win, strip)) = cover_areas(&rear, self.area_x, yc, width, self.def.window) {
                let spheres: Vec<TopSphere> = (0..s.len())
                    .map(|k| TopSphere {
                        centre: s.position[k].to_array(),
                        radius: s.radius[k],
                        class: Class::Soil,
                    })
                    .collect();
                let c = &w.capsules;
                let capsules: Vec<TopCapsule> = (0..c.len())
                    .map(|k| {
                        let (p, q) = c.ends(k);
                        TopCapsule {
                            p: p.to_array(),
                            q: q.to_array(),
                            radius: c.radius[k],
                            class: Class::Residue,
                        }
                    })
                    .collect();
                let images = self.dir.join("images");
                std::fs::create_dir_all(&images).map_err(io(&images))?;
                for (name, area) in [("window", win), ("strip", strip)] {
                    let v = TopView::render(area, self.def.pixel, &spheres, &capsules)?;
                    v.write_binary_png(images.join(format!("cover_{name}.png")))?;
                    let c = Some(v.cover());
                    let a = Some([area.x0, area.x1, area.y0, area.y1]);
                    if name == "window" {
                        (cover_window, window_area) = (c, a);
                    } else {
                        (cover_strip, strip_area) = (c, a);
                    }
                }
            }
        }

        let yz: Vec<[f64; 3]> = (0..bins.count).map(|k| [x_s, bins.centre(k), pd.surface[k]]).collect();
        let bottom: Vec<[f64; 3]> = (0..bins.count).map(|k| [x_s, bins.centre(k), pd.bottom[k]]).collect();
        match self.pictures(w, x_s, &by_disp, &yz, &bottom) {
            Ok(warnings) => lines.extend(warnings.into_iter().map(|m| format!("warning: {m}"))),
            Err(e) => lines.push(format!("warning: no harrow pictures ({e})")),
        }
        let summary = HarrowSummary {
            discs,
            window_travel_m: (lo, hi),
            samples: inside.len(),
            total_draft_n: f_t,
            total_lateral_n: total(1),
            total_vertical_n: total(2),
            imbalance_per_disc: imbalance_per_disc(&steady),
            imbalance_between_discs: imbalance_between(&means),
            section_x_m: x_s,
            section_particles: by_disp.len(),
            surface_roughness_m: roughness(&pd.surface),
            by_displacement,
            by_velocity,
            cover_window,
            cover_strip,
            cover_window_area_m: window_area,
            cover_strip_area_m: strip_area,
        };
        let f = |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{v:.4}"));
        for d in &summary.discs {
            lines.push(format!(
                "harrow disc {}: F_D {:.2} N, F_L {:.2} N, F_V {:.2} N, torque {:.3} N·m (steady travel {lo:.3}–{hi:.3} m)",
                d.name, d.draft_n, d.lateral_n, d.vertical_n, d.torque_nm
            ));
        }
        lines.push(format!(
            "harrow: F_t {} N, ΣF_L {} N, I {}, I_b {}, surface roughness {} m, furrow-bottom roughness {} m, A_h {:.5} m², \
             η_raw {} (by displacement); A_h {:.5} m², η_raw {} (by speed while the rear gang passed); \
             cover {} (window), {} (strip)",
            f(summary.total_draft_n),
            f(summary.total_lateral_n),
            f(summary.imbalance_per_disc),
            f(summary.imbalance_between_discs),
            f(summary.surface_roughness_m),
            f(summary.by_displacement.furrow_bottom_roughness_m),
            summary.by_displacement.disturbed_area_m2,
            f(summary.by_displacement.efficiency_raw),
            summary.by_velocity.disturbed_area_m2,
            f(summary.by_velocity.efficiency_raw),
            f(summary.cover_window),
            f(summary.cover_strip),
        ));
        let value = serde_json::to_value(&summary).expect("the harrow summary serialises");
        Ok(Finished { section: Some(Section::Other { name: "harrow".into(), value }), lines })
    }
}

#[cfg(test)]
mod tests {
    use super::cover_areas;

    #[test]
    fn the_cover_views_lie_in_the_soil_every_rear_disc_has_passed() {
        // the scaled Perp run's rear gang (R 0.23 m) after 1.78 m of travel, residue zone
        // 0.15 … 1.65 m: strip 0.15 … 0.6125 − 0.23 m, the 0.6 m window cut to it
        let rear: Vec<(f64, f64, f64)> =
            [-0.96, -1.0292, -1.0983, -1.1675].iter().map(|&x| (x, x + 1.78, 0.23)).collect();
        let (win, strip) = cover_areas(&rear, (0.15, 1.65), 0.5, 0.76, 0.6).unwrap();
        assert_eq!((strip.x0, strip.y0, strip.y1), (0.15, 0.5 - 0.38, 0.5 + 0.38));
        assert!((strip.x1 - (-1.1675 + 1.78 - 0.23)).abs() < 1e-12, "{strip:?}");
        assert_eq!((win.x0, win.x1, win.y0, win.y1), (strip.x0, strip.x1, 0.2, 0.8));
        // a long strip: the window is the square centred on it
        let rear: Vec<(f64, f64, f64)> = rear.iter().map(|d| (d.0, d.1 + 1.0, d.2)).collect();
        let (win, strip) = cover_areas(&rear, (-1.0, 3.0), 0.5, 0.76, 0.6).unwrap();
        // from the leading rear disc's start + R (−0.96 + 0.23) to the trailing one's now − R
        assert!((strip.x0 - (-0.73)).abs() < 1e-12 && (strip.x1 - 1.3825).abs() < 1e-12, "{strip:?}");
        let xm = 0.5 * (strip.x0 + strip.x1);
        assert!((win.x0 - (xm - 0.3)).abs() < 1e-12 && (win.x1 - (xm + 0.3)).abs() < 1e-12, "{win:?}");
        // not yet past the residue zone's start: no view
        let rear = [(-1.0, 0.3, 0.23)];
        assert!(cover_areas(&rear, (0.15, 1.65), 0.5, 0.76, 0.6).is_none());
        assert!(cover_areas(&[], (0.15, 1.65), 0.5, 0.76, 0.6).is_none());
    }
}
