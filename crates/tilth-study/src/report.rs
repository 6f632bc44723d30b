//! `study_report.md` (with `analysis.json` beside it) and the PNG plots under `plots/`.

use crate::analysis::{
    relative_error_percent, AnalysisOutput, Compromise, Confirmation, InverseResult, OptimiseResult,
    SurfaceResult, TrendResult,
};
use crate::fit::fmt_sig;
use crate::optimise::TwoObjective;
use crate::plot::{self, Mark};
use crate::results::Results;
use crate::spec::{Study, Transform};
use crate::{write_atomic, StudyError};
use plotters::style::RGBColor;
use std::fmt::Write;
use std::path::{Path, PathBuf};

fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), fmt_sig)
}

fn pval(v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(p) if p < 1e-4 => format!("{p:.2e}"),
        Some(p) => format!("{p:.4}"),
    }
}

fn var_label(study: &Study, i: usize) -> String {
    let f = &study.factors[i];
    let base = match &f.unit {
        Some(u) => format!("{} [{u}]", f.name),
        None => f.name.clone(),
    };
    match f.transform {
        Transform::Raw => base,
        t => t.label(&base),
    }
}

fn raw_text(study: &Study, name: &str, v: f64) -> String {
    let f = &study.factors[study.factor_index(name).expect("a factor")];
    format!("{} {}", fmt_sig(v), f.unit.clone().unwrap_or_default()).trim().to_string()
}

fn out_unit(study: &Study, output: &str) -> String {
    study
        .outputs
        .iter()
        .find(|o| o.name == output)
        .and_then(|o| o.unit.clone())
        .map_or(String::new(), |u| format!("[{u}]"))
}

/// Writes the report and plots; returns the report's path. Plot failures (no font) become
/// notes in the report, not errors.
pub fn write(study: &Study, res: &Results, a: &AnalysisOutput) -> Result<PathBuf, StudyError> {
    let out = study.out_dir();
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots).map_err(crate::io(&plots))?;
    let mut notes = a.notes.clone();
    let mut md = String::new();
    let w = &mut md;
    header(study, res, w);
    factor_table(study, w);
    results_table(study, res, w);
    for s in &a.surfaces {
        surface_section(study, s, a, w, &plots, &mut notes);
    }
    for v in &a.inverses {
        inverse_section(study, v, w);
    }
    for o in &a.optimisations {
        optimise_section(study, o, a, w, &plots, &mut notes);
    }
    for t in &a.trends {
        trend_section(study, t, w, &plots, &mut notes);
    }
    for c in &a.calibrations {
        calibration_section(study, c, w, &mut notes);
    }
    if !notes.is_empty() {
        let _ = writeln!(w, "\n## Notes\n");
        for n in &notes {
            let _ = writeln!(w, "- {n}");
        }
    }
    let path = out.join("study_report.md");
    write_atomic(&path, md.as_bytes())?;
    write_atomic(&out.join("analysis.json"), serde_json::to_string_pretty(a).expect("json").as_bytes())?;
    Ok(path)
}

/// Draws the plot `name` under `plots` and links it into the report as `alt`; a plot that
/// cannot be drawn (no font) leaves a note instead of the link.
fn embed(
    w: &mut String,
    notes: &mut Vec<String>,
    plots: &Path,
    name: &str,
    alt: &str,
    draw: impl FnOnce(&Path) -> Result<(), String>,
) {
    let file = plots.join(name);
    match draw(&file) {
        Ok(()) => {
            let _ = writeln!(w, "\n![{alt}](plots/{name})");
        }
        Err(e) => notes.push(format!("plot {}: {e}", file.display())),
    }
}

/// The title, description and one line on the study's files, design and cases.
fn header(study: &Study, res: &Results, w: &mut String) {
    let _ = writeln!(w, "# Study {}\n", study.name);
    if let Some(d) = &study.description {
        let _ = writeln!(w, "{d}\n");
    }
    let done = res.rows.iter().filter(|r| r.status == crate::Status::Done).count();
    let wall: f64 = res.rows.iter().filter_map(|r| r.wall_time_s).sum();
    let _ = writeln!(
        w,
        "Study file `{}`, base scenario `{}`; design {:?}; {} cases, {} done; {:.1} s of case wall time in all.\n",
        study.file.display(),
        study.scenario.display(),
        study.design,
        res.rows.len(),
        done,
        wall
    );
}

