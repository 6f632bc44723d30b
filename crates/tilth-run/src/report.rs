//! `tilth report RUN_DIR`: the report of a finished disc-harrow run (studies.md §4.8–§4.9)
//! against the field values of calibration_targets.md §3, read from the run's folder only
//! (`forces.csv`, `summary.json`, `resolved_scenario.json`), so it also serves runs written
//! by an older tilth.
//!
//! * **Forces** are recomputed from `forces.csv` over one window of travel in which every
//!   disc is in the soil: by default from where the last disc's cut (its chord at the soil
//!   surface) lies wholly inside the bin to where the first disc's cut comes within one
//!   disc radius of the far wall ([`engaged_window`]); `--window` sets it. Per disc: mean
//!   and sample SD of F_D, F_L, F_V and the torque; the implement: F_t = Σ F_D (mean and
//!   SD of the per-interval sums), Σ F_L, Σ F_V; I (Eq. 5.1 per disc) and I_b (between the
//!   discs' means). The run's own steady-window figures (`summary.json` → `harrow`, the
//!   `[output] steady_window` share of the travel) are listed beside them.
//! * **Section, cover and tracers** are the run's (`summary.json` → `harrow`, `residue`).
//!   `--section-behind D` adds a section `D` behind the rear gang's centre measured from
//!   the last VTK frame and `harrow_reference.bin` (the displacement rule only: the speed
//!   rule needs the speeds sampled while the gang passed, which the folder does not keep),
//!   so a run can be compared at another distance than the one it ran with.
//! * **Field comparison**: RE = |model − field| / field × 100 % for every §3 quantity the
//!   model has (cover before tillage, the stubble's mass, count, row spacing, height and
//!   diameter); §3 has no field values after tillage (forward displacement, cover after),
//!   so those rows say so.
//!
//! Writes `harrow_report.md` and `harrow_report.json` into the run folder.

use crate::error::{io, Result, RunError};
use crate::summary::Summary;
use serde::Serialize;
use serde_json::Value;
use std::path::Path;
use tilth_measure::harrow::{imbalance_between, imbalance_per_disc, Dlv};

/// The field values of calibration_targets.md §3 (Table 5.2 and §3.2): mean, SD.
pub mod field {
    /// Surface residue cover before tillage [%] (§3.2; no SD given).
    pub const COVER_BEFORE_PCT: f64 = 45.7;
    /// Single standing wheat stubble dry mass [g].
    pub const STUBBLE_MASS_G: (f64, f64) = (0.32, 0.08);
    /// Standing wheat stubble dry mass [kg/ha].
    pub const STUBBLE_MASS_KG_HA: (f64, f64) = (735.6, 134.9);
    /// Standing stubbles per m² [D]: 735.6 kg/ha ÷ 0.32 g.
    pub const STUBBLES_PER_M2: f64 = 229.9;
    /// Row spacing [mm].
    pub const ROW_SPACING_MM: (f64, f64) = (285.0, 30.0);
    /// Stubble height [mm] (cut at the surface: the height above the soil).
    pub const STUBBLE_HEIGHT_MM: (f64, f64) = (210.0, 50.0);
    /// Stubble diameter [mm].
    pub const STUBBLE_DIAMETER_MM: (f64, f64) = (3.62, 0.17);
}

/// Relative error |model − field| / field in percent.
pub fn relative_error_pct(model: f64, field: f64) -> f64 {
    (model - field).abs() / field.abs() * 100.0
}

/// One disc's geometry for [`engaged_window`]: its centre at the start (x), radius, the
/// height of its centre above the soil surface and the disc angle β (its plane against
/// the travel direction).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiscPlan {
    pub x0: f64,
    pub radius: f64,
    pub centre_above_soil: f64,
    pub angle: f64,
}

impl DiscPlan {
    /// Half the extent along travel of the disc's cut at the soil surface: the chord
    /// √(R² − h²) of the rim at the surface, seen at the angle β (0 if the disc is above).
    pub fn half_cut(&self) -> f64 {
        let h = self.centre_above_soil;
        (self.radius * self.radius - h * h).max(0.0).sqrt() * self.angle.cos()
    }
}

/// The travel window in which every disc cuts soil inside the bin `x_min ..= x_max`: from
/// the travel at which the last disc's cut has wholly entered (its rear end at `x_min`) to
/// that at which the first disc's cut comes within `margin` of `x_max`, clipped to
/// `0 ..= travel_max`. `None` when that leaves nothing.
pub fn engaged_window(
    discs: &[DiscPlan],
    x_min: f64,
    x_max: f64,
    margin: f64,
    travel_max: f64,
) -> Option<(f64, f64)> {
    if discs.is_empty() {
        return None;
    }
    let lo = discs.iter().map(|d| x_min + d.half_cut() - d.x0).fold(0.0f64, f64::max);
    let hi = discs.iter().map(|d| x_max - margin - d.half_cut() - d.x0).fold(travel_max, f64::min);
    (hi > lo).then_some((lo, hi))
}

/// Mean and sample SD (n − 1) of the finite values (`None` under two values).
fn mean_sd(v: &[f64]) -> Option<(f64, f64)> {
    let x: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if x.len() < 2 {
        return None;
    }
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let ss: f64 = x.iter().map(|a| (a - m) * (a - m)).sum();
    Some((m, (ss / (n - 1.0)).sqrt()))
}

/// One disc's window statistics: (mean, SD) of F_D, F_L, F_V [N] and the torque [N·m].
#[derive(Clone, Debug, Serialize)]
pub struct DiscStats {
    pub name: String,
    pub draft_n: (f64, f64),
    pub lateral_n: (f64, f64),
    pub vertical_n: (f64, f64),
    pub torque_nm: (f64, f64),
}

