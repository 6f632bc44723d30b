//! Crop residue in scenarios: `[[residue]]` layers of rigid pieces spread over an area,
//! and `[tracers]` placed relative to a disc's contact contour with the soil surface
//! (studies.md §2.4, §2.8). Both are laid out at the start of their stage, on top of the
//! soil as it is then, and fall onto it during the stage.

use crate::error::SceneError;
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::{RawResidue, RawSpheres, RawTopView, RawTracers};
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tilth_engine::body::capsules::capsule_mass_properties;
use tilth_engine::body::segment::closest_segments;
use tilth_engine::{CapsuleInit, MassModel, World};
use toml::Spanned;

/// Default disc travel at which tracers are placed (studies.md §2.8: forces steady by then).
pub const DEFAULT_TRACER_TRAVEL: f64 = 0.6;
/// Tries per piece before a layer is declared too dense to lay out without overlap.
const TRIES_PER_PIECE: usize = 20_000;
/// With `stack = true`: failed tries in a row after which a layer is full.
const STACK_AFTER_FAILS: usize = 2_000;
/// With `stack = true`: at most this many layers above the first.
const MAX_STACK_LEVELS: u32 = 20;
/// Clearance kept between laid-out pieces [m].
const CLEARANCE: f64 = 1e-4;

fn mass_model(name: &str) -> MassModel {
    if name == "capsule" {
        MassModel::Capsule
    } else {
        MassModel::Cylinder
    }
}

/// Reads "random", "travel", "lateral" or an angle like "30 deg" as a heading [rad].
fn heading(text: &str) -> Option<Option<f64>> {
    match text.trim() {
        "random" => Some(None),
        "travel" => Some(Some(0.0)),
        "lateral" => Some(Some(std::f64::consts::FRAC_PI_2)),
        t => crate::units::parse_quantity::<crate::units::Angle>(t).ok().map(Some),
    }
}

