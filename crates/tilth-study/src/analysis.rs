//! `[[analysis]]` sections run on the collected results: surfaces, inverse solutions (with
//! an optional confirmation run and its RE, Eq. 3.1), optimisation, trend fits.

use crate::cases::{self, Runner};
use crate::fit::{self, SurfaceFit, Term};
use crate::inverse::{self, Root, System};
use crate::optimise::{self, TwoObjective};
use crate::results::{self, Results};
use crate::spec::{Analysis, InverseSpec, OptimiseSpec, Study, SurfaceSpec, TrendSpec};
use crate::trend::{self, Model, TrendFit};
use crate::StudyError;
use serde::Serialize;
use std::collections::BTreeMap;

fn names(study: &Study) -> Vec<String> {
    study.factors.iter().map(|f| f.name.clone()).collect()
}

fn surface_spec<'a>(study: &'a Study, name: &str) -> Option<&'a SurfaceSpec> {
    study.analyses.iter().find_map(|a| match a {
        Analysis::Surface(s) if s.name == name => Some(s),
        _ => None,
    })
}

/// The factor indices a surface's terms use, in factor order.
fn used_vars(study: &Study, s: &SurfaceSpec) -> Result<Vec<usize>, String> {
    let vars = names(study);
    let mut used = Vec::new();
    for t in &s.terms {
        for (v, _) in Term::parse(t, &vars)?.powers {
            if !used.contains(&v) {
                used.push(v);
            }
        }
    }
    used.sort();
    Ok(used)
}

fn box_keys(
    study: &Study,
    what: &str,
    b: &Option<BTreeMap<String, [f64; 2]>>,
    vars: &[usize],
) -> Result<(), String> {
    if let Some(b) = b {
        for (k, [lo, hi]) in b {
            let Some(i) = study.factor_index(k) else {
                return Err(format!("{what}.{k}: no such factor"));
            };
            if !vars.contains(&i) {
                return Err(format!("{what}.{k}: the surfaces do not use this factor"));
            }
            if !(lo < hi) || !lo.is_finite() || !hi.is_finite() {
                return Err(format!("{what}.{k} = [{lo}, {hi}]: need finite lo < hi (in analysis units)"));
            }
        }
    }
    Ok(())
}

/// Checks every analysis against the study's factors, outputs and other analyses.
pub fn check(study: &Study) -> Result<(), String> {
    for (i, a) in study.analyses.iter().enumerate() {
        let checked = match a {
            Analysis::Surface(s) => check_surface(study, s),
            Analysis::Inverse(v) => check_inverse(study, v),
            Analysis::Optimise(o) => check_optimise(study, o),
            Analysis::Trend(t) => check_trend(study, t),
            Analysis::Calibrate(c) => crate::calibrate::check(study, c),
        };
        checked.map_err(|m| format!("analysis[{i}] ({}): {m}", a.name()))?;
    }
    Ok(())
}

/// The study's output names, for messages and look-ups.
fn output_names(study: &Study) -> Vec<&str> {
    study.outputs.iter().map(|o| o.name.as_str()).collect()
}

/// Adds to `used` the factor indices of `more` it does not hold yet (first-use order).
fn push_new(used: &mut Vec<usize>, more: Vec<usize>) {
    for u in more {
        if !used.contains(&u) {
            used.push(u);
        }
    }
}

/// A surface names an output and at least one term, each of known factors.
fn check_surface(study: &Study, s: &SurfaceSpec) -> Result<(), String> {
    let outputs = output_names(study);
    if !outputs.contains(&s.output.as_str()) {
        return Err(format!(
            "output = \"{}\": no such [[output]] (outputs: {})",
            s.output,
            outputs.join(", ")
        ));
    }
    if s.terms.is_empty() {
        return Err("terms = [...] lists at least one term, e.g. [\"1\", \"x\", \"x^2\"]".into());
    }
    let vars = names(study);
    for t in &s.terms {
        Term::parse(t, &vars)?;
    }
    Ok(())
}