/// The implement's window statistics.
#[derive(Clone, Debug, Serialize)]
pub struct ForceStats {
    pub window_travel_m: (f64, f64),
    /// How the window was chosen.
    pub window_rule: String,
    pub samples: usize,
    pub discs: Vec<DiscStats>,
    /// F_t = Σ F_D: (mean, SD) of the per-interval sums [N].
    pub total_draft_n: (f64, f64),
    pub total_lateral_n: (f64, f64),
    pub total_vertical_n: (f64, f64),
    pub imbalance_per_disc: Option<f64>,
    pub imbalance_between_discs: Option<f64>,
}

/// The discs' columns of `forces.csv`: per row the carriage travel (the first disc's) and
/// each disc's [F_D, F_L, F_V] and torque.
pub struct DiscForces {
    pub names: Vec<String>,
    pub times: Vec<f64>,
    pub travel: Vec<f64>,
    pub forces: Vec<Vec<(Dlv, f64)>>,
}

impl DiscForces {
    /// Reads the columns `<name>_travel_m`, `_draft_N`, `_lateral_N`, `_vertical_N`,
    /// `_torque_Nm` of every disc name from a `forces.csv` text.
    pub fn parse(text: &str, names: &[String]) -> std::result::Result<Self, String> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let col = |n: &str, q: &str| {
            header
                .iter()
                .position(|h| *h == format!("{n}_{q}"))
                .ok_or(format!("forces.csv has no column {n}_{q}"))
        };
        let mut cols = Vec::new();
        for n in names {
            cols.push([
                col(n, "travel_m")?,
                col(n, "draft_N")?,
                col(n, "lateral_N")?,
                col(n, "vertical_N")?,
                col(n, "torque_Nm")?,
            ]);
        }
        let mut travel = Vec::new();
        let mut times = Vec::new();
        let mut forces = vec![Vec::new(); names.len()];
        for line in lines {
            let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap_or(f64::NAN)).collect();
            if v.len() != header.len() {
                continue;
            }
            times.push(v[0]);
            travel.push(cols.first().map_or(f64::NAN, |c| v[c[0]]));
            for (k, c) in cols.iter().enumerate() {
                forces[k].push(([v[c[1]], v[c[2]], v[c[3]]], v[c[4]]));
            }
        }
        Ok(Self { names: names.to_vec(), times, travel, forces })
    }

    /// The statistics over the rows whose travel lies in `lo ..= hi`.
    pub fn stats(&self, (lo, hi): (f64, f64), rule: String) -> ForceStats {
        let rows: Vec<usize> =
            (0..self.travel.len()).filter(|&r| self.travel[r] >= lo && self.travel[r] <= hi).collect();
        let nan2 = (f64::NAN, f64::NAN);
        let of = |k: usize, f: &dyn Fn(&(Dlv, f64)) -> f64| -> (f64, f64) {
            mean_sd(&rows.iter().map(|&r| f(&self.forces[k][r])).collect::<Vec<_>>()).unwrap_or(nan2)
        };
        let discs: Vec<DiscStats> = (0..self.names.len())
            .map(|k| DiscStats {
                name: self.names[k].clone(),
                draft_n: of(k, &|x| x.0[0]),
                lateral_n: of(k, &|x| x.0[1]),
                vertical_n: of(k, &|x| x.0[2]),
                torque_nm: of(k, &|x| x.1),
            })
            .collect();
        let sum = |c: usize| -> (f64, f64) {
            let v: Vec<f64> = rows.iter().map(|&r| self.forces.iter().map(|d| d[r].0[c]).sum()).collect();
            mean_sd(&v).unwrap_or(nan2)
        };
        let steady: Vec<Vec<Dlv>> =
            self.forces.iter().map(|d| rows.iter().map(|&r| d[r].0).collect()).collect();
        let means: Vec<Dlv> = discs.iter().map(|d| [d.draft_n.0, d.lateral_n.0, d.vertical_n.0]).collect();
        ForceStats {
            window_travel_m: (lo, hi),
            window_rule: rule,
            samples: rows.len(),
            discs,
            total_draft_n: sum(0),
            total_lateral_n: sum(1),
            total_vertical_n: sum(2),
            imbalance_per_disc: imbalance_per_disc(&steady),
            imbalance_between_discs: imbalance_between(&means),
        }
    }
}

/// One line of the field comparison.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub quantity: String,
    pub model: Option<f64>,
    pub field_mean: Option<f64>,
    pub field_sd: Option<f64>,
    pub relative_error_pct: Option<f64>,
    pub note: String,
}

impl Comparison {
    fn new(quantity: &str, model: Option<f64>, field: (Option<f64>, Option<f64>), note: &str) -> Self {
        let re = match (model, field.0) {
            (Some(m), Some(f)) if m.is_finite() => Some(relative_error_pct(m, f)),
            _ => None,
        };
        Comparison {
            quantity: quantity.into(),
            model: model.filter(|m| m.is_finite()),
            field_mean: field.0,
            field_sd: field.1,
            relative_error_pct: re,
            note: note.into(),
        }
    }
}

