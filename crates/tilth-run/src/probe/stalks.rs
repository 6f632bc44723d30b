//! Stalk outcomes of a run (studies.md §3.8): `stalks.csv` (one row per stalk), the
//! `stalks` section of `summary.json`, and for a notched-blade calibration the
//! force–displacement curve (`blade_curve.csv`, `plots/blade_curve.png`) with its peak and
//! RE against 395.9 N (calibration_targets.md §2.1).
//!
//! Sampled on the tool-force grid (`[output] force_interval`): the maximum particle speed
//! and both sinkages per stalk (over the whole run, and over the cutting event: from the
//! first tool contact to the cut, `EventSinkage`), and — whenever bonds have broken since the last sample —
//! the bond graph of each stalk not yet cut; at the first sample where a stalk is fully
//! cut the soil supporting and stalk intrusion forces are taken in all variants. The
//! outcome (fully / partially / uncut) is decided on the final state. A resumed run starts
//! these maxima afresh at the resume (they are not carried by the checkpoint).

use super::{At, Finished, Probe, Section, Setup};
use crate::error::{io, Result};
use serde::Serialize;
use std::path::PathBuf;
use tilth_engine::{BondStatus, DVec3, World};
use tilth_measure::stalks::{
    component_sizes, downward_displacement, effectiveness, force_maxima, is_fully_cut, principal_axis,
    sinkage_below_surface, verdict, worst_section, ContactForce, EventSample, EventSinkage, ForceMaxima,
    Verdict,
};
use tilth_scene::stalk::{stalk_id_ranges, StalkSpheres};
use tilth_scene::{Scenario, ToolShapeDef};

/// The measured peak cutting force of the calibration (calibration_targets.md §2.1) [N].
pub const TARGET_PEAK_N: f64 = 395.9;

/// The forces at the moment a stalk becomes fully cut (§3.8, three variants each).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct CutForces {
    pub time_s: f64,
    /// Soil supporting force: over all soil particles (single contact, resultant) …
    pub soil: ForceMaxima,
    /// … and over the soil particles under the stalk being cut.
    pub soil_under_stalk: ForceMaxima,
    /// Stalk intrusion force: over all stalk particles …
    pub stalk_all: ForceMaxima,
    /// … and over the particles of the stalk being cut.
    pub stalk_own: ForceMaxima,
}

/// One stalk's row of `stalks.csv`.
#[derive(Clone, Debug, Serialize)]
pub struct StalkResult {
    pub row: String,
    pub index: usize,
    pub particles: usize,
    pub bonds: usize,
    pub broken_bonds: usize,
    pub outcome: Verdict,
    /// Largest pieces (particles), largest first (up to 3).
    pub pieces: Vec<usize>,
    /// Largest broken share of one cross-section's bonds.
    pub worst_section_broken: f64,
    pub max_speed_m_s: f64,
    /// Max speed above the thesis's indicator (2 m/s).
    pub speed_indicator: bool,
    /// Sinkage (a) during the cutting event (§3.8): max of z_s − lowest particle bottom
    /// from the first tool contact to the cut (to the last contact if never cut) [m] (NaN
    /// without a surface or without a window).
    pub sinkage_cut_m: f64,
    /// Sinkage (b) over the same window: max downward displacement of the lowest particle
    /// bottom from its first sample [m].
    pub lowest_drop_cut_m: f64,
    /// Sinkage (a) at the sample of the cut [m] (NaN when never cut).
    pub sinkage_at_cut_m: f64,
    /// The window of the two above: first tool contact and its end [s] (NaN: none).
    pub event_start_s: f64,
    pub event_end_s: f64,
    /// Sinkage (a), max over the whole run [m] (reached after the cut where the disc
    /// carries the pieces down its furrow).
    pub sinkage_run_max_m: f64,
    /// Sinkage (b), max over the whole run [m].
    pub lowest_drop_run_max_m: f64,
    pub cut: Option<CutForces>,
}

/// A bond as (slot, slot, intact).
type SlotBond = (usize, usize, bool);

#[derive(Clone, Debug)]
struct Track {
    first_lowest: Option<f64>,
    max_speed: f64,
    sinkage: f64,
    drop: f64,
    event: EventSinkage,
    cut: Option<CutForces>,
}

impl Default for Track {
    fn default() -> Self {
        Track {
            first_lowest: None,
            max_speed: 0.0,
            sinkage: f64::NEG_INFINITY,
            drop: 0.0,
            event: EventSinkage::default(),
            cut: None,
        }
    }
}

