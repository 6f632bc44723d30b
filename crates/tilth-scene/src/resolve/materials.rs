//! `[[material]]`: unique names, and the lookups every other table makes by material name.

use crate::error::SceneError;
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;
use tilth_engine::MaterialId;
use toml::Spanned;

/// The id of a material whose name has been checked: its place in `names` (the order of
/// `Scenario::materials`, which is the order `build_world` adds them to the world's table).
pub(crate) fn material_id(names: &[&str], name: &str) -> MaterialId {
    names.iter().position(|n| *n == name).expect("material name checked before") as MaterialId
}

impl Ctx<'_> {
    pub(super) fn materials(&self, raw: &[RawMaterial]) -> R<Vec<MaterialDef>> {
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
            out.push(MaterialDef {
                name,
                density: m.density.map(|d| d.si),
                damp: m.damp.map(|d| d.value).unwrap_or(0.0),
                line: self.line(&m.name.span()),
            });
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
