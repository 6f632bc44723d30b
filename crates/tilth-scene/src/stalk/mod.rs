//! Breakable stalks (studies.md §3.5): `[[stalk]]` rows of cylinders filled with bonded
//! equal spheres, laid on the soil (or on a plate) at the start of their stage.
//!
//! Each stalk is an entity: its spheres get consecutive stable ids when it is laid out, so
//! stalk k of a row owns the ids `first + k·n .. first + (k+1)·n` (n spheres per stalk),
//! where `first` is the lowest id of the row's material. [`stalk_id_ranges`] recovers the
//! ranges from any world (also a resumed one) without the engine knowing of stalks; hence
//! each `[[stalk]]` row has a material of its own.

pub mod fill;

use crate::error::SceneError;
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::{RawSpheres, RawStalk};
use glam::{DQuat, DVec3};
use serde::Serialize;
use std::ops::Range;
use tilth_engine::body::segment::closest_segment_triangle;
use tilth_engine::{MaterialId, SphereInit, World};

/// Default distance between neighbouring stalks of a row (§3.5: 50 mm).
pub const DEFAULT_SPACING: f64 = 0.05;
/// Default largest bonded gap, as a share of the sphere diameter: the fill leaves touching
/// neighbours 0.2 % apart; 5 % bonds ≈ 5.8 neighbours per sphere (measured on the 25 mm
/// calibration stalk), 10 % ≈ 6.7.
pub const DEFAULT_BOND_GAP: f64 = 0.05;
/// Default share of the particles each of two pieces must hold for "fully cut" (§3.8).
pub const DEFAULT_CUT_SHARE: f64 = 0.2;
/// Default share of one cross-section's bonds broken for "partially cut".
pub const DEFAULT_PARTIAL_SHARE: f64 = 0.5;
/// The thesis's speed indicator of a cut (§3.8).
pub const DEFAULT_CUT_SPEED: f64 = 2.0;

/// A resolved `[[stalk]]` row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StalkDef {
    pub name: String,
    pub material: String,
    #[serde(skip)]
    pub material_id: MaterialId,
    /// Cylinder radius and length [m].
    pub radius: f64,
    pub length: f64,
    pub sphere_radius: f64,
    /// Spheres per stalk.
    pub spheres: usize,
    /// Stalks in the row, laid at `start + k·spacing·x̂`.
    pub count: usize,
    pub spacing: f64,
    pub start: [f64; 2],
    /// Horizontal heading of the stalk axes from +x [rad] (π/2: lateral).
    pub heading: f64,
    /// Surface the stalks rest on [m]; `None`: the top of the spheres below them.
    pub rest_on: Option<f64>,
    pub drop_gap: f64,
    /// Largest contact gap bonded [m].
    pub bond_gap: f64,
    /// Bound on the largest initial overlap (share of the sphere diameter).
    pub max_overlap: f64,
    pub cut_share: f64,
    pub partial_share: f64,
    pub cut_speed: f64,
    /// The original soil surface z_s for sinkage [m]: the trim height in force at the
    /// stage, else `rest_on`.
    pub surface: Option<f64>,
    pub stage: String,
    pub stage_index: usize,
    #[serde(skip)]
    pub line: usize,
}

impl StalkDef {
    /// Unit axis of the stalks (horizontal).
    pub fn axis(&self) -> DVec3 {
        DVec3::new(self.heading.cos(), self.heading.sin(), 0.0)
    }

    /// Plan centre of stalk `k` of the row.
    pub fn centre(&self, k: usize) -> [f64; 2] {
        [self.start[0] + k as f64 * self.spacing, self.start[1]]
    }

    /// Plan half-extents (x, y) of one stalk.
    fn half_extent(&self) -> [f64; 2] {
        let a = self.axis();
        let h = 0.5 * self.length;
        [h * a.x.abs() + self.radius * a.y.abs(), h * a.y.abs() + self.radius * a.x.abs()]
    }
}

