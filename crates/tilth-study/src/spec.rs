//! The study file: `[study]`, `[[factor]]`, `[design]`, `[[output]]`, `[[analysis]]`.
//! Parsed strictly (unknown keys are errors) and checked as a whole, so a wrong factor
//! name, a missing level or a design that does not fit is reported before anything runs.

use crate::design;
use crate::keypath::KeyPath;
use crate::StudyError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    study: RawStudy,
    #[serde(default)]
    factor: Vec<RawFactor>,
    design: RawDesign,
    #[serde(default)]
    output: Vec<RawOutput>,
    #[serde(default)]
    analysis: Vec<toml::Table>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStudy {
    name: String,
    scenario: String,
    seed: Option<u64>,
    seeds: Option<String>,
    description: Option<String>,
    fork_before: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFactor {
    name: String,
    unit: Option<String>,
    set: Vec<RawSet>,
    levels: Option<Vec<f64>>,
    min: Option<f64>,
    max: Option<f64>,
    transform: Option<String>,
    integer: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSet {
    key: String,
    scale: Option<f64>,
    create: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDesign {
    #[serde(rename = "type")]
    kind: String,
    base: Option<BTreeMap<String, f64>>,
    runs: Option<Vec<Vec<f64>>>,
    samples: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    name: String,
    path: String,
    file: Option<String>,
    unit: Option<String>,
}

/// How analysis sees a factor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Transform {
    Raw,
    Log10,
    Ln,
}

impl Transform {
    /// The name a study file gives it.
    pub fn name(self) -> &'static str {
        match self {
            Transform::Raw => "raw",
            Transform::Log10 => "log10",
            Transform::Ln => "ln",
        }
    }
    pub fn apply(self, v: f64) -> f64 {
        match self {
            Transform::Raw => v,
            Transform::Log10 => v.log10(),
            Transform::Ln => v.ln(),
        }
    }
    pub fn invert(self, v: f64) -> f64 {
        match self {
            Transform::Raw => v,
            Transform::Log10 => 10f64.powf(v),
            Transform::Ln => v.exp(),
        }
    }
    /// How the transformed variable is written: `log10(K_s)`.
    pub fn label(self, name: &str) -> String {
        match self {
            Transform::Raw => name.to_string(),
            Transform::Log10 => format!("log10({name})"),
            Transform::Ln => format!("ln({name})"),
        }
    }
}

/// A scenario key a factor sets: value × scale.
#[derive(Clone, Debug)]
pub struct SetKey {
    pub path: KeyPath,
    pub scale: f64,
    pub create: bool,
}

#[derive(Clone, Debug)]
pub struct Factor {
    pub name: String,
    pub unit: Option<String>,
    pub sets: Vec<SetKey>,
    /// Levels (empty for a Latin hypercube factor, which has `range`).
    pub levels: Vec<f64>,
    pub range: Option<(f64, f64)>,
    pub transform: Transform,
    /// Written as whole numbers (LHS values rounded).
    pub integer: bool,
}

#[derive(Clone, Debug)]
pub struct Output {
    pub name: String,
    /// Dotted path into the case's JSON file.
    pub path: String,
    /// The JSON file in the case directory (default `summary.json`).
    pub file: String,
    pub unit: Option<String>,
}

/// Seeds of the cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedMode {
    /// The scenario's own seed for every case.
    Scenario,
    /// `seed` for every case (common random numbers: the same packing in every case).
    Common(u64),
    /// A seed per case derived from `seed` and the case index.
    PerCase(u64),
}

#[derive(Clone, Debug)]
pub enum DesignKind {
    FullFactorial,
    Ofat { base: Vec<f64> },
    List,
    Orthogonal,
    Lhs { samples: usize },
}