/// The factors: units, transform, the scenario keys they set and their levels (or range).
fn factor_table(study: &Study, w: &mut String) {
    let _ = writeln!(
        w,
        "## Factors\n\n| factor | unit | analysed as | scenario keys | levels |\n|---|---|---|---|---|"
    );
    for f in &study.factors {
        let keys: Vec<String> = f
            .sets
            .iter()
            .map(|s| {
                if s.scale == 1.0 {
                    format!("`{}`", s.path)
                } else {
                    format!("`{}` × {}", s.path, s.scale)
                }
            })
            .collect();
        let lv = if f.levels.is_empty() {
            f.range.map_or(String::new(), |(a, b)| format!("{a} … {b}"))
        } else {
            f.levels.iter().map(|v| crate::keypath::fmt_number(*v)).collect::<Vec<_>>().join(", ")
        };
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} |",
            f.name,
            f.unit.clone().unwrap_or_default(),
            f.transform.label(&f.name),
            keys.join(", "),
            lv
        );
    }
}

/// One row a case: status, factor values, outputs and wall time; then the values that
/// could not be read.
fn results_table(study: &Study, res: &Results, w: &mut String) {
    let _ = writeln!(w, "\n## Results\n");
    let mut head = String::from("| case | status |");
    let mut rule = String::from("|---|---|");
    for f in &study.factors {
        head.push_str(&format!(" {} |", f.name));
        rule.push_str("---|");
    }
    for o in &study.outputs {
        head.push_str(&format!(
            " {} {} |",
            o.name,
            o.unit.as_ref().map_or(String::new(), |u| format!("[{u}]"))
        ));
        rule.push_str("---|");
    }
    head.push_str(" wall time [s] |");
    rule.push_str("---|");
    let _ = writeln!(w, "{head}\n{rule}");
    for r in &res.rows {
        let mut line = format!("| {} | {:?} |", r.case, r.status);
        for f in &study.factors {
            line.push_str(&format!(" {} |", crate::keypath::fmt_number(r.factors[&f.name])));
        }
        for o in &study.outputs {
            line.push_str(&format!(" {} |", opt(r.outputs.get(&o.name).copied().flatten())));
        }
        line.push_str(&format!(" {} |", r.wall_time_s.map_or("—".into(), |t| format!("{t:.1}"))));
        let _ = writeln!(w, "{line}");
    }
    if !res.missing.is_empty() {
        let _ = writeln!(w, "\nValues that could not be read:\n");
        for m in &res.missing {
            let _ = writeln!(w, "- {m}");
        }
    }
}