/// An inverse solution is a square system: as many surfaces (and targets) as the factors
/// they use.
fn check_inverse(study: &Study, v: &InverseSpec) -> Result<(), String> {
    let vars = names(study);
    let mut used = Vec::new();
    for s in &v.surfaces {
        let sp =
            surface_spec(study, s).ok_or_else(|| format!("surfaces: \"{s}\" is not a surface analysis"))?;
        push_new(&mut used, used_vars(study, sp)?);
    }
    if v.targets.len() != v.surfaces.len() {
        return Err(format!(
            "{} surfaces need {} targets; there are {}",
            v.surfaces.len(),
            v.surfaces.len(),
            v.targets.len()
        ));
    }
    if used.len() != v.surfaces.len() {
        return Err(format!(
            "{} equations in {} unknowns ({}): an inverse solution needs as many surfaces as factors",
            v.surfaces.len(),
            used.len(),
            used.iter().map(|&u| vars[u].as_str()).collect::<Vec<_>>().join(", ")
        ));
    }
    box_keys(study, "search", &v.search, &used)?;
    if let Some(w) = v.widen {
        if !(w >= 0.0) || !w.is_finite() {
            return Err(format!("widen = {w}: a span fraction ≥ 0"));
        }
    }
    Ok(())
}

/// An optimisation has one or two objectives on surfaces, a known method and sane weights.
fn check_optimise(study: &Study, o: &OptimiseSpec) -> Result<(), String> {
    if o.objectives.is_empty() || o.objectives.len() > 2 {
        return Err("objectives: give one or two { surface = \"…\", goal = \"min\" | \"max\" }".into());
    }
    let mut used = Vec::new();
    for ob in &o.objectives {
        let sp = surface_spec(study, &ob.surface)
            .ok_or_else(|| format!("objective surface \"{}\" is not a surface analysis", ob.surface))?;
        if ob.goal != "min" && ob.goal != "max" {
            return Err(format!("goal = \"{}\": allowed are \"min\", \"max\"", ob.goal));
        }
        push_new(&mut used, used_vars(study, sp)?);
    }
    box_keys(study, "bounds", &o.bounds, &used)?;
    match o.method.as_deref() {
        None | Some("weighted_sum") | Some("desirability") => {}
        Some(m) => return Err(format!("method = \"{m}\": allowed are \"weighted_sum\", \"desirability\"")),
    }
    if let Some(w) = &o.weights {
        if w.len() != 2 || w.iter().any(|v| !(*v >= 0.0)) || w.iter().sum::<f64>() <= 0.0 {
            return Err("weights = [w1, w2]: two non-negative numbers, not both 0".into());
        }
    }
    Ok(())
}

/// A trend names an output, a factor, known models and only other factors to hold.
fn check_trend(study: &Study, t: &TrendSpec) -> Result<(), String> {
    if !output_names(study).contains(&t.output.as_str()) {
        return Err(format!("output = \"{}\": no such [[output]]", t.output));
    }
    if study.factor_index(&t.factor).is_none() {
        return Err(format!(
            "factor = \"{}\": no such factor (factors: {})",
            t.factor,
            names(study).join(", ")
        ));
    }
    for m in t.models.iter().flatten() {
        if Model::parse(m).is_none() {
            return Err(format!(
                "model \"{m}\": allowed are \"linear\", \"exponential\", \"logarithmic\", \"plateau\""
            ));
        }
    }
    for k in t.hold.iter().flat_map(|h| h.keys()) {
        if study.factor_index(k).is_none() || *k == t.factor {
            return Err(format!("hold.{k}: not another factor of the study"));
        }
    }
    Ok(())
}

/// A fitted surface and the runs it was fitted to.
#[derive(Clone, Debug, Serialize)]
pub struct SurfaceResult {
    pub name: String,
    pub output: String,
    pub fit: SurfaceFit,
    /// Factor indices the terms use.
    pub used: Vec<usize>,
    pub cases: Vec<usize>,
    /// Transformed factor values of every used run (all factors).
    pub x: Vec<Vec<f64>>,
}