pub struct Stalks {
    sc: Scenario,
    dir: PathBuf,
    interval: f64,
    next: f64,
    tracks: Vec<Track>,
    cuts: CutWatch,
}

/// Which stalks are fully cut: the bond graph of each stalk not yet cut is checked whenever
/// bonds have broken since the last check. Shared by the stalk outcomes and the pictures
/// at cuts, so both see a cut at the same sample.
pub(crate) struct CutWatch {
    broken_seen: usize,
    cut: Vec<bool>,
}

impl CutWatch {
    /// Watching from `w` on; `known_cut` marks the stalks already cut now (a resumed run's
    /// pictures are not drawn again), else every stalk counts as uncut.
    pub(crate) fn new(w: &World, sc: &Scenario, known_cut: bool) -> Self {
        let mut c = CutWatch { broken_seen: w.bonds.len() - w.bonds.intact(), cut: Vec::new() };
        if known_cut {
            let stalks = stalk_id_ranges(w, sc);
            let slots = Stalks::slots(w, &stalks);
            c.cut = (0..stalks.len()).map(|i| Stalks::fully_cut(w, sc, &stalks, &slots, i)).collect();
        }
        c
    }

    /// Whether bonds have broken since the last look (only then can a stalk be newly cut).
    pub(crate) fn bonds_broke(&self, w: &World) -> bool {
        w.bonds.len() - w.bonds.intact() != self.broken_seen
    }

    /// The stalks (indices into `stalks`) that are fully cut now and were not before.
    pub(crate) fn newly_cut(
        &mut self,
        w: &World,
        sc: &Scenario,
        stalks: &[StalkSpheres],
        slots: &[Vec<usize>],
    ) -> Vec<usize> {
        self.cut.resize(stalks.len(), false);
        let broken = w.bonds.len() - w.bonds.intact();
        if broken == self.broken_seen {
            return Vec::new();
        }
        self.broken_seen = broken;
        let mut out = Vec::new();
        for i in 0..stalks.len() {
            if !self.cut[i] && Stalks::fully_cut(w, sc, stalks, slots, i) {
                self.cut[i] = true;
                out.push(i);
            }
        }
        out
    }
}

impl Stalks {
    /// `None` for a scenario without `[[stalk]]` rows.
    pub fn new(s: &Setup) -> Result<Option<Self>> {
        if s.sc.stalks.is_empty() {
            return Ok(None);
        }
        let interval = s.sc.output.force_interval;
        Ok(Some(Self {
            sc: s.sc.clone(),
            dir: s.dir.to_path_buf(),
            interval,
            next: tilth_measure::next_on_grid(s.world.time, interval),
            tracks: Vec::new(),
            cuts: CutWatch::new(s.world, s.sc, false),
        }))
    }

    /// Whether stalk `i` is fully cut now (its bond graph split, §3.8).
    fn fully_cut(w: &World, sc: &Scenario, stalks: &[StalkSpheres], slots: &[Vec<usize>], i: usize) -> bool {
        let own = &slots[i];
        let (intact, _) = Self::bonds_of(w, own);
        let sizes = component_sizes(own.len(), intact);
        is_fully_cut(&sizes, own.len(), sc.stalks[stalks[i].row].cut_share)
    }

    /// Slots of each stalk's spheres, in id order (the slot order changes with reordering).
    pub(crate) fn slots(w: &World, stalks: &[StalkSpheres]) -> Vec<Vec<usize>> {
        let mut out: Vec<Vec<(u32, usize)>> = vec![Vec::new(); stalks.len()];
        for k in 0..w.spheres.len() {
            let id = w.spheres.id[k];
            if let Some(i) = stalks.iter().position(|st| st.ids.contains(&id)) {
                out[i].push((id, k));
            }
        }
        out.into_iter()
            .map(|mut v| {
                v.sort_unstable();
                v.into_iter().map(|(_, k)| k).collect()
            })
            .collect()
    }