/// An inverse solution: the equations, the boxes, the roots and the confirmation run.
fn inverse_section(study: &Study, v: &InverseResult, w: &mut String) {
    let _ = writeln!(w, "\n## Inverse solution {}\n", v.name);
    let eqs: Vec<String> =
        v.surfaces.iter().zip(&v.targets).map(|(s, t)| format!("{s} = {}", fmt_sig(*t))).collect();
    let _ = writeln!(w, "Solved {} for {} (analysis units).", eqs.join(", "), v.variables.join(", "));
    let bx = |b: &[(f64, f64)]| {
        v.variables
            .iter()
            .zip(b)
            .map(|(n, (a, c))| format!("{n} ∈ [{}, {}]", fmt_sig(*a), fmt_sig(*c)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        w,
        "Search box {}; sampled box {}. Damped Newton from a grid of starts; roots deduplicated.\n",
        bx(&v.search),
        bx(&v.sampled)
    );
    if v.roots.is_empty() {
        let _ = writeln!(w, "No root found in the search box: the surfaces do not reach both targets there.");
    } else {
        roots_table(study, v, w);
    }
    if let Some(c) = &v.compromise {
        compromise_table(study, v, c, w);
    }
    match &v.confirmation {
        Some(c) => confirmation_table(c, w),
        None => {
            let what = if v.compromise.is_some() { "the compromise" } else { "the chosen root" };
            let _ = writeln!(w, "\nNo confirmation run (run `tilth study analyse STUDY --confirm` to simulate {what} and get its RE, Eq. 3.1).");
        }
    }
}

/// The roots of an inverse solution, in analysis and raw units, and how the chosen one is
/// picked.
fn roots_table(study: &Study, v: &InverseResult, w: &mut String) {
    let mut h = String::from("| root |");
    for n in &v.variables {
        h.push_str(&format!(" {n} (analysis) | {n} |"));
    }
    h.push_str(" inside sampled box | max residual | starts |");
    let _ = writeln!(w, "{h}\n|{}", "---|".repeat(4 + 2 * v.variables.len()));
    for (k, r) in v.roots.iter().enumerate() {
        let mut l = format!("| {k}{} |", if Some(k) == v.chosen { " (chosen)" } else { "" });
        for (i, n) in v.variables.iter().enumerate() {
            l.push_str(&format!(" {} | {} |", fmt_sig(r.root.x[i]), raw_text(study, n, r.raw[n])));
        }
        let res_max = r.root.residual.iter().map(|v| v.abs()).fold(0.0, f64::max);
        l.push_str(&format!(
            " {} | {:.1e} | {} |",
            if r.root.inside { "yes" } else { "no" },
            res_max,
            r.root.starts
        ));
        let _ = writeln!(w, "{l}");
    }
    let _ = writeln!(
        w,
        "\nThe chosen root is the `choose` index of the study file if given, else the first inside the sampled box, else the one nearest its centre; discard roots that are not physically realistic by setting `choose`."
    );
}

/// The best compromise of an inverse without a root: where it lies and what the surfaces
/// predict there against the targets.
fn compromise_table(study: &Study, v: &InverseResult, c: &Compromise, w: &mut String) {
    let at: Vec<String> = v
        .variables
        .iter()
        .zip(&c.x)
        .map(|(n, x)| format!("{n} = {} ({} in analysis units)", raw_text(study, n, c.raw[n]), fmt_sig(*x)))
        .collect();
    let _ = writeln!(
        w,
        "\nBest compromise (the least mean relative error, Eq. 3.1, of the surfaces against the targets over the sampled box): {}.\n\n| surface | predicted | target | RE [%] |\n|---|---|---|---|",
        at.join(", ")
    );
    for ((s, p), t) in v.surfaces.iter().zip(&c.predicted).zip(&v.targets) {
        let _ = writeln!(
            w,
            "| {s} | {} | {} | {:.2} |",
            fmt_sig(*p),
            fmt_sig(*t),
            relative_error_percent(*p, *t)
        );
    }
    let _ = writeln!(w, "\nPredicted overall RE: {:.2} %.", c.re_percent);
}

/// The confirmation run's outputs against the targets and the overall RE (Eq. 3.1).
fn confirmation_table(c: &Confirmation, w: &mut String) {
    let _ = writeln!(
        w,
        "\nConfirmation run in `{}` ({}):\n\n| output | simulated | measured | RE [%] |\n|---|---|---|---|",
        c.dir, c.status
    );
    for (o, sim, meas, re) in &c.compared {
        let _ = writeln!(
            w,
            "| {o} | {} | {} | {} |",
            opt(*sim),
            fmt_sig(*meas),
            re.map_or("—".into(), |r| format!("{r:.2}"))
        );
    }
    let _ = writeln!(
        w,
        "\nOverall RE (Eq. 3.1, N = {}): {}",
        c.compared.len(),
        c.re_percent.map_or("—".into(), |r| format!("{r:.2} %"))
    );
}

/// An optimisation: objectives, box and the optimum (one objective) or the Pareto front
/// and its two compromises (two).
fn optimise_section(
    study: &Study,
    o: &OptimiseResult,
    a: &AnalysisOutput,
    w: &mut String,
    plots: &Path,
    notes: &mut Vec<String>,
) {
    let _ = writeln!(w, "\n## Optimisation {}\n", o.name);
    let goals: Vec<String> = o.objectives.iter().map(|(s, g)| format!("{g} {s}")).collect();
    let bx: Vec<String> = o
        .variables
        .iter()
        .zip(&o.bounds)
        .map(|(n, (a, b))| format!("{} ≤ {n} ≤ {}", fmt_sig(*a), fmt_sig(*b)))
        .collect();
    let _ = writeln!(
        w,
        "Objectives: {}; box {} (analysis units), on the fitted surfaces.\n",
        goals.join(", "),
        bx.join(", ")
    );
    if let Some((x, v)) = &o.single {
        let xs: Vec<String> =
            o.variables.iter().zip(x).map(|(n, v)| format!("{n} = {}", fmt_sig(*v))).collect();
        let _ = writeln!(
            w,
            "Optimum: {} → {} = {} (grid search, then compass search in the box).",
            xs.join(", "),
            o.objectives[0].0,
            fmt_sig(*v)
        );
    }
    if let Some(t) = &o.two {
        pareto_section(study, o, t, a, w, plots, notes);
    }
}

/// Two objectives: the size of the Pareto front, the weighted-sum and desirability
/// compromises (the chosen one marked) and the front's plot.
fn pareto_section(
    study: &Study,
    o: &OptimiseResult,
    t: &TwoObjective,
    a: &AnalysisOutput,
    w: &mut String,
    plots: &Path,
    notes: &mut Vec<String>,
) {
    let pt = |p: &crate::optimise::ParetoPoint| {
        let xs: Vec<String> =
            o.variables.iter().zip(&p.x).map(|(n, v)| format!("{n} = {}", fmt_sig(*v))).collect();
        format!(
            "{} → {} = {}, {} = {}",
            xs.join(", "),
            o.objectives[0].0,
            fmt_sig(p.f[0]),
            o.objectives[1].0,
            fmt_sig(p.f[1])
        )
    };
    let _ = writeln!(w, "Pareto front: {} non-dominated points of the grid.\n", t.front.len());
    let _ = writeln!(
        w,
        "- normalised weighted sum (weights {:.3}, {:.3}; each objective scaled to [0, 1] over the front){}: {}",
        t.weights[0],
        t.weights[1],
        if o.method == "weighted_sum" { " — **chosen**" } else { "" },
        pt(&t.weighted_sum)
    );
    let _ = writeln!(
        w,
        "- desirability (linear, best/worst over the box, geometric mean D = {:.3}){}: {}",
        t.desirability_value,
        if o.method == "desirability" { " — **chosen**" } else { "" },
        pt(&t.desirability)
    );
    let front: Vec<(f64, f64)> = t.front.iter().map(|p| (p.f[0], p.f[1])).collect();
    let marks = [
        Mark {
            x: t.weighted_sum.f[0],
            y: t.weighted_sum.f[1],
            label: "weighted sum".into(),
            colour: RGBColor(213, 94, 0),
        },
        Mark {
            x: t.desirability.f[0],
            y: t.desirability.f[1],
            label: "desirability".into(),
            colour: RGBColor(0, 158, 115),
        },
    ];
    let fl = |k: usize| {
        let s = &o.objectives[k].0;
        let out = a.surfaces.iter().find(|x| &x.name == s).map(|x| x.output.clone()).unwrap_or_default();
        format!("{s}: {out} {} ({})", out_unit(study, &out), o.objectives[k].1)
    };
    embed(w, notes, plots, &format!("pareto_{}.png", o.name), "Pareto front", |file| {
        plot::pareto(file, &format!("Pareto front — {}", o.name), &fl(0), &fl(1), &front, &marks)
    });
}

/// A trend: the models' fits to the one-factor sweep and, with two points or more, the plot.
fn trend_section(study: &Study, t: &TrendResult, w: &mut String, plots: &Path, notes: &mut Vec<String>) {
    let fi = study.factor_index(&t.factor).expect("checked");
    let _ = writeln!(w, "\n## Trend {}: {} against {}\n", t.name, t.output, var_label(study, fi));
    let _ = writeln!(
        w,
        "{} point{} (case{} {}).\n",
        t.x.len(),
        if t.x.len() == 1 { "" } else { "s" },
        if t.cases.len() == 1 { "" } else { "s" },
        t.cases.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(w, "| model | fit | R² |\n|---|---|---|");
    let mut curves = Vec::new();
    let (x0, x1) = t.x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    for (m, f) in &t.fits {
        match f {
            Ok(f) => {
                let _ = writeln!(w, "| {} | {} | {:.4} |", m.name(), f.formula, f.r2);
                let pts: Vec<(f64, f64)> = (0..=100)
                    .map(|i| x0 + (x1 - x0) * i as f64 / 100.0)
                    .map(|x| (x, m.eval(&f.params, x)))
                    .collect();
                curves.push((format!("{} (R² = {:.3})", m.name(), f.r2), pts));
            }
            Err(e) => {
                let _ = writeln!(w, "| {} | not fitted: {e} | — |", m.name());
            }
        }
    }
    let pts: Vec<(f64, f64)> = t.x.iter().copied().zip(t.y.iter().copied()).collect();
    if pts.len() >= 2 {
        embed(w, notes, plots, &format!("trend_{}.png", t.name), "trend", |file| {
            plot::trend(
                file,
                &format!("{} — {}", t.name, t.output),
                &var_label(study, fi),
                &format!("{} {}", t.output, out_unit(study, &t.output)),
                &pts,
                &curves,
            )
        });
    }
}

/// A calibration: per layer the picked case, the calibrated value and whether the file took
/// it; a value at the sweep's bound is flagged (the minimum may lie beyond the sweep).
fn calibration_section(
    study: &Study,
    c: &crate::calibrate::CalibrateResult,
    w: &mut String,
    notes: &mut Vec<String>,
) {
    let _ = writeln!(w, "\n## Calibration {}: {} at the lowest |{}|\n", c.name, c.factor, c.output);
    let _ = writeln!(w, "File: `{}`.\n", c.file);
    let _ = writeln!(
        w,
        "| layer | cases done | case | {} | {} {} | at the sweep's bound | written |\n|---|---|---|---|---|---|---|",
        c.factor,
        c.output,
        out_unit(study, &c.output)
    );
    for p in &c.picks {
        let _ = writeln!(
            w,
            "| {} | {} of {} | {} | {} | {} | {} | {} |",
            p.layer,
            p.done,
            p.cases,
            p.case.map_or("—".into(), |k| k.to_string()),
            p.value.map_or("—".into(), |v| raw_text(study, &c.factor, v)),
            opt(p.output),
            if p.at_bound { "yes" } else { "no" },
            if p.written { "yes" } else { "no" }
        );
        if p.at_bound {
            notes.push(format!(
                "calibration {}: {}'s lowest |{}| is at the sweep's bound ({}): the minimum may lie outside the swept levels",
                c.name,
                p.layer,
                c.output,
                p.value.map_or("—".into(), |v| raw_text(study, &c.factor, v))
            ));
        }
        if !p.written {
            notes.push(format!(
                "calibration {}: {} not written ({} of {} cases done)",
                c.name, p.layer, p.done, p.cases
            ));
        }
    }
}

/// A fitted surface: its equation, coefficients, ANOVA, the parity plot and, in two
/// variables, the contour map.
fn surface_section(
    study: &Study,
    s: &SurfaceResult,
    a: &AnalysisOutput,
    w: &mut String,
    plots: &Path,
    notes: &mut Vec<String>,
) {
    let f = &s.fit;
    let _ = writeln!(w, "\n## Surface {}: {}\n", s.name, s.output);
    let vars: Vec<String> =
        s.used.iter().map(|&u| format!("{} = {}", study.factors[u].name, var_label(study, u))).collect();
    let _ = writeln!(w, "Variables: {}. Least squares (QR) over {} cases.\n", vars.join(", "), f.n);
    let _ = writeln!(w, "    {}\n", f.equation(&s.output));
    let _ = writeln!(
        w,
        "R² = {:.6}, adjusted R² = {}, residual df = {}.\n",
        f.r2,
        f.adj_r2.map_or("—".into(), |v| format!("{v:.6}")),
        f.df_residual
    );
    let _ = writeln!(w, "| term | coefficient | std. error | t | p |\n|---|---|---|---|---|");
    for k in 0..f.terms.len() {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} |",
            f.terms[k].label,
            fmt_sig(f.coef[k]),
            opt(f.se[k]),
            opt(f.t[k]),
            pval(f.p[k])
        );
    }
    let _ = writeln!(w, "\nANOVA (sequential, type I: each term after those above it):\n\n| source | df | SS | MS | F | p |\n|---|---|---|---|---|---|");
    for r in &f.anova {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} |",
            r.source,
            r.df,
            fmt_sig(r.ss),
            opt(r.ms),
            opt(r.f),
            pval(r.p)
        );
    }
    let unit = out_unit(study, &s.output);
    embed(w, notes, plots, &format!("parity_{}.png", s.name), "fitted vs simulated", |file| {
        plot::parity(
            file,
            &format!("{} — fitted against simulated", s.name),
            &format!("{} {unit}", s.output),
            &f.observed,
            &f.fitted,
        )
    });
    if s.used.len() == 2 {
        let (u, v) = (s.used[0], s.used[1]);
        let c = contour_points(study, s, a);
        let nf = study.factors.len();
        let eval = |x: f64, y: f64| {
            let mut p = vec![0.0; nf];
            p[u] = x;
            p[v] = y;
            f.eval(&p)
        };
        embed(w, notes, plots, &format!("contour_{}.png", s.name), "response surface", |file| {
            plot::contour(
                file,
                &format!("{} — {} {unit}", s.name, s.output),
                &var_label(study, u),
                &var_label(study, v),
                &eval,
                c.xr,
                c.yr,
                &c.pts,
                &c.marks,
            )
        });
    }
}