/// Analyses, configured in `[[analysis]]` (see `analysis.rs`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    pub name: String,
    pub output: String,
    pub terms: Vec<String>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InverseSpec {
    pub name: String,
    /// Names of `surface` analyses, one equation each.
    pub surfaces: Vec<String>,
    /// Measured values the surfaces must equal, in the same order.
    pub targets: Vec<f64>,
    /// Search box per variable in analysis (transformed) units; default: the sampled box
    /// widened by `widen` × its span on each side.
    pub search: Option<BTreeMap<String, [f64; 2]>>,
    pub widen: Option<f64>,
    /// Starting points per variable (default 15).
    pub starts: Option<usize>,
    /// Index of the root to confirm (default: the first inside the sampled box, else the
    /// nearest to its centre).
    pub choose: Option<usize>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Objective {
    pub surface: String,
    pub goal: String,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimiseSpec {
    pub name: String,
    pub objectives: Vec<Objective>,
    /// Box per variable in analysis units; default: the sampled box.
    pub bounds: Option<BTreeMap<String, [f64; 2]>>,
    /// Grid points per variable (default 201).
    pub grid: Option<usize>,
    /// Two objectives: "weighted_sum" (default) or "desirability".
    pub method: Option<String>,
    pub weights: Option<Vec<f64>>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrendSpec {
    pub name: String,
    pub output: String,
    pub factor: String,
    /// Default: all of linear, exponential, logarithmic, plateau.
    pub models: Option<Vec<String>>,
    /// Values the other factors must have (raw units); default: the OFAT base.
    pub hold: Option<BTreeMap<String, f64>>,
}

/// `type = "calibrate"` (see `calibrate.rs`): per level of `group`, the case of the lowest
/// |`minimise`| gives `factor`'s calibrated value, written into the `[[layer]]` named by
/// `layers` (one per group level, in level order) of the calibrated-parameters `file`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrateSpec {
    pub name: String,
    pub minimise: String,
    pub factor: String,
    pub group: Option<String>,
    pub layers: Vec<String>,
    /// Relative to the study file.
    pub file: String,
    /// The layer's key written (default: the factor's name).
    pub key: Option<String>,
}

#[derive(Clone, Debug)]
pub enum Analysis {
    Surface(SurfaceSpec),
    Inverse(InverseSpec),
    Optimise(OptimiseSpec),
    Trend(TrendSpec),
    Calibrate(CalibrateSpec),
}

impl Analysis {
    pub fn name(&self) -> &str {
        match self {
            Analysis::Surface(s) => &s.name,
            Analysis::Inverse(s) => &s.name,
            Analysis::Optimise(s) => &s.name,
            Analysis::Trend(s) => &s.name,
            Analysis::Calibrate(s) => &s.name,
        }
    }
}

/// A checked study.
#[derive(Clone, Debug)]
pub struct Study {
    /// The study file as given.
    pub file: PathBuf,
    pub name: String,
    pub description: Option<String>,
    /// The base scenario (resolved against the study file's folder).
    pub scenario: PathBuf,
    pub seeds: SeedMode,
    /// `study.fork_before = "STAGE"`: the stages before STAGE run once, in
    /// `cases/fork/`, and every case starts from that run's checkpoint (the same settled or
    /// inserted bed for every level of a factor of the later stages).
    pub fork_before: Option<String>,
    pub factors: Vec<Factor>,
    pub design: DesignKind,
    /// The design's runs: one raw value per factor.
    pub runs: Vec<Vec<f64>>,
    pub outputs: Vec<Output>,
    pub analyses: Vec<Analysis>,
}

fn ident(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl Study {
    /// The folder with the study's cases, manifest and results: `<study dir>/<name>/`.
    pub fn out_dir(&self) -> PathBuf {
        self.file.parent().unwrap_or(Path::new(".")).join(&self.name)
    }

    pub fn factor_index(&self, name: &str) -> Option<usize> {
        self.factors.iter().position(|f| f.name == name)
    }

    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            StudyError::Invalid(format!("cannot read the study file {}: {e}", path.display()))
        })?;
        Study::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Study, StudyError> {
        let file = path.display().to_string();
        let err = |m: String| StudyError::Invalid(format!("{file}: {m}"));
        let raw: RawFile = toml::from_str(text).map_err(|e| err(e.to_string().trim_end().to_string()))?;
        let s = raw.study;
        if s.name.is_empty() || !s.name.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c)) {
            return Err(err(format!(
                "study.name = \"{}\": use letters, digits, '_', '-' or '.' (it names the study folder)",
                s.name
            )));
        }
        let scenario = crate::resolve_relative(path, &s.scenario);
        let seeds = parse_seeds(s.seeds.as_deref(), s.seed).map_err(err)?;
        if let (Some(stage), SeedMode::PerCase(_)) = (&s.fork_before, seeds) {
            return Err(err(format!(
                "study.fork_before = \"{stage}\": every case starts from one run, so every case needs one seed: \
                 seeds = \"common\" or \"scenario\", not \"per_case\""
            )));
        }
        let factors = parse_factors(raw.factor).map_err(err)?;
        let (design, runs) = parse_design(raw.design, &factors, seeds).map_err(err)?;
        let outputs = parse_outputs(raw.output, &factors).map_err(err)?;
        let analyses = parse_analyses(raw.analysis).map_err(err)?;
        let study = Study {
            file: path.to_path_buf(),
            name: s.name,
            description: s.description,
            scenario,
            seeds,
            fork_before: s.fork_before,
            factors,
            design,
            runs,
            outputs,
            analyses,
        };
        crate::analysis::check(&study).map_err(|e| err(e))?;
        Ok(study)
    }

    /// The seed written to case `index`, or `None` to keep the scenario's.
    pub fn case_seed(&self, index: usize) -> Option<u64> {
        match self.seeds {
            SeedMode::Scenario => None,
            SeedMode::Common(s) => Some(s),
            SeedMode::PerCase(s) => Some(design::case_seed(s, index)),
        }
    }
}