impl Ctx<'_> {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn residue(
        &self,
        raw: &[RawResidue],
        materials: &[MaterialDef],
        contacts: &[ContactDef],
        spheres: &[RawSpheres],
        walls: &[WallDef],
        tools: &[ToolDef],
        stages: &[Stage],
    ) -> R<Vec<ResidueDef>> {
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        let mut out: Vec<ResidueDef> = Vec::new();
        for (i, r) in raw.iter().enumerate() {
            let key = |k: &str| format!("residue[{i}].{k}");
            let name = r.name.get_ref().trim().to_string();
            if out.iter().any(|o| o.name == name) {
                return Err(self.at(
                    r.name.span(),
                    key("name"),
                    format!("a [[residue]] named '{name}' is already defined"),
                ));
            }
            let Some(mat) = materials.iter().find(|m| &m.name == r.material.get_ref()) else {
                return Err(self.unknown_material(&r.material, key("material"), &names));
            };
            let Some(density) = mat.density else {
                return Err(self.at(
                    r.material.span(),
                    key("material"),
                    format!("material '{}' has no density; residue pieces need one (e.g. density = \"178.3 kg/m3\")", mat.name),
                ));
            };
            // every body the pieces can touch needs a model with them
            let mut partners: Vec<String> = vec![mat.name.clone()];
            partners.extend(spheres.iter().map(|g| g.material.get_ref().clone()));
            partners.extend(walls.iter().map(|w| w.material.clone()));
            partners.extend(tools.iter().map(|t| t.material.clone()));
            partners.extend(out.iter().map(|o| o.material.clone()));
            self.residue_partners_have_models(i, r, &mat.name, &partners, contacts)?;
            let radius = 0.5 * r.diameter.get_ref().si;
            let length = r.length.get_ref().si;
            if length < 2.0 * radius {
                return Err(self.at(
                    r.length.span(),
                    key("length"),
                    format!("a piece must be at least as long as it is thick ({} m)", 2.0 * radius),
                ));
            }
            let model = match &r.mass_model {
                None => "cylinder".to_string(),
                Some(m) if matches!(m.get_ref().trim(), "cylinder" | "capsule") => m.get_ref().trim().to_string(),
                Some(m) => {
                    return Err(self.at(
                        m.span(),
                        key("mass_model"),
                        "expected \"cylinder\" (solid-cylinder mass and inertia, as the thesis's rigid cylinders) or \"capsule\"",
                    ))
                }
            };
            let (piece_mass, _, _) = capsule_mass_properties(mass_model(&model), density, radius, length);
            let (count, requested_mass) = self.residue_count(i, r, piece_mass)?;
            let (lo, hi) = (r.min.get_ref().si, r.max.get_ref().si);
            if !(hi[0] - lo[0] > length && hi[1] - lo[1] > length) {
                return Err(self.at(
                    r.max.span(),
                    key("max"),
                    format!("the area must be larger than one piece ({length} m) in x and y"),
                ));
            }
            let heading = match &r.orientation {
                None => None,
                Some(o) => heading(o.get_ref()).ok_or_else(|| {
                    self.at(o.span(), key("orientation"), "expected \"random\" (horizontal, random heading), \"travel\", \"lateral\" or a heading like \"30 deg\"")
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
                    "residue is laid on the finished bin: name a stage after the bin = true stages",
                ));
            }
            let (standing, embed, rows, tracer_line) = self.residue_rows(i, r, radius, length, walls)?;
            let (socket, spring) = match r.anchor.as_ref().map(|a| (a.get_ref().trim().to_string(), a.span())) {
                None => (true, false),
                Some((a, _)) if a == "socket" => (true, false),
                Some((a, _)) if a == "spring" => (true, true),
                Some((a, _)) if a == "none" => (false, false),
                Some((_, sp)) => {
                    return Err(self.at(
                        sp,
                        key("anchor"),
                        "expected \"socket\" (soil spheres overlapping the embedded base are removed; the soil around \
                         holds it), \"spring\" (a socket, and the base tied to the nearest soil spheres by `spring`) \
                         or \"none\"",
                    ))
                }
            };
            let spring = match (&r.spring, spring) {
                (Some(sp), true) => {
                    let raw = sp.get_ref();
                    let spheres = raw.spheres.as_ref().map_or(3, |n| *n.get_ref());
                    if !(1..=12).contains(&spheres) {
                        let span = raw.spheres.as_ref().map_or(sp.span(), |n| n.span());
                        return Err(self.at(
                            span,
                            key("spring.spheres"),
                            "expected 1 to 12 soil spheres per piece",
                        ));
                    }
                    Some(crate::scenario::AnchorSpringDef {
                        stiffness: raw.stiffness.get_ref().si,
                        strength: raw.strength.as_ref().map_or(f64::INFINITY, |f| f.get_ref().si),
                        spheres: spheres as usize,
                        damping: raw.damping.as_ref().map_or(0.0, |d| d.get_ref().value),
                    })
                }
                (None, true) => {
                    let sp = r.anchor.as_ref().expect("anchor given").span();
                    return Err(self.at(
                        sp,
                        key("anchor"),
                        "anchor = \"spring\" needs spring = { stiffness = \"200 N/m\", strength = \"2 N\", spheres = 3, damping = 0.2 } \
                         (stiffness and strength: totals per piece; strength and the rest optional)",
                    ));
                }
                (Some(sp), false) => {
                    return Err(self.at(
                        sp.span(),
                        key("spring"),
                        "spring applies with anchor = \"spring\" only",
                    ));
                }
                (None, false) => None,
            };
            if let (false, Some(a)) = (standing, &r.anchor) {
                return Err(self.at(
                    a.span(),
                    key("anchor"),
                    "anchor applies to standing pieces only (standing = true)",
                ));
            }
            out.push(ResidueDef {
                name,
                material_id: crate::resolve::material_id(&names, &mat.name),
                material: mat.name.clone(),
                radius,
                length,
                count,
                requested_mass,
                piece_mass,
                total_mass: piece_mass * count as f64,
                min: lo,
                max: hi,
                drop_gap: r.drop_gap.as_ref().map_or(0.5 * radius, |g| g.get_ref().si),
                heading,
                mass_model: model,
                stage: stage_name.to_string(),
                stage_index,
                line: self.line(&r.name.span()),
                standing,
                embed,
                socket,
                spring,
                stack: r.stack.as_ref().is_some_and(|s| *s.get_ref()),
                rows,
                tracer_line,
            });
        }
        Ok(out)
    }

    /// `standing`, `embed`, `rows` and `tracer_line` of layer `i`, checked against its area
    /// and the bin.
    fn residue_rows(
        &self,
        i: usize,
        r: &RawResidue,
        radius: f64,
        length: f64,
        walls: &[WallDef],
    ) -> R<(bool, f64, Option<RowsDef>, Option<TracerLineDef>)> {
        let key = |k: &str| format!("residue[{i}].{k}");
        let standing = r.standing.as_ref().is_some_and(|s| *s.get_ref());
        let embed = r.embed.as_ref().map_or(0.01, |e| e.get_ref().si);
        if let (false, Some(e)) = (standing, &r.embed) {
            return Err(self.at(
                e.span(),
                key("embed"),
                "embed applies to standing pieces only (standing = true)",
            ));
        }
        if standing && embed >= length {
            let sp = r.embed.as_ref().map_or(r.length.span(), |e| e.span());
            return Err(self.at(
                sp,
                key("embed"),
                format!("a standing piece {length} m long cannot be embedded {embed} m deep"),
            ));
        }
        let (lo, hi) = (r.min.get_ref().si, r.max.get_ref().si);
        if standing || r.rows.is_some() {
            if let BinAreaDef::Box { wall, min, max } = crate::resolve::default_bin_area(walls) {
                for (k, (a, b)) in [("min", (lo, [min[0], min[1]])), ("max", (hi, [max[0], max[1]]))] {
                    let outside =
                        if k == "min" { a[0] < b[0] || a[1] < b[1] } else { a[0] > b[0] || a[1] > b[1] };
                    if outside {
                        let sp = if k == "min" { r.min.span() } else { r.max.span() };
                        return Err(self.at(
                            sp,
                            key(k),
                            format!(
                                "the residue area [{}, {}] .. [{}, {}] m reaches outside bin '{wall}' ([{}, {}] .. [{}, {}] m)",
                                lo[0], lo[1], hi[0], hi[1], min[0], min[1], max[0], max[1]
                            ),
                        ));
                    }
                }
            }
        }
        let rows = match &r.rows {
            None => None,
            Some(rw) => {
                let raw = rw.get_ref();
                let lateral = match raw.along.get_ref().trim() {
                    "lateral" => true,
                    "travel" => false,
                    _ => {
                        return Err(self.at(
                            raw.along.span(),
                            key("rows.along"),
                            "expected \"lateral\" (rows across travel: lines of constant x) or \"travel\" (rows along \
                             travel: lines of constant y)",
                        ))
                    }
                };
                let count = *raw.count.get_ref();
                if count == 0 {
                    return Err(self.at(raw.count.span(), key("rows.count"), "must be at least 1"));
                }
                let def = RowsDef {
                    count,
                    spacing: raw.spacing.get_ref().si,
                    lateral,
                    width: raw.width.as_ref().map_or(0.0, |w| w.get_ref().si),
                };
                let axis = if lateral { 0 } else { 1 };
                let lines = def.lines(0.5 * (lo[axis] + hi[axis]));
                // the band of piece centres, which must lie inside the area (a lying piece
                // near the area's edge then takes a heading that keeps it inside)
                let reach = 0.5 * def.width + radius;
                let (first, last) = (lines[0] - reach, lines[lines.len() - 1] + reach);
                if first < lo[axis] || last > hi[axis] {
                    let c = if lateral { "x" } else { "y" };
                    return Err(self.at(
                        rw.span(),
                        key("rows"),
                        format!(
                            "{count} rows {} m apart reach {c} = {first:.4} .. {last:.4} m (pieces included) but the residue \
                             area spans {c} = {} .. {} m: use fewer rows, a smaller spacing or width, or a larger area",
                            def.spacing, lo[axis], hi[axis]
                        ),
                    ));
                }
                Some(def)
            }
        };
        let tracer_line = match &r.tracer_line {
            None => None,
            Some(t) => {
                let raw = t.get_ref();
                if !standing {
                    return Err(self.at(
                        t.span(),
                        key("tracer_line"),
                        "a tracer line is of standing pieces: add standing = true",
                    ));
                }
                let side = match raw.toward.as_ref().map(|s| s.get_ref().trim().to_string()).as_deref() {
                    None | Some("right") => -1.0,
                    Some("left") => 1.0,
                    Some(_) => {
                        let sp = raw.toward.as_ref().expect("given").span();
                        return Err(self.at(
                            sp,
                            key("tracer_line.toward"),
                            "expected \"right\" (−y) or \"left\" (+y)",
                        ));
                    }
                };
                let count = *raw.count.get_ref();
                if count == 0 || count > 1000 {
                    return Err(self.at(
                        raw.count.span(),
                        key("tracer_line.count"),
                        "must lie in 1 ..= 1000",
                    ));
                }
                let def = TracerLineDef {
                    start: raw.start.get_ref().si,
                    count,
                    spacing: raw.spacing.as_ref().map_or(0.095, |s| s.get_ref().si),
                    side,
                };
                for (k, p) in def.positions().iter().enumerate() {
                    if p[0] < lo[0] || p[0] > hi[0] || p[1] < lo[1] || p[1] > hi[1] {
                        return Err(self.at(
                            t.span(),
                            key("tracer_line"),
                            format!(
                                "tracer T{k} at ({:.4}, {:.4}) m lies outside the residue area",
                                p[0], p[1]
                            ),
                        ));
                    }
                }
                Some(def)
            }
        };
        Ok((standing, embed, rows, tracer_line))
    }

    /// Every material the pieces of residue `r` can touch needs a model with theirs.
    fn residue_partners_have_models(
        &self,
        i: usize,
        r: &RawResidue,
        mat: &str,
        partners: &[String],
        contacts: &[ContactDef],
    ) -> R<()> {
        for other in partners {
            if !crate::resolve::pair_has_model(contacts, mat, other) {
                return Err(self.at(
                    r.material.span(),
                    format!("residue[{i}].material"),
                    format!(
                        "residue of '{mat}' can touch '{other}' but no [[contact]] gives their model; add [[contact]] with \
                         materials = [\"{mat}\", \"{other}\"] (residue contacts use the linear model, e.g. kn, ks, fric)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The number of pieces (given, or from `mass` and the piece mass) and the mass asked for.
    fn residue_count(&self, i: usize, r: &RawResidue, piece_mass: f64) -> R<(u64, Option<f64>)> {
        let key = |k: &str| format!("residue[{i}].{k}");
        Ok(match (&r.count, &r.mass) {
            (Some(c), None) => {
                if *c.get_ref() == 0 {
                    return Err(self.at(c.span(), key("count"), "must be at least 1"));
                }
                (*c.get_ref(), None)
            }
            (None, Some(m)) => {
                let n = (m.get_ref().si / piece_mass).round();
                if n < 1.0 {
                    return Err(self.at(
                        m.span(),
                        key("mass"),
                        format!("less than one piece ({piece_mass:.4e} kg each)"),
                    ));
                }
                (n as u64, Some(m.get_ref().si))
            }
            (Some(c), Some(_)) => {
                return Err(self.at(
                    c.span(),
                    key("count"),
                    "give either count or mass (the count follows from it), not both",
                ))
            }
            (None, None) => {
                return Err(self.near(
                    r.name.span(),
                    format!("residue[{i}]"),
                    "give count = 85 (pieces) or mass = \"520 g\" (the count follows from the piece mass)",
                ))
            }
        })
    }

    pub(crate) fn tracers(
        &self,
        raw: Option<&Spanned<RawTracers>>,
        residue: &[ResidueDef],
        tools: &[ToolDef],
    ) -> R<Option<TracerDef>> {
        let Some(raw) = raw else { return Ok(None) };
        if let Some(r) = residue.iter().find(|r| r.tracer_line.is_some()) {
            return Err(self.near(
                raw.span(),
                "tracers",
                format!(
                    "[tracers] and the tracer_line of [[residue]] '{}' (line {}) would both be tracers: keep one",
                    r.name, r.line
                ),
            ));
        }
        let t = raw.get_ref();
        let rname = t.residue.get_ref().trim();
        let Some(residue_index) = residue.iter().position(|r| r.name == rname) else {
            let all: Vec<&str> = residue.iter().map(|r| r.name.as_str()).collect();
            return Err(self.at(
                t.residue.span(),
                "tracers.residue",
                format!(
                    "no [[residue]] named '{rname}'; defined: {}",
                    if all.is_empty() { "none".into() } else { all.join(", ") }
                ),
            ));
        };
        let tname = t.tool.get_ref().trim();
        let Some(tool_index) = tools.iter().position(|x| x.name == tname) else {
            return Err(self.at(t.tool.span(), "tracers.tool", format!("no [[tool]] named '{tname}'")));
        };
        let tool = &tools[tool_index];
        if tool.disc.is_none() || tool.axis.is_none() || tool.radius.is_none() {
            return Err(self.at(
                t.tool.span(),
                "tracers.tool",
                "tracers are placed on a disc's contact contour: name a concave_disc or notched_disc tool",
            ));
        }
        let distances: Vec<f64> = t.distances.get_ref().iter().map(|d| d.get_ref().si).collect();
        if distances.is_empty() {
            return Err(self.at(
                t.distances.span(),
                "tracers.distances",
                "give at least one distance, e.g. [\"0 mm\", \"60 mm\"]",
            ));
        }
        let side = match &t.side {
            None => "throw".to_string(),
            Some(s) if matches!(s.get_ref().trim(), "throw" | "left" | "right") => {
                s.get_ref().trim().to_string()
            }
            Some(s) => {
                return Err(self.at(
                    s.span(),
                    "tracers.side",
                    "expected \"throw\" (the disc's concave side), \"left\" (+y) or \"right\" (−y)",
                ))
            }
        };
        let heading = match &t.orientation {
            None => 0.0,
            Some(o) => match heading(o.get_ref()) {
                Some(Some(h)) => h,
                _ => {
                    return Err(self.at(
                        o.span(),
                        "tracers.orientation",
                        "expected \"travel\", \"lateral\" or a heading like \"30 deg\"",
                    ))
                }
            },
        };
        Ok(Some(TracerDef {
            residue: rname.to_string(),
            tool: tname.to_string(),
            residue_index,
            tool_index,
            distances,
            side,
            heading,
            at_travel: t.at_travel.as_ref().map_or(DEFAULT_TRACER_TRAVEL, |a| a.get_ref().si),
            line: self.line(&raw.span()),
        }))
    }

    pub(crate) fn topview(
        &self,
        raw: Option<&Spanned<RawTopView>>,
        residue: &[ResidueDef],
    ) -> R<Option<TopViewDef>> {
        let area = residue.first().map(|r| (r.min, r.max));
        let Some(raw) = raw else {
            return Ok(area.map(|(min, max)| TopViewDef { pixel: 1e-3, min, max }));
        };
        let t = raw.get_ref();
        let (min, max) = match (&t.min, &t.max, area) {
            (Some(a), Some(b), _) => (a.get_ref().si, b.get_ref().si),
            (None, None, Some(a)) => a,
            _ => {
                return Err(self.near(
                    raw.span(),
                    "output.topview",
                    "give both min and max of the viewed area (default: the first [[residue]] area)",
                ))
            }
        };
        let pixel = t.pixel.as_ref().map_or(1e-3, |p| p.get_ref().si);
        if !(max[0] > min[0] && max[1] > min[1]) {
            return Err(self.near(raw.span(), "output.topview", "max must lie beyond min in x and y"));
        }
        let pixels = ((max[0] - min[0]) / pixel).ceil() * ((max[1] - min[1]) / pixel).ceil();
        if pixels > 1e8 {
            return Err(self.near(
                raw.span(),
                "output.topview.pixel",
                format!("{pixels:.3e} pixels is too many (at most 1e8): use a larger pixel"),
            ));
        }
        Ok(Some(TopViewDef { pixel, min, max }))
    }
}

/// The front point A of a disc's contact contour with the soil surface: where the rim
/// circle (at the working pose, `travel` along x from the start) crosses the surface plane,
/// the crossing farther forward (studies.md §2.8). `None` if the rim does not reach the
/// surface.
pub fn contour_front(tool: &ToolDef, travel: f64) -> Option<DVec3> {
    let disc = tool.disc.as_ref()?;
    let n = tool.axis_vec()?.normalize();
    let r = tool.radius?;
    let lift = tool.ramp.map_or(0.0, |(_, drop)| drop);
    let c =
        DVec3::from_array(tool.center) - DVec3::Z * lift + DVec3::from_array(tool.travel_direction) * travel;
    let u = n.cross(DVec3::Z);
    if u.length_squared() < 1e-24 {
        return None; // rim plane horizontal
    }
    let u = u.normalize();
    let v = n.cross(u);
    let s = (disc.soil_surface - c.z) / (r * v.z);
    if !(s.abs() <= 1.0) {
        return None;
    }
    let phi = s.asin();
    let a = c + (u * phi.cos() + v * phi.sin()) * r;
    let b = c + (u * (std::f64::consts::PI - phi).cos() + v * (std::f64::consts::PI - phi).sin()) * r;
    Some(if a.x >= b.x { a } else { b })
}

/// Unit lateral direction tracers are offset along: the concave (throw) side of the disc,
/// or +y / −y.
pub fn tracer_side(tool: &ToolDef, side: &str) -> DVec3 {
    match side {
        "left" => DVec3::Y,
        "right" => -DVec3::Y,
        _ => {
            let ny = tool.axis.map_or(1.0, |a| a[1]);
            if ny < 0.0 {
                -DVec3::Y
            } else {
                DVec3::Y
            }
        }
    }
}

/// Plan positions (x, y) of the tracers: A + d · side.
pub fn tracer_positions(s: &Scenario) -> Option<Vec<DVec3>> {
    let t = s.tracers.as_ref()?;
    let tool = s.tools.get(t.tool_index)?;
    let a = contour_front(tool, t.at_travel)?;
    let side = tracer_side(tool, &t.side);
    Some(t.distances.iter().map(|d| a + side * *d).collect())
}

/// Highest sphere top inside the plan rectangle (the soil surface before residue is laid).
fn soil_top(world: &World, min: [f64; 2], max: [f64; 2]) -> f64 {
    let s = &world.spheres;
    (0..s.len())
        .filter(|&k| {
            let p = s.position[k];
            p.x >= min[0] && p.x <= max[0] && p.y >= min[1] && p.y <= max[1]
        })
        .map(|k| s.position[k].z + s.radius[k])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// A piece laid out in plan: centre and unit axis (horizontal), for overlap checks.
struct Laid {
    centre: DVec3,
    axis: DVec3,
    half: f64,
    radius: f64,
}

/// Whether a piece overlaps one laid before, in plan (`in_3d` false: the pieces of one
/// layer lie at one height, so only the horizontal distance of the axes counts) or in
/// space (stacked layers).
fn overlaps_in(laid: &[Laid], c: DVec3, axis: DVec3, half: f64, radius: f64, in_3d: bool) -> bool {
    laid.iter().any(|o| {
        let (_, _, x, y) = closest_segments(
            c - axis * half,
            c + axis * half,
            o.centre - o.axis * o.half,
            o.centre + o.axis * o.half,
        );
        let d = if in_3d { (y - x).length() } else { DVec3::new(y.x - x.x, y.y - x.y, 0.0).length() };
        d < radius + o.radius + CLEARANCE
    })
}

/// Lays out the residue of stage `index` (and its tracers): tracers first at their
/// contour positions, then each layer's pieces at random non-overlapping plan positions
/// and headings, all lying horizontally `drop_gap` above the soil top. Deterministic for
/// the scenario's seed. Returns the number of pieces added.
pub fn lay_out(world: &mut World, s: &Scenario, index: usize) -> Result<usize, SceneError> {
    let layers: Vec<&ResidueDef> = s.residue.iter().filter(|r| r.stage_index == index).collect();
    if layers.is_empty() {
        return Ok(0);
    }
    let engine =
        |e| SceneError::Engine { context: format!("{}: laying out residue", s.source_path), source: e };
    let mut laid: Vec<Laid> = Vec::new();
    let mut added = 0;
    if let Some(t) = &s.tracers {
        if let Some(r) = s.residue.get(t.residue_index).filter(|r| r.stage_index == index) {
            let mat = r.material_id;
            let positions = tracer_positions(s).ok_or_else(|| {
                s.error_at(
                    t.line,
                    "tracers",
                    format!("the rim of tool '{}' does not reach its soil surface, so there is no contact contour", t.tool),
                )
            })?;
            let half = 0.5 * r.length - r.radius;
            let axis = DVec3::new(t.heading.cos(), t.heading.sin(), 0.0);
            for (k, p) in positions.iter().enumerate() {
                let top = soil_top(world, [p.x - r.length, p.y - r.length], [p.x + r.length, p.y + r.length]);
                let top = if top.is_finite() { top } else { 0.0 };
                let centre = DVec3::new(p.x, p.y, top + r.radius + r.drop_gap);
                let mut init = CapsuleInit::at(centre, axis, r.radius, r.length, mat);
                init.mass_model = mass_model(&r.mass_model);
                init.tag = k as u32 + 1;
                world.add_capsule(init).map_err(engine)?;
                laid.push(Laid { centre, axis, half, radius: r.radius });
                added += 1;
            }
        }
    }
    for (li, r) in layers.iter().enumerate() {
        let mat = r.material_id;
        let top = soil_top(world, r.min, r.max);
        let z = if top.is_finite() { top } else { 0.0 } + r.radius + r.drop_gap;
        let seed = s.simulation.seed ^ (0x5eed_0000_0000_0000u64.wrapping_add(index as u64 * 64 + li as u64));
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let half = 0.5 * r.length - r.radius;
        // a standing piece: upright, its base `embed` below the soil top under it
        let standing_centre = |world: &World, x: f64, y: f64| {
            let w = 2.0 * r.radius + 0.02;
            let t = soil_top(world, [x - w, y - w], [x + w, y + w]);
            let t = if t.is_finite() { t } else { top.max(0.0) };
            DVec3::new(x, y, t - r.embed + 0.5 * r.length)
        };
        // embedded parts of standing pieces: (lowest point, soil-top point)
        let mut sockets: Vec<(DVec3, DVec3)> = Vec::new();
        // the capsules of the standing pieces, in laying order
        let mut standing: Vec<usize> = Vec::new();
        let base = |c: DVec3| (c - DVec3::Z * (0.5 * r.length), c - DVec3::Z * (0.5 * r.length - r.embed));
        if let Some(line) = &r.tracer_line {
            for (k, p) in line.positions().iter().enumerate() {
                let centre = standing_centre(world, p[0], p[1]);
                sockets.push(base(centre));
                let mut init = CapsuleInit::at(centre, DVec3::Z, r.radius, r.length, mat);
                init.mass_model = mass_model(&r.mass_model);
                init.tag = k as u32 + 1;
                standing.push(world.add_capsule(init).map_err(engine)?);
                laid.push(Laid { centre, axis: DVec3::Z, half, radius: r.radius });
                added += 1;
            }
        }
        let lines = r.rows.as_ref().map(|rows| {
            let axis = if rows.lateral { 0 } else { 1 };
            rows.lines(0.5 * (r.min[axis] + r.max[axis]))
        });
        // with `stack`, a layer that has no room left for a piece starts another one on top
        let (mut level, mut fails) = (0u32, 0usize);
        for n in 0..r.count {
            let mut placed = false;
            for _ in 0..TRIES_PER_PIECE {
                if r.stack && fails >= STACK_AFTER_FAILS && level < MAX_STACK_LEVELS {
                    level += 1;
                    fails = 0;
                }
                let th = r.heading.unwrap_or_else(|| rng.gen_range(0.0..std::f64::consts::PI));
                let axis = if r.standing { DVec3::Z } else { DVec3::new(th.cos(), th.sin(), 0.0) };
                let ex = half * axis.x.abs() + r.radius;
                let ey = half * axis.y.abs() + r.radius;
                if r.max[0] - r.min[0] <= 2.0 * ex || r.max[1] - r.min[1] <= 2.0 * ey {
                    continue;
                }
                let (x, y) = match (&r.rows, &lines) {
                    (Some(rows), Some(lines)) => {
                        // rows in turn, random along the row, within the row's band across it
                        let at = lines[(n % rows.count) as usize];
                        let off = if rows.width > 0.0 {
                            rng.gen_range(-0.5 * rows.width..0.5 * rows.width)
                        } else {
                            0.0
                        };
                        let (x, y) = if rows.lateral {
                            (at + off, rng.gen_range(r.min[1] + ey..r.max[1] - ey))
                        } else {
                            (rng.gen_range(r.min[0] + ex..r.max[0] - ex), at + off)
                        };
                        if x - ex < r.min[0] || x + ex > r.max[0] || y - ey < r.min[1] || y + ey > r.max[1] {
                            continue;
                        }
                        (x, y)
                    }
                    _ => (
                        rng.gen_range(r.min[0] + ex..r.max[0] - ex),
                        rng.gen_range(r.min[1] + ey..r.max[1] - ey),
                    ),
                };
                let lift = level as f64 * (2.0 * r.radius + CLEARANCE);
                let centre =
                    if r.standing { standing_centre(world, x, y) } else { DVec3::new(x, y, z + lift) };
                if overlaps_in(&laid, centre, axis, half, r.radius, r.stack) {
                    fails += 1;
                    continue;
                }
                let mut init = CapsuleInit::at(centre, axis, r.radius, r.length, mat);
                init.mass_model = mass_model(&r.mass_model);
                let c = world.add_capsule(init).map_err(engine)?;
                laid.push(Laid { centre, axis, half, radius: r.radius });
                if r.standing {
                    sockets.push(base(centre));
                    standing.push(c);
                }
                added += 1;
                placed = true;
                break;
            }
            if !placed {
                return Err(s.error_at(
                    r.line,
                    format!("residue '{}'", r.name),
                    format!(
                        "could lay out only {n} of {} pieces side by side without overlap over the area; \
                         lower the count or mass, or enlarge the area",
                        r.count
                    ),
                ));
            }
        }
        if r.standing && r.socket && !sockets.is_empty() {
            // the socket: soil spheres overlapping an embedded base go (bucketed by plan cell)
            // a cell no smaller than the reach, so the neighbouring cells hold every overlap
            let cell = world.spheres.radius.iter().copied().fold(0.0, f64::max) + r.radius + 1e-6;
            let mut buckets: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
            for (k, (p, _)) in sockets.iter().enumerate() {
                buckets
                    .entry(((p.x / cell).floor() as i64, (p.y / cell).floor() as i64))
                    .or_default()
                    .push(k);
            }
            let rc = r.radius;
            world.retain_spheres(|x, rs, _| {
                let (cx, cy) = ((x.x / cell).floor() as i64, (x.y / cell).floor() as i64);
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for &k in buckets.get(&(cx + dx, cy + dy)).map_or(&[][..], |v| v.as_slice()) {
                            let (p, q) = sockets[k];
                            let (_, on) = tilth_engine::body::segment::closest_on_segment(x, p, q);
                            if (x - on).length() < rs + rc {
                                return false;
                            }
                        }
                    }
                }
                true
            });
        }
        if let (true, Some(sp)) = (r.standing, &r.spring) {
            tie_to_soil(world, &standing, sp).map_err(engine)?;
        }
    }
    Ok(added)
}

/// `anchor = "spring"`: ties the base of each standing capsule (the lower end of its axis
/// segment) to its `spheres` nearest spheres by centre distance (ties to the lower slot),
/// each by a spring with an equal share of the stiffness and strength.
fn tie_to_soil(
    world: &mut World,
    capsules: &[usize],
    sp: &crate::scenario::AnchorSpringDef,
) -> Result<(), tilth_engine::EngineError> {
    let n = sp.spheres;
    let (k, strength) = (sp.stiffness / n as f64, sp.strength / n as f64);
    for &c in capsules {
        let caps = &world.capsules;
        let local = DVec3::new(0.0, 0.0, -caps.half_length[c]);
        let p = caps.position[c] + caps.orientation[c] * local;
        let mut near: Vec<(f64, usize)> =
            world.spheres.position.iter().enumerate().map(|(j, x)| ((*x - p).length_squared(), j)).collect();
        let n = n.min(near.len());
        if n == 0 {
            return Err(tilth_engine::EngineError::Invalid(
                "anchor = \"spring\": there are no soil spheres to tie to".into(),
            ));
        }
        near.select_nth_unstable_by(n - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut chosen: Vec<(f64, usize)> = near[..n].to_vec();
        chosen.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (_, j) in chosen {
            let (mc, ms) = (world.capsules.mass[c], world.spheres.mass[j]);
            let m_eff = mc * ms / (mc + ms);
            let damping = sp.damping * 2.0 * (k * m_eff).sqrt();
            world.add_anchor(tilth_engine::AnchorInit {
                capsule: c,
                sphere: j,
                local,
                stiffness: k,
                damping,
                strength,
            })?;
        }
    }
    Ok(())
}