/// The whole report (`harrow_report.json`).
#[derive(Clone, Debug, Serialize)]
pub struct HarrowReport {
    pub run: String,
    pub scenario: String,
    pub simulated_time_s: f64,
    pub forces: ForceStats,
    /// The run's own `summary.json` → `harrow` section, as written.
    pub run_harrow: Value,
    /// Tracers' forward displacement Δx [m] (name, Δx) and their mean.
    pub tracers_forward_m: Vec<(String, f64)>,
    pub mean_forward_m: Option<f64>,
    /// `[output] harrow.window` [m].
    pub cover_window_size_m: f64,
    /// The cover after tillage measured here from the last VTK frame, for a run whose
    /// summary predates the views' areas (its window could reach soil without residue).
    pub cover_from_frame: Option<FrameCover>,
    pub section_from_frame: Option<FrameSection>,
    pub comparisons: Vec<Comparison>,
}

/// The cover views of [`crate::probe::harrow::cover_areas`] rendered from a VTK frame.
#[derive(Clone, Debug, Serialize)]
pub struct FrameCover {
    pub frame_time_s: f64,
    pub travel_m: f64,
    pub window: f64,
    pub window_area_m: [f64; 4],
    pub strip: f64,
    pub strip_area_m: [f64; 4],
}

/// Options of [`harrow_report`].
#[derive(Clone, Copy, Debug, Default)]
pub struct ReportOptions {
    /// The force window in travel [m] (default: [`engaged_window`] with a one-radius margin).
    pub window: Option<(f64, f64)>,
    /// A section this far behind the rear gang's centre [m], measured from the last frame.
    pub section_behind: Option<f64>,
}

/// A section behind the rear gang measured from the run's last VTK frame (displacement rule).
#[derive(Clone, Debug, Serialize)]
pub struct FrameSection {
    pub frame_time_s: f64,
    pub section_behind_m: f64,
    /// x of the slice's centre [m].
    pub x_m: f64,
    pub slice_m: f64,
    pub particles: usize,
    pub disturbed_particles: usize,
    pub rule: String,
    pub surface_roughness_m: Option<f64>,
    pub furrow_bottom_roughness_m: Option<f64>,
    pub disturbed_area_m2: f64,
    /// η_raw and η_SI with the window's F_t.
    pub efficiency_raw: Option<f64>,
    pub efficiency_si_mm3_per_j: Option<f64>,
}

fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    serde_json::from_str(&text).map_err(|error| RunError::Json { path: path.to_path_buf(), error })
}

fn report_error(dir: &Path, what: String) -> RunError {
    RunError::Report(format!("{}: {what}", dir.display()))
}

