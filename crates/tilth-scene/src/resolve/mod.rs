//! Raw scenario → resolved scenario: defaults, SI, and the checks that involve more than
//! one value (names that must exist, keys that go together, pairs that need a model).

use crate::error::{line_col, reword, Located, SceneError};
use crate::scenario::*;
use crate::schema::*;
use std::ops::Range;
pub(crate) use walls::default_bin_area;

/// Parses and validates scenario text; `file` is used in messages.
pub fn parse(text: &str, file: &str) -> Result<Scenario, SceneError> {
    if let Some(at) = text.find(|c: char| c.is_control() && !matches!(c, '\n' | '\r' | '\t')) {
        // toml would call it a syntax error about something else; name the character
        let (line, column) = line_col(text, at);
        let c = text[at..].chars().next().unwrap_or('\0');
        return Err(SceneError::Scenario(Box::new(Located {
            file: file.to_string(),
            line,
            column,
            key: String::new(),
            value: None,
            message: format!(
                "control character U+{:04X}{} at column {column}: a scenario is plain text \
                 (only tabs and line breaks are allowed)",
                c as u32,
                if c == '\0' { " (NUL)" } else { "" }
            ),
        })));
    }
    let de = toml::Deserializer::new(text);
    let raw: RawScenario = serde_path_to_error::deserialize(de).map_err(|e| from_toml(e, text, file))?;
    Ctx { file, text }.resolve(raw)
}

/// The error for a file that is not UTF-8 text: the line and column of the first bad byte.
pub(crate) fn not_utf8(bytes: &[u8], e: std::str::Utf8Error, file: &str) -> SceneError {
    let good = std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or_default();
    let (line, column) = line_col(good, good.len());
    let bad = bytes.get(e.valid_up_to()).copied().unwrap_or(0);
    SceneError::Scenario(Box::new(Located {
        file: file.to_string(),
        line,
        column,
        key: String::new(),
        value: None,
        message: format!(
            "byte 0x{bad:02X} at column {column} is not UTF-8: a scenario is UTF-8 text (save it as UTF-8)"
        ),
    }))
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
    // `[[simulation]]` for `[simulation]`: serde reads the array's first table as a field
    if let Some(table) =
        ["simulation", "output", "tracers"].into_iter().find(|t| key.starts_with(&format!("{t}[")))
    {
        return SceneError::Scenario(Box::new(Located {
            file: file.to_string(),
            line,
            column,
            key: table.to_string(),
            value: None,
            message: format!("[{table}] is a single table: write [{table}], not [[{table}]]"),
        }));
    }
    let value = match &span {
        Some(s) if !about_key && !key.is_empty() => snippet(text, s),
        _ => None,
    };
    if key.is_empty() && span.is_some() && !about_key {
        // a TOML syntax error: toml's own message is already about the text there
        message = format!("invalid TOML at column {column}: {message}");
    }
    let message = without_repeated_value(message, value.as_deref());
    SceneError::Scenario(Box::new(Located { file: file.to_string(), line, column, key, value, message }))
}

/// The value is shown next to the key: drop a repeated `, got <value>` from `message`.
fn without_repeated_value(message: String, value: Option<&str>) -> String {
    match (value, message.rsplit_once(", got ")) {
        (Some(v), Some((head, got))) if got == v => head.to_string(),
        _ => message,
    }
}

pub(crate) struct Ctx<'a> {
    pub(crate) file: &'a str,
    pub(crate) text: &'a str,
}

pub(crate) type R<T> = Result<T, SceneError>;