// The parts of `Study::parse`, one a section of the file. Each returns its message without
// the study file's name, which `parse` puts in front.

/// `study.seeds` and `study.seed`: which of the three seed modes, checked for a seed that is
/// missing or has no use.
fn parse_seeds(seeds: Option<&str>, seed: Option<u64>) -> Result<SeedMode, String> {
    match (seeds, seed) {
        (None | Some("per_case"), Some(seed)) => Ok(SeedMode::PerCase(seed)),
        (Some("common"), Some(seed)) => Ok(SeedMode::Common(seed)),
        (None | Some("scenario"), None) => Ok(SeedMode::Scenario),
        (Some("per_case" | "common"), None) => {
            Err("study.seeds = \"per_case\" or \"common\" needs study.seed".into())
        }
        (Some("scenario"), Some(_)) => {
            Err("study.seeds = \"scenario\" keeps the scenario's seed; remove study.seed".into())
        }
        (Some(o), _) => {
            Err(format!("study.seeds = \"{o}\": allowed are \"per_case\", \"common\", \"scenario\""))
        }
    }
}

/// Every `[[factor]]`, in order: at least one, names unique.
fn parse_factors(raw: Vec<RawFactor>) -> Result<Vec<Factor>, String> {
    if raw.is_empty() {
        return Err("a study needs at least one [[factor]]".into());
    }
    let mut factors = Vec::new();
    for (i, f) in raw.into_iter().enumerate() {
        let factor = parse_factor(i, f, &factors)?;
        factors.push(factor);
    }
    Ok(factors)
}

/// One `[[factor]]` (index `i`), checked against the factors before it.
fn parse_factor(i: usize, f: RawFactor, before: &[Factor]) -> Result<Factor, String> {
    let at = format!("factor[{i}] ({})", f.name);
    if !ident(&f.name) {
        return Err(format!(
            "factor[{i}].name = \"{}\": use a name like K_s or alpha (letters, digits, '_'; it is \
             used in analysis terms)",
            f.name
        ));
    }
    if before.iter().any(|g: &Factor| g.name == f.name) {
        return Err(format!("{at}: the name is used twice"));
    }
    if f.set.is_empty() {
        return Err(format!("{at}: set = [{{ key = \"…\" }}] names at least one scenario key"));
    }
    let mut sets = Vec::new();
    for (k, st) in f.set.iter().enumerate() {
        let path = KeyPath::parse(&st.key).map_err(|e| format!("{at}, set[{k}]: {e}"))?;
        let scale = st.scale.unwrap_or(1.0);
        if !scale.is_finite() || scale == 0.0 {
            return Err(format!("{at}, set[{k}].scale = {scale}: must be finite and non-zero"));
        }
        sets.push(SetKey { path, scale, create: st.create.unwrap_or(false) });
    }
    let transform = match f.transform.as_deref() {
        None | Some("raw") => Transform::Raw,
        Some("log10") => Transform::Log10,
        Some("ln") => Transform::Ln,
        Some(o) => return Err(format!("{at}: transform = \"{o}\": allowed are \"raw\", \"log10\", \"ln\"")),
    };
    let levels = f.levels.unwrap_or_default();
    if let Some(v) = levels.iter().find(|v| !v.is_finite()) {
        return Err(format!("{at}: level {v} is not a finite number"));
    }
    let range = match (f.min, f.max) {
        (Some(a), Some(b)) if a < b && a.is_finite() && b.is_finite() => Some((a, b)),
        (None, None) => None,
        (a, b) => {
            let show = |v: Option<f64>| v.map_or("(not given)".to_string(), |v| v.to_string());
            return Err(format!(
                "{at}: min = {}, max = {}: give both, finite, with min < max (Latin hypercube)",
                show(a),
                show(b)
            ));
        }
    };
    let check_positive = |vals: &[f64]| -> Result<(), String> {
        if transform != Transform::Raw {
            if let Some(v) = vals.iter().find(|v| **v <= 0.0) {
                return Err(format!(
                    "{at}: transform = \"{}\" needs positive values; {v} is not",
                    transform.name()
                ));
            }
        }
        Ok(())
    };
    check_positive(&levels)?;
    if let Some((a, b)) = range {
        check_positive(&[a, b])?;
    }
    if let Some(u) = &f.unit {
        if u.trim().is_empty() || u.contains('"') {
            return Err(format!("{at}: unit = \"{u}\" is not a unit (e.g. \"N/m\", \"deg\")"));
        }
    }
    Ok(Factor {
        name: f.name,
        unit: f.unit.map(|u| u.trim().to_string()),
        sets,
        levels,
        range,
        transform,
        integer: f.integer.unwrap_or(false),
    })
}