/// Builds the report of the harrow run in `dir` and writes `harrow_report.md` and
/// `harrow_report.json` there; returns the report and its Markdown text.
pub fn harrow_report(dir: &Path, opts: ReportOptions) -> Result<(HarrowReport, String)> {
    let summary = Summary::read(dir)?;
    let run_harrow = summary.sections.get("harrow").cloned().ok_or_else(|| {
        report_error(dir, "summary.json has no harrow section: only a finished run with a type = \"harrow\" tool has a harrow report".into())
    })?;
    let sc = read_json(&dir.join("resolved_scenario.json"))?;
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    // the harrow's discs in the order of engagement
    let mut discs: Vec<(u64, String, DiscPlan)> = sc["tools"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|t| t["implement"].is_object())
        .map(|t| {
            let plan = DiscPlan {
                x0: f(&t["center"][0]),
                radius: f(&t["radius"]),
                centre_above_soil: f(&t["center"][2]) - f(&t["disc"]["soil_surface"]),
                angle: f(&t["disc"]["disc_angle"]),
            };
            (
                t["implement"]["number"].as_u64().unwrap_or(0),
                t["name"].as_str().unwrap_or("").to_string(),
                plan,
            )
        })
        .collect();
    discs.sort_by_key(|d| d.0);
    if discs.is_empty() {
        return Err(report_error(dir, "resolved_scenario.json has no harrow discs".into()));
    }
    let names: Vec<String> = discs.iter().map(|d| d.1.clone()).collect();
    let path = dir.join("forces.csv");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    let table = DiscForces::parse(&text, &names).map_err(|e| report_error(dir, e))?;
    let travel_max = table.travel.iter().copied().filter(|x| x.is_finite()).fold(0.0, f64::max);
    let (window, rule) = match opts.window {
        Some(w) => (Some(w), format!("given: travel {:.3}–{:.3} m", w.0, w.1)),
        None => {
            let (x_min, x_max) = (f(&sc["bin"]["min"][0]), f(&sc["bin"]["max"][0]));
            let plans: Vec<DiscPlan> = discs.iter().map(|d| d.2).collect();
            let margin = plans[0].radius;
            (
                engaged_window(&plans, x_min, x_max, margin, travel_max),
                format!(
                    "every disc cuts inside the bin: from the last disc's cut wholly past x = {x_min} m to the \
                     first disc's cut {:.0} mm (one radius) short of x = {x_max} m",
                    margin * 1e3
                ),
            )
        }
    };
    let window = window.ok_or_else(|| {
        report_error(dir, format!("no travel in which every disc cuts inside the bin (travel reached {travel_max:.3} m): give --window LO,HI"))
    })?;
    let forces = table.stats(window, rule);

    // tracers and residue
    let residue = summary.residue.as_ref();
    let tracers_forward_m: Vec<(String, f64)> = residue
        .map(|r| r.tracer_displacements.iter().map(|t| (t.name.clone(), t.forward_m)).collect())
        .unwrap_or_default();
    let fw: Vec<f64> = tracers_forward_m.iter().map(|t| t.1).filter(|x| x.is_finite()).collect();
    let mean_forward_m = (!fw.is_empty()).then(|| fw.iter().sum::<f64>() / fw.len() as f64);

    // the §3 comparison
    let mut comparisons = Vec::new();
    let cover_before = residue.and_then(|r| r.before.map(|b| b.residue_cover * 100.0));
    comparisons.push(Comparison::new(
        "residue cover before tillage, %",
        cover_before,
        (Some(field::COVER_BEFORE_PCT), None),
        "model: top view of the residue zone just before the harrow's stage; field: a 600 × 600 mm quadrat",
    ));
    let standing: Vec<&Value> = sc["residue"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|r| r["standing"].as_bool() == Some(true))
        .collect();
    let some = |x: (f64, f64)| (Some(x.0), Some(x.1));
    if standing.is_empty() {
        comparisons.push(Comparison::new(
            "standing stubble",
            None,
            (None, None),
            "the scenario has no standing residue (`standing = true`)",
        ));
    } else {
        let count: f64 = standing.iter().map(|r| f(&r["count"])).sum();
        let mass: f64 = standing.iter().map(|r| f(&r["total_mass"])).sum();
        let s = standing[0];
        let area = (f(&s["max"][0]) - f(&s["min"][0])) * (f(&s["max"][1]) - f(&s["min"][1]));
        comparisons.push(Comparison::new(
            "single stubble dry mass, g",
            Some(f(&s["piece_mass"]) * 1e3),
            some(field::STUBBLE_MASS_G),
            "",
        ));
        comparisons.push(Comparison::new(
            "standing stubble dry mass, kg/ha",
            Some(mass / area * 1e4),
            some(field::STUBBLE_MASS_KG_HA),
            &format!("{count} standing pieces over the {area:.3} m² residue zone"),
        ));
        comparisons.push(Comparison::new(
            "standing stubbles per m²",
            Some(count / area),
            (Some(field::STUBBLES_PER_M2), None),
            "field: 735.6 kg/ha ÷ 0.32 g [D]",
        ));
        comparisons.push(Comparison::new(
            "row spacing, mm",
            s["rows"]["spacing"].as_f64().map(|x| x * 1e3),
            some(field::ROW_SPACING_MM),
            "",
        ));
        comparisons.push(Comparison::new(
            "stubble height above the soil, mm",
            Some((f(&s["length"]) - s["embed"].as_f64().unwrap_or(0.0)) * 1e3),
            some(field::STUBBLE_HEIGHT_MM),
            &format!(
                "model: length {:.0} mm less the embedded {:.0} mm",
                f(&s["length"]) * 1e3,
                s["embed"].as_f64().unwrap_or(0.0) * 1e3
            ),
        ));
        comparisons.push(Comparison::new(
            "stubble diameter, mm",
            Some(2e3 * f(&s["radius"])),
            some(field::STUBBLE_DIAMETER_MM),
            "",
        ));
    }
    comparisons.push(Comparison::new(
        "stubble forward displacement, mm (mean of the tracers)",
        mean_forward_m.map(|m| m * 1e3),
        (None, None),
        "calibration_targets.md §3 has no field value (studies.md §4.9 asks for one)",
    ));
    let size = f(&sc["output"]["harrow"]["window"]);
    let cover_from_frame = if run_harrow.get("cover_window_area_m").is_some() {
        None
    } else {
        frame_cover(dir, &sc, &table)
            .map_err(|e| report_error(dir, format!("the cover from the last frame: {e}")))?
    };
    let cover_after = match &cover_from_frame {
        Some(c) => Some(c.window * 100.0),
        None => run_harrow["cover_window"].as_f64().map(|c| c * 100.0),
    };
    comparisons.push(Comparison::new(
        &format!("residue cover after tillage, % ({:.0} mm window)", size * 1e3),
        cover_after,
        (None, None),
        if cover_from_frame.is_some() {
            "from the last VTK frame (see Residue); calibration_targets.md §3 has no field value"
        } else {
            "calibration_targets.md §3 has no field value"
        },
    ));

    let section_from_frame =
        match opts.section_behind {
            None => None,
            Some(d) => Some(frame_section(dir, &sc, &table, d, forces.total_draft_n.0).map_err(|e| {
                report_error(dir, format!("the section {d} m behind from the last frame: {e}"))
            })?),
        };

    let report = HarrowReport {
        run: dir.display().to_string(),
        scenario: summary.scenario.clone(),
        simulated_time_s: summary.simulated_time_s,
        forces,
        run_harrow: run_harrow.clone(),
        tracers_forward_m,
        mean_forward_m,
        cover_window_size_m: size,
        cover_from_frame,
        section_from_frame,
        comparisons,
    };
    let md = markdown(&report, &summary);
    let path = dir.join("harrow_report.md");
    std::fs::write(&path, &md).map_err(io(&path))?;
    let path = dir.join("harrow_report.json");
    let json = serde_json::to_string_pretty(&report).expect("the report serialises");
    std::fs::write(&path, json).map_err(io(&path))?;
    Ok((report, md))
}

/// The stage's start time from the last force row (t − travel / V) and the carriage travel
/// at time `t`.
fn travel_at(table: &DiscForces, speed: f64, t: f64) -> std::result::Result<f64, String> {
    let times = &table.times;
    let r = (0..table.travel.len())
        .rev()
        .find(|&r| table.travel[r].is_finite() && times[r].is_finite())
        .ok_or("no force rows")?;
    let t0 = times[r] - table.travel[r] / speed;
    Ok(speed * (t - t0))
}

/// The spheres' files of the last VTK frame and its time.
fn last_frame(dir: &Path, stem: &str) -> Option<(f64, std::path::PathBuf)> {
    let pvd = tilth_measure::Pvd::load(&dir.join("frames.pvd")).ok()?;
    let last = pvd.entries().iter().map(|e| e.time).fold(f64::NEG_INFINITY, f64::max);
    pvd.entries()
        .iter()
        .find(|e| {
            e.time == last
                && Path::new(&e.file).file_name().is_some_and(|n| n.to_string_lossy().starts_with(stem))
        })
        .map(|e| (last, dir.join(&e.file)))
}

