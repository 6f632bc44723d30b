//! Raw scenario → resolved scenario: defaults, SI, and the checks that involve more than
//! one value (names that must exist, keys that go together, pairs that need a model).

use crate::error::{line_col, reword, Located, SceneError};
use crate::scenario::*;
use crate::schema::*;
use crate::units::{PositiveNum, PositivePressure, Quantity};
use std::collections::HashSet;
use std::ops::Range;
use toml::Spanned;

/// Parses and validates scenario text; `file` is used in messages.
pub fn parse(text: &str, file: &str) -> Result<Scenario, SceneError> {
    let de = toml::Deserializer::new(text);
    let raw: RawScenario = serde_path_to_error::deserialize(de).map_err(|e| from_toml(e, text, file))?;
    Ctx { file, text }.resolve(raw)
}

/// A short, single-line excerpt of the file at `span`, used as "the value".
fn snippet(text: &str, span: &Range<usize>) -> Option<String> {
    let s = text.get(span.clone())?.trim();
    if s.is_empty() || s.contains('\n') || s.chars().count() > 80 {
        return None;
    }
    Some(s.to_string())
}

fn from_toml(e: serde_path_to_error::Error<toml::de::Error>, text: &str, file: &str) -> SceneError {
    // `toml::Spanned` shows up in the path as a private field: drop it
    let path = e.path().to_string().replace(".$__serde_spanned_private_value", "");
    let mut key = if path == "." || path == "?" { String::new() } else { path };
    let inner = e.into_inner();
    let span = inner.span();
    let (line, column) = span.as_ref().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
    let mut message = reword(inner.message());
    let about_key = message.starts_with("unknown key") || message.starts_with("missing required key");
    if message.starts_with("unknown key") {
        // the path ends with the unknown key itself; name the table it is in
        if let Some(bad) = message.split('\'').nth(1) {
            if key == bad {
                key.clear();
            } else if let Some(table) = key.strip_suffix(&format!(".{bad}")) {
                key = table.to_string();
            }
        }
    }
    let value = match &span {
        Some(s) if !about_key && !key.is_empty() => snippet(text, s),
        _ => None,
    };
    if key.is_empty() && span.is_some() && !about_key {
        // a TOML syntax error: toml's own message is already about the text there
        message = format!("invalid TOML at column {column}: {message}");
    }
    if let Some(v) = &value {
        // the value is shown next to the key; drop the repeated `, got <value>`
        if let Some((head, got)) = message.rsplit_once(", got ") {
            if got == v {
                message = head.to_string();
            }
        }
    }
    SceneError::Scenario(Box::new(Located { file: file.to_string(), line, column, key, value, message }))
}

pub(crate) struct Ctx<'a> {
    pub(crate) file: &'a str,
    pub(crate) text: &'a str,
}

pub(crate) type R<T> = Result<T, SceneError>;

/// A pair of springs as given: (normal, shear) stiffness, or (modulus, ratio).
enum Springs {
    Fixed(f64, f64),
    Modulus(f64, f64),
}