/// The factors' names joined for a message.
fn factor_names(factors: &[Factor]) -> String {
    factors.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ")
}

/// `[design]`: its kind and the runs it makes of the factors' levels (or ranges).
fn parse_design(
    d: RawDesign,
    factors: &[Factor],
    seeds: SeedMode,
) -> Result<(DesignKind, Vec<Vec<f64>>), String> {
    let need_levels = |kind: &str| -> Result<(), String> {
        for f in factors {
            if f.levels.is_empty() {
                return Err(format!("design {kind}: factor {} has no levels = [...]", f.name));
            }
        }
        Ok(())
    };
    let unused = |what: &str, present: bool, kind: &str| -> Result<(), String> {
        if present {
            Err(format!("design.{what} does not apply to design type \"{kind}\""))
        } else {
            Ok(())
        }
    };
    let levels: Vec<Vec<f64>> = factors.iter().map(|f| f.levels.clone()).collect();
    match d.kind.as_str() {
        "full_factorial" => {
            need_levels("full_factorial")?;
            unused("base", d.base.is_some(), &d.kind)?;
            unused("runs", d.runs.is_some(), &d.kind)?;
            unused("samples", d.samples.is_some(), &d.kind)?;
            Ok((DesignKind::FullFactorial, design::full_factorial(&levels)))
        }
        "ofat" => {
            need_levels("ofat")?;
            let b = ofat_base(d.base, factors)?;
            Ok((DesignKind::Ofat { base: b.clone() }, design::ofat(&levels, &b)))
        }
        "list" => Ok((DesignKind::List, list_runs(d.runs, factors)?)),
        "orthogonal" => {
            need_levels("orthogonal")?;
            let p = levels[0].len();
            if let Some(f) = factors.iter().find(|f| f.levels.len() != p) {
                return Err(format!(
                    "design orthogonal: every factor needs the same number of levels; {} has {}, {} has {p}",
                    f.name,
                    f.levels.len(),
                    factors[0].name
                ));
            }
            let arr = design::orthogonal_array(p, factors.len()).map_err(|e| format!("design: {e}"))?;
            let runs = arr.iter().map(|r| r.iter().enumerate().map(|(f, &l)| levels[f][l]).collect()).collect();
            Ok((DesignKind::Orthogonal, runs))
        }
        "lhs" => {
            let n = d
                .samples
                .filter(|&n| n >= 2)
                .ok_or_else(|| "design type \"lhs\" needs samples = N (at least 2)".to_string())?;
            Ok((DesignKind::Lhs { samples: n }, lhs_runs(n, factors, seeds)?))
        }
        o => Err(format!(
            "design.type = \"{o}\": allowed are \"full_factorial\", \"ofat\", \"list\", \"orthogonal\", \"lhs\""
        )),
    }
}

/// The OFAT base point: `design.base` has a value for every factor and no other key.
fn ofat_base(base: Option<BTreeMap<String, f64>>, factors: &[Factor]) -> Result<Vec<f64>, String> {
    let base = base.ok_or_else(|| {
        "design type \"ofat\" needs base = { <factor> = <value>, … } for every factor".to_string()
    })?;
    for k in base.keys() {
        if !factors.iter().any(|f| &f.name == k) {
            return Err(format!("design.base.{k}: no such factor (factors: {})", factor_names(factors)));
        }
    }
    factors
        .iter()
        .map(|f| base.get(&f.name).copied().ok_or_else(|| format!("design.base has no value for {}", f.name)))
        .collect()
}

