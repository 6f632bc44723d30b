//! Outputs picked from each case's `summary.json` by key path, gathered into `results.csv`
//! and `results.json` in the study folder.
//!
//! Paths use the one key-path syntax of the study ([`crate::keypath`]): dotted keys, `[i]`
//! indexes an array, `[name=disc]` selects the array element whose `"name"` is `disc` —
//! `tools[name=disc].draft_n.mean`, `final_walls[name=bin.zmin].force_n[2]`. Deprecated
//! alias (studies written before the selector): a key applied to an array selects the
//! element of that name, the longest run of segments that names one
//! (`tools.disc.draft_n.mean`, `final_walls.bin.zmin.force_n[2]`).

use crate::cases::{self, CasePlan, Status};
use crate::keypath::{KeyPath, PathError, Seg};
use crate::spec::Study;
use crate::{write_atomic, StudyError};
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

fn describe(v: &Value) -> String {
    match v {
        Value::Object(m) => {
            format!("an object with keys {}", m.keys().cloned().collect::<Vec<_>>().join(", "))
        }
        Value::Array(a) => {
            let names: Vec<&str> = a.iter().filter_map(|e| e.get("name").and_then(Value::as_str)).collect();
            if names.is_empty() {
                format!("an array of {} elements", a.len())
            } else {
                format!("an array of {} elements named {}", a.len(), names.join(", "))
            }
        }
        Value::Null => "null (not computed for this run)".into(),
        v => format!("the value {v}"),
    }
}

/// Whether the array element `e` has `key` equal to `values` (one string, or a list of
/// strings compared order-insensitively), as [`crate::keypath`] selectors do.
fn selected(e: &Value, key: &str, values: &[String]) -> bool {
    let mut have: Vec<String> = match e.get(key) {
        Some(Value::String(s)) => vec![s.clone()],
        Some(Value::Array(a)) => a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect(),
        _ => return false,
    };
    let mut want = values.to_vec();
    have.sort();
    want.sort();
    have == want
}

/// The deprecated alias: the longest run of key segments from `k` that names an element
/// of `a`; returns it, the next segment and the name.
fn by_name<'a>(a: &'a [Value], segs: &[Seg], k: usize) -> Option<(&'a Value, usize, String)> {
    let mut found = None;
    let mut name = String::new();
    for (j, seg) in segs.iter().enumerate().skip(k) {
        let Seg::Key(s) = seg else { break };
        if j > k {
            name.push('.');
        }
        name.push_str(s);
        if let Some(e) = a.iter().find(|e| e.get("name").and_then(Value::as_str) == Some(name.as_str())) {
            found = Some((e, j + 1, name.clone()));
        }
    }
    found
}

/// The number at `path` in `json`; errors say where the path stopped and what is there.
pub fn extract(json: &Value, path: &str) -> Result<f64, PathError> {
    let segs = KeyPath::parse(path)?.segs;
    let mut cur = json;
    let mut at = String::from("(top)");
    let mut k = 0;
    let err = |m: String| Err(PathError(m));
    while k < segs.len() {
        match (&segs[k], cur) {
            (Seg::Index(i), Value::Array(a)) => {
                let Some(e) = a.get(*i) else {
                    return err(format!("{at} has no element [{i}]: it is {}", describe(cur)));
                };
                cur = e;
                at.push_str(&format!("[{i}]"));
                k += 1;
            }
            (Seg::Select { key, values }, Value::Array(a)) => {
                let Some(e) = a.iter().find(|e| selected(e, key, values)) else {
                    return err(format!(
                        "{at} has no element with {key} = {}: it is {}",
                        values.join(","),
                        describe(cur)
                    ));
                };
                cur = e;
                at.push_str(&format!("[{key}={}]", values.join(",")));
                k += 1;
            }
            (Seg::Key(key), Value::Object(m)) => {
                let Some(e) = m.get(key) else {
                    return err(format!("{at} has no key \"{key}\": it is {}", describe(cur)));
                };
                cur = e;
                at = if at == "(top)" { key.clone() } else { format!("{at}.{key}") };
                k += 1;
            }
            (Seg::Key(key), Value::Array(a)) => {
                let Some((e, next, name)) = by_name(a, &segs, k) else {
                    return err(format!("{at} has no element named \"{key}\": it is {}", describe(cur)));
                };
                cur = e;
                at.push_str(&format!(".{name}"));
                k = next;
            }
            (Seg::Index(i), v) => {
                return err(format!("{at} is not an array (for [{i}]): it is {}", describe(v)))
            }
            (Seg::Select { key, .. }, v) => {
                return err(format!("{at} is not an array (to select by {key}): it is {}", describe(v)))
            }
            (Seg::Key(key), v) => return err(format!("{at} has no key \"{key}\": it is {}", describe(v))),
        }
    }
    match cur {
        Value::Number(n) => n.as_f64().ok_or_else(|| PathError(format!("{at} is not a finite number"))),
        v => err(format!("{at} is {}, not a number", describe(v))),
    }
}