/// The section `behind` the rear gang's centre (where it stood at the last frame) with the
/// run's slice, bins, width and displacement threshold, from the last frame's spheres and
/// `harrow_reference.bin` (positions when the harrow's stage began): surface and
/// furrow-bottom roughness, A_h and η with `f_t`, as the harrow probe measures them at the end.
fn frame_section(
    dir: &Path,
    sc: &Value,
    table: &DiscForces,
    behind: f64,
    f_t: f64,
) -> std::result::Result<FrameSection, String> {
    use tilth_measure::harrow::{
        disturbed_by_displacement, efficiency, profiles, roughness, Bins, SectionParticle,
    };
    let (time, sp) = last_frame(dir, "spheres_").ok_or("no spheres frame in frames.pvd")?;
    let refp = dir.join("harrow_reference.bin");
    let bytes = std::fs::read(&refp).map_err(|e| format!("{}: {e}", refp.display()))?;
    let reference = crate::probe::harrow::decode(&bytes);
    let sa = tilth_measure::read_f64_arrays(&sp).map_err(|e| e.to_string())?;
    let get = |k: &str| sa.get(k).ok_or(format!("{} has no {k} array", sp.display()));
    let (pts, rad) = (get("Points")?, get("radius")?);
    let ia = tilth_measure::read_i32_arrays(&sp).map_err(|e| e.to_string())?;
    let ids = ia.get("id").ok_or(format!("{} has no id array", sp.display()))?;
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let tools: Vec<&Value> =
        sc["tools"].as_array().into_iter().flatten().filter(|t| t["implement"].is_object()).collect();
    if tools.is_empty() {
        return Err("resolved_scenario.json has no harrow discs".into());
    }
    let last_gang = tools.iter().filter_map(|t| t["implement"]["gang"].as_u64()).max().unwrap_or(0);
    let travel = travel_at(table, f(&tools[0]["speed"]), time)?;
    let rear: Vec<f64> = tools
        .iter()
        .filter(|t| t["implement"]["gang"].as_u64() == Some(last_gang))
        .map(|t| f(&t["center"][0]) + travel)
        .collect();
    let x_s = rear.iter().sum::<f64>() / rear.len() as f64 - behind;
    let hd = &sc["output"]["harrow"];
    let (slice, threshold) = (f(&hd["slice"]), f(&hd["displacement"]));
    let yc = tools.iter().map(|t| f(&t["center"][1])).sum::<f64>() / tools.len() as f64;
    let width = f(&tools[0]["implement"]["per_gang"]) * f(&tools[0]["implement"]["spacing"]);
    let bins = Bins::across(yc - 0.5 * width, yc + 0.5 * width, f(&hd["bin"]));
    let mut set = Vec::new();
    for k in 0..rad.len() {
        let p = [pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]];
        if (p[0] - x_s).abs() > 0.5 * slice {
            continue;
        }
        let from = reference.get(ids[k] as usize).copied().unwrap_or([f64::NAN; 3]);
        let disturbed = from[0].is_finite() && disturbed_by_displacement(from, p, threshold);
        set.push(SectionParticle { y: p[1], z: p[2], radius: rad[k], disturbed });
    }
    if set.is_empty() {
        return Err(format!(
            "no soil particle lies in the section at x = {x_s:.3} m (slice {slice} m wide): the distance puts it outside the soil; give a distance that keeps x inside the bin"
        ));
    }
    let pr = profiles(&set, bins);
    let a = pr.disturbed_area();
    let eta = efficiency(a, f_t);
    Ok(FrameSection {
        frame_time_s: time,
        section_behind_m: behind,
        x_m: x_s,
        slice_m: slice,
        particles: set.len(),
        disturbed_particles: set.iter().filter(|q| q.disturbed).count(),
        rule: format!("displacement > {threshold} m"),
        surface_roughness_m: roughness(&pr.surface),
        furrow_bottom_roughness_m: roughness(&pr.bottom),
        disturbed_area_m2: a,
        efficiency_raw: eta.map(|e| e.0),
        efficiency_si_mm3_per_j: eta.map(|e| e.1),
    })
}