/// `design.runs` of a list design: one finite value per factor in each run, and some runs.
fn list_runs(runs: Option<Vec<Vec<f64>>>, factors: &[Factor]) -> Result<Vec<Vec<f64>>, String> {
    let runs = runs.ok_or_else(|| "design type \"list\" needs runs = [[…], …]".to_string())?;
    for (i, r) in runs.iter().enumerate() {
        if r.len() != factors.len() {
            return Err(format!(
                "design.runs[{i}] has {} values; the study has {} factors ({})",
                r.len(),
                factors.len(),
                factor_names(factors)
            ));
        }
        if let Some(v) = r.iter().find(|v| !v.is_finite()) {
            return Err(format!("design.runs[{i}]: {v} is not a finite number"));
        }
    }
    if runs.is_empty() {
        return Err("design.runs is empty".into());
    }
    Ok(runs)
}

/// `n` Latin hypercube runs over the factors' ranges, seeded from the study seed.
fn lhs_runs(n: usize, factors: &[Factor], seeds: SeedMode) -> Result<Vec<Vec<f64>>, String> {
    let mut ranges = Vec::new();
    for f in factors {
        let r = f
            .range
            .ok_or_else(|| format!("design lhs: factor {} needs min and max (instead of levels)", f.name))?;
        ranges.push(r);
    }
    let seed = match seeds {
        SeedMode::PerCase(s) | SeedMode::Common(s) => s,
        SeedMode::Scenario => 0,
    };
    // uniform in the analysis variable: log-spaced for a log10 factor
    let unit = design::latin_hypercube(n, factors.len(), seed);
    Ok(unit
        .iter()
        .map(|u| {
            u.iter()
                .enumerate()
                .map(|(k, &t)| {
                    let f = &factors[k];
                    let (a, b) = (f.transform.apply(ranges[k].0), f.transform.apply(ranges[k].1));
                    let v = f.transform.invert(a + t * (b - a));
                    if f.integer {
                        v.round()
                    } else {
                        v
                    }
                })
                .collect()
        })
        .collect())
}

/// Every `[[output]]`: names unique among outputs and factors, paths not empty.
fn parse_outputs(raw: Vec<RawOutput>, factors: &[Factor]) -> Result<Vec<Output>, String> {
    let mut outputs: Vec<Output> = Vec::new();
    for (i, o) in raw.into_iter().enumerate() {
        if !ident(&o.name) {
            return Err(format!(
                "output[{i}].name = \"{}\": use a name like F_D (letters, digits, '_')",
                o.name
            ));
        }
        if outputs.iter().any(|p| p.name == o.name) || factors.iter().any(|f| f.name == o.name) {
            return Err(format!("output[{i}]: the name {} is already used", o.name));
        }
        if o.path.trim().is_empty() {
            return Err(format!("output[{i}] ({}): path is empty", o.name));
        }
        outputs.push(Output {
            name: o.name,
            path: o.path,
            file: o.file.unwrap_or_else(|| "summary.json".into()),
            unit: o.unit,
        });
    }
    Ok(outputs)
}

/// Every `[[analysis]]`, read by its `type`; names unique. Checked against the rest of the
/// study later, by [`crate::analysis::check`].
fn parse_analyses(raw: Vec<toml::Table>) -> Result<Vec<Analysis>, String> {
    let mut analyses = Vec::new();
    for (i, table) in raw.into_iter().enumerate() {
        let mut table = table;
        let kind = table.remove("type").and_then(|v| v.as_str().map(str::to_string));
        let name = table.get("name").and_then(|v| v.as_str()).unwrap_or("?").to_string();
        let at = format!("analysis[{i}] ({name})");
        let val = toml::Value::Table(table);
        let conv = |e: toml::de::Error| format!("{at}: {}", e.to_string().trim_end());
        let a = match kind.as_deref() {
            Some("surface") => Analysis::Surface(val.try_into().map_err(conv)?),
            Some("inverse") => Analysis::Inverse(val.try_into().map_err(conv)?),
            Some("optimise" | "optimize") => Analysis::Optimise(val.try_into().map_err(conv)?),
            Some("trend") => Analysis::Trend(val.try_into().map_err(conv)?),
            Some("calibrate") => Analysis::Calibrate(val.try_into().map_err(conv)?),
            o => {
                return Err(format!(
                    "{at}: type = {o:?}: allowed are \"surface\", \"inverse\", \"optimise\", \"trend\", \"calibrate\""
                ))
            }
        };
        if !ident(a.name()) || analyses.iter().any(|b: &Analysis| b.name() == a.name()) {
            return Err(format!("{at}: name must be a unique name (letters, digits, '_')"));
        }
        analyses.push(a);
    }
    Ok(analyses)
}