/// One stalk of a world: its row, index in the row, and its spheres' stable ids.
#[derive(Clone, Debug, PartialEq)]
pub struct StalkSpheres {
    pub row: usize,
    pub index: usize,
    pub ids: Range<u32>,
}

/// The id range of every laid-out stalk of `s` in `world` (rows not yet laid out are
/// absent): row r's stalks follow the lowest id of its material.
pub fn stalk_id_ranges(world: &World, s: &Scenario) -> Vec<StalkSpheres> {
    let sp = &world.spheres;
    let mut out = Vec::new();
    for (row, d) in s.stalks.iter().enumerate() {
        let first = (0..sp.len()).filter(|&k| sp.material[k] == d.material_id).map(|k| sp.id[k]).min();
        let Some(first) = first else { continue };
        for index in 0..d.count {
            let a = first + (index * d.spheres) as u32;
            out.push(StalkSpheres { row, index, ids: a..a + d.spheres as u32 });
        }
    }
    out
}

/// Reads "lateral", "travel" or an angle like "30 deg" as a heading [rad].
fn heading(text: &str) -> Option<f64> {
    match text.trim() {
        "lateral" => Some(std::f64::consts::FRAC_PI_2),
        "travel" => Some(0.0),
        t => crate::units::parse_quantity::<crate::units::Angle>(t).ok(),
    }
}