impl Ctx<'_> {
    pub(crate) fn line(&self, span: &Range<usize>) -> usize {
        line_col(self.text, span.start).0
    }

    /// Error at `span`, showing the value written there.
    pub(crate) fn at(
        &self,
        span: Range<usize>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> SceneError {
        let value = snippet(self.text, &span);
        self.located(span, key.into(), value, message.into())
    }

    /// Error at the start of `span`, without a value (the whole table or key is meant).
    pub(crate) fn near(
        &self,
        span: Range<usize>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> SceneError {
        self.located(span, key.into(), None, message.into())
    }

    fn located(&self, span: Range<usize>, key: String, value: Option<String>, message: String) -> SceneError {
        let (line, column) = line_col(self.text, span.start);
        SceneError::Scenario(Box::new(Located {
            file: self.file.to_string(),
            line,
            column,
            key,
            value,
            message,
        }))
    }

    fn at_line(&self, line: usize, key: impl Into<String>, message: impl Into<String>) -> SceneError {
        SceneError::Scenario(Box::new(Located {
            file: self.file.to_string(),
            line,
            column: 1,
            key: key.into(),
            value: None,
            message: message.into(),
        }))
    }

    fn resolve(&self, raw: RawScenario) -> R<Scenario> {
        let simulation = self.simulation(raw.simulation)?;
        let materials = self.materials(&raw.material)?;
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        let contacts = self.contacts(&raw.contact, &names)?;
        let walls = self.walls(&raw.wall, &names)?;
        let spheres = self.spheres(&raw.spheres, &materials)?;
        self.pairs_have_models(&raw.spheres, &raw.wall, &contacts)?;
        let mut tools = self.tools(&raw.tool, &names, &walls, &spheres)?;
        self.tools_have_models(&raw.spheres, &raw.tool, &contacts)?;
        let has_bond_model = contacts.iter().any(|c| c.bond.is_some());
        let stages = self.stages(&raw.stage, &names, &materials, &walls, &tools, has_bond_model)?;
        let bin = stages
            .iter()
            .find_map(|st| st.bulk_density.as_ref().map(|b| b.area.clone()))
            .unwrap_or_else(|| default_bin_area(&walls));
        self.tool_stages(&raw.tool, &mut tools, &stages)?;
        let residue =
            self.residue(&raw.residue, &materials, &contacts, &raw.spheres, &walls, &tools, &stages)?;
        let tracers = self.tracers(raw.tracers.as_ref(), &residue, &tools)?;
        let topview = self.topview(raw.output.as_ref().and_then(|o| o.topview.as_ref()), &residue)?;
        let output = match raw.output {
            None => Output {
                topview,
                interval: None,
                force_interval: 1e-3,
                frame_interval: None,
                checkpoint_every: 600.0,
                steady_window: (0.25, 0.75),
            },
            Some(o) => Output {
                topview,
                interval: o.interval.map(|q| q.si),
                force_interval: o.force_interval.map_or(1e-3, |q| q.si),
                frame_interval: o.frame_interval.map(|q| q.si),
                checkpoint_every: o.checkpoint_every.map_or(600.0, |q| q.si),
                steady_window: o.steady_window.map_or((0.25, 0.75), |w| (w[0], w[1])),
            },
        };
        let (a, b) = output.steady_window;
        if !(0.0 <= a && a < b && b <= 1.0) {
            let line = self
                .text
                .lines()
                .position(|l| l.trim_start().starts_with("steady_window"))
                .map_or(1, |n| n + 1);
            return Err(self.at_line(
                line,
                "output.steady_window",
                format!("[{a}, {b}]: expected two fractions of the travel with 0 ≤ from < to ≤ 1, e.g. [0.25, 0.75]"),
            ));
        }
        if output.force_interval > 1.0 / 65.0 {
            let line = self
                .text
                .lines()
                .position(|l| l.trim_start().starts_with("force_interval"))
                .map_or(1, |n| n + 1);
            return Err(self.at_line(
                line,
                "output.force_interval",
                format!(
                    "{} s is too coarse: tool forces are sampled at 65 Hz or faster (at most 0.0153 s),                      like the lab dynamometer",
                    output.force_interval
                ),
            ));
        }
        let s = Scenario {
            source_path: self.file.to_string(),
            text: self.text.to_string(),
            simulation,
            materials,
            contacts,
            walls,
            tools,
            spheres,
            stages,
            residue,
            tracers,
            bin,
            output,
        };
        if s.output.interval.is_none() && !(s.planned_duration() > 0.0) {
            let line = s.stages.first().map(|st| st.line).unwrap_or(1);
            return Err(self.at_line(
                line,
                "output.interval",
                "the run's duration is not known (stages are given in steps with timestep = \"auto\"), \
                 so the default sampling interval (1/200 of the run) cannot be worked out; \
                 set [output] interval = \"1 ms\" (or similar), or give the stages a duration",
            ));
        }
        Ok(s)
    }

    fn simulation(&self, raw: Option<RawSimulation>) -> R<Simulation> {
        let stem = std::path::Path::new(self.file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".to_string());
        let Some(raw) = raw else {
            return Ok(Simulation {
                name: stem,
                seed: 1,
                timestep: TimestepDef::Auto { safety: 0.8 },
                gravity: 9.81,
                skin: None,
                max_speed: None,
                reorder_every: 25,
            });
        };
        let timestep = match raw.timestep.as_ref().map(|t| *t.get_ref()) {
            None | Some(RawTimestep::Auto) => TimestepDef::Auto {
                safety: raw.timestep_safety.as_ref().map(|s| s.get_ref().value).unwrap_or(0.8),
            },
            Some(RawTimestep::Fixed(dt)) => {
                if let Some(s) = &raw.timestep_safety {
                    return Err(self.at(
                        s.span(),
                        "simulation.timestep_safety",
                        "timestep_safety only applies to timestep = \"auto\"; remove it or set timestep = \"auto\"",
                    ));
                }
                TimestepDef::Fixed { dt }
            }
        };
        Ok(Simulation {
            name: raw.name.unwrap_or(stem),
            seed: raw.seed.unwrap_or(1),
            timestep,
            gravity: raw.gravity.map(|g| g.si).unwrap_or(9.81),
            skin: raw.skin.map(|q| q.si),
            max_speed: raw.max_speed.map(|q| q.si),
            reorder_every: raw.reorder_every.unwrap_or(25),
        })
    }

    fn materials(&self, raw: &[RawMaterial]) -> R<Vec<MaterialDef>> {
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

    fn contacts(&self, raw: &[RawContact], names: &[&str]) -> R<Vec<ContactDef>> {
        let mut out: Vec<ContactDef> = Vec::new();
        for (i, c) in raw.iter().enumerate() {
            let key = |k: &str| format!("contact[{i}].{k}");
            let mats = c.materials.get_ref();
            if mats.len() != 2 {
                return Err(self.at(
                    c.materials.span(),
                    key("materials"),
                    format!(
                        "expected the two materials of the pair, such as [\"soil\", \"steel\"], got {} name(s)",
                        mats.len()
                    ),
                ));
            }
            for (k, m) in mats.iter().enumerate() {
                if !names.contains(&m.get_ref().as_str()) {
                    return Err(self.unknown_material(m, format!("contact[{i}].materials[{k}]"), names));
                }
            }
            let pair = [mats[0].get_ref().clone(), mats[1].get_ref().clone()];
            if let Some(prev) = out.iter().find(|p| {
                (p.materials[0] == pair[0] && p.materials[1] == pair[1])
                    || (p.materials[0] == pair[1] && p.materials[1] == pair[0])
            }) {
                return Err(self.at(
                    c.materials.span(),
                    key("materials"),
                    format!(
                        "the pair '{}'–'{}' already has a [[contact]] at line {}; give each pair once",
                        pair[0], pair[1], prev.line
                    ),
                ));
            }
            let model_span = c.model.span();
            let keys = ["kn", "ks", "emod", "kratio"].map(|k| key(k));
            let stiffness = match self.spring_pair(&keys, &c.kn, &c.ks, &c.emod, &c.kratio)? {
                Some(Springs::Fixed(kn, ks)) => LinearStiffnessDef::Fixed { kn, ks },
                Some(Springs::Modulus(emod, kratio)) => LinearStiffnessDef::Deformability { emod, kratio },
                None => {
                    return Err(self.near(
                        c.materials.span(),
                        format!("contact[{i}]"),
                        "no stiffness given: set kn and ks (such as \"1e5 N/m\"), or emod (such as \"1e8 Pa\") with kratio",
                    ))
                }
            };
            let bond_keys: [(&str, Option<Range<usize>>); 9] = [
                ("pb_kn", c.pb_kn.as_ref().map(|s| s.span())),
                ("pb_ks", c.pb_ks.as_ref().map(|s| s.span())),
                ("pb_emod", c.pb_emod.as_ref().map(|s| s.span())),
                ("pb_kratio", c.pb_kratio.as_ref().map(|s| s.span())),
                ("pb_rmul", c.pb_rmul.as_ref().map(|s| s.span())),
                ("pb_mcf", c.pb_mcf.as_ref().map(|s| s.span())),
                ("pb_ten", c.pb_ten.as_ref().map(|s| s.span())),
                ("pb_coh", c.pb_coh.as_ref().map(|s| s.span())),
                ("pb_fa", c.pb_fa.as_ref().map(|s| s.span())),
            ];
            let model = *c.model.get_ref();
            let bond = match model {
                RawModel::Linear => {
                    if let Some((k, Some(span))) = bond_keys.iter().find(|(_, s)| s.is_some()) {
                        return Err(self.at(
                            span.clone(),
                            key(k),
                            format!(
                                "{k} is a parallel-bond key but this contact's model is \"linear\"; \
                                 set model = \"linearpbond\" or remove {k}"
                            ),
                        ));
                    }
                    None
                }
                RawModel::LinearPbond => Some(self.bond(c, i, model_span.clone())?),
            };
            out.push(ContactDef {
                materials: pair,
                model: match model {
                    RawModel::Linear => ModelKind::Linear,
                    RawModel::LinearPbond => ModelKind::Linearpbond,
                },
                stiffness,
                fric: c.fric.map(|f| f.value).unwrap_or(0.0),
                rgap: c.rgap.map(|r| r.si).unwrap_or(0.0),
                lin_mode: c.lin_mode.map(|m| m.0 as u8).unwrap_or(0),
                dp_nratio: c.dp_nratio.map(|f| f.value).unwrap_or(0.0),
                dp_sratio: c.dp_sratio.map(|f| f.value).unwrap_or(0.0),
                dp_mode: c.dp_mode.map(|m| m.0 as u8).unwrap_or(0),
                bond,
                line: self.line(&c.materials.span()),
            });
        }
        Ok(out)
    }

    /// PFC's two ways to give a pair of springs (linear or bond): normal and shear
    /// stiffness together, or a modulus with its stiffness ratio (default 1), never both.
    /// `keys` are the full key paths of (normal, shear, modulus, ratio). `None`: none given.
    fn spring_pair<D, B>(
        &self,
        keys: &[String; 4],
        kn: &Option<Spanned<Quantity<D, B>>>,
        ks: &Option<Spanned<Quantity<D, B>>>,
        modulus: &Option<Spanned<PositivePressure>>,
        ratio: &Option<Spanned<PositiveNum>>,
    ) -> R<Option<Springs>> {
        let name = |k: &String| k.rsplit('.').next().unwrap_or(k).to_string();
        let [n, sh, m, r] = keys.each_ref().map(name);
        Ok(Some(match (kn, ks, modulus) {
            (Some(_), _, Some(e)) | (_, Some(_), Some(e)) => {
                return Err(self.at(
                    e.span(),
                    keys[2].clone(),
                    format!("give either {n} and {sh}, or {m} (with {r}), not both"),
                ))
            }
            (Some(kn), Some(ks), None) => {
                if let Some(kr) = ratio {
                    return Err(self.at(
                        kr.span(),
                        keys[3].clone(),
                        format!(
                            "{r} only applies with {m} (deformability method); with {n} and {sh} remove it"
                        ),
                    ));
                }
                Springs::Fixed(kn.get_ref().si, ks.get_ref().si)
            }
            (Some(kn), None, None) => {
                return Err(self.at(
                    kn.span(),
                    keys[0].clone(),
                    format!("{sh} is missing: {n} and {sh} are given together"),
                ))
            }
            (None, Some(ks), None) => {
                return Err(self.at(
                    ks.span(),
                    keys[1].clone(),
                    format!("{n} is missing: {n} and {sh} are given together"),
                ))
            }
            (None, None, Some(e)) => {
                Springs::Modulus(e.get_ref().si, ratio.as_ref().map_or(1.0, |k| k.get_ref().value))
            }
            (None, None, None) => return Ok(None),
        }))
    }

    fn bond(&self, c: &RawContact, i: usize, model_span: Range<usize>) -> R<BondDef> {
        let key = |k: &str| format!("contact[{i}].{k}");
        let keys = ["pb_kn", "pb_ks", "pb_emod", "pb_kratio"].map(|k| key(k));
        let stiffness = match self.spring_pair(&keys, &c.pb_kn, &c.pb_ks, &c.pb_emod, &c.pb_kratio)? {
            Some(Springs::Fixed(pb_kn, pb_ks)) => BondStiffnessDef::Fixed { pb_kn, pb_ks },
            Some(Springs::Modulus(pb_emod, pb_kratio)) => {
                BondStiffnessDef::Deformability { pb_emod, pb_kratio }
            }
            None => return Err(self.at(
                model_span,
                key("model"),
                "model \"linearpbond\" needs bond stiffness: set pb_kn and pb_ks (such as \"4.95e7 Pa/m\"), \
                     or pb_emod (such as \"2.5e7 Pa\") with pb_kratio",
            )),
        };
        let (Some(ten), Some(coh)) = (&c.pb_ten, &c.pb_coh) else {
            let missing = match (&c.pb_ten, &c.pb_coh) {
                (None, None) => "pb_ten and pb_coh",
                (None, _) => "pb_ten",
                _ => "pb_coh",
            };
            return Err(self.at(
                model_span,
                key("model"),
                format!(
                    "model \"linearpbond\" needs the bond strengths: {missing} missing \
                     (tensile strength pb_ten and cohesion pb_coh, such as \"3.82e4 Pa\")"
                ),
            ));
        };
        let pb_fa = c.pb_fa.as_ref().map(|f| f.get_ref().si).unwrap_or(0.0);
        if pb_fa >= std::f64::consts::FRAC_PI_2 {
            let span = c.pb_fa.as_ref().map(|f| f.span()).unwrap_or(model_span);
            return Err(self.at(span, key("pb_fa"), "the bond friction angle must lie in [0 deg, 90 deg)"));
        }
        Ok(BondDef {
            stiffness,
            pb_rmul: c.pb_rmul.as_ref().map(|v| v.get_ref().value).unwrap_or(1.0),
            pb_mcf: c.pb_mcf.as_ref().map(|v| v.get_ref().value).unwrap_or(1.0),
            pb_ten: ten.get_ref().si,
            pb_coh: coh.get_ref().si,
            pb_fa,
        })
    }

    fn walls(&self, raw: &[RawWall], names: &[&str]) -> R<Vec<WallDef>> {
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

    fn spheres(&self, raw: &[RawSpheres], materials: &[MaterialDef]) -> R<Vec<SphereGen>> {
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        let mut out = Vec::new();
        for (i, g) in raw.iter().enumerate() {
            let key = |k: &str| format!("spheres[{i}].{k}");
            let Some(mat) = materials.iter().find(|m| &m.name == g.material.get_ref()) else {
                return Err(self.unknown_material(&g.material, key("material"), &names));
            };
            if mat.density.is_none() {
                return Err(self.at(
                    g.material.span(),
                    key("material"),
                    format!(
                        "material '{}' (line {}) has no density; spheres need one: add density = \"2650 kg/m3\" (or similar) to it",
                        mat.name, mat.line
                    ),
                ));
            }
            let radius = match (&g.radius, &g.radius_min, &g.radius_max) {
                (Some(r), None, None) => RadiusDef::Fixed { radius: r.get_ref().si },
                (Some(_), Some(s), _) | (Some(_), _, Some(s)) => {
                    return Err(self.at(
                        s.span(),
                        key(if g.radius_min.is_some() { "radius_min" } else { "radius_max" }),
                        "give either radius, or radius_min and radius_max, not both",
                    ))
                }
                (None, Some(lo), Some(hi)) => {
                    if lo.get_ref().si > hi.get_ref().si {
                        return Err(self.at(
                            hi.span(),
                            key("radius_max"),
                            "radius_max must not be below radius_min",
                        ));
                    }
                    RadiusDef::Uniform { min: lo.get_ref().si, max: hi.get_ref().si }
                }
                (None, Some(s), None) => {
                    return Err(self.at(
                        s.span(),
                        key("radius_min"),
                        "radius_max is missing: give both, or radius",
                    ))
                }
                (None, None, Some(s)) => {
                    return Err(self.at(
                        s.span(),
                        key("radius_max"),
                        "radius_min is missing: give both, or radius",
                    ))
                }
                (None, None, None) => {
                    return Err(self.near(
                        g.material.span(),
                        format!("spheres[{i}]"),
                        "no radius given: set radius = \"5 mm\" (or radius_min and radius_max)",
                    ))
                }
            };
            let r_max = radius.max();
            let (lo, hi) = (g.min.get_ref().si, g.max.get_ref().si);
            if let Some(axis) = (0..3).find(|&a| !(hi[a] - lo[a] >= 2.0 * r_max)) {
                return Err(self.at(
                    g.max.span(),
                    key("max"),
                    format!(
                        "the region is too small along {}: max − min must be at least one diameter ({} m) \
                         since centres stay one radius inside",
                        ["x", "y", "z"][axis],
                        2.0 * r_max
                    ),
                ));
            }
            if let Some(c) = &g.count {
                if *c.get_ref() == 0 {
                    return Err(self.at(c.span(), key("count"), "count must be at least 1"));
                }
            }
            let arrangement = match *g.arrangement.get_ref() {
                RawArrangement::Random => {
                    for (k, span) in [
                        ("spacing", g.spacing.as_ref().map(|s| s.span())),
                        ("jitter", g.jitter.as_ref().map(|s| s.span())),
                    ] {
                        if let Some(span) = span {
                            return Err(self.at(
                                span,
                                key(k),
                                format!("'{k}' only applies to arrangement = \"lattice\""),
                            ));
                        }
                    }
                    let Some(count) = &g.count else {
                        return Err(self.at(
                            g.arrangement.span(),
                            key("arrangement"),
                            "arrangement \"random\" needs count = <number of spheres>",
                        ));
                    };
                    ArrangementDef::Random { count: *count.get_ref() }
                }
                RawArrangement::Lattice => {
                    let spacing = match &g.spacing {
                        Some(s) => {
                            let s_si = s.get_ref().si;
                            if s_si < 2.0 * r_max {
                                return Err(self.at(
                                    s.span(),
                                    key("spacing"),
                                    format!(
                                        "spacing must be at least one diameter ({} m), or the spheres overlap",
                                        2.0 * r_max
                                    ),
                                ));
                            }
                            s_si
                        }
                        None => 2.0 * r_max * 1.02,
                    };
                    ArrangementDef::Lattice {
                        spacing,
                        jitter: g.jitter.as_ref().map(|j| j.get_ref().value).unwrap_or(0.0),
                        count: g.count.as_ref().map(|c| *c.get_ref()),
                    }
                }
            };
            out.push(SphereGen {
                material: mat.name.clone(),
                radius,
                arrangement,
                min: lo,
                max: hi,
                velocity: g.velocity.map(|v| v.si).unwrap_or([0.0; 3]),
                line: self.line(&g.material.span()),
            });
        }
        Ok(out)
    }

    /// Every pair of materials that can touch (sphere–sphere, sphere–wall) needs a model.
    fn pairs_have_models(&self, spheres: &[RawSpheres], walls: &[RawWall], contacts: &[ContactDef]) -> R<()> {
        let has = |a: &str, b: &str| {
            contacts.iter().any(|c| {
                (c.materials[0] == a && c.materials[1] == b) || (c.materials[0] == b && c.materials[1] == a)
            })
        };
        let missing = |a: &str, b: &str, who: String| {
            format!(
                "materials '{a}' and '{b}' meet ({who}) but no [[contact]] gives their model; \
                 add [[contact]] with materials = [\"{a}\", \"{b}\"] (pair properties are never combined from per-material values)"
            )
        };
        for (i, g) in spheres.iter().enumerate() {
            let a = g.material.get_ref().as_str();
            for (j, h) in spheres.iter().enumerate().take(i + 1) {
                let b = h.material.get_ref().as_str();
                if !has(a, b) {
                    let who = if i == j {
                        format!("spheres[{i}] touch each other")
                    } else {
                        format!("spheres[{j}] and spheres[{i}]")
                    };
                    return Err(self.at(
                        g.material.span(),
                        format!("spheres[{i}].material"),
                        missing(b, a, who),
                    ));
                }
            }
        }
        for (k, w) in walls.iter().enumerate() {
            let b = w.material.get_ref().as_str();
            for (i, g) in spheres.iter().enumerate() {
                let a = g.material.get_ref().as_str();
                if !has(a, b) {
                    let who = format!("spheres[{i}] and wall '{}'", w.name.get_ref());
                    return Err(self.at(
                        w.material.span(),
                        format!("wall[{k}].material"),
                        missing(a, b, who),
                    ));
                }
            }
        }
        Ok(())
    }

    fn stages(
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
            let name = match &st.name {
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
            };
            // a line for the stage: its first located key
            let first_span = [
                st.name.as_ref().map(|s| s.span()),
                st.duration.as_ref().map(|s| s.span()),
                st.steps.as_ref().map(|s| s.span()),
                st.until_ratio_average.as_ref().map(|s| s.span()),
                st.install_bonds.as_ref().map(|s| s.span()),
                st.reset_linear_force.as_ref().map(|s| s.span()),
            ]
            .into_iter()
            .flatten()
            .min_by_key(|s| s.start);
            let line = first_span.as_ref().map(|s| self.line(s)).unwrap_or(1);
            let end = match (&st.duration, &st.steps) {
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
            let install_bonds = match &st.install_bonds {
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
            };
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
                wall_velocity.push(WallVelocity { wall: w.clone(), velocity: wv.velocity.si });
            }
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
                until_ratio_average: st.until_ratio_average.as_ref().map(|u| u.get_ref().value),
                delete_above: st.delete_above.map(|q| q.si),
                layers,
                bulk_density,
                install_bonds,
                reset_linear_force,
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
}

/// The bin for V_d when no `bulk_density` names one: the only `box` wall, else the spheres.
fn default_bin_area(walls: &[WallDef]) -> BinAreaDef {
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

impl Ctx<'_> {
    fn material_with_density(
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

    fn layers(&self, i: usize, st: &RawStage, names: &[&str], materials: &[MaterialDef]) -> R<Vec<LayerDef>> {
        let Some(raw) = &st.layers else { return Ok(Vec::new()) };
        if raw.get_ref().is_empty() {
            return Err(self.near(
                raw.span(),
                format!("stage[{i}].layers"),
                "give at least one layer: [{ material = \"topsoil\", above = \"100 mm\" }, …]",
            ));
        }
        let mut out: Vec<LayerDef> = Vec::new();
        for (k, l) in raw.get_ref().iter().enumerate() {
            let material = self.material_with_density(
                &l.material,
                format!("stage[{i}].layers[{k}].material"),
                names,
                materials,
            )?;
            let above = l.above.get_ref().si;
            if let Some(prev) = out.last() {
                if !(above < prev.above) {
                    return Err(self.at(
                        l.above.span(),
                        format!("stage[{i}].layers[{k}].above"),
                        format!(
                            "layer heights must be strictly descending (highest first): {} m follows {} m",
                            above, prev.above
                        ),
                    ));
                }
            }
            out.push(LayerDef { material, above });
        }
        Ok(out)
    }

    fn bulk_density(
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
                Some(x) => {
                    return Err(self.at(
                        w.span(),
                        key("wall"),
                        format!(
                            "wall '{}' (line {}) is not a box; V_d needs a box's plan area and floor",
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
        let Some(height) = last_trim else {
            return Err(self.near(
                raw.span(),
                format!("stage[{i}].bulk_density"),
                "V_d needs the trim height: give delete_above in this stage or an earlier one",
            ));
        };
        if let BinAreaDef::Box { wall, min, .. } = &area {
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
        Ok(Some(BulkDensityDef { materials: mats, target: b.target.get_ref().si, area, height }))
    }
}
