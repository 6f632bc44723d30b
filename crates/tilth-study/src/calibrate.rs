//! `type = "calibrate"`: per level of a grouping factor (a soil layer's target, say), the
//! case whose output is lowest in absolute value (an RE) gives the calibrated value of
//! another factor (σ), which is written into the named `[[layer]]` tables of a
//! calibrated-parameters file that scenarios read by reference (`pb_from`). The file's
//! comments, order and other keys are kept; only the calibrated key, `re_pct` and the
//! provenance keys of the picked layers change.

use crate::results::{ResultRow, Results};
use crate::spec::{CalibrateSpec, Study};
use crate::{cases, StudyError};
use serde::Serialize;

/// One group's pick.
#[derive(Clone, Debug, Serialize)]
pub struct Pick {
    /// The `[[layer]]` name written.
    pub layer: String,
    /// The grouping factor's level (`None` without a group).
    pub group_level: Option<f64>,
    /// Cases of the group, and how many are done.
    pub cases: usize,
    pub done: usize,
    /// The picked case, its calibrated value (raw units) and its output.
    pub case: Option<usize>,
    pub value: Option<f64>,
    pub output: Option<f64>,
    /// The value is the lowest or highest level swept: the minimum may lie outside.
    pub at_bound: bool,
    /// Written into the file (all the group's cases done).
    pub written: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct CalibrateResult {
    pub name: String,
    pub output: String,
    pub factor: String,
    pub file: String,
    pub picks: Vec<Pick>,
}

/// Checked with the study: the output, the factors, one layer name per group level.
pub fn check(study: &Study, c: &CalibrateSpec) -> Result<(), String> {
    if !study.outputs.iter().any(|o| o.name == c.minimise) {
        return Err(format!("minimise = \"{}\": no such [[output]]", c.minimise));
    }
    let factor = |name: &str, key: &str| {
        study.factor_index(name).ok_or_else(|| {
            let names: Vec<&str> = study.factors.iter().map(|f| f.name.as_str()).collect();
            format!("{key} = \"{name}\": no such factor (factors: {})", names.join(", "))
        })
    };
    let fi = factor(&c.factor, "factor")?;
    if study.factors[fi].levels.is_empty() {
        return Err(format!("factor = \"{}\": a calibrated factor needs levels", c.factor));
    }
    let groups = match &c.group {
        Some(g) => {
            let gi = factor(g, "group")?;
            if gi == fi {
                return Err(format!("group = \"{g}\": the group must be another factor than factor"));
            }
            study.factors[gi].levels.len()
        }
        None => 1,
    };
    if c.layers.len() != groups {
        return Err(format!(
            "layers: {} name(s) for {groups} group(s) (one per level of {}, in level order)",
            c.layers.len(),
            c.group.as_deref().map_or("the study: no group".to_string(), |g| format!("factor \"{g}\""))
        ));
    }
    if c.file.trim().is_empty() {
        return Err("file = \"\": name the calibrated-parameters file".into());
    }
    Ok(())
}

/// Picks per group and writes the picks whose groups are complete into the file.
pub fn run(study: &Study, c: &CalibrateSpec, res: &Results) -> Result<CalibrateResult, StudyError> {
    let fi = study.factor_index(&c.factor).expect("checked");
    let levels = &study.factors[fi].levels;
    let (lo, hi) = levels.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300);
    let group_levels: Vec<Option<f64>> = match &c.group {
        Some(g) => {
            study.factors[study.factor_index(g).expect("checked")].levels.iter().map(|&v| Some(v)).collect()
        }
        None => vec![None],
    };
    let mut picks = Vec::new();
    for (layer, gl) in c.layers.iter().zip(&group_levels) {
        let in_group = |r: &&ResultRow| match (gl, &c.group) {
            (Some(v), Some(g)) => r.factors.get(g).is_some_and(|x| same(*x, *v)),
            _ => true,
        };
        let rows: Vec<&ResultRow> = res.rows.iter().filter(in_group).collect();
        let done: Vec<(&ResultRow, f64)> = rows
            .iter()
            .filter(|r| r.status == cases::Status::Done)
            .filter_map(|r| r.outputs.get(&c.minimise).copied().flatten().map(|y| (*r, y)))
            .filter(|(_, y)| y.is_finite())
            .collect();
        // lowest |output|; ties to the lower case number (the rows are in case order)
        let best = done.iter().fold(None::<(&ResultRow, f64)>, |b, &(r, y)| match b {
            Some((_, by)) if by.abs() <= y.abs() => b,
            _ => Some((r, y)),
        });
        let value = best.and_then(|(r, _)| r.factors.get(&c.factor).copied());
        picks.push(Pick {
            layer: layer.clone(),
            group_level: *gl,
            cases: rows.len(),
            done: done.len(),
            case: best.map(|(r, _)| r.case),
            value,
            output: best.map(|(_, y)| y),
            at_bound: value.is_some_and(|v| levels.len() > 1 && (same(v, lo) || same(v, hi))),
            written: false,
        });
    }
    let path = crate::resolve_relative(&study.file, &c.file);
    let complete: Vec<usize> =
        (0..picks.len()).filter(|&i| picks[i].value.is_some() && picks[i].done == picks[i].cases).collect();
    if !complete.is_empty() {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            StudyError::Invalid(format!(
                "{}: analysis {}: cannot read the calibrated-parameters file {}: {e}",
                study.file.display(),
                c.name,
                path.display()
            ))
        })?;
        let unit = study.factors[fi].unit.as_deref().unwrap_or("");
        let edited = write_picks(&text, c, unit, &study.name, &picks, &complete).map_err(|m| {
            StudyError::Invalid(format!(
                "{}: analysis {}: {}: {m}",
                study.file.display(),
                c.name,
                path.display()
            ))
        })?;
        crate::write_atomic(&path, edited.as_bytes())?;
        for &i in &complete {
            picks[i].written = true;
        }
    }
    Ok(CalibrateResult {
        name: c.name.clone(),
        output: c.minimise.clone(),
        factor: c.factor.clone(),
        file: path.display().to_string(),
        picks,
    })
}

