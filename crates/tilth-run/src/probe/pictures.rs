//! Pictures of particle fields (`images/`, through `tilth_measure::render`) at chosen
//! instants (`[output.pictures]`): at the first force sample where a stalk is fully cut
//! (the same sample at which `stalks.csv` takes its cut forces), at given times and at the
//! end of the run.
//!
//! Two maps, each in the chosen views (top; side = the longitudinal section y = y_c ± t/2;
//! front = the lateral section x = x_c ± t/2, with (x_c, y_c) the centre of the first
//! tool's triangles, else of all spheres):
//! - `stalk_speed_<view>_<tag>.png`: stalk particles coloured by speed (viridis from 0 to
//!   the larger of the fastest particle and the 2 m/s indicator); the sections show the
//!   soil in grey behind them.
//! - `soil_force_<view>_<tag>.png`: soil particles coloured by the sum of their contact-force
//!   magnitudes (pairs and walls), the `high_force_share` with the largest sums in red.
//!
//! Tool triangles are drawn flat grey (in a section only those whose centroid lies in it).
//! `<tag>` is `cut_t<time>s`, `t<time>s` or `end_t<time>s`. A picture that cannot be drawn (too many pixels)
//! is a warning in the log, not the end of the run.

use super::stalks::{CutWatch, Stalks};
use super::{At, Finished, Probe, Section, Setup};
use crate::error::{io, Result};
use serde::Serialize;
use std::path::PathBuf;
use tilth_engine::World;
use tilth_measure::render::{
    category, format_value, Axis, ColourMap, Picture, Resolution, Scale, Slab, View, HIGHLIGHT_RED, NO_VALUE,
    TOOL_GREY,
};
use tilth_scene::stalk::stalk_id_ranges;
use tilth_scene::{PictureMap, PictureView, PicturesDef, Scenario};

/// One instant's pictures, for `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Drawn {
    pub time_s: f64,
    pub event: String,
    pub files: Vec<String>,
}

pub struct Pictures {
    def: PicturesDef,
    sc: Scenario,
    dir: PathBuf,
    interval: f64,
    next: f64,
    cuts: Option<CutWatch>,
    /// Index of the next of `def.times` to draw.
    next_time: usize,
    drawn: Vec<Drawn>,
    warnings: Vec<String>,
}

/// Stalk index of every sphere slot (−1: not a stalk sphere).
pub(crate) fn stalk_of_slots(w: &World, sc: &Scenario) -> Vec<i32> {
    let stalks = stalk_id_ranges(w, sc);
    let mut ranges: Vec<(u32, u32, i32)> =
        stalks.iter().enumerate().map(|(i, s)| (s.ids.start, s.ids.end, i as i32)).collect();
    ranges.sort_unstable();
    w.spheres
        .id
        .iter()
        .map(|&id| {
            let k = ranges.partition_point(|r| r.0 <= id);
            match k.checked_sub(1).map(|k| ranges[k]) {
                Some((a, b, i)) if id >= a && id < b => i,
                _ => -1,
            }
        })
        .collect()
}

impl Pictures {
    /// `None` without `[output.pictures]` (and without stalks, which turn it on).
    pub fn new(s: &Setup) -> Result<Option<Self>> {
        let Some(def) = s.sc.output.pictures.clone() else { return Ok(None) };
        let t = s.world.time;
        // a resumed run drew the earlier times already, and the cuts before it
        let next_time = def.times.iter().position(|&x| x >= t).unwrap_or(def.times.len());
        let interval = s.sc.output.force_interval;
        Ok(Some(Self {
            cuts: def.at_cuts.then(|| CutWatch::new(s.world, s.sc, s.resumed.is_some())),
            def,
            sc: s.sc.clone(),
            dir: s.dir.to_path_buf(),
            interval,
            next: tilth_measure::next_on_grid(t, interval),
            next_time,
            drawn: Vec::new(),
            warnings: Vec::new(),
        }))
    }

    /// Stalks newly fully cut now.
    fn check_cuts(&mut self, w: &World) -> Vec<usize> {
        let Some(cuts) = &mut self.cuts else { return Vec::new() };
        if !cuts.bonds_broke(w) {
            return Vec::new();
        }
        let stalks = stalk_id_ranges(w, &self.sc);
        let slots = Stalks::slots(w, &stalks);
        cuts.newly_cut(w, &self.sc, &stalks, &slots)
    }