    /// Intact bonds among `slots` as local index pairs, and every bond (slot pairs, intact).
    fn bonds_of(w: &World, slots: &[usize]) -> (Vec<(usize, usize)>, Vec<SlotBond>) {
        let mut local = vec![usize::MAX; w.spheres.len()];
        for (i, &k) in slots.iter().enumerate() {
            local[k] = i;
        }
        let b = &w.bonds;
        let (mut intact, mut all) = (Vec::new(), Vec::new());
        for k in 0..b.len() {
            let (i, j) = (local[b.end1[k] as usize], local[b.end2[k] as usize]);
            if i == usize::MAX || j == usize::MAX {
                continue;
            }
            let ok = b.status[k] == BondStatus::Bonded;
            if ok {
                intact.push((i, j));
            }
            all.push((b.end1[k] as usize, b.end2[k] as usize, ok));
        }
        (intact, all)
    }

    /// The forces of §3.8 now, for the stalk with `own` slots.
    fn cut_forces(&self, w: &World, own: &[usize], time: f64) -> CutForces {
        let n = w.spheres.len();
        let mut contacts = Vec::new();
        w.for_each_pair_force(|a, b, force| contacts.push(ContactForce { a, b: Some(b), force }));
        w.for_each_wall_force(|a, _, force| contacts.push(ContactForce { a, b: None, force }));
        let stalk_mats: Vec<u16> = self.sc.stalks.iter().map(|d| d.material_id).collect();
        let is_stalk = |k: usize| stalk_mats.contains(&w.spheres.material[k]);
        let mut mine = vec![false; n];
        own.iter().for_each(|&k| mine[k] = true);
        // under the stalk: soil whose centre lies in the stalk's plan box (grown by the
        // soil sphere's radius) and below the stalk's lowest particle centre
        let (lo, hi) =
            own.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(a, b), &k| {
                (a.min(w.spheres.position[k]), b.max(w.spheres.position[k]))
            });
        let under = |k: usize| {
            let (p, r) = (w.spheres.position[k], w.spheres.radius[k]);
            !is_stalk(k)
                && p.x >= lo.x - r
                && p.x <= hi.x + r
                && p.y >= lo.y - r
                && p.y <= hi.y + r
                && p.z < lo.z
        };
        CutForces {
            time_s: time,
            soil: force_maxima(&contacts, n, |k| !is_stalk(k)),
            soil_under_stalk: force_maxima(&contacts, n, under),
            stalk_all: force_maxima(&contacts, n, is_stalk),
            stalk_own: force_maxima(&contacts, n, |k| mine[k]),
        }
    }

    fn observe(&mut self, w: &World) {
        let stalks = stalk_id_ranges(w, &self.sc);
        if stalks.is_empty() {
            return;
        }
        let slots = Self::slots(w, &stalks);
        self.tracks.resize(stalks.len(), Track::default());
        let newly = self.cuts.newly_cut(w, &self.sc, &stalks, &slots);
        // particles a tool touches now
        let tools: Vec<usize> = self.sc.tools.iter().map(|t| t.wall_index).collect();
        let mut touched = vec![false; w.spheres.len()];
        w.for_each_wall_force(|a, wall, _| {
            if tools.contains(&wall) {
                touched[a] = true;
            }
        });
        for (i, st) in stalks.iter().enumerate() {
            let s = &w.spheres;
            let own = &slots[i];
            let speed = own.iter().map(|&k| s.velocity[k].length()).fold(0.0, f64::max);
            let lowest = own.iter().map(|&k| s.position[k].z - s.radius[k]).fold(f64::INFINITY, f64::min);
            let surface = self.sc.stalks[st.row].surface;
            let t = &mut self.tracks[i];
            t.max_speed = t.max_speed.max(speed);
            let first = *t.first_lowest.get_or_insert(lowest);
            let drop = downward_displacement(first, lowest);
            let sinkage = surface.map_or(f64::NAN, |zs| sinkage_below_surface(zs, lowest));
            t.drop = t.drop.max(drop);
            t.sinkage = t.sinkage.max(sinkage);
            t.event.add(EventSample {
                time: w.time,
                sinkage,
                drop,
                touched: own.iter().any(|&k| touched[k]),
                cut: newly.contains(&i),
            });
        }
        for i in newly {
            let f = self.cut_forces(w, &slots[i], w.time);
            self.tracks[i].cut = Some(f);
        }
    }

    fn results(&self, w: &World) -> Vec<StalkResult> {
        let stalks = stalk_id_ranges(w, &self.sc);
        let slots = Self::slots(w, &stalks);
        let mut out = Vec::new();
        for (i, st) in stalks.iter().enumerate() {
            let d = &self.sc.stalks[st.row];
            let own = &slots[i];
            let (intact, all) = Self::bonds_of(w, own);
            let sizes = component_sizes(own.len(), intact.iter().copied());
            let pts: Vec<DVec3> = own.iter().map(|&k| w.spheres.position[k]).collect();
            let axis = principal_axis(&pts, d.axis());
            let axial: Vec<(f64, f64, bool)> = all
                .iter()
                .map(|&(a, b, ok)| (w.spheres.position[a].dot(axis), w.spheres.position[b].dot(axis), ok))
                .collect();
            let (_, worst) = worst_section(&axial, d.sphere_radius);
            let t = self.tracks.get(i).cloned().unwrap_or_default();
            let (start, end) = t.event.window().unwrap_or((f64::NAN, f64::NAN));
            out.push(StalkResult {
                row: d.name.clone(),
                index: st.index,
                particles: own.len(),
                bonds: all.len(),
                broken_bonds: all.len() - intact.len(),
                outcome: verdict(&sizes, own.len(), d.cut_share, worst, d.partial_share),
                pieces: sizes.iter().take(3).copied().collect(),
                worst_section_broken: worst,
                max_speed_m_s: t.max_speed,
                speed_indicator: t.max_speed > d.cut_speed,
                sinkage_cut_m: t.event.sinkage(),
                lowest_drop_cut_m: t.event.drop(),
                sinkage_at_cut_m: t.event.at_cut(),
                event_start_s: start,
                event_end_s: end,
                sinkage_run_max_m: if t.sinkage.is_finite() { t.sinkage } else { f64::NAN },
                lowest_drop_run_max_m: t.drop,
                cut: t.cut,
            });
        }
        out
    }

    fn write_csv(&self, rows: &[StalkResult]) -> std::io::Result<()> {
        use std::io::Write;
        let path = self.dir.join("stalks.csv");
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        let fm = |m: Option<ForceMaxima>, single: bool| {
            m.map_or("NaN".to_string(), |m| format!("{:.6e}", if single { m.single } else { m.resultant }))
        };
        writeln!(
            f,
            "row,index,particles,bonds,broken_bonds,outcome,piece1,piece2,worst_section_broken,max_speed_m_s,\
             speed_indicator,sinkage_cut_m,lowest_drop_cut_m,sinkage_at_cut_m,event_start_s,event_end_s,\
             sinkage_run_max_m,lowest_drop_run_max_m,cut_time_s,soil_single_N,soil_resultant_N,\
             soil_under_single_N,soil_under_resultant_N,stalk_single_N,stalk_resultant_N,\
             stalk_own_single_N,stalk_own_resultant_N"
        )?;
        for r in rows {
            let c = r.cut;
            writeln!(
                f,
                "{},{},{},{},{},{},{},{},{:.4},{:.6e},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{},{},{},{},{},{},{}",
                r.row,
                r.index,
                r.particles,
                r.bonds,
                r.broken_bonds,
                r.outcome.as_str(),
                r.pieces.first().copied().unwrap_or(0),
                r.pieces.get(1).copied().unwrap_or(0),
                r.worst_section_broken,
                r.max_speed_m_s,
                r.speed_indicator,
                r.sinkage_cut_m,
                r.lowest_drop_cut_m,
                r.sinkage_at_cut_m,
                r.event_start_s,
                r.event_end_s,
                r.sinkage_run_max_m,
                r.lowest_drop_run_max_m,
                c.map_or("NaN".to_string(), |c| format!("{:.6e}", c.time_s)),
                fm(c.map(|c| c.soil), true),
                fm(c.map(|c| c.soil), false),
                fm(c.map(|c| c.soil_under_stalk), true),
                fm(c.map(|c| c.soil_under_stalk), false),
                fm(c.map(|c| c.stalk_all), true),
                fm(c.map(|c| c.stalk_all), false),
                fm(c.map(|c| c.stalk_own), true),
                fm(c.map(|c| c.stalk_own), false),
            )?;
        }
        f.flush()
    }
}

