//! `[[stage]]`: stage ends, bonding, wall motion, damping changes, depth layers and the
//! bulk-density target (Eq. 6.2).

use super::material_id;
use super::walls::default_bin_area;
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;
use std::collections::HashSet;

impl Ctx<'_> {
    pub(super) fn stages(
        &self,
        raw: &[RawStage],
        names: &[&str],
        materials: &[MaterialDef],
        walls: &[WallDef],
        tools: &[ToolDef],
        has_bond_model: bool,
    ) -> R<Vec<Stage>> {
        if raw.is_empty() {
            let last = self.text.lines().count().max(1);
            return Err(self.at_line(
                last,
                "stage",
                "the scenario has no [[stage]]; add at least one, such as [[stage]] name = \"settle\" duration = \"0.2 s\"",
            ));
        }
        let wall_names: Vec<String> =
            walls.iter().flat_map(|w| std::iter::once(w.name.clone()).chain(w.engine_names())).collect();
        let mut out: Vec<Stage> = Vec::new();
        let mut seen = HashSet::new();
        let mut last_trim: Option<f64> = None;
        for (i, st) in raw.iter().enumerate() {
            let key = |k: &str| format!("stage[{i}].{k}");
            let name = self.stage_name(i, st, &mut seen)?;
            // a line for the stage: its first located key
            let first_span = [
                st.name.as_ref().map(|s| s.span()),
                st.duration.as_ref().map(|s| s.span()),
                st.steps.as_ref().map(|s| s.span()),
                st.until_ratio_average.as_ref().map(|s| s.span()),
                st.install_bonds.as_ref().map(|s| s.span()),
                st.reset_linear_force.as_ref().map(|s| s.span()),
                st.fix_outside.as_ref().map(|s| s.span()),
            ]
            .into_iter()
            .flatten()
            .min_by_key(|s| s.start);
            let line = first_span.as_ref().map(|s| self.line(s)).unwrap_or(1);
            if let (Some(t), true) = (&st.travel, st.duration.is_some() || st.steps.is_some()) {
                return Err(self.at(t.span(), key("travel"), "give one of duration, steps or travel"));
            }
            let end = match (&st.duration, &st.steps) {
                (None, None) if st.travel.is_some() => StageEnd::Duration(f64::NAN),
                (Some(d), None) => StageEnd::Duration(d.get_ref().si),
                (None, Some(n)) => {
                    if *n.get_ref() == 0 {
                        return Err(self.at(n.span(), key("steps"), "steps must be at least 1"));
                    }
                    StageEnd::Steps(*n.get_ref())
                }
                (Some(_), Some(n)) => {
                    return Err(self.at(n.span(), key("steps"), "give either duration or steps, not both"))
                }
                (None, None) => {
                    return Err(self.at_line(
                        line,
                        format!("stage[{i}]"),
                        format!("stage '{name}' needs duration = \"0.2 s\" (or similar) or steps = <number>"),
                    ))
                }
            };
            let install_bonds = self.install_bonds(i, st, has_bond_model)?;
            let reset_linear_force = match &st.reset_linear_force {
                Some(r) if install_bonds.is_none() => {
                    return Err(self.at(
                        r.span(),
                        key("reset_linear_force"),
                        "reset_linear_force only applies together with install_bonds in the same stage",
                    ))
                }
                Some(r) => *r.get_ref(),
                None => false,
            };
            let fix_outside = match &st.fix_outside {
                None => None,
                Some(f) => {
                    let f = f.get_ref();
                    if !names.contains(&f.material.get_ref().as_str()) {
                        return Err(self.unknown_material(&f.material, key("fix_outside.material"), names));
                    }
                    Some(FixOutsideDef {
                        material: f.material.get_ref().clone(),
                        material_id: material_id(names, f.material.get_ref()),
                        radius: f.radius.get_ref().si,
                        center: f.center.as_ref().map_or([0.0, 0.0], |c| c.get_ref().si),
                    })
                }
            };
            let wall_velocity = self.wall_velocities(i, st, walls, tools, &wall_names)?;
            let mut damp = Vec::new();
            for (k, d) in st.damp.iter().flatten().enumerate() {
                if !names.contains(&d.material.get_ref().as_str()) {
                    return Err(self.unknown_material(
                        &d.material,
                        format!("stage[{i}].damp[{k}].material"),
                        names,
                    ));
                }
                damp.push(DampChange {
                    material_id: material_id(names, d.material.get_ref()),
                    material: d.material.get_ref().clone(),
                    damp: d.damp.get_ref().value,
                    line: self.line(&d.damp.span()),
                });
            }
            if let Some(h) = st.delete_above {
                last_trim = Some(h.si);
            }
            let layers = self.layers(i, st, names, materials)?;
            let bulk_density = self.bulk_density(i, st, names, materials, walls, last_trim)?;
            out.push(Stage {
                name,
                end,
                travel: st.travel.as_ref().map(|t| t.get_ref().si),
                until_ratio_average: st.until_ratio_average.as_ref().map(|u| u.get_ref().value),
                delete_above: st.delete_above.map(|q| q.si),
                layers,
                bulk_density,
                install_bonds,
                reset_linear_force,
                fix_outside,
                wall_velocity,
                damp,
                bin: st.bin.as_ref().is_some_and(|b| *b.get_ref()),
                line,
            });
        }
        // the bin stages come first: the saved bin is the world after the last of them
        if let Some(k) = out.iter().position(|s| !s.bin) {
            if let Some(late) = out[k..].iter().find(|s| s.bin) {
                return Err(self.at_line(
                    late.line,
                    "stage.bin",
                    format!(
                        "stage '{}' is marked bin = true after stage '{}', which is not: the stages that build \
                         the soil bin must come first",
                        late.name, out[k].name
                    ),
                ));
            }
        }
        Ok(out)
    }
    /// The stage's name (unique), or `stageN` when none is given.
    fn stage_name(&self, i: usize, st: &RawStage, seen: &mut HashSet<String>) -> R<String> {
        let key = |k: &str| format!("stage[{i}].{k}");
        Ok(match &st.name {
            Some(n) => {
                let name = n.get_ref().trim().to_string();
                if name.is_empty() {
                    return Err(self.at(n.span(), key("name"), "a stage name must not be empty"));
                }
                if !seen.insert(name.clone()) {
                    return Err(self.at(
                        n.span(),
                        key("name"),
                        format!("stage '{name}' is defined twice; names must be unique"),
                    ));
                }
                name
            }
            None => {
                // unnamed: `stageN`, kept clear of names given earlier
                let mut name = format!("stage{}", i + 1);
                while seen.contains(&name) {
                    name.push('_');
                }
                seen.insert(name.clone());
                name
            }
        })
    }

    /// `install_bonds = { gap … }`: the gap range bonds are installed over.
    fn install_bonds(&self, i: usize, st: &RawStage, has_bond_model: bool) -> R<Option<BondInstall>> {
        let key = |k: &str| format!("stage[{i}].{k}");
        Ok(match &st.install_bonds {
            None => None,
            Some(ib) => {
                let span = ib.span();
                let b = ib.get_ref();
                if !has_bond_model {
                    return Err(self.near(
                        span,
                        key("install_bonds"),
                        "no [[contact]] uses model = \"linearpbond\", so no pair can be bonded",
                    ));
                }
                Some(match (&b.gap, &b.gap_min, &b.gap_max) {
                (Some(g), None, None) => BondInstall { gap_min: None, gap_max: g.get_ref().si },
                (Some(_), Some(s), _) | (Some(_), _, Some(s)) => {
                    return Err(self.at(
                        s.span(),
                        key("install_bonds"),
                        "give either gap, or gap_min and gap_max, not both",
                    ))
                }
                (None, lo, Some(hi)) => {
                    let gap_min = lo.as_ref().map(|l| l.get_ref().si);
                    if let Some(l) = gap_min {
                        if l > hi.get_ref().si {
                            return Err(self.at(
                                hi.span(),
                                key("install_bonds.gap_max"),
                                "gap_max must not be below gap_min",
                            ));
                        }
                    }
                    BondInstall { gap_min, gap_max: hi.get_ref().si }
                }
                (None, Some(lo), None) => {
                    return Err(self.at(
                        lo.span(),
                        key("install_bonds.gap_min"),
                        "gap_max is missing: give gap, or gap_min and gap_max",
                    ))
                }
                (None, None, None) => {
                    return Err(self.near(
                        span,
                        key("install_bonds"),
                        "give the bonding gap: { gap = \"0.5 mm\" } or { gap_min = \"0 mm\", gap_max = \"0.5 mm\" }",
                    ))
                }
            })
            }
        })
    }

    /// `wall_velocity`: walls (or box planes) set moving, resolved to engine wall indices.
    fn wall_velocities(
        &self,
        i: usize,
        st: &RawStage,
        walls: &[WallDef],
        tools: &[ToolDef],
        wall_names: &[String],
    ) -> R<Vec<WallVelocity>> {
        let mut wall_velocity = Vec::new();
        for (k, wv) in st.wall_velocity.iter().flatten().enumerate() {
            let w = wv.wall.get_ref();
            if let Some(t) = tools.iter().find(|t| &t.name == w) {
                return Err(self.at(
                    wv.wall.span(),
                    format!("stage[{i}].wall_velocity[{k}].wall"),
                    format!(
                        "'{w}' is a [[tool]] (line {}); a tool moves with its own speed and rolling \
                     from the stage named by its 'stage' key, not by wall_velocity",
                        t.line
                    ),
                ));
            }
            if !wall_names.contains(w) {
                let defined = if walls.is_empty() {
                    "no [[wall]] is defined".to_string()
                } else {
                    format!(
                        "defined walls: {} (a box's planes are also reachable as name.xmin, name.zmin, …)",
                        walls.iter().map(|w| w.name.as_str()).collect::<Vec<_>>().join(", ")
                    )
                };
                return Err(self.at(
                    wv.wall.span(),
                    format!("stage[{i}].wall_velocity[{k}].wall"),
                    format!("no wall named '{w}'; {defined}"),
                ));
            }
            let wall_indices = engine_indices(walls, w);
            wall_velocity.push(WallVelocity { wall: w.clone(), wall_indices, velocity: wv.velocity.si });
        }
        Ok(wall_velocity)
    }

    pub(super) fn layers(
        &self,
        i: usize,
        st: &RawStage,
        names: &[&str],
        materials: &[MaterialDef],
    ) -> R<Vec<LayerDef>> {
        let Some(raw) = &st.layers else { return Ok(Vec::new()) };
        if raw.get_ref().is_empty() {
            return Err(self.near(
                raw.span(),
                format!("stage[{i}].layers"),
                "give at least one layer: [{ material = \"topsoil\", above = \"100 mm\" }, …]",
            ));
        }
        let mut out: Vec<LayerDef> = Vec::new();
        let by_depth = raw.get_ref()[0].depth.is_some();
        for (k, l) in raw.get_ref().iter().enumerate() {
            let key = |f: &str| format!("stage[{i}].layers[{k}].{f}");
            let material = self.material_with_density(&l.material, key("material"), names, materials)?;
            let id = material_id(names, &material);
            match (&l.above, &l.depth) {
                (Some(a), Some(_)) => {
                    return Err(self.at(a.span(), key("above"), "give either above (a height) or depth (a range below the surface), not both"))
                }
                (None, None) => {
                    return Err(self.near(
                        l.material.span(),
                        format!("stage[{i}].layers[{k}]"),
                        "a layer needs above = \"100 mm\" (a height) or depth = [\"0 mm\", \"50 mm\"] (below the surface)",
                    ))
                }
                (Some(a), None) if by_depth => {
                    return Err(self.at(a.span(), key("above"), "the first layer is given by depth: give every layer by depth (or every one by above)"))
                }
                (None, Some(d)) if !by_depth => {
                    return Err(self.at(d.span(), key("depth"), "the first layer is given by above: give every layer by above (or every one by depth)"))
                }
                (Some(a), None) => {
                    let above = a.get_ref().si;
                    if let Some(prev) = out.last() {
                        if !(above < prev.above) {
                            return Err(self.at(
                                a.span(),
                                key("above"),
                                format!(
                                    "layer heights must be strictly descending (highest first): {} m follows {} m",
                                    above, prev.above
                                ),
                            ));
                        }
                    }
                    out.push(LayerDef { material_id: id, material, above, depth: None });
                }
                (None, Some(d)) => {
                    let [from, to] = d.get_ref().si;
                    if !(to > from) {
                        return Err(self.at(d.span(), key("depth"), format!("a depth range runs downward: [from, to] with to > from, got [{from} m, {to} m]")));
                    }
                    let expected = out.last().and_then(|p| p.depth).map_or(0.0, |r| r[1]);
                    if (from - expected).abs() > 1e-9 {
                        let what = if k == 0 {
                            "the first layer must start at the surface (depth 0)".to_string()
                        } else if from > expected {
                            format!("a gap: this layer starts at {:.3} mm but the one above ends at {:.3} mm", 1e3 * from, 1e3 * expected)
                        } else {
                            format!("an overlap: this layer starts at {:.3} mm but the one above reaches down to {:.3} mm", 1e3 * from, 1e3 * expected)
                        };
                        return Err(self.at(d.span(), key("depth"), format!("layers must tile the depth without gaps or overlaps, top first: {what}")));
                    }
                    out.push(LayerDef { material_id: id, material, above: f64::NEG_INFINITY, depth: Some([from, to]) });
                }
            }
        }
        Ok(out)
    }

    pub(super) fn bulk_density(
        &self,
        i: usize,
        st: &RawStage,
        names: &[&str],
        materials: &[MaterialDef],
        walls: &[WallDef],
        last_trim: Option<f64>,
    ) -> R<Option<BulkDensityDef>> {
        let Some(raw) = &st.bulk_density else { return Ok(None) };
        let key = |k: &str| format!("stage[{i}].bulk_density.{k}");
        let b = raw.get_ref();
        let mats: Vec<String> = match (&b.material, &b.materials) {
            (Some(m), None) => vec![self.material_with_density(m, key("material"), names, materials)?],
            (None, Some(ms)) => {
                if ms.get_ref().is_empty() {
                    return Err(self.at(ms.span(), key("materials"), "give at least one material"));
                }
                let mut v: Vec<String> = Vec::new();
                for (k, m) in ms.get_ref().iter().enumerate() {
                    let name = self.material_with_density(m, format!("stage[{i}].bulk_density.materials[{k}]"), names, materials)?;
                    if v.contains(&name) {
                        return Err(self.at(m.span(), format!("stage[{i}].bulk_density.materials[{k}]"), format!("material '{name}' is listed twice")));
                    }
                    v.push(name);
                }
                v
            }
            (Some(_), Some(ms)) => {
                return Err(self.at(ms.span(), key("materials"), "give either material or materials, not both"))
            }
            (None, None) => {
                return Err(self.near(
                    raw.span(),
                    format!("stage[{i}].bulk_density"),
                    "name the soil: { material = \"soil\", target = \"1458 kg/m3\" } (or materials = [\"topsoil\", \"subsoil\"])",
                ))
            }
        };
        let area = match &b.wall {
            None => default_bin_area(walls),
            Some(w) => match walls.iter().find(|x| &x.name == w.get_ref()) {
                Some(WallDef { name, shape: WallShapeDef::Box { min, max, .. }, .. }) => {
                    BinAreaDef::Box { wall: name.clone(), min: *min, max: *max }
                }
                Some(WallDef { name, shape: WallShapeDef::Cylinder { center, radius, .. }, .. }) => {
                    BinAreaDef::Cylinder { wall: name.clone(), center: *center, radius: *radius }
                }
                Some(x) => {
                    return Err(self.at(
                        w.span(),
                        key("wall"),
                        format!(
                            "wall '{}' (line {}) is neither a box nor a cylinder; V_d needs a bin's plan \
                             area and floor",
                            x.name, x.line
                        ),
                    ))
                }
                None => {
                    let boxes: Vec<&str> = walls
                        .iter()
                        .filter(|x| matches!(x.shape, WallShapeDef::Box { .. }))
                        .map(|x| x.name.as_str())
                        .collect();
                    return Err(self.at(
                        w.span(),
                        key("wall"),
                        format!(
                            "no box wall named '{}'; box walls: {}",
                            w.get_ref(),
                            if boxes.is_empty() { "none".to_string() } else { boxes.join(", ") }
                        ),
                    ));
                }
            },
        };
        let height = match (last_trim, &area) {
            (Some(h), _) => Some(h),
            (None, BinAreaDef::Cylinder { .. }) => None,
            (None, _) => {
                return Err(self.near(
                    raw.span(),
                    format!("stage[{i}].bulk_density"),
                    "V_d needs the trim height: give delete_above in this stage or an earlier one (only a \
                 cylinder bin may go without: its V_d then reaches the measured bed surface)",
                ));
            }
        };
        if let (BinAreaDef::Box { wall, min, .. }, Some(height)) = (&area, height) {
            if !(height > min[2]) {
                return Err(self.near(
                    raw.span(),
                    format!("stage[{i}].bulk_density"),
                    format!(
                        "the trim height {height} m is not above the floor of box '{wall}' ({} m)",
                        min[2]
                    ),
                ));
            }
        }
        let material_ids = mats.iter().map(|m| material_id(names, m)).collect();
        Ok(Some(BulkDensityDef {
            materials: mats,
            material_ids,
            target: b.target.get_ref().si,
            area,
            height,
        }))
    }
}

/// The indices in `World::walls` of the engine walls `name` stands for: all planes of a box,
/// or the one wall (or box plane) of that name. `name` has been checked to exist.
fn engine_indices(walls: &[WallDef], name: &str) -> Vec<usize> {
    let mut first = 0;
    for w in walls {
        let planes = w.engine_names();
        if w.name == name {
            return (first..first + planes.len()).collect();
        }
        if let Some(k) = planes.iter().position(|p| p == name) {
            return vec![first + k];
        }
        first += planes.len();
    }
    Vec::new()
}