/// The cover views after tillage rendered from the run's last VTK frame (spheres and
/// residue at the same time): the areas of [`crate::probe::harrow::cover_areas`] with the
/// rear discs where they stood at the frame (start + the travel then, from the speed and
/// the forces' travel-time relation). `None` without residue or frames.
fn frame_cover(
    dir: &Path,
    sc: &Value,
    table: &DiscForces,
) -> std::result::Result<Option<FrameCover>, String> {
    use tilth_measure::topview::{Class, TopCapsule, TopSphere, TopView};
    let pvd = dir.join("frames.pvd");
    let Ok(pvd) = tilth_measure::Pvd::load(&pvd) else { return Ok(None) };
    let last = pvd.entries().iter().map(|e| e.time).fold(f64::NEG_INFINITY, f64::max);
    let at = |stem: &str| {
        pvd.entries()
            .iter()
            .find(|e| {
                e.time == last
                    && Path::new(&e.file).file_name().is_some_and(|n| n.to_string_lossy().starts_with(stem))
            })
            .map(|e| dir.join(&e.file))
    };
    let (Some(sp), Some(rp)) = (at("spheres_"), at("residue_")) else { return Ok(None) };
    let e = |x: tilth_measure::MeasureError| x.to_string();
    let sa = tilth_measure::read_f64_arrays(&sp).map_err(e)?;
    let ra = tilth_measure::read_f64_arrays(&rp).map_err(e)?;
    let get = |m: &std::collections::BTreeMap<String, Vec<f64>>, k: &str, p: &Path| {
        m.get(k).cloned().ok_or(format!("{} has no {k} array", p.display()))
    };
    let (pts, rad) = (get(&sa, "Points", &sp)?, get(&sa, "radius", &sp)?);
    let spheres: Vec<TopSphere> = rad
        .iter()
        .enumerate()
        .map(|(k, &r)| TopSphere {
            centre: [pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]],
            radius: r,
            class: Class::Soil,
        })
        .collect();
    let (c, ax, len, cr) = (
        get(&ra, "Points", &rp)?,
        get(&ra, "axis", &rp)?,
        get(&ra, "length", &rp)?,
        get(&ra, "radius", &rp)?,
    );
    let capsules: Vec<TopCapsule> = cr
        .iter()
        .enumerate()
        .map(|(k, &r)| {
            let h = 0.5 * len[k] - r;
            let (m, a) = ([c[3 * k], c[3 * k + 1], c[3 * k + 2]], [ax[3 * k], ax[3 * k + 1], ax[3 * k + 2]]);
            TopCapsule {
                p: [m[0] - h * a[0], m[1] - h * a[1], m[2] - h * a[2]],
                q: [m[0] + h * a[0], m[1] + h * a[1], m[2] + h * a[2]],
                radius: r,
                class: Class::Residue,
            }
        })
        .collect();
    if capsules.is_empty() {
        return Ok(None);
    }
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let tools: Vec<&Value> =
        sc["tools"].as_array().into_iter().flatten().filter(|t| t["implement"].is_object()).collect();
    let last_gang = tools.iter().filter_map(|t| t["implement"]["gang"].as_u64()).max().unwrap_or(0);
    let speed = f(&tools[0]["speed"]);
    let travel = travel_at(table, speed, last)?;
    let rear: Vec<(f64, f64, f64)> = tools
        .iter()
        .filter(|t| t["implement"]["gang"].as_u64() == Some(last_gang))
        .map(|t| (f(&t["center"][0]), f(&t["center"][0]) + travel, f(&t["radius"])))
        .collect();
    let bin = (f(&sc["bin"]["min"][0]), f(&sc["bin"]["max"][0]));
    let res = sc["residue"].as_array().cloned().unwrap_or_default();
    let lo = res.iter().map(|r| f(&r["min"][0])).fold(f64::INFINITY, f64::min);
    let hi = res.iter().map(|r| f(&r["max"][0])).fold(f64::NEG_INFINITY, f64::max);
    let zone = (bin.0.max(lo), bin.1.min(hi));
    let yc = tools.iter().map(|t| f(&t["center"][1])).sum::<f64>() / tools.len() as f64;
    let width = f(&tools[0]["implement"]["per_gang"]) * f(&tools[0]["implement"]["spacing"]);
    let hd = &sc["output"]["harrow"];
    let Some((win, strip)) = crate::probe::harrow::cover_areas(&rear, zone, yc, width, f(&hd["window"]))
    else {
        return Ok(None);
    };
    let images = dir.join("images");
    std::fs::create_dir_all(&images).map_err(|e| e.to_string())?;
    let mut cover = [0.0; 2];
    for (k, (name, area)) in [("window", win), ("strip", strip)].into_iter().enumerate() {
        let v = TopView::render(area, f(&hd["pixel"]), &spheres, &capsules).map_err(e)?;
        v.write_binary_png(images.join(format!("cover_{name}_report.png"))).map_err(e)?;
        cover[k] = v.cover();
    }
    Ok(Some(FrameCover {
        frame_time_s: last,
        travel_m: travel,
        window: cover[0],
        window_area_m: [win.x0, win.x1, win.y0, win.y1],
        strip: cover[1],
        strip_area_m: [strip.x0, strip.x1, strip.y0, strip.y1],
    }))
}

fn num(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "—".into(),
    }
}

fn pm(x: (f64, f64), digits: usize) -> String {
    format!("{} ± {}", num(Some(x.0), digits), num(Some(x.1), digits))
}