impl Probe for Stalks {
    fn sample(&mut self, at: &At) -> Result<()> {
        if at.world.time >= self.next - 1e-9 * self.interval {
            self.next = tilth_measure::next_on_grid(at.world.time, self.interval);
            self.observe(at.world);
        }
        Ok(())
    }

    fn finish(&mut self, w: &World) -> Result<Finished> {
        self.observe(w);
        let rows = self.results(w);
        let path = self.dir.join("stalks.csv");
        self.write_csv(&rows).map_err(io(&path))?;
        let verdicts: Vec<Verdict> = rows.iter().map(|r| r.outcome).collect();
        let (simulated, field) = effectiveness(&verdicts);
        let count = |v: Verdict| verdicts.iter().filter(|x| **x == v).count();
        let mut lines = vec![format!(
            "stalks: {} fully cut, {} partially cut, {} uncut of {}; cutting effectiveness {simulated:.1} % (fully cut) / \
             {field:.1} % (fully + partially); {} above the 2 m/s speed indicator",
            count(Verdict::FullyCut),
            count(Verdict::PartiallyCut),
            count(Verdict::Uncut),
            rows.len(),
            rows.iter().filter(|r| r.speed_indicator).count()
        )];
        let mut value = serde_json::json!({
            "stalks": rows,
            "fully_cut": count(Verdict::FullyCut),
            "partially_cut": count(Verdict::PartiallyCut),
            "uncut": count(Verdict::Uncut),
            "effectiveness_fully_pct": simulated,
            "effectiveness_field_pct": field,
            "speed_indicator_count": rows.iter().filter(|r| r.speed_indicator).count(),
        });
        if let Some(blade) = blade_curve(&self.sc, &self.dir, &mut lines)? {
            value["blade"] = blade;
        }
        Ok(Finished { section: Some(Section::Other { name: "stalks".into(), value }), lines })
    }
}