    /// Draws every map in every view of `w` now.
    fn draw(&mut self, w: &World, tag: &str, event: String) -> Result<()> {
        let images = self.dir.join("images");
        std::fs::create_dir_all(&images).map_err(io(&images))?;
        let stalk = stalk_of_slots(w, &self.sc);
        let tris = tool_triangles(w, &self.sc);
        let centre = section_centre(w, &tris);
        let mut files = Vec::new();
        for &view in &self.def.views {
            for &map in &self.def.maps {
                let name = format!("{}_{}_{tag}.png", map_name(map), view_name(view));
                let pic = self.picture(w, map, view, &stalk, &tris, centre, &event);
                let Some(pic) = pic else {
                    self.warnings.push(format!("picture {name}: no {} particle in the view", map_name(map)));
                    continue;
                };
                match pic.write_png(images.join(&name)) {
                    Ok(warnings) => {
                        for m in warnings {
                            if !self.warnings.contains(&m) {
                                self.warnings.push(m);
                            }
                        }
                        files.push(format!("images/{name}"));
                    }
                    Err(e) => self.warnings.push(format!("picture {name}: {e}")),
                }
            }
        }
        self.drawn.push(Drawn { time_s: w.time, event, files });
        Ok(())
    }

    /// One map in one view; `None` when the map has no particle in the view.
    #[allow(clippy::too_many_arguments)]
    fn picture(
        &self,
        w: &World,
        map: PictureMap,
        view: PictureView,
        stalk: &[i32],
        tris: &[[[f64; 3]; 3]],
        centre: [f64; 2],
        event: &str,
    ) -> Option<Picture> {
        let (v, slab) = match view {
            PictureView::Top => (View::Top, None),
            PictureView::Side => {
                (View::Side, Some(Slab::new(Axis::Y, centre[1], self.def.section_thickness)))
            }
            PictureView::Front => {
                (View::Front, Some(Slab::new(Axis::X, centre[0], self.def.section_thickness)))
            }
        };
        let inside = |p: [f64; 3]| slab.is_none_or(|s: Slab| s.contains(p));
        let s = &w.spheres;
        let mut pic = Picture::new(v);
        pic.slab = slab;
        pic.resolution = self.def.pixel.map_or(Resolution::Width(self.def.width), Resolution::Pixel);
        let section = match (view, slab) {
            (PictureView::Side, Some(sl)) => {
                format!(", section y = {:.1} ± {:.1} mm", sl.at * 1e3, sl.half_thickness * 1e3)
            }
            (PictureView::Front, Some(sl)) => {
                format!(", section x = {:.1} ± {:.1} mm", sl.at * 1e3, sl.half_thickness * 1e3)
            }
            _ => String::new(),
        };
        if self.def.tools {
            for t in tris {
                let c = [0, 1, 2].map(|a| (t[0][a] + t[1][a] + t[2][a]) / 3.0);
                if inside(c) {
                    pic.triangle(*t, TOOL_GREY);
                }
            }
            if !pic.triangles.is_empty() {
                pic.category("tool", TOOL_GREY);
            }
        }
        match map {
            PictureMap::StalkSpeed => {
                let idx: Vec<usize> =
                    (0..s.len()).filter(|&k| stalk[k] >= 0 && inside(s.position[k].to_array())).collect();
                if idx.is_empty() {
                    return None;
                }
                let indicator = self.sc.stalks.iter().map(|d| d.cut_speed).fold(0.0, f64::max);
                let vmax = idx.iter().map(|&k| s.velocity[k].length()).fold(indicator, f64::max);
                let scale =
                    Scale::new(ColourMap::Viridis, 0.0, vmax.max(1e-9), "stalk particle speed", "m/s");
                let mut box_ = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
                for &k in &idx {
                    let (p, r) = (s.position[k].to_array(), s.radius[k]);
                    let [u, vv, _] = v.project(p);
                    box_ = [box_[0].min(u - r), box_[1].max(u + r), box_[2].min(vv - r), box_[3].max(vv + r)];
                    pic.sphere(p, r, scale.colour(s.velocity[k].length()));
                }
                if view != PictureView::Top {
                    // the soil of the section, behind and around the stalk, in grey
                    for k in (0..s.len()).filter(|&k| stalk[k] < 0 && inside(s.position[k].to_array())) {
                        pic.sphere(s.position[k].to_array(), s.radius[k], NO_VALUE);
                    }
                    pic.category("soil", NO_VALUE);
                }
                // the stalks with a margin of a quarter of their size (at least 10 mm)
                let m = (0.25 * (box_[1] - box_[0]).max(box_[3] - box_[2])).max(0.01);
                pic.extent = Some([box_[0] - m, box_[1] + m, box_[2] - m, box_[3] + m]);
                pic.title = format!("Stalk particle speed, t = {:.4} s{section} ({event})", w.time);
                pic.colour_bar = Some(scale);
            }
            PictureMap::SoilForce => {
                let force = w.contact_force_magnitudes();
                let idx: Vec<usize> =
                    (0..s.len()).filter(|&k| stalk[k] < 0 && inside(s.position[k].to_array())).collect();
                if idx.is_empty() {
                    return None;
                }
                let mut sorted: Vec<f64> = idx.iter().map(|&k| force[k]).collect();
                sorted.sort_unstable_by(|a, b| b.total_cmp(a));
                let n_high = (self.def.high_force_share * sorted.len() as f64).ceil() as usize;
                let threshold = (n_high > 0).then(|| sorted[n_high - 1]).filter(|&t| t > 0.0);
                let hi = threshold.unwrap_or(sorted[0]).max(1e-9);
                let scale = Scale::new(ColourMap::Viridis, 0.0, hi, "soil contact-force sum", "N");
                for &k in &idx {
                    let f = force[k];
                    let c = match threshold {
                        Some(t) if f >= t => HIGHLIGHT_RED,
                        _ => scale.colour(f),
                    };
                    pic.sphere(s.position[k].to_array(), s.radius[k], c);
                }
                let stalk_colour = category(4);
                let mut any_stalk = false;
                for k in (0..s.len()).filter(|&k| stalk[k] >= 0 && inside(s.position[k].to_array())) {
                    pic.sphere(s.position[k].to_array(), s.radius[k], stalk_colour);
                    any_stalk = true;
                }
                let c = &w.capsules;
                for i in 0..c.len() {
                    let (p, q) = c.ends(i);
                    pic.capsule(p.to_array(), q.to_array(), c.radius[i], category(1));
                }
                if let Some(t) = threshold {
                    pic.categories.insert(
                        0,
                        (
                            format!(
                                "≥ {} N (top {} %)",
                                format_value(t),
                                format_value(100.0 * self.def.high_force_share)
                            ),
                            HIGHLIGHT_RED,
                        ),
                    );
                }
                if any_stalk {
                    pic.category("stalk", stalk_colour);
                }
                if !c.is_empty() {
                    pic.category("residue", category(1));
                }
                pic.title = format!("Soil contact forces, t = {:.4} s{section} ({event})", w.time);
                pic.colour_bar = Some(scale);
            }
        }
        Some(pic)
    }
}

