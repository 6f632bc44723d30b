//! `[[wall]]`: boxes, planes and rectangles, with the names of their engine planes.

use super::material_id;
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;
use std::ops::Range;

impl Ctx<'_> {
    pub(super) fn walls(&self, raw: &[RawWall], names: &[&str]) -> R<Vec<WallDef>> {
        let mut out: Vec<WallDef> = Vec::new();
        for (i, w) in raw.iter().enumerate() {
            let key = |k: &str| format!("wall[{i}].{k}");
            let name = w.name.get_ref().trim().to_string();
            if name.is_empty() {
                return Err(self.at(w.name.span(), key("name"), "a wall needs a name"));
            }
            if let Some(prev) = out.iter().find(|p| p.name == name) {
                return Err(self.at(
                    w.name.span(),
                    key("name"),
                    format!("wall '{name}' is already defined at line {}; names must be unique", prev.line),
                ));
            }
            if !names.contains(&w.material.get_ref().as_str()) {
                return Err(self.unknown_material(&w.material, key("material"), names));
            }
            let kind = *w.kind.get_ref();
            let (type_name, wanted): (&str, &[&str]) = match kind {
                RawWallType::Box => ("box", &["min", "max", "open_top"]),
                RawWallType::Plane => ("plane", &["point", "normal"]),
                RawWallType::Rect => ("rect", &["center", "u", "v", "size"]),
                RawWallType::Cylinder => ("cylinder", &["center", "radius", "height", "segments"]),
            };
            let given: Vec<(&str, Option<Range<usize>>)> = vec![
                ("min", w.min.as_ref().map(|s| s.span())),
                ("max", w.max.as_ref().map(|s| s.span())),
                ("open_top", w.open_top.as_ref().map(|s| s.span())),
                ("point", w.point.as_ref().map(|s| s.span())),
                ("normal", w.normal.as_ref().map(|s| s.span())),
                ("center", w.center.as_ref().map(|s| s.span())),
                ("u", w.u.as_ref().map(|s| s.span())),
                ("v", w.v.as_ref().map(|s| s.span())),
                ("size", w.size.as_ref().map(|s| s.span())),
                ("radius", w.radius.as_ref().map(|s| s.span())),
                ("height", w.height.as_ref().map(|s| s.span())),
                ("segments", w.segments.as_ref().map(|s| s.span())),
            ];
            for (k, span) in &given {
                if let Some(span) = span {
                    if !wanted.contains(k) {
                        return Err(self.at(
                            span.clone(),
                            key(k),
                            format!(
                                "'{k}' does not apply to a wall of type \"{type_name}\", which takes: {}",
                                wanted.join(", ")
                            ),
                        ));
                    }
                }
            }
            let need = |k: &str| {
                self.near(
                    w.kind.span(),
                    format!("wall[{i}]"),
                    format!("a wall of type \"{type_name}\" needs '{k}' (it takes: {})", wanted.join(", ")),
                )
            };
            let shape = match kind {
                RawWallType::Box => {
                    let min = w.min.as_ref().ok_or_else(|| need("min"))?;
                    let max = w.max.as_ref().ok_or_else(|| need("max"))?;
                    let (lo, hi) = (min.get_ref().si, max.get_ref().si);
                    if let Some(axis) = (0..3).find(|&a| !(hi[a] > lo[a])) {
                        return Err(self.at(
                            max.span(),
                            key("max"),
                            format!(
                                "max must exceed min in every component ({} is not)",
                                ["x", "y", "z"][axis]
                            ),
                        ));
                    }
                    WallShapeDef::Box {
                        min: lo,
                        max: hi,
                        open_top: w.open_top.as_ref().map(|b| *b.get_ref()).unwrap_or(false),
                    }
                }
                RawWallType::Plane => {
                    let point = w.point.as_ref().ok_or_else(|| need("point"))?;
                    let normal = w.normal.as_ref().ok_or_else(|| need("normal"))?;
                    WallShapeDef::Plane { point: point.get_ref().si, normal: normal.get_ref().0 }
                }
                RawWallType::Cylinder => {
                    let center = w.center.as_ref().ok_or_else(|| need("center"))?;
                    let radius = w.radius.as_ref().ok_or_else(|| need("radius"))?;
                    let height = w.height.as_ref().ok_or_else(|| need("height"))?;
                    let segments = w.segments.as_ref().map_or(64, |s| *s.get_ref());
                    if !(8..=4096).contains(&segments) {
                        return Err(self.at(
                            w.segments.as_ref().expect("given").span(),
                            key("segments"),
                            format!("a cylinder needs 8 to 4096 side facets, got {segments}"),
                        ));
                    }
                    WallShapeDef::Cylinder {
                        center: center.get_ref().si,
                        radius: radius.get_ref().si,
                        height: height.get_ref().si,
                        segments,
                    }
                }
                RawWallType::Rect => {
                    let center = w.center.as_ref().ok_or_else(|| need("center"))?;
                    let u = w.u.as_ref().ok_or_else(|| need("u"))?;
                    let v = w.v.as_ref().ok_or_else(|| need("v"))?;
                    let size = w.size.as_ref().ok_or_else(|| need("size"))?;
                    let (u0, v0) = (u.get_ref().0, v.get_ref().0);
                    let d = u0[0] * v0[0] + u0[1] * v0[1] + u0[2] * v0[2];
                    let vp = [v0[0] - d * u0[0], v0[1] - d * u0[1], v0[2] - d * u0[2]];
                    let len = (vp[0] * vp[0] + vp[1] * vp[1] + vp[2] * vp[2]).sqrt();
                    if !(len > 1e-6) {
                        return Err(self.at(
                            v.span(),
                            key("v"),
                            "u and v must not be parallel: they span the rectangle's plane",
                        ));
                    }
                    WallShapeDef::Rect {
                        center: center.get_ref().si,
                        u: u0,
                        v: [vp[0] / len, vp[1] / len, vp[2] / len],
                        size: size.get_ref().0,
                    }
                }
            };
            let def = WallDef {
                name,
                material_id: material_id(names, w.material.get_ref()),
                material: w.material.get_ref().clone(),
                shape,
                velocity: w.velocity.map(|v| v.si).unwrap_or([0.0; 3]),
                line: self.line(&w.name.span()),
            };
            // a box's planes are named `box.side`: those names must be free too
            for engine_name in def.engine_names() {
                if let Some(prev) =
                    out.iter().find(|p| p.name == engine_name || p.engine_names().contains(&engine_name))
                {
                    return Err(self.at(
                        w.name.span(),
                        key("name"),
                        format!(
                            "the wall name '{engine_name}' is already taken by wall '{}' (line {}); \
                             box walls are named box.xmin, box.xmax, …",
                            prev.name, prev.line
                        ),
                    ));
                }
            }
            out.push(def);
        }
        Ok(out)
    }
}

/// The bin for V_d when no `bulk_density` names one: the only `box` wall, else the only
/// `cylinder` wall, else the spheres.
pub(crate) fn default_bin_area(walls: &[WallDef]) -> BinAreaDef {
    let cylinders: Vec<&WallDef> =
        walls.iter().filter(|w| matches!(w.shape, WallShapeDef::Cylinder { .. })).collect();
    let boxes = walls.iter().filter(|w| matches!(w.shape, WallShapeDef::Box { .. })).count();
    if let ([w], 0) = (cylinders.as_slice(), boxes) {
        if let WallShapeDef::Cylinder { center, radius, .. } = &w.shape {
            return BinAreaDef::Cylinder { wall: w.name.clone(), center: *center, radius: *radius };
        }
    }
    let boxes: Vec<&WallDef> = walls.iter().filter(|w| matches!(w.shape, WallShapeDef::Box { .. })).collect();
    match boxes.as_slice() {
        [w] => match &w.shape {
            WallShapeDef::Box { min, max, .. } => {
                BinAreaDef::Box { wall: w.name.clone(), min: *min, max: *max }
            }
            _ => BinAreaDef::Spheres,
        },
        _ => BinAreaDef::Spheres,
    }
}