mod contacts;
mod materials;
mod pictures;
pub(crate) use contacts::pair_has_model;
pub(crate) use materials::material_id;
mod simulation;
mod spheres;
mod stages;
mod walls;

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

    /// Error at `span` from serde's `message` about the value there (reworded as the errors
    /// of the first pass are).
    pub(crate) fn value_error(&self, span: Range<usize>, key: String, message: &str) -> SceneError {
        let message = reword(message);
        let about_key = message.starts_with("unknown key") || message.starts_with("missing required key");
        let value = if about_key { None } else { snippet(self.text, &span) };
        let message = without_repeated_value(message, value.as_deref());
        self.located(span, key, value, message)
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

    /// The first line that sets `key` (1 if none does), for values read without a place.
    fn key_line(&self, key: &str) -> usize {
        self.text.lines().position(|l| l.trim_start().starts_with(key)).map_or(1, |n| n + 1)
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

    /// Stages given by `travel`: duration = travel / speed of the tools starting at them.
    fn travel_stages(&self, raw: &[RawStage], stages: &mut [Stage], tools: &[ToolDef]) -> R<()> {
        for (i, (st, def)) in raw.iter().zip(stages.iter_mut()).enumerate() {
            let Some(t) = &st.travel else { continue };
            let speed = tools.iter().filter(|x| x.stage_index == i).map(|x| x.speed).fold(0.0, f64::max);
            if !(speed > 0.0) {
                return Err(self.at(
                    t.span(),
                    format!("stage[{i}].travel"),
                    "no tool starts moving at this stage with a speed, so a travel gives no duration: give duration \
                     instead, or set the tools' stage to this one",
                ));
            }
            def.end = StageEnd::Duration(t.get_ref().si / speed);
        }
        Ok(())
    }

    fn resolve(&self, raw: RawScenario) -> R<Scenario> {
        let inheritance_span =
            raw.simulation.as_ref().and_then(|s| s.property_inheritance.as_ref()).map(|p| p.span());
        let simulation = self.simulation(raw.simulation)?;
        let materials = self.materials(&raw.material, simulation.property_inheritance, inheritance_span)?;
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
        let mut stages = stages;
        self.travel_stages(&raw.stage, &mut stages, &tools)?;
        let fixed_dt = match simulation.timestep {
            TimestepDef::Fixed { dt } => Some(dt),
            TimestepDef::Auto { .. } => None,
        };
        self.lift_stages(&raw.tool, &tools, &stages, fixed_dt)?;
        let residue =
            self.residue(&raw.residue, &materials, &contacts, &raw.spheres, &walls, &tools, &stages)?;
        let tracers = self.tracers(raw.tracers.as_ref(), &residue, &tools)?;
        let mut stalk_partners: Vec<String> =
            raw.spheres.iter().map(|g| g.material.get_ref().clone()).collect();
        stalk_partners.extend(walls.iter().map(|w| w.material.clone()));
        stalk_partners.extend(tools.iter().map(|t| t.material.clone()));
        let stalks =
            self.stalks(&raw.stalk, &materials, &contacts, &raw.spheres, &stalk_partners, &stages, &bin)?;
        let topview = self.topview(raw.output.as_ref().and_then(|o| o.topview.as_ref()), &residue)?;
        let pictures = self.pictures(
            raw.output.as_ref().and_then(|o| o.pictures.as_ref()),
            &stalks,
            !raw.spheres.is_empty(),
        )?;
        let output = match &raw.output {
            None => Output {
                topview,
                pictures,
                interval: None,
                force_interval: 1e-3,
                frame_interval: None,
                checkpoint_every: 600.0,
                steady_window: (0.25, 0.75),
                harrow: None,
            },
            Some(o) => Output {
                topview,
                pictures,
                interval: o.interval.map(|q| q.si),
                force_interval: o.force_interval.map_or(1e-3, |q| q.si),
                frame_interval: o.frame_interval.map(|q| q.si),
                checkpoint_every: o.checkpoint_every.map_or(600.0, |q| q.si),
                steady_window: o.steady_window.map_or((0.25, 0.75), |w| (w[0], w[1])),
                harrow: None,
            },
        };
        let raw_harrow = raw.output.as_ref().and_then(|o| o.harrow.as_ref());
        let mut output = output;
        output.harrow = self.harrow_output(raw_harrow, &tools, &spheres)?;
        let (a, b) = output.steady_window;
        if !(0.0 <= a && a < b && b <= 1.0) {
            return Err(self.at_line(
                self.key_line("steady_window"),
                "output.steady_window",
                format!("[{a}, {b}]: expected two fractions of the travel with 0 ≤ from < to ≤ 1, e.g. [0.25, 0.75]"),
            ));
        }
        if output.force_interval > 1.0 / 65.0 {
            return Err(self.at_line(
                self.key_line("force_interval"),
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
            stalks,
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
}