/// The file's text with the picked layers' key (`c.key`, default the factor's name),
/// `re_pct` and provenance replaced.
fn write_picks(
    text: &str,
    c: &CalibrateSpec,
    unit: &str,
    study: &str,
    picks: &[Pick],
    which: &[usize],
) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| e.to_string())?;
    let layers = doc
        .get_mut("layer")
        .and_then(|l| l.as_array_of_tables_mut())
        .ok_or("no [[layer]] tables to write into")?;
    let key = c.key.as_deref().unwrap_or(&c.factor);
    for &i in which {
        let p = &picks[i];
        let names: Vec<String> =
            layers.iter().filter_map(|t| t.get("name")?.as_str().map(str::to_string)).collect();
        let t = layers
            .iter_mut()
            .find(|t| t.get("name").and_then(|n| n.as_str()) == Some(p.layer.as_str()))
            .ok_or_else(|| format!("no [[layer]] named \"{}\" (layers: {})", p.layer, names.join(", ")))?;
        let v = p.value.expect("complete picks have a value");
        let written =
            if unit.is_empty() { toml_edit::value(v) } else { toml_edit::value(format!("{v} {unit}")) };
        t[key] = written;
        t["re_pct"] = toml_edit::value(p.output.expect("complete picks have an output").abs());
        t["calibrated_by"] = toml_edit::value(format!("study {study}, case {}", p.case.expect("picked")));
        t["at_sweep_bound"] = toml_edit::value(p.at_bound);
    }
    Ok(doc.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> CalibrateSpec {
        CalibrateSpec {
            name: "sigma".into(),
            minimise: "RE".into(),
            factor: "sigma".into(),
            group: Some("T_M".into()),
            layers: vec!["L1".into(), "L2".into()],
            file: "cal.toml".into(),
            key: None,
        }
    }

    #[test]
    fn the_picked_layers_change_and_the_rest_of_the_file_is_kept() {
        let text = "# header comment\n[[layer]]\nname = \"L1\"\ndepth = [\"0 mm\", \"50 mm\"]\nsigma = \"1.5e5 Pa\"  # placeholder\nre_pct = nan\n\n[[layer]]\nname = \"L2\"\nsigma = \"1.5e5 Pa\"\nre_pct = nan\n";
        let pick = |layer: &str, case, value, output, at_bound| Pick {
            layer: layer.into(),
            group_level: None,
            cases: 3,
            done: 3,
            case: Some(case),
            value: Some(value),
            output: Some(output),
            at_bound,
            written: false,
        };
        let picks = [pick("L1", 4, 130000.0, -3.69, false), pick("L2", 9, 200000.0, 87.05, true)];
        let out = write_picks(text, &spec(), "Pa", "ch6", &picks, &[0]).unwrap();
        assert!(out.starts_with("# header comment\n"), "{out}");
        let v: toml::Value = toml::from_str(&out).unwrap();
        let l = v["layer"].as_array().unwrap();
        assert_eq!(l[0]["sigma"].as_str(), Some("130000 Pa"));
        assert_eq!(l[0]["re_pct"].as_float(), Some(3.69));
        assert_eq!(l[0]["calibrated_by"].as_str(), Some("study ch6, case 4"));
        assert_eq!(l[0]["at_sweep_bound"].as_bool(), Some(false));
        assert_eq!(l[0]["depth"].as_array().unwrap().len(), 2);
        // L2 was not asked for: untouched
        assert_eq!(l[1]["sigma"].as_str(), Some("1.5e5 Pa"));
        assert!(l[1]["re_pct"].as_float().unwrap().is_nan());
        // a layer the file lacks is named in the error
        let e = write_picks(text, &spec(), "Pa", "ch6", &[pick("L9", 1, 1.0, 1.0, false)], &[0]).unwrap_err();
        assert!(e.contains("no [[layer]] named \"L9\"") && e.contains("L1, L2"), "{e}");
    }
}