/// What the contour map of a surface in two variables shows: its cases and the roots of the
/// inverse solutions that use it, and the padded box around them all.
fn contour_points(study: &Study, s: &SurfaceResult, a: &AnalysisOutput) -> ContourPoints {
    let (u, v) = (s.used[0], s.used[1]);
    let pts: Vec<(f64, f64)> = s.x.iter().map(|x| (x[u], x[v])).collect();
    let (mut xr, mut yr) =
        (crate::plot_span(pts.iter().map(|p| p.0)), crate::plot_span(pts.iter().map(|p| p.1)));
    // include inverse roots and optima that use this surface
    let mut marks = Vec::new();
    for inv in a.inverses.iter().filter(|i| i.surfaces.contains(&s.name)) {
        let iu = inv.variables.iter().position(|n| *n == study.factors[u].name);
        let iv = inv.variables.iter().position(|n| *n == study.factors[v].name);
        let (Some(iu), Some(iv)) = (iu, iv) else { continue };
        for (k, r) in inv.roots.iter().enumerate() {
            marks.push(Mark {
                x: r.root.x[iu],
                y: r.root.x[iv],
                label: format!("{} root {k}", inv.name),
                colour: RGBColor(213, 94, 0),
            });
        }
        if let Some(c) = &inv.compromise {
            marks.push(Mark {
                x: c.x[iu],
                y: c.x[iv],
                label: format!("{} best compromise", inv.name),
                colour: RGBColor(0, 114, 178),
            });
        }
    }
    for m in &marks {
        xr = (xr.0.min(m.x), xr.1.max(m.x));
        yr = (yr.0.min(m.y), yr.1.max(m.y));
    }
    let pad = |(a, b): (f64, f64)| {
        let d = if b > a { 0.05 * (b - a) } else { 1.0 };
        (a - d, b + d)
    };
    ContourPoints { pts, marks, xr: pad(xr), yr: pad(yr) }
}

/// The points, marks and box of a contour map (see [`contour_points`]).
struct ContourPoints {
    pts: Vec<(f64, f64)>,
    marks: Vec<Mark>,
    xr: (f64, f64),
    yr: (f64, f64),
}