fn map_name(m: PictureMap) -> &'static str {
    match m {
        PictureMap::StalkSpeed => "stalk_speed",
        PictureMap::SoilForce => "soil_force",
    }
}

fn view_name(v: PictureView) -> &'static str {
    match v {
        PictureView::Top => "top",
        PictureView::Side => "side",
        PictureView::Front => "front",
    }
}

/// The tools' triangles in world coordinates (not the bin's walls, which would hide it).
fn tool_triangles(w: &World, sc: &Scenario) -> Vec<[[f64; 3]; 3]> {
    let mut out = Vec::new();
    for t in &sc.tools {
        if let Some((v, tri)) = w.wall_triangles(t.wall_index) {
            out.extend(tri.iter().map(|t| t.map(|i| v[i as usize].to_array())));
        }
    }
    out
}

/// Plan centre (x, y) of the sections: of the tools' triangles, else of all spheres.
fn section_centre(w: &World, tris: &[[[f64; 3]; 3]]) -> [f64; 2] {
    let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    let mut add = |p: [f64; 3]| b = [b[0].min(p[0]), b[1].max(p[0]), b[2].min(p[1]), b[3].max(p[1])];
    if tris.is_empty() {
        w.spheres.position.iter().for_each(|p| add(p.to_array()));
    } else {
        tris.iter().flatten().for_each(|&p| add(p));
    }
    if b[1] >= b[0] {
        [0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])]
    } else {
        [0.0, 0.0]
    }
}