/// A case's output file as JSON. `summary.json` is read as the run library's typed
/// [`tilth_run::Summary`] (its schema checked); a file that is not a full summary (written
/// by another program, or a stand-in runner in tests) is read as plain JSON.
pub(crate) fn read_output_file(dir: &Path, file: &str) -> Result<Value, String> {
    if file == tilth_run::Summary::FILE {
        if let Ok(s) = tilth_run::Summary::read(dir) {
            return Ok(serde_json::to_value(&s).expect("a summary converts to JSON"));
        }
    }
    let path = dir.join(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// One case's row of results.
#[derive(Clone, Debug, Serialize)]
pub struct ResultRow {
    pub case: usize,
    pub seed: Option<u64>,
    pub status: Status,
    /// Raw factor values.
    pub factors: BTreeMap<String, f64>,
    /// `None` where the case is not done or the value is missing.
    pub outputs: BTreeMap<String, Option<f64>>,
    pub wall_time_s: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Results {
    pub study: String,
    pub factors: Vec<String>,
    pub outputs: Vec<String>,
    pub rows: Vec<ResultRow>,
    /// Values that could not be read: "case 3, F_D: …".
    pub missing: Vec<String>,
}

/// Reads every case's outputs and writes `results.csv` and `results.json`.
pub fn collect(study: &Study, plans: &[CasePlan]) -> Result<Results, StudyError> {
    cases::write_manifest(study, plans)?;
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    for p in plans {
        let st = cases::read_status(&p.dir).filter(|s| s.scenario_hash == p.hash);
        let done = cases::is_done(p);
        let status = if done { Status::Done } else { st.as_ref().map_or(Status::Pending, |s| s.status) };
        let mut outputs = BTreeMap::new();
        let mut files: BTreeMap<String, Result<Value, String>> = BTreeMap::new();
        for o in &study.outputs {
            let v = if done {
                let j = files.entry(o.file.clone()).or_insert_with(|| read_output_file(&p.dir, &o.file));
                match j {
                    Ok(j) => match extract(j, &o.path) {
                        Ok(v) => Some(v),
                        Err(e) => {
                            missing.push(format!(
                                "case {}, {} ({} in {}): {e}",
                                p.index, o.name, o.path, o.file
                            ));
                            None
                        }
                    },
                    Err(e) => {
                        missing.push(format!("case {}, {}: {e}", p.index, o.name));
                        None
                    }
                }
            } else {
                None
            };
            outputs.insert(o.name.clone(), v);
        }
        rows.push(ResultRow {
            case: p.index,
            seed: p.seed,
            status,
            factors: study.factors.iter().zip(&p.values).map(|(f, v)| (f.name.clone(), *v)).collect(),
            outputs,
            wall_time_s: st.and_then(|s| s.wall_time_s),
        });
    }
    let res = Results {
        study: study.name.clone(),
        factors: study.factors.iter().map(|f| f.name.clone()).collect(),
        outputs: study.outputs.iter().map(|o| o.name.clone()).collect(),
        rows,
        missing,
    };
    let out = study.out_dir();
    write_atomic(&out.join("results.json"), serde_json::to_string_pretty(&res).expect("json").as_bytes())?;
    write_atomic(&out.join("results.csv"), csv(study, &res).as_bytes())?;
    Ok(res)
}

/// `results.csv`: case, seed, status, factor values (with units in the header), outputs.
/// No timings, so runs on different machines give the same file.
pub fn csv(study: &Study, r: &Results) -> String {
    let named = |name: &str, unit: &Option<String>| match unit {
        Some(u) => format!("{name} [{u}]"),
        None => name.to_string(),
    };
    let mut header = vec!["case".to_string(), "seed".into(), "status".into()];
    header.extend(study.factors.iter().map(|f| named(&f.name, &f.unit)));
    header.extend(study.outputs.iter().map(|o| named(&o.name, &o.unit)));
    let mut w = tilth_measure::csv::writer(Vec::new());
    w.write_record(&header).expect("writing into memory");
    for row in &r.rows {
        let status = serde_json::to_value(row.status).ok().and_then(|v| v.as_str().map(str::to_string));
        let mut fields = vec![row.case.to_string(), row.seed.map_or(String::new(), |x| x.to_string())];
        fields.push(status.unwrap_or_default());
        fields.extend(study.factors.iter().map(|f| row.factors[&f.name].to_string()));
        fields.extend(
            study.outputs.iter().map(|o| row.outputs[&o.name].map_or(String::new(), |v| v.to_string())),
        );
        w.write_record(&fields).expect("writing into memory");
    }
    String::from_utf8(w.into_inner().expect("writing into memory")).expect("UTF-8 fields")
}

/// Reads `results.json` of the study (written by `collect`).
pub fn read(study: &Study) -> Result<Results, StudyError> {
    let path = study.out_dir().join("results.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        StudyError::Invalid(format!(
            "cannot read {} ({e}); run `tilth study collect` (or run) first",
            path.display()
        ))
    })?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| StudyError::Invalid(format!("{}: {e}", path.display())))?;
    let rows = v["rows"]
        .as_array()
        .ok_or_else(|| StudyError::Invalid(format!("{}: no rows", path.display())))?
        .iter()
        .map(|r| -> Result<ResultRow, StudyError> {
            let bad = || StudyError::Invalid(format!("{}: a row is malformed: {r}", path.display()));
            Ok(ResultRow {
                case: r["case"].as_u64().ok_or_else(bad)? as usize,
                seed: r["seed"].as_u64(),
                status: serde_json::from_value(r["status"].clone()).map_err(|_| bad())?,
                factors: serde_json::from_value(r["factors"].clone()).map_err(|_| bad())?,
                outputs: serde_json::from_value(r["outputs"].clone()).map_err(|_| bad())?,
                wall_time_s: r["wall_time_s"].as_f64(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let strings = |k: &str| -> Vec<String> {
        v[k].as_array()
            .map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
            .unwrap_or_default()
    };
    Ok(Results {
        study: study.name.clone(),
        factors: strings("factors"),
        outputs: strings("outputs"),
        rows,
        missing: strings("missing"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_select_by_name_index_and_dotted_names() {
        let j: Value = serde_json::json!({
            "tools": [{"name": "disc", "draft_n": {"mean": 168.4, "std": 2.0}, "lateral_n": null}],
            "final_walls": [{"name": "bin.zmin", "force_n": [0.0, 1.0, 42.5]}],
            "contacts": 12
        });
        assert_eq!(extract(&j, "tools.disc.draft_n.mean").unwrap(), 168.4);
        assert_eq!(extract(&j, "tools[0].draft_n.std").unwrap(), 2.0);
        assert_eq!(extract(&j, "final_walls.bin.zmin.force_n[2]").unwrap(), 42.5);
        assert_eq!(extract(&j, "contacts").unwrap(), 12.0);
        let e = extract(&j, "tools.plate.draft_n.mean").unwrap_err();
        assert!(e.contains("no element named \"plate\"") && e.contains("named disc"), "{e}");
        let e = extract(&j, "tools.disc.lateral_n.mean").unwrap_err();
        assert!(e.contains("null"), "{e}");
        let e = extract(&j, "residue.incorporation_rate_percent").unwrap_err();
        assert!(
            e.contains("(top) has no key \"residue\"") && e.contains("keys contacts, final_walls, tools"),
            "{e}"
        );
        assert!(extract(&j, "tools[3]").unwrap_err().contains("no element [3]"));
    }

    #[test]
    fn one_key_path_syntax_for_outputs_with_selectors() {
        let j: Value = serde_json::json!({
            "tools": [{"name": "plate"}, {"name": "disc", "draft_n": {"mean": 168.4, "std": 2.0}}],
            "final_walls": [{"name": "bin.zmin", "force_n": [0.0, 1.0, 42.5]}],
            "pairs": [{"materials": ["soil", "residue"], "n": 3}]
        });
        assert_eq!(extract(&j, "tools[name=disc].draft_n.mean").unwrap(), 168.4);
        assert_eq!(extract(&j, "final_walls[name=bin.zmin].force_n[2]").unwrap(), 42.5);
        assert_eq!(extract(&j, "pairs[materials=residue,soil].n").unwrap(), 3.0);
        // the selector form and the deprecated alias read the same value
        assert_eq!(
            extract(&j, "tools.disc.draft_n.std").unwrap(),
            extract(&j, "tools[name=disc].draft_n.std").unwrap()
        );
        let e = extract(&j, "tools[name=vane].draft_n.mean").unwrap_err();
        assert!(
            e.contains("tools has no element with name = vane") && e.contains("named plate, disc"),
            "{e}"
        );
        let e = extract(&j, "final_walls[0][name=x]").unwrap_err();
        assert!(e.contains("not an array (to select by name)"), "{e}");
        // the factor-key parser is the one that reads output paths
        assert!(extract(&j, "tools..disc").unwrap_err().contains("an empty key"));
        assert_eq!(
            crate::keypath::KeyPath::parse("tools[name=disc].draft_n.mean").unwrap().segs[1],
            Seg::Select { key: "name".into(), values: vec!["disc".into()] }
        );
    }
}
