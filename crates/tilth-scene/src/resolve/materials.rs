//! `[[material]]`: unique names, and the lookups every other table makes by material name.

use crate::error::SceneError;
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;
use std::ops::Range;
use tilth_engine::MaterialId;
use toml::Spanned;

/// The id of a material whose name has been checked: its place in `names` (the order of
/// `Scenario::materials`, which is the order `build_world` adds them to the world's table).
pub(crate) fn material_id(names: &[&str], name: &str) -> MaterialId {
    names.iter().position(|n| *n == name).expect("material name checked before") as MaterialId
}

impl Ctx<'_> {
    /// `inheritance`: `[simulation] property_inheritance` (at `inheritance_span`), which
    /// the surface keys `kn`, `ks`, `fric` need, and which needs at least one of them.
    pub(super) fn materials(
        &self,
        raw: &[RawMaterial],
        inheritance: bool,
        inheritance_span: Option<Range<usize>>,
    ) -> R<Vec<MaterialDef>> {
        let mut out: Vec<MaterialDef> = Vec::new();
        for (i, m) in raw.iter().enumerate() {
            let name = m.name.get_ref().trim().to_string();
            if name.is_empty() {
                return Err(self.at(m.name.span(), format!("material[{i}].name"), "a material needs a name"));
            }
            if let Some(prev) = out.iter().find(|p| p.name == name) {
                return Err(self.at(
                    m.name.span(),
                    format!("material[{i}].name"),
                    format!(
                        "material '{name}' is already defined at line {}; names must be unique",
                        prev.line
                    ),
                ));
            }
            let surface = [
                ("kn", m.kn.as_ref().map(|k| (k.span(), k.get_ref().si))),
                ("ks", m.ks.as_ref().map(|k| (k.span(), k.get_ref().si))),
                ("fric", m.fric.as_ref().map(|f| (f.span(), f.get_ref().value))),
            ];
            if let (false, Some((k, Some((span, _))))) =
                (inheritance, surface.iter().find(|(_, v)| v.is_some()))
            {
                return Err(self.at(
                    span.clone(),
                    format!("material[{i}].{k}"),
                    format!(
                        "{k} on a material is a PFC surface property, used only under property inheritance: \
                         set property_inheritance = true in [simulation], or give {k} in the pair's [[contact]]"
                    ),
                ));
            }
            let [kn, ks, fric] = surface.map(|(_, v)| v.map(|(_, x)| x));
            out.push(MaterialDef {
                name,
                density: m.density.map(|d| d.si),
                damp: m.damp.map(|d| d.value).unwrap_or(0.0),
                kn,
                ks,
                fric,
                line: self.line(&m.name.span()),
            });
        }
        if let (true, Some(span)) = (inheritance, inheritance_span) {
            if !out.iter().any(|m| m.kn.is_some() || m.ks.is_some() || m.fric.is_some()) {
                return Err(self.at(
                    span,
                    "simulation.property_inheritance",
                    "property inheritance needs surface properties: give kn, ks or fric to the \
                     [[material]] entries (or remove property_inheritance)",
                ));
            }
        }
        Ok(out)
    }

    pub(crate) fn unknown_material(&self, name: &Spanned<String>, key: String, names: &[&str]) -> SceneError {
        let defined = if names.is_empty() {
            "no [[material]] is defined".to_string()
        } else {
            format!("defined materials: {}", names.join(", "))
        };
        self.at(name.span(), key, format!("no material named '{}'; {defined}", name.get_ref()))
    }

    pub(super) fn material_with_density(
        &self,
        name: &Spanned<String>,
        key: String,
        names: &[&str],
        materials: &[MaterialDef],
    ) -> R<String> {
        let Some(m) = materials.iter().find(|m| &m.name == name.get_ref()) else {
            return Err(self.unknown_material(name, key, names));
        };
        if m.density.is_none() {
            return Err(self.at(
                name.span(),
                key,
                format!(
                    "material '{}' (line {}) has no density; spheres need one: add density = \"2650 kg/m3\" (or similar) to it",
                    m.name, m.line
                ),
            ));
        }
        Ok(m.name.clone())
    }
}