fn markdown(r: &HarrowReport, s: &Summary) -> String {
    let mut o = String::new();
    let h = &r.run_harrow;
    let g = |v: &Value| v.as_f64();
    o += &format!("# Harrow report: {} ({})\n\n", r.scenario, r.run);
    o += &format!(
        "Simulated to t = {:.4} s; {} steps; state hash {}.\n\n",
        r.simulated_time_s, s.steps, s.state_hash
    );
    let fs = &r.forces;
    o += &format!(
        "## Forces (from forces.csv)\n\nWindow: travel {:.3}–{:.3} m, {} intervals ({}).\n\n",
        fs.window_travel_m.0, fs.window_travel_m.1, fs.samples, fs.window_rule
    );
    o += "| disc | F_D [N] | F_L [N] | F_V [N] | torque [N·m] |\n|---|---|---|---|---|\n";
    for d in &fs.discs {
        o += &format!(
            "| {} | {} | {} | {} | {} |\n",
            d.name,
            pm(d.draft_n, 1),
            pm(d.lateral_n, 1),
            pm(d.vertical_n, 1),
            pm(d.torque_nm, 2)
        );
    }
    o += &format!(
        "\nF_t = Σ F_D = {} N; Σ F_L = {} N; Σ F_V = {} N (mean ± SD over the intervals); \
         I (Eq. 5.1 per disc) = {}; I_b (between the discs' means) = {}.\n\n",
        pm(fs.total_draft_n, 1),
        pm(fs.total_lateral_n, 1),
        pm(fs.total_vertical_n, 1),
        num(fs.imbalance_per_disc, 4),
        num(fs.imbalance_between_discs, 4)
    );
    let w = &h["window_travel_m"];
    o += &format!(
        "The run's own figures (summary.json, `[output] steady_window` of the travel {}–{} m, {} intervals): \
         F_t {} N, Σ F_L {} N, I {}, I_b {}.\n\n",
        num(g(&w[0]), 3),
        num(g(&w[1]), 3),
        h["samples"],
        num(g(&h["total_draft_n"]), 1),
        num(g(&h["total_lateral_n"]), 1),
        num(g(&h["imbalance_per_disc"]), 4),
        num(g(&h["imbalance_between_discs"]), 4)
    );
    o += &format!(
        "## Section behind the rear gang (summary.json)\n\nx = {} m, {} particles; surface roughness {} mm.\n\n",
        num(g(&h["section_x_m"]), 3),
        h["section_particles"],
        num(g(&h["surface_roughness_m"]).map(|x| x * 1e3), 2)
    );
    o += "| rule | disturbed particles | furrow-bottom roughness [mm] | A_h [mm²] | η_raw (run's F_t) | η_raw (F_t above) | η_SI (F_t above) [mm³/J] |\n|---|---|---|---|---|---|---|\n";
    for k in ["by_displacement", "by_velocity"] {
        let x = &h[k];
        let a = g(&x["disturbed_area_m2"]).map(|v| v * 1e6);
        let eta = a.map(|a| a / fs.total_draft_n.0).filter(|e| e.is_finite());
        o += &format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            x["rule"].as_str().unwrap_or(k),
            x["disturbed_particles"],
            num(g(&x["furrow_bottom_roughness_m"]).map(|v| v * 1e3), 2),
            num(a, 0),
            num(g(&x["efficiency_raw"]), 3),
            num(eta, 3),
            num(eta.map(|e| e * 1e3), 1)
        );
    }
    o += "\nη_raw = A_h[mm²]/F_t[N] (mm³ per N·mm), η_SI = 1000 η_raw (mm³/J); the run's F_t is that of \
          its steady window, the other the F_t of the window above.\n\n";
    if let Some(x) = &r.section_from_frame {
        o += &format!(
            "Section {:.0} mm behind the rear gang's centre from the last VTK frame (t = {:.4} s; x = {:.3} m, \
             {} particles, {} disturbed by {}): surface roughness {} mm, furrow-bottom roughness {} mm, \
             A_h {} mm², η_raw {} (F_t above), η_SI {} mm³/J.\n\n",
            x.section_behind_m * 1e3,
            x.frame_time_s,
            x.x_m,
            x.particles,
            x.disturbed_particles,
            x.rule,
            num(x.surface_roughness_m.map(|v| v * 1e3), 2),
            num(x.furrow_bottom_roughness_m.map(|v| v * 1e3), 2),
            num(Some(x.disturbed_area_m2 * 1e6), 0),
            num(x.efficiency_raw, 3),
            num(x.efficiency_si_mm3_per_j, 1)
        );
    }
    o += "## Residue\n\n";
    let area = |k: &str| match h[k].as_array() {
        Some(a) if a.len() == 4 => format!(
            " (x {}–{} m, y {}–{} m)",
            num(g(&a[0]), 3),
            num(g(&a[1]), 3),
            num(g(&a[2]), 3),
            num(g(&a[3]), 3)
        ),
        _ => String::new(),
    };
    let res = s.residue.as_ref();
    o += &format!(
        "Cover: before {} % (residue zone), after {} % (residue zone), {} % ({:.0} mm window{}), {} % (tilled strip{}).\n\n",
        num(res.and_then(|r| r.before.map(|b| b.residue_cover * 100.0)), 2),
        num(res.and_then(|r| r.after.map(|b| b.residue_cover * 100.0)), 2),
        num(g(&h["cover_window"]).map(|c| c * 100.0), 2),
        r.cover_window_size_m * 1e3,
        area("cover_window_area_m"),
        num(g(&h["cover_strip"]).map(|c| c * 100.0), 2),
        area("cover_strip_area_m"),
    );
    if let Some(c) = &r.cover_from_frame {
        let a = |v: &[f64; 4]| format!("x {:.3}–{:.3} m, y {:.3}–{:.3} m", v[0], v[1], v[2], v[3]);
        o += &format!(
            "This run's summary predates the cover views' areas (its window was centred between the rear \
             gang's mean start and end, clamped only to the bin, so it could hold soil without residue); \
             measured here from the last VTK frame (t = {:.4} s, travel {:.3} m) over the soil every rear \
             disc has wholly passed within the residue zone: **{:.2} %** (window, {}), **{:.2} %** (strip, {}); \
             images/cover_{{window,strip}}_report.png.\n\n",
            c.frame_time_s,
            c.travel_m,
            c.window * 100.0,
            a(&c.window_area_m),
            c.strip * 100.0,
            a(&c.strip_area_m)
        );
    }
    if !r.tracers_forward_m.is_empty() {
        o += "| tracer | forward Δx [mm] |\n|---|---|\n";
        for (n, x) in &r.tracers_forward_m {
            o += &format!("| {n} | {} |\n", num(Some(x * 1e3), 1));
        }
        o += &format!("| mean | {} |\n\n", num(r.mean_forward_m.map(|m| m * 1e3), 1));
    }
    o += "## Against calibration_targets.md §3\n\n| quantity | model | field (mean ± SD) | RE [%] | note |\n|---|---|---|---|---|\n";
    for c in &r.comparisons {
        let field = match (c.field_mean, c.field_sd) {
            (Some(m), Some(sd)) => format!("{m} ± {sd}"),
            (Some(m), None) => format!("{m}"),
            _ => "—".into(),
        };
        o += &format!(
            "| {} | {} | {} | {} | {} |\n",
            c.quantity,
            num(c.model, 3),
            field,
            num(c.relative_error_pct, 2),
            c.note
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(x0: f64) -> DiscPlan {
        // R = 230 mm, 100 mm deep: centre 130 mm above the soil, β = 20°
        DiscPlan { x0, radius: 0.23, centre_above_soil: 0.13, angle: 20f64.to_radians() }
    }

    #[test]
    fn the_cut_of_a_460_mm_disc_100_mm_deep() {
        // chord half √(0.23² − 0.13²) = 0.18974 m, times cos 20° = 0.17830 m
        let c = disc(0.0).half_cut();
        assert!((c - 0.189737 * 20f64.to_radians().cos()).abs() < 1e-6, "{c}");
        assert!((c - 0.178295).abs() < 1e-5, "{c}");
        // a disc above the soil cuts nothing
        assert_eq!(DiscPlan { centre_above_soil: 0.3, ..disc(0.0) }.half_cut(), 0.0);
    }

    #[test]
    fn the_engaged_window_runs_from_the_last_disc_in_to_the_first_disc_near_the_far_wall() {
        let c = disc(0.0).half_cut();
        // D1 at −0.26 m, the last disc at −1.1675 m; bin 0 … 1.8 m, margin 0.23 m
        let d = [disc(-0.26), disc(-0.7), disc(-1.1675)];
        let (lo, hi) = engaged_window(&d, 0.0, 1.8, 0.23, 1.78).unwrap();
        assert!((lo - (1.1675 + c)).abs() < 1e-12, "{lo}");
        assert!((hi - (1.8 - 0.23 - c + 0.26)).abs() < 1e-12, "{hi}");
        // clipped to the travel that was run
        let (_, hi) = engaged_window(&d, 0.0, 1.8, 0.23, 1.5).unwrap();
        assert_eq!(hi, 1.5);
        // a travel that never has every disc in: none
        assert!(engaged_window(&d, 0.0, 1.8, 0.23, 1.0).is_none());
        assert!(engaged_window(&[], 0.0, 1.8, 0.23, 1.0).is_none());
    }

    #[test]
    fn relative_error_in_percent() {
        assert!((relative_error_pct(41.945, 45.7) - 8.2166).abs() < 1e-3);
        assert_eq!(relative_error_pct(285.0, 285.0), 0.0);
        assert!((relative_error_pct(200.0, 210.0) - 4.7619).abs() < 1e-4);
    }

    #[test]
    fn window_statistics_of_a_constructed_forces_table() {
        // two discs, four rows at travel 0.1 … 0.4; window 0.15 … 0.35 keeps rows 2 and 3
        let text = "time_s,A_travel_m,A_draft_N,A_lateral_N,A_vertical_N,A_torque_Nm,A_power_W,\
                    B_travel_m,B_draft_N,B_lateral_N,B_vertical_N,B_torque_Nm,B_power_W\n\
                    0.1,0.1,99,9,9,9,0,0.1,99,9,9,9,0\n\
                    0.2,0.2,10,-4,2,1,0,0.2,20,5,4,3,0\n\
                    0.3,0.3,30,-8,6,3,0,0.3,40,7,8,5,0\n\
                    0.4,0.4,99,9,9,9,0,0.4,99,9,9,9,0\n";
        let names = vec!["A".to_string(), "B".to_string()];
        let t = DiscForces::parse(text, &names).unwrap();
        let s = t.stats((0.15, 0.35), "test".into());
        assert_eq!(s.samples, 2);
        // (mean, SD) of two values a, b: ((a + b)/2, |a − b|/√2)
        let close = |got: (f64, f64), a: f64, b: f64| {
            let want = (0.5 * (a + b), (a - b).abs() / 2f64.sqrt());
            assert!((got.0 - want.0).abs() < 1e-12 && (got.1 - want.1).abs() < 1e-12, "{got:?} vs {want:?}");
        };
        close(s.discs[0].draft_n, 10.0, 30.0);
        close(s.discs[0].lateral_n, -4.0, -8.0);
        close(s.discs[1].lateral_n, 5.0, 7.0);
        close(s.discs[1].torque_nm, 3.0, 5.0);
        // F_t per row: 30, 70; Σ F_L: 1, −1; Σ F_V: 6, 14
        close(s.total_draft_n, 30.0, 70.0);
        close(s.total_lateral_n, 1.0, -1.0);
        close(s.total_vertical_n, 6.0, 14.0);
        // I: disc A (2/3 + 1/2 + 2/3)/3, disc B (1/2 + 2/7 + 1/2)/3, averaged
        let ia = (20.0 / 30.0 + 4.0 / 8.0 + 4.0 / 6.0) / 3.0;
        let ib = (20.0 / 40.0 + 2.0 / 7.0 + 4.0 / 8.0) / 3.0;
        assert!((s.imbalance_per_disc.unwrap() - 0.5 * (ia + ib)).abs() < 1e-12);
        // I_b from the means A (20, −6, 4), B (30, 6, 6): (10/30 + 0 + 2/6)/3
        assert!((s.imbalance_between_discs.unwrap() - (1.0 / 3.0 + 1.0 / 3.0) / 3.0).abs() < 1e-12);
        // a missing column is named
        let e = DiscForces::parse(text, &["C".to_string()]).err().unwrap();
        assert!(e.contains("C_travel_m"), "{e}");
    }
}