impl Ctx<'_> {
    /// Resolves the `[[stalk]]` rows: materials, sizes, the fill's feasibility (a count the
    /// cylinder cannot hold is refused here, so `tilth check` sees it), the row inside
    /// the bin, and the pairs a stalk sphere can meet.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn stalks(
        &self,
        raw: &[RawStalk],
        materials: &[MaterialDef],
        contacts: &[ContactDef],
        spheres: &[RawSpheres],
        partners: &[String],
        stages: &[Stage],
        bin: &BinAreaDef,
    ) -> R<Vec<StalkDef>> {
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        let mut out: Vec<StalkDef> = Vec::new();
        for (i, r) in raw.iter().enumerate() {
            let key = |k: &str| format!("stalk[{i}].{k}");
            let name = r.name.get_ref().trim().to_string();
            if out.iter().any(|o| o.name == name) {
                return Err(self.at(
                    r.name.span(),
                    key("name"),
                    format!("a [[stalk]] named '{name}' is already defined"),
                ));
            }
            let mat = r.material.get_ref().as_str();
            self.stalk_material(r, i, materials, contacts, spheres, partners, &out)?;
            let radius = 0.5 * r.diameter.get_ref().si;
            let length = r.length.get_ref().si;
            let sphere_radius = 0.5 * r.sphere_diameter.get_ref().si;
            let n = *r.spheres.get_ref() as usize;
            if !(sphere_radius <= radius && 2.0 * sphere_radius <= length) {
                return Err(self.at(
                    r.sphere_diameter.span(),
                    key("sphere_diameter"),
                    format!(
                        "a sphere of {} m does not fit in the stalk (diameter {} m, length {length} m)",
                        2.0 * sphere_radius,
                        2.0 * radius
                    ),
                ));
            }
            let phi = fill::solid_fraction(radius, length, sphere_radius, n);
            if n == 0 || phi > fill::MAX_SOLID_FRACTION {
                return Err(self.at(
                    r.spheres.span(),
                    key("spheres"),
                    format!(
                        "the cylinder cannot hold {n} spheres: solid fraction {phi:.3}, allowed 0 < fraction ≤ {} (at most {} spheres of this size)",
                        fill::MAX_SOLID_FRACTION,
                        (fill::MAX_SOLID_FRACTION / fill::solid_fraction(radius, length, sphere_radius, 1)).floor()
                    ),
                ));
            }
            let count = r.count.as_ref().map_or(1, |c| *c.get_ref()) as usize;
            if count == 0 {
                return Err(self.at(
                    r.count.as_ref().expect("given").span(),
                    key("count"),
                    "must be at least 1",
                ));
            }
            let heading = match &r.axis {
                None => std::f64::consts::FRAC_PI_2,
                Some(a) => heading(a.get_ref()).ok_or_else(|| {
                    self.at(a.span(), key("axis"), "expected \"lateral\" (along y, perpendicular to travel), \"travel\" (along x) or a heading from +x like \"30 deg\"")
                })?,
            };
            let stage_name = r.stage.get_ref().trim();
            let Some(stage_index) = stages.iter().position(|s| s.name == stage_name) else {
                let all: Vec<&str> = stages.iter().map(|s| s.name.as_str()).collect();
                return Err(self.at(
                    r.stage.span(),
                    key("stage"),
                    format!("no stage named '{stage_name}'; stages: {}", all.join(", ")),
                ));
            };
            if stages[stage_index].bin {
                return Err(self.at(
                    r.stage.span(),
                    key("stage"),
                    "stalks are laid on the finished bin: name a stage after the bin = true stages",
                ));
            }
            let trim = stages[..=stage_index].iter().rev().find_map(|s| s.delete_above);
            let rest_on = r.rest_on.as_ref().map(|z| z.get_ref().si);
            let share = |v: &Option<toml::Spanned<crate::units::Fraction>>, d: f64| {
                v.as_ref().map_or(d, |f| f.get_ref().value)
            };
            let def = StalkDef {
                name,
                material: mat.to_string(),
                material_id: crate::resolve::material_id(&names, mat),
                radius,
                length,
                sphere_radius,
                spheres: n,
                count,
                spacing: r.spacing.as_ref().map_or(DEFAULT_SPACING, |s| s.get_ref().si),
                start: r.start.get_ref().si,
                heading,
                rest_on,
                drop_gap: r.drop_gap.as_ref().map_or(0.5 * sphere_radius, |g| g.get_ref().si),
                bond_gap: r
                    .bond_gap
                    .as_ref()
                    .map_or(DEFAULT_BOND_GAP * 2.0 * sphere_radius, |g| g.get_ref().si),
                max_overlap: share(&r.max_overlap, fill::DEFAULT_MAX_OVERLAP),
                cut_share: share(&r.cut_share, DEFAULT_CUT_SHARE),
                partial_share: share(&r.partial_share, DEFAULT_PARTIAL_SHARE),
                cut_speed: r.cut_speed.as_ref().map_or(DEFAULT_CUT_SPEED, |v| v.get_ref().si),
                surface: trim.or(rest_on),
                stage: stage_name.to_string(),
                stage_index,
                line: self.line(&r.name.span()),
            };
            if def.cut_share <= 0.0 || def.cut_share > 0.5 {
                let span = r.cut_share.as_ref().expect("default is valid").span();
                return Err(self.at(
                    span,
                    key("cut_share"),
                    "expected 0 < share ≤ 0.5 (two pieces must each hold it)",
                ));
            }
            if def.partial_share <= 0.0 {
                let span = r.partial_share.as_ref().expect("default is valid").span();
                return Err(self.at(span, key("partial_share"), "expected 0 < share < 1"));
            }
            self.stalk_row_fits(r, i, &def, bin)?;
            out.push(def);
        }
        Ok(out)
    }

    /// The row's material: known, with a density, its own, bonded with itself, and with a
    /// model for every body its spheres can touch.
    #[allow(clippy::too_many_arguments)]
    fn stalk_material(
        &self,
        r: &RawStalk,
        i: usize,
        materials: &[MaterialDef],
        contacts: &[ContactDef],
        spheres: &[RawSpheres],
        partners: &[String],
        out: &[StalkDef],
    ) -> R<()> {
        let key = |k: &str| format!("stalk[{i}].{k}");
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        let mat = r.material.get_ref().as_str();
        let Some(m) = materials.iter().find(|m| m.name == mat) else {
            return Err(self.unknown_material(&r.material, key("material"), &names));
        };
        if m.density.is_none() {
            return Err(self.at(
                r.material.span(),
                key("material"),
                format!("material '{mat}' needs a density (Table 4.1: density = \"450 kg/m3\")"),
            ));
        }
        let shared =
            spheres.iter().any(|g| g.material.get_ref() == mat) || out.iter().any(|o| o.material == mat);
        if shared {
            return Err(self.at(
                r.material.span(),
                key("material"),
                format!("material '{mat}' is used by other spheres; each [[stalk]] row needs a material of its own (outputs find a stalk's spheres by it)"),
            ));
        }
        let own = contacts.iter().find(|c| c.materials[0] == mat && c.materials[1] == mat);
        if !own.is_some_and(|c| c.bond.is_some()) {
            return Err(self.at(
                r.material.span(),
                key("material"),
                format!("stalk spheres are bonded with their own pair's parallel bond: add [[contact]] with materials = [\"{mat}\", \"{mat}\"] and model = \"linearpbond\""),
            ));
        }
        for other in partners.iter().map(String::as_str).chain(out.iter().map(|o| o.material.as_str())) {
            if !crate::resolve::pair_has_model(contacts, mat, other) {
                return Err(self.at(
                    r.material.span(),
                    key("material"),
                    format!("stalk spheres of '{mat}' can touch '{other}' but no [[contact]] gives their model; add [[contact]] with materials = [\"{mat}\", \"{other}\"] (§3.6: linear, stalk–soil kn = ks = 5e4 N/m, stalk–wall 1e8 N/m, friction 0.5)"),
                ));
            }
        }
        Ok(())
    }

    /// The whole row must lie inside the bin's plan area (a box wall).
    fn stalk_row_fits(&self, r: &RawStalk, i: usize, d: &StalkDef, bin: &BinAreaDef) -> R<()> {
        let BinAreaDef::Box { wall, min, max } = bin else { return Ok(()) };
        let [hx, hy] = d.half_extent();
        for k in 0..d.count {
            let [x, y] = d.centre(k);
            let inside = x - hx >= min[0] && x + hx <= max[0] && y - hy >= min[1] && y + hy <= max[1];
            if !inside {
                return Err(self.at(
                    r.start.span(),
                    format!("stalk[{i}].start"),
                    format!(
                        "stalk {} of '{}' (plan centre [{x:.4}, {y:.4}] m, half-extent [{hx:.4}, {hy:.4}] m) does not fit inside \
                         wall '{wall}' (x {}–{} m, y {}–{} m); move start, or lower count or spacing",
                        k + 1,
                        d.name,
                        min[0],
                        max[0],
                        min[1],
                        max[1]
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Highest sphere top (spheres not of `skip`) over the plan rectangle.
fn support_top(world: &World, lo: [f64; 2], hi: [f64; 2], skip: &[MaterialId]) -> f64 {
    let s = &world.spheres;
    (0..s.len())
        .filter(|&k| !skip.contains(&s.material[k]))
        .filter(|&k| {
            let p = s.position[k];
            p.x >= lo[0] && p.x <= hi[0] && p.y >= lo[1] && p.y <= hi[1]
        })
        .map(|k| s.position[k].z + s.radius[k])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// What laying out a stage's stalks did (for the log).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StalkLayout {
    pub stalks: usize,
    pub spheres: usize,
    pub bonds: usize,
    /// Largest initial overlap over all stalks (share of the sphere diameter).
    pub max_overlap: f64,
}

/// Lays out the stalks of stage `index`: each one filled (seeded by the scenario's seed,
/// the row and the stalk), turned to its axis, resting `drop_gap` above the surface below
/// it, its spheres bonded among themselves only (gap ≤ `bond_gap`, linear force reset).
/// Refuses a tool that starts inside a stalk.
pub fn lay_out(world: &mut World, s: &Scenario, index: usize) -> Result<StalkLayout, SceneError> {
    let mut done = StalkLayout::default();
    let skip: Vec<MaterialId> = s.stalks.iter().map(|d| d.material_id).collect();
    for (row, d) in s.stalks.iter().enumerate().filter(|(_, d)| d.stage_index == index) {
        let engine = |e| SceneError::Engine {
            context: format!("{}: laying out stalk '{}'", s.source_path, d.name),
            source: e,
        };
        let turn = DQuat::from_rotation_arc(DVec3::Z, d.axis());
        let [hx, hy] = d.half_extent();
        for k in 0..d.count {
            let seed =
                s.simulation.seed ^ 0x57a1_0000_0000_0000u64.wrapping_add((row as u64) << 20 | k as u64);
            let f = fill::fill_cylinder(d.radius, d.length, d.sphere_radius, d.spheres, seed, d.max_overlap)
                .map_err(|e| {
                    s.error_at(
                        d.line,
                        format!("stalk '{}'", d.name),
                        format!("cannot fill stalk {}: {e}", k + 1),
                    )
                })?;
            let [x, y] = d.centre(k);
            let top = d.rest_on.unwrap_or_else(|| {
                let t = support_top(world, [x - hx, y - hy], [x + hx, y + hy], &skip);
                if t.is_finite() {
                    t
                } else {
                    0.0
                }
            });
            let centre = DVec3::new(x, y, top + d.drop_gap + d.radius);
            let placed: Vec<DVec3> = f.centres.iter().map(|c| centre + turn * *c).collect();
            refuse_tool_inside(world, s, d, &placed, k)?;
            let mut first = None;
            for c in &placed {
                let id =
                    world.add_sphere(SphereInit::at(*c, d.sphere_radius, d.material_id)).map_err(engine)?;
                first.get_or_insert(id);
            }
            let first = first.expect("a stalk has spheres");
            done.bonds += world
                .install_bonds_among(first..first + d.spheres as u32, d.bond_gap, true)
                .map_err(engine)?;
            done.stalks += 1;
            done.spheres += d.spheres;
            done.max_overlap = done.max_overlap.max(f.max_overlap);
        }
    }
    Ok(done)
}

/// A tool whose start pose cuts into stalk `k` (some sphere at `centres` within its radius
/// of the tool's surface) would break it at t = 0: refused. Tools whose bounding box is
/// clear of the stalk's are skipped without looking at their triangles.
fn refuse_tool_inside(
    world: &World,
    s: &Scenario,
    d: &StalkDef,
    centres: &[DVec3],
    k: usize,
) -> Result<(), SceneError> {
    let r = d.sphere_radius;
    let (slo, shi) =
        centres.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(a, b), c| {
            (a.min(*c - r), b.max(*c + r))
        });
    for t in &s.tools {
        let Some((verts, tris)) = world.wall_triangles(t.wall_index) else { continue };
        let (lo, hi) =
            verts.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        if slo.cmpgt(hi).any() || shi.cmplt(lo).any() {
            continue;
        }
        let hit = centres.iter().find(|c| match &world.walls[t.wall_index].shape {
            tilth_engine::WallShape::Mesh(m) => m.closest_point(**c).1 < r,
            _ => tris.iter().any(|tri| {
                let [a, b, cc] = tri.map(|v| verts[v as usize]);
                closest_segment_triangle(**c, **c + DVec3::splat(1e-12), a, b, cc).distance < r
            }),
        });
        if let Some(c) = hit {
            return Err(s.error_at(
                t.line,
                format!("tool '{}'", t.name),
                format!(
                    "the tool starts inside stalk {} of '{}' (a stalk sphere at [{:.4}, {:.4}, {:.4}] m touches it; the stalk spans z {:.4}–{:.4} m): start the tool clear of the stalk, e.g. raise its position",
                    k + 1, d.name, c.x, c.y, c.z, slo.z, shi.z
                ),
            ));
        }
    }
    Ok(())
}