/// For a scenario with a `notched_blade`: its vertical force against its travel from
/// `forces.csv` (so the curve is whatever the tool-force recorder wrote: interval values
/// where it averages), written as `blade_curve.csv` and `plots/blade_curve.png`; the peak
/// and its RE against 395.9 N (Eq. 4.1 with N = 1).
fn blade_curve(
    sc: &Scenario,
    dir: &std::path::Path,
    lines: &mut Vec<String>,
) -> Result<Option<serde_json::Value>> {
    let Some(tool) = sc.tools.iter().find(|t| matches!(t.shape, ToolShapeDef::NotchedBlade { .. })) else {
        return Ok(None);
    };
    let path = dir.join("forces.csv");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    let mut rows = text.lines();
    let header: Vec<&str> = rows.next().unwrap_or("").split(',').collect();
    let col = |name: String| header.iter().position(|h| *h == name);
    let (Some(ct), Some(cf)) =
        (col(format!("{}_travel_m", tool.name)), col(format!("{}_vertical_N", tool.name)))
    else {
        lines.push(format!("warning: forces.csv has no travel/vertical columns for '{}'", tool.name));
        return Ok(None);
    };
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for r in rows {
        let f: Vec<&str> = r.split(',').collect();
        if let (Some(a), Some(b)) =
            (f.get(ct).and_then(|v| v.parse::<f64>().ok()), f.get(cf).and_then(|v| v.parse::<f64>().ok()))
        {
            x.push(a * 1e3);
            y.push(b);
        }
    }
    let (mut peak, mut at) = (f64::NEG_INFINITY, f64::NAN);
    for (a, b) in x.iter().zip(&y) {
        if *b > peak {
            peak = *b;
            at = *a;
        }
    }
    let out = dir.join("blade_curve.csv");
    let mut csv = String::from("displacement_mm,force_N\n");
    for (a, b) in x.iter().zip(&y) {
        csv.push_str(&format!("{a:.6e},{b:.6e}\n"));
    }
    std::fs::write(&out, csv).map_err(io(&out))?;
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(io(&plots))?;
    let png = plots.join("blade_curve.png");
    let series = [tilth_measure::Series::new("vertical force on the blade", x.clone(), y.clone())];
    if let Err(e) = tilth_measure::line_plot(
        &png,
        "Notched blade: cutting force",
        "blade displacement (mm)",
        "force (N)",
        &series,
    ) {
        lines.push(format!("warning: no blade plot ({e})"));
    }
    let re = 100.0 * (TARGET_PEAK_N - peak).abs() / TARGET_PEAK_N;
    lines.push(format!(
        "blade '{}': peak cutting force {peak:.1} N at {at:.2} mm, RE {re:.1} % against {TARGET_PEAK_N} N",
        tool.name
    ));
    Ok(Some(serde_json::json!({
        "tool": tool.name,
        "peak_force_N": peak,
        "peak_displacement_mm": at,
        "target_N": TARGET_PEAK_N,
        "relative_error_pct": re,
        "curve": "blade_curve.csv",
    })))
}