#[derive(Clone, Debug, Serialize)]
pub struct RootOut {
    pub root: Root,
    /// Raw factor values of the solved factors (in their units).
    pub raw: BTreeMap<String, f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Confirmation {
    pub dir: String,
    pub values: BTreeMap<String, f64>,
    pub status: String,
    /// (output, simulated, measured, |sim − meas|/meas × 100 %)
    pub compared: Vec<(String, Option<f64>, f64, Option<f64>)>,
    /// Eq. 3.1: the mean of the relative errors [%].
    pub re_percent: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct InverseResult {
    pub name: String,
    pub surfaces: Vec<String>,
    pub targets: Vec<f64>,
    pub variables: Vec<String>,
    pub search: Vec<(f64, f64)>,
    pub sampled: Vec<(f64, f64)>,
    pub roots: Vec<RootOut>,
    pub chosen: Option<usize>,
    /// Where no root exists: the point of the sampled box where the surfaces come
    /// closest to the targets (the confirmation then runs there).
    pub compromise: Option<Compromise>,
    pub confirmation: Option<Confirmation>,
}

/// The best compromise of an inverse without a root: the point of the sampled box with the
/// least mean relative error of the surfaces against the targets (Eq. 3.1 on the fitted
/// surfaces). Searched in the sampled box only, where the surfaces rest on runs.
#[derive(Clone, Debug, Serialize)]
pub struct Compromise {
    /// Variables in analysis units.
    pub x: Vec<f64>,
    /// Raw factor values (in their units).
    pub raw: BTreeMap<String, f64>,
    /// Each surface's value there, in the order of the inverse's surfaces.
    pub predicted: Vec<f64>,
    /// The predicted RE, Eq. 3.1 [%].
    pub re_percent: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct OptimiseResult {
    pub name: String,
    pub variables: Vec<String>,
    pub bounds: Vec<(f64, f64)>,
    pub objectives: Vec<(String, String)>,
    /// One objective: the optimum (analysis units) and its value.
    pub single: Option<(Vec<f64>, f64)>,
    pub two: Option<TwoObjective>,
    pub method: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct TrendResult {
    pub name: String,
    pub output: String,
    pub factor: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub cases: Vec<usize>,
    pub fits: Vec<(Model, Result<TrendFit, String>)>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct AnalysisOutput {
    pub surfaces: Vec<SurfaceResult>,
    pub inverses: Vec<InverseResult>,
    pub optimisations: Vec<OptimiseResult>,
    pub trends: Vec<TrendResult>,
    pub calibrations: Vec<crate::calibrate::CalibrateResult>,
    /// Lines to show the user (skipped analyses and why).
    pub notes: Vec<String>,
}

/// Transformed values of a result row (study factor order).
fn row_x(study: &Study, r: &results::ResultRow) -> Vec<f64> {
    study
        .factors
        .iter()
        .map(|f| f.transform.apply(r.factors.get(&f.name).copied().unwrap_or(f64::NAN)))
        .collect()
}

/// The surfaces' variables reduced to the used ones: the n × n system of an inverse.
struct Reduced<'a> {
    inner: inverse::Surfaces<'a>,
    used: Vec<usize>,
    nfactors: usize,
}

impl Reduced<'_> {
    fn full(&self, x: &[f64]) -> Vec<f64> {
        let mut v = vec![0.0; self.nfactors];
        for (k, &u) in self.used.iter().enumerate() {
            v[u] = x[k];
        }
        v
    }
}

impl System for Reduced<'_> {
    fn dim(&self) -> usize {
        self.used.len()
    }
    fn values(&self, x: &[f64]) -> Vec<f64> {
        self.inner.values(&self.full(x))
    }
    fn jacobian(&self, x: &[f64]) -> Vec<f64> {
        let full = self.inner.jacobian(&self.full(x));
        let n = self.nfactors;
        let mut j = Vec::with_capacity(self.used.len() * self.used.len());
        for i in 0..self.inner.surfaces.len() {
            for &u in &self.used {
                j.push(full[i * n + u]);
            }
        }
        j
    }
}

fn sampled_box(study: &Study, xs: &[Vec<f64>], used: &[usize]) -> Vec<(f64, f64)> {
    let _ = study;
    used.iter()
        .map(|&u| {
            xs.iter().map(|x| x[u]).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
        })
        .collect()
}

/// Runs all analyses. With `confirm`, inverse solutions run a confirmation case each.
pub fn run(
    study: &Study,
    res: &Results,
    confirm: Option<(&Runner, usize)>,
) -> Result<AnalysisOutput, StudyError> {
    let mut out = AnalysisOutput::default();
    let done: Vec<&results::ResultRow> =
        res.rows.iter().filter(|r| r.status == cases::Status::Done).collect();
    if done.is_empty() && !study.analyses.is_empty() {
        return Err(invalid(
            study,
            format!(
                "no case has results yet (0 of {} done): run the study first (`tilth study run {}`)",
                res.rows.len(),
                study.file.display()
            ),
        ));
    }
    // surfaces first: the others refer to them
    for a in &study.analyses {
        let Analysis::Surface(s) = a else { continue };
        let fitted = fit_surface(study, s, res, &done, &mut out.notes)?;
        out.surfaces.push(fitted);
    }
    for a in &study.analyses {
        match a {
            Analysis::Surface(_) => {}
            Analysis::Inverse(v) => {
                let r = inverse_result(study, v, &out.surfaces, confirm, &mut out.notes)?;
                out.inverses.push(r);
            }
            Analysis::Optimise(o) => {
                let r = optimise_result(study, o, &out.surfaces);
                out.optimisations.push(r);
            }
            Analysis::Trend(t) => {
                let r = trend_result(study, t, &done);
                out.trends.push(r);
            }
            Analysis::Calibrate(c) => {
                let r = crate::calibrate::run(study, c, res)?;
                out.calibrations.push(r);
            }
        }
    }
    Ok(out)
}

/// An error of the analysis, named by the study file.
fn invalid(study: &Study, m: String) -> StudyError {
    StudyError::Invalid(format!("{}: {m}", study.file.display()))
}

/// Fits one surface to the done cases that have its output; a note says how many lack it.
fn fit_surface(
    study: &Study,
    s: &SurfaceSpec,
    res: &Results,
    done: &[&results::ResultRow],
    notes: &mut Vec<String>,
) -> Result<SurfaceResult, StudyError> {
    let err = |m: String| invalid(study, m);
    let vars = names(study);
    let terms: Vec<Term> =
        s.terms.iter().map(|t| Term::parse(t, &vars)).collect::<Result<_, _>>().map_err(err)?;
    let mut x = Vec::new();
    let mut y = Vec::new();
    let mut used_cases = Vec::new();
    for r in done {
        if let Some(Some(v)) = r.outputs.get(&s.output) {
            x.push(row_x(study, r));
            y.push(*v);
            used_cases.push(r.case);
        }
    }
    let missing = res.rows.len() - used_cases.len();
    if missing > 0 {
        notes.push(format!(
            "surface {}: {} of {} cases have no {} yet (not done or value missing); fitted to {}",
            s.name,
            missing,
            res.rows.len(),
            s.output,
            used_cases.len()
        ));
    }
    let fit = fit::fit_surface(&vars, &terms, &x, &y)
        .map_err(|e| err(format!("surface {} ({}): {e}", s.name, s.output)))?;
    let used = used_vars(study, s).map_err(err)?;
    Ok(SurfaceResult { name: s.name.clone(), output: s.output.clone(), fit, used, cases: used_cases, x })
}

/// The fitted surface of the given name (checked to exist).
fn surface_named(surfaces: &[SurfaceResult], name: &str) -> SurfaceResult {
    surfaces.iter().find(|s| s.name == name).cloned().expect("checked")
}

/// The factors a set of surfaces uses together (sorted) and the box their cases sampled.
fn used_and_sampled(study: &Study, ss: &[SurfaceResult]) -> (Vec<usize>, Vec<(f64, f64)>) {
    let mut used: Vec<usize> = ss.iter().flat_map(|s| s.used.clone()).collect();
    used.sort();
    used.dedup();
    let all_x: Vec<Vec<f64>> = ss.iter().flat_map(|s| s.x.clone()).collect();
    let sampled = sampled_box(study, &all_x, &used);
    (used, sampled)
}

/// Solves an inverse: the roots in the search box, the chosen one and, with `confirm`, its
/// confirmation run.
fn inverse_result(
    study: &Study,
    v: &InverseSpec,
    surfaces: &[SurfaceResult],
    confirm: Option<(&Runner, usize)>,
    notes: &mut Vec<String>,
) -> Result<InverseResult, StudyError> {
    let vars = names(study);
    let ss: Vec<SurfaceResult> = v.surfaces.iter().map(|n| surface_named(surfaces, n)).collect();
    let (used, sampled) = used_and_sampled(study, &ss);
    let search = search_box(v, &vars, &used, &sampled);
    let scale = residual_scale(&ss);
    let sys = Reduced {
        inner: inverse::Surfaces {
            surfaces: ss.iter().map(|s| &s.fit).collect(),
            targets: v.targets.clone(),
        },
        used: used.clone(),
        nfactors: vars.len(),
    };
    let roots = inverse::solve_all(&sys, &search, &sampled, v.starts.unwrap_or(15), &scale);
    let roots: Vec<RootOut> =
        roots.into_iter().map(|root| RootOut { raw: raw_values(study, &used, &root.x), root }).collect();
    let chosen = choose_root(v, &roots, &sampled, notes);
    let compromise = roots.is_empty().then(|| {
        let predicted = |x: &[f64]| -> Vec<f64> { ss.iter().map(|s| s.fit.eval(&sys.full(x))).collect() };
        let re = |x: &[f64]| relative_error(&predicted(x), &v.targets);
        let (x, re_percent) = optimise::minimise(&re, &sampled, 201);
        let raw = raw_values(study, &used, &x);
        Compromise { predicted: predicted(&x), raw, x, re_percent }
    });
    let at = chosen.map(|k| &roots[k].raw).or(compromise.as_ref().map(|c| &c.raw));
    let confirmation = match (confirm, at) {
        (Some((runner, threads)), Some(raw)) => {
            Some(confirm_run(study, &v.name, raw, &ss, &v.targets, runner, threads)?)
        }
        _ => None,
    };
    Ok(InverseResult {
        name: v.name.clone(),
        surfaces: v.surfaces.clone(),
        targets: v.targets.clone(),
        variables: used.iter().map(|&u| vars[u].clone()).collect(),
        search,
        sampled,
        roots,
        chosen,
        compromise,
        confirmation,
    })
}

/// The raw values (factor units) of the used factors at `x` (analysis units).
fn raw_values(study: &Study, used: &[usize], x: &[f64]) -> BTreeMap<String, f64> {
    used.iter()
        .zip(x)
        .map(|(&u, &x)| (study.factors[u].name.clone(), study.factors[u].transform.invert(x)))
        .collect()
}

/// One output's relative error |value − target| / |target| in percent (a term of Eq. 3.1).
pub fn relative_error_percent(value: f64, target: f64) -> f64 {
    (value - target).abs() / target.abs() * 100.0
}

/// Eq. 3.1: the mean of the outputs' relative errors, in percent.
fn relative_error(values: &[f64], targets: &[f64]) -> f64 {
    let n = values.len().max(1) as f64;
    values.iter().zip(targets).map(|(&v, &t)| relative_error_percent(v, t)).sum::<f64>() / n
}

/// The inverse's search box: `search` where given, else the sampled box widened by
/// `widen` (default 0.5) × its span on each side.
fn search_box(v: &InverseSpec, vars: &[String], used: &[usize], sampled: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let widen = v.widen.unwrap_or(0.5);
    used.iter()
        .zip(sampled)
        .map(|(&u, &(lo, hi))| match v.search.as_ref().and_then(|b| b.get(&vars[u])) {
            Some([a, b]) => (*a, *b),
            None => {
                let span = (hi - lo).max(1e-12);
                (lo - widen * span, hi + widen * span)
            }
        })
        .collect()
}

/// The scale of each surface's residual: the span of its observed values (never zero), so
/// that roots are judged alike for outputs of different sizes.
fn residual_scale(ss: &[SurfaceResult]) -> Vec<f64> {
    ss.iter()
        .map(|s| {
            let (a, b) = s
                .fit
                .observed
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            (b - a).abs().max(s.fit.observed.iter().map(|v| v.abs()).fold(0.0, f64::max) * 1e-6).max(1e-300)
        })
        .collect()
}

/// The root to confirm: `choose` if it is a root's index (else a note and none), else the
/// first inside the sampled box, else the one nearest its centre (in span units).
fn choose_root(
    v: &InverseSpec,
    roots: &[RootOut],
    sampled: &[(f64, f64)],
    notes: &mut Vec<String>,
) -> Option<usize> {
    let centre: Vec<f64> = sampled.iter().map(|(a, b)| 0.5 * (a + b)).collect();
    match v.choose {
        Some(k) if k < roots.len() => Some(k),
        Some(k) => {
            notes.push(format!("inverse {}: choose = {k}, but there are {} roots", v.name, roots.len()));
            None
        }
        None => roots.iter().position(|r| r.root.inside).or_else(|| {
            (0..roots.len()).min_by(|&a, &b| {
                let d = |r: &RootOut| {
                    r.root
                        .x
                        .iter()
                        .zip(&centre)
                        .zip(sampled)
                        .map(|((x, c), (lo, hi))| ((x - c) / (hi - lo).max(1e-12)).powi(2))
                        .sum::<f64>()
                };
                d(&roots[a]).total_cmp(&d(&roots[b]))
            })
        }),
    }
}

/// Optimises on the fitted surfaces in the bounds (default: the sampled box): one
/// objective's optimum, or two objectives' Pareto front and compromises.
fn optimise_result(study: &Study, o: &OptimiseSpec, surfaces: &[SurfaceResult]) -> OptimiseResult {
    let vars = names(study);
    let ss: Vec<SurfaceResult> = o.objectives.iter().map(|ob| surface_named(surfaces, &ob.surface)).collect();
    let (used, sampled) = used_and_sampled(study, &ss);
    let bounds: Vec<(f64, f64)> = used
        .iter()
        .zip(&sampled)
        .map(|(&u, &s)| o.bounds.as_ref().and_then(|b| b.get(&vars[u])).map_or(s, |[a, b]| (*a, *b)))
        .collect();
    let nf = vars.len();
    let full = |x: &[f64]| {
        let mut v = vec![0.0; nf];
        for (k, &u) in used.iter().enumerate() {
            v[u] = x[k];
        }
        v
    };
    let m = o.grid.unwrap_or(201);
    let method = o.method.clone().unwrap_or_else(|| "weighted_sum".into());
    let mut r = OptimiseResult {
        name: o.name.clone(),
        variables: used.iter().map(|&u| vars[u].clone()).collect(),
        bounds: bounds.clone(),
        objectives: o.objectives.iter().map(|ob| (ob.surface.clone(), ob.goal.clone())).collect(),
        single: None,
        two: None,
        method,
    };
    if ss.len() == 1 {
        let sign = if o.objectives[0].goal == "min" { 1.0 } else { -1.0 };
        let f = |x: &[f64]| sign * ss[0].fit.eval(&full(x));
        let (x, v) = optimise::minimise(&f, &bounds, m);
        r.single = Some((x, sign * v));
    } else {
        let f0 = |x: &[f64]| ss[0].fit.eval(&full(x));
        let f1 = |x: &[f64]| ss[1].fit.eval(&full(x));
        let w = o.weights.clone().unwrap_or(vec![0.5, 0.5]);
        let sum = w[0] + w[1];
        r.two = optimise::two_objective(
            [&f0, &f1],
            [o.objectives[0].goal == "min", o.objectives[1].goal == "min"],
            &bounds,
            m,
            [w[0] / sum, w[1] / sum],
        );
    }
    r
}

/// Fits the trend models to the done cases that hold the other factors at their values.
fn trend_result(study: &Study, t: &TrendSpec, done: &[&results::ResultRow]) -> TrendResult {
    let fi = study.factor_index(&t.factor).expect("checked");
    let hold = trend_hold(study, t);
    let mut pts: Vec<(f64, f64, usize)> = done
        .iter()
        .filter(|r| {
            hold.iter()
                .all(|(k, v)| r.factors.get(k).is_some_and(|x| (x - v).abs() <= 1e-9 * v.abs().max(1e-300)))
        })
        .filter_map(|r| r.outputs.get(&t.output).copied().flatten().map(|y| (row_x(study, r)[fi], y, r.case)))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let models: Vec<Model> = match &t.models {
        Some(ms) => ms.iter().map(|m| Model::parse(m).expect("checked")).collect(),
        None => Model::ALL.to_vec(),
    };
    let fits = models.iter().map(|&m| (m, trend::fit(m, &x, &y))).collect();
    TrendResult {
        name: t.name.clone(),
        output: t.output.clone(),
        factor: t.factor.clone(),
        x,
        y,
        cases: pts.iter().map(|p| p.2).collect(),
        fits,
    }
}

/// The other factors' values a trend's cases must have: `hold`, else the OFAT base, else
/// none.
fn trend_hold(study: &Study, t: &TrendSpec) -> BTreeMap<String, f64> {
    match (&t.hold, &study.design) {
        (Some(h), _) => h.clone(),
        (None, crate::spec::DesignKind::Ofat { base }) => study
            .factors
            .iter()
            .zip(base)
            .filter(|(f, _)| f.name != t.factor)
            .map(|(f, b)| (f.name.clone(), *b))
            .collect(),
        _ => BTreeMap::new(),
    }
}

/// Runs (or reuses) the confirmation case of an inverse solution at `raw` (the chosen
/// root's or the compromise's factor values) and its RE (Eq. 3.1).
fn confirm_run(
    study: &Study,
    name: &str,
    raw: &BTreeMap<String, f64>,
    surfaces: &[SurfaceResult],
    targets: &[f64],
    runner: &Runner,
    threads: usize,
) -> Result<Confirmation, StudyError> {
    let values: Vec<Option<f64>> = study.factors.iter().map(|f| raw.get(&f.name).copied()).collect();
    let dir = study.out_dir().join("confirm").join(name);
    let plan = cases::plan_one(
        study,
        &values,
        dir.clone(),
        &format!("{}_confirm_{name}", study.name),
        study.case_seed(study.runs.len()),
    )?;
    let (st, _) = cases::run_case(study, &plan, threads, runner)?;
    let summary = results::read_output_file(&dir, tilth_run::Summary::FILE).ok();
    let mut compared = Vec::new();
    let mut res = Vec::new();
    for (s, &meas) in surfaces.iter().zip(targets) {
        let o = study.outputs.iter().find(|o| o.name == s.output).expect("checked");
        let sim = summary.as_ref().and_then(|j| results::extract(j, &o.path).ok());
        let re = sim.map(|v| relative_error_percent(v, meas));
        if let Some(r) = re {
            res.push(r);
        }
        compared.push((s.output.clone(), sim, meas, re));
    }
    let re_percent =
        (res.len() == surfaces.len() && !res.is_empty()).then(|| res.iter().sum::<f64>() / res.len() as f64);
    Ok(Confirmation {
        dir: dir.display().to_string(),
        values: raw.clone(),
        status: format!("{:?}", st.status).to_lowercase()
            + &st.error.map_or(String::new(), |e| format!(": {e}")),
        compared,
        re_percent,
    })
}