impl Probe for Pictures {
    fn sample(&mut self, at: &At) -> Result<()> {
        let w = at.world;
        if self.cuts.is_some() && w.time >= self.next - 1e-9 * self.interval {
            self.next = tilth_measure::next_on_grid(w.time, self.interval);
            let cut = self.check_cuts(w);
            if !cut.is_empty() {
                let which: Vec<String> = cut.iter().map(|i| i.to_string()).collect();
                let event = format!("stalk {} fully cut", which.join(", "));
                self.draw(w, &format!("cut_t{:.4}s", w.time), event)?;
            }
        }
        while self.next_time < self.def.times.len() && w.time >= self.def.times[self.next_time] - 1e-12 {
            let t = self.def.times[self.next_time];
            self.next_time += 1;
            self.draw(w, &format!("t{t:.4}s"), format!("at {t} s"))?;
        }
        Ok(())
    }

    fn finish(&mut self, w: &World) -> Result<Finished> {
        // a cut first seen in the final state (the stalk outcome's last look too)
        let cut = self.check_cuts(w);
        if !cut.is_empty() {
            let which: Vec<String> = cut.iter().map(|i| i.to_string()).collect();
            self.draw(w, &format!("cut_t{:.4}s", w.time), format!("stalk {} fully cut", which.join(", ")))?;
        }
        if self.def.at_end {
            self.draw(w, &format!("end_t{:.4}s", w.time), "end of the run".into())?;
        }
        let n: usize = self.drawn.iter().map(|d| d.files.len()).sum();
        let mut lines = vec![format!(
            "pictures: {n} PNG at {} instants in images/ ({})",
            self.drawn.len(),
            self.drawn
                .iter()
                .map(|d| format!("t = {:.4} s: {}", d.time_s, d.event))
                .collect::<Vec<_>>()
                .join("; ")
        )];
        lines.extend(self.warnings.iter().map(|m| format!("warning: {m}")));
        let value = serde_json::json!({ "drawn": self.drawn, "warnings": self.warnings });
        Ok(Finished { section: Some(Section::Other { name: "pictures".into(), value }), lines })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use tilth_engine::BondStatus;
    use tilth_scene::{build_world, parse, run_stage};

    /// A bonded 10 mm soil lattice (30 × 20 × 4 = 2,400 spheres) in a 0.3 × 0.2 m box, a
    /// notched blade above it, and one calibration stalk (1,264 × 2 mm, Ø22.8 × 25 mm) on it.
    pub(crate) fn scenario(pictures: &str) -> String {
        format!(
            r#"
[simulation]
name = "pictures_test"
seed = 3
timestep = "1e-6 s"

[[material]]
name = "soil"
density = "2650 kg/m3"

[[material]]
name = "stalk"
density = "450 kg/m3"

[[material]]
name = "steel"

[[contact]]
materials = ["soil", "soil"]
model = "linearpbond"
kn = "3000 N/m"
ks = "3000 N/m"
fric = 0.36
pb_kn = "4.95e7 Pa/m"
pb_ks = "4.95e7 Pa/m"
pb_rmul = 0.5
pb_ten = "3.82e4 Pa"
pb_coh = "1.39e4 Pa"

[[contact]]
materials = ["stalk", "stalk"]
model = "linearpbond"
kn = "5e4 N/m"
ks = "5e4 N/m"
fric = 0.5
pb_kn = "2e9 Pa/m"
pb_ks = "2e9 Pa/m"
pb_rmul = 0.5
pb_ten = "8e6 Pa"
pb_coh = "8e6 Pa"

[[contact]]
materials = ["stalk", "soil"]
model = "linear"
kn = "5e4 N/m"
ks = "5e4 N/m"
fric = 0.5

[[contact]]
materials = ["soil", "steel"]
model = "linear"
kn = "1e6 N/m"
ks = "1e6 N/m"
fric = 0.5

[[contact]]
materials = ["stalk", "steel"]
model = "linear"
kn = "1e6 N/m"
ks = "1e6 N/m"
fric = 0.5

[[wall]]
name = "bin"
material = "steel"
type = "box"
min = ["0 m", "0 m", "0 m"]
max = ["0.3 m", "0.2 m", "0.3 m"]
open_top = true

[[tool]]
name = "blade"
material = "steel"
type = "notched_blade"
position = ["0.1 m", "0.1 m", "0.2 m"]
speed = "0.42 m/s"
stage = "lay"

[[spheres]]
material = "soil"
radius = "5 mm"
arrangement = "lattice"
min = ["0 m", "0 m", "0 m"]
max = ["0.3 m", "0.2 m", "0.04 m"]

[[stalk]]
name = "corn"
material = "stalk"
diameter = "22.8 mm"
length = "25 mm"
sphere_diameter = "2 mm"
spheres = 1264
start = ["0.1 m", "0.1 m"]
stage = "lay"

[[stage]]
name = "bond"
install_bonds = {{ gap = "0.5 mm" }}
steps = 1

[[stage]]
name = "lay"
steps = 1

{pictures}
"#
        )
    }

    pub(crate) fn world(text: &str) -> (Scenario, World) {
        let sc = parse(text, "pictures.toml").unwrap();
        let mut w = build_world(&sc).unwrap();
        run_stage(&mut w, &sc, 0, &mut |_, _| {}).unwrap();
        run_stage(&mut w, &sc, 1, &mut |_, _| {}).unwrap();
        (sc, w)
    }

    fn sample(p: &mut Pictures, w: &World) {
        let at = At { world: w, stage: 1, stage_name: "lay", ratio: None, steps: 1 };
        p.sample(&at).unwrap();
    }

    pub(crate) fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tilth-pictures-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn pictures_are_drawn_at_the_sample_where_the_stalk_falls_apart() {
        let (sc, mut w) = world(&scenario(""));
        let dir = scratch("cut");
        let setup = Setup { sc: &sc, dir: &dir, world: &w, resumed: None };
        let mut p = Pictures::new(&setup).unwrap().expect("on by default with stalks");
        assert_eq!(p.def.views, [PictureView::Top, PictureView::Side]);
        // nothing broken: nothing drawn
        w.time += sc.output.force_interval;
        sample(&mut p, &w);
        assert!(p.drawn.is_empty());
        // break every stalk bond crossing the plane through the stalk's centre across its
        // axis (y, the default lateral axis): two halves of ≈ 632 spheres, each > 20 %
        let stalk = stalk_of_slots(&w, &sc);
        let n_stalk = stalk.iter().filter(|&&s| s == 0).count();
        assert_eq!(n_stalk, 1264);
        let slots: Vec<usize> = (0..w.spheres.len()).filter(|&k| stalk[k] == 0).collect();
        let yc = slots.iter().map(|&k| w.spheres.position[k].y).sum::<f64>() / n_stalk as f64;
        let mut broken = 0;
        for k in 0..w.bonds.len() {
            let (a, b) = (w.bonds.end1[k] as usize, w.bonds.end2[k] as usize);
            let (ya, yb) = (w.spheres.position[a].y, w.spheres.position[b].y);
            if stalk[a] == 0 && (ya - yc) * (yb - yc) <= 0.0 {
                w.bonds.status[k] = BondStatus::BrokenTension;
                broken += 1;
            }
        }
        assert!(broken > 50, "{broken} bonds across the stalk");
        // between force samples the cut is not looked for; at the next sample it is
        w.time += 0.5 * sc.output.force_interval;
        sample(&mut p, &w);
        assert!(p.drawn.is_empty());
        w.time += 0.5 * sc.output.force_interval;
        sample(&mut p, &w);
        assert_eq!(p.drawn.len(), 1);
        let d = &p.drawn[0];
        assert_eq!((d.time_s, d.event.as_str()), (w.time, "stalk 0 fully cut"));
        assert_eq!(d.files.len(), 4, "{:?} {:?}", d.files, p.warnings);
        for f in &d.files {
            assert!(dir.join(f).is_file(), "{f}");
        }
        // drawn once: the next sample does not draw it again
        w.time += sc.output.force_interval;
        sample(&mut p, &w);
        assert_eq!(p.drawn.len(), 1);
        if std::env::var_os("TILTH_KEEP").is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }

    #[test]
    fn the_maps_hold_the_particles_they_name() {
        let (sc, w) = world(&scenario(""));
        let dir = scratch("maps");
        let setup = Setup { sc: &sc, dir: &dir, world: &w, resumed: None };
        let p = Pictures::new(&setup).unwrap().unwrap();
        let stalk = stalk_of_slots(&w, &sc);
        let tris = tool_triangles(&w, &sc);
        assert!(!tris.is_empty());
        let centre = section_centre(&w, &tris);
        // the blade is centred at (0.1, 0.1) m
        assert!((centre[0] - 0.1).abs() < 1e-6 && (centre[1] - 0.1).abs() < 1e-6, "{centre:?}");
        let top =
            p.picture(&w, PictureMap::StalkSpeed, PictureView::Top, &stalk, &tris, centre, "x").unwrap();
        let r = top.render().unwrap();
        // the top stalk-speed view: every stalk sphere and no soil
        assert_eq!(r.spheres_drawn, 1264);
        let soil =
            p.picture(&w, PictureMap::SoilForce, PictureView::Top, &stalk, &tris, centre, "x").unwrap();
        let n_soil = w.spheres.len() - 1264;
        // soil plus the stalk in its own colour; the 5 % highest sums in red (ties may add)
        assert_eq!(soil.spheres.len(), w.spheres.len());
        let red = soil.spheres.iter().filter(|s| s.colour == HIGHLIGHT_RED).count();
        let force = w.contact_force_magnitudes();
        if force.iter().any(|&f| f > 0.0) {
            assert!(red >= (0.05 * n_soil as f64).ceil() as usize, "{red} red of {n_soil}");
        }
        // the side view is the section y = 0.1 ± 25 mm
        let side =
            p.picture(&w, PictureMap::SoilForce, PictureView::Side, &stalk, &tris, centre, "x").unwrap();
        let r = side.render().unwrap();
        let inside = (0..w.spheres.len())
            .filter(|&k| stalk[k] < 0 && (w.spheres.position[k].y - 0.1).abs() <= 0.025)
            .count();
        assert_eq!(
            r.spheres_drawn,
            inside
                + (0..w.spheres.len())
                    .filter(|&k| stalk[k] >= 0 && (w.spheres.position[k].y - 0.1).abs() <= 0.025)
                    .count()
        );
        assert!(inside > 0 && inside < n_soil);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn pictures_at_given_times() {
        let text = scenario(
            "[output.pictures]\nat_cuts = false\ntimes = [\"1.5 ms\", \"3 ms\"]\nmaps = [\"soil_force\"]\nviews = [\"front\"]\nwidth = 300",
        );
        let (sc, mut w) = world(&text);
        let dir = scratch("times");
        let setup = Setup { sc: &sc, dir: &dir, world: &w, resumed: None };
        let mut p = Pictures::new(&setup).unwrap().unwrap();
        assert!(p.cuts.is_none());
        w.time = 1.4e-3;
        sample(&mut p, &w);
        assert!(p.drawn.is_empty());
        w.time = 3.2e-3;
        sample(&mut p, &w);
        // both times are due at this report: each drawn once, named by its time
        let files: Vec<&str> = p.drawn.iter().flat_map(|d| d.files.iter().map(|f| f.as_str())).collect();
        assert_eq!(files, ["images/soil_force_front_t0.0015s.png", "images/soil_force_front_t0.0030s.png"]);
        sample(&mut p, &w);
        assert_eq!(p.drawn.len(), 2);
        // and the final state (at_end is on by default with stalks)
        let done = p.finish(&w).unwrap();
        assert_eq!(p.drawn.len(), 3);
        assert_eq!(p.drawn[2].files, ["images/soil_force_front_end_t0.0032s.png"]);
        assert!(done.lines[0].starts_with("pictures: 3 PNG at 3 instants"), "{:?}", done.lines);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
