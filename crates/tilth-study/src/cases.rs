//! Cases: the scenario of each, its run directory `<study>/cases/case_NNN/`, its
//! `status.json` (the truth about that case, written only by whoever runs it, so Slurm tasks
//! and MPI ranks never write the same file), and `manifest.json`, the study-wide view
//! rebuilt from the status files. A case is done when its status says so for the same
//! scenario text and its `summary.json` exists; everything else is run (again) — resumed
//! from the case's own checkpoint when it was cut off while running.

use crate::keypath::{self, NewValue};
use crate::spec::Study;
use crate::{io, write_atomic, StudyError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Instant, SystemTime, UNIX_EPOCH};
use toml_edit::{DocumentMut, Item, Value};

/// One case ready to run: its values, seed, directory and scenario text.
#[derive(Clone, Debug)]
pub struct CasePlan {
    pub index: usize,
    /// Raw factor values (study order).
    pub values: Vec<f64>,
    pub seed: Option<u64>,
    pub dir: PathBuf,
    pub scenario_text: String,
    /// FNV-1a of `scenario_text`: a done case counts only for the text it ran.
    pub hash: String,
    /// (key path, value as written) of every override.
    pub overrides: Vec<(String, String)>,
}

impl CasePlan {
    pub fn scenario_path(&self) -> PathBuf {
        self.dir.join("scenario.toml")
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Pending,
    Running,
    Done,
    Failed,
    /// Stopped before its end (Ctrl-C, `--stop-at`): continues from its checkpoint.
    Interrupted,
}

/// `status.json` of a case.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CaseStatus {
    pub case: usize,
    pub status: Status,
    pub values: BTreeMap<String, f64>,
    pub seed: Option<u64>,
    pub scenario_hash: String,
    pub error: Option<String>,
    pub wall_time_s: Option<f64>,
    pub started_unix_s: Option<f64>,
    pub finished_unix_s: Option<f64>,
    pub threads: Option<usize>,
    pub host: Option<String>,
}

/// What a runner is asked to do: run `scenario` (or continue from `resume`, or start it
/// from the study's fork checkpoint `from`) into `dir` with `threads` threads, writing
/// `summary.json` there — or, with `stop_before`, stop when that stage is about to begin
/// (the study's fork run).
#[derive(Clone, Debug, Default)]
pub struct CaseJob {
    pub index: usize,
    pub scenario: PathBuf,
    pub dir: PathBuf,
    pub threads: usize,
    pub resume: Option<PathBuf>,
    pub from: Option<PathBuf>,
    pub stop_before: Option<String>,
}

/// Why a case run failed; its message becomes the case's `error` in `status.json`.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The simulation failed.
    #[error("{0}")]
    Run(#[from] tilth_run::RunError),
    /// Another runner's failure (a stand-in runner in tests), as its message.
    #[error("{0}")]
    Other(String),
}

/// Runs one case: [`Simulator`] (the run library), or any `Fn(&CaseJob) -> Result<(), E>`
/// with a printable error (stand-ins in tests).
pub trait CaseRunner: Sync {
    fn run(&self, job: &CaseJob) -> Result<(), CaseError>;
}

impl<F, E> CaseRunner for F
where
    F: Fn(&CaseJob) -> Result<(), E> + Sync,
    E: std::fmt::Display,
{
    fn run(&self, job: &CaseJob) -> Result<(), CaseError> {
        self(job).map_err(|e| CaseError::Other(e.to_string()))
    }
}

/// Runs a case with the simulator (tilth-run) in its own pool of `job.threads` threads,
/// quietly, to its end. A study's Ctrl-C ends the process (see the CLI), so no stop flag
/// is set here; a case cut off resumes from its checkpoint on the next run.
pub struct Simulator;

impl CaseRunner for Simulator {
    fn run(&self, job: &CaseJob) -> Result<(), CaseError> {
        let start = match (&job.resume, &job.from) {
            (Some(c), _) => tilth_run::Start::Resume(c.clone()),
            (None, Some(c)) => {
                tilth_run::Start::Fork { checkpoint: c.clone(), scenario: job.scenario.clone() }
            }
            (None, None) => tilth_run::Start::Scenario(job.scenario.clone()),
        };
        let threads = job.threads.max(1);
        // the case folder holds the study's scenario and status: the study owns it
        let opts = tilth_run::RunOptions {
            out: Some(job.dir.clone()),
            existing: tilth_run::Existing::Managed,
            stop_before: job.stop_before.clone(),
            ..tilth_run::RunOptions::new(threads)
        };
        tilth_run::with_threads(threads, || tilth_run::run(start, opts, &mut tilth_run::Silent))??;
        Ok(())
    }
}

/// The runner argument of the functions here.
pub type Runner<'a> = dyn CaseRunner + 'a;

pub fn fnv1a(text: &str) -> String {
    format!("{:016x}", tilth_engine::hash::fnv1a64(text.as_bytes()))
}

fn now_unix() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// `case_007`: at least three digits, more when the study has ≥ 1000 cases.
pub fn case_name(index: usize, count: usize) -> String {
    let width = count.saturating_sub(1).to_string().len().max(3);
    format!("case_{index:0width$}")
}

/// `to` relative to the folder `from` when both are on the same root; else `to` absolute.
fn relative_to(from: &Path, to: &Path) -> PathBuf {
    let (Ok(from), Ok(to)) = (std::path::absolute(from), std::path::absolute(to)) else {
        return to.to_path_buf();
    };
    fn norm(p: &Path) -> Vec<Component<'_>> {
        let mut out: Vec<Component> = Vec::new();
        for c in p.components() {
            match c {
                Component::CurDir => {}
                Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                    out.pop();
                }
                c => out.push(c),
            }
        }
        out
    }
    let (f, t) = (norm(&from), norm(&to));
    if f.first() != t.first() {
        return to;
    }
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut r = PathBuf::new();
    for _ in common..f.len() {
        r.push("..");
    }
    for c in &t[common..] {
        r.push(c.as_os_str());
    }
    r
}

/// Re-points relative file names (keys `file` or `*_file`) from the base scenario's folder
/// to the case directory, where the case's scenario lives.
fn repoint_files(item: &mut Item, base: &Path, case_dir: &Path) {
    match item {
        Item::Table(t) => repoint_table(t, base, case_dir),
        Item::ArrayOfTables(a) => {
            for t in a.iter_mut() {
                repoint_table(t, base, case_dir);
            }
        }
        Item::Value(Value::InlineTable(t)) => {
            for (k, v) in t.iter_mut() {
                if is_file_key(&k) {
                    repoint_value(v, base, case_dir);
                }
            }
        }
        _ => {}
    }
}

fn is_file_key(k: &str) -> bool {
    k == "file" || k.ends_with("_file")
}

/// The file keys of one table, and those of the tables inside it.
fn repoint_table(t: &mut toml_edit::Table, base: &Path, case_dir: &Path) {
    for (k, v) in t.iter_mut() {
        if is_file_key(&k) {
            if let Some(v) = v.as_value_mut() {
                repoint_value(v, base, case_dir);
                continue;
            }
        }
        repoint_files(v, base, case_dir);
    }
}

/// A relative file name, re-pointed from `base`'s folder to `case_dir`; comments kept.
fn repoint_value(v: &mut Value, base: &Path, case_dir: &Path) {
    if let Some(s) = v.as_str() {
        if !Path::new(s).is_absolute() {
            let target = crate::resolve_relative(base, s);
            let rel = relative_to(case_dir, &target);
            let decor = v.decor().clone();
            *v = Value::from(rel.to_string_lossy().to_string());
            *v.decor_mut() = decor;
        }
    }
}

/// The value a factor level writes at one key.
pub fn new_value(f: &crate::spec::Factor, level: f64, scale: f64) -> NewValue {
    let v = level * scale;
    match &f.unit {
        Some(u) => NewValue::Quantity(v, u.clone()),
        None if f.integer => NewValue::Integer(v.round() as i64),
        None => NewValue::Number(v),
    }
}

fn read_base(study: &Study) -> Result<DocumentMut, StudyError> {
    let base_text = std::fs::read_to_string(&study.scenario).map_err(|e| {
        StudyError::Invalid(format!(
            "{}: study.scenario: cannot read {}: {e}",
            study.file.display(),
            study.scenario.display()
        ))
    })?;
    base_text.parse().map_err(|e| {
        StudyError::Invalid(format!(
            "{}: the scenario {} is not valid TOML: {e}",
            study.file.display(),
            study.scenario.display()
        ))
    })
}

/// One case's scenario from the base document: `values[f]` = `None` leaves factor f as the
/// scenario has it.
fn build(
    study: &Study,
    base: &DocumentMut,
    index: usize,
    values: &[Option<f64>],
    dir: PathBuf,
    name: &str,
    seed: Option<u64>,
) -> Result<CasePlan, StudyError> {
    let mut doc = base.clone();
    let mut overrides = Vec::new();
    for (f, level) in study.factors.iter().zip(values) {
        let Some(level) = *level else { continue };
        for s in &f.sets {
            let v = new_value(f, level, s.scale);
            keypath::set(&mut doc, &s.path, &v, s.create).map_err(|e| {
                StudyError::Invalid(format!(
                    "{}: factor {} (scenario {}): {e}",
                    study.file.display(),
                    f.name,
                    study.scenario.display()
                ))
            })?;
            overrides.push((s.path.text.clone(), keypath::get_text(&doc, &s.path).unwrap_or_default()));
        }
    }
    let set_sim = |doc: &mut DocumentMut, key: &str, v: Value| {
        if !doc.contains_key("simulation") {
            doc.insert("simulation", Item::Table(toml_edit::Table::new()));
        }
        if let Some(t) = doc["simulation"].as_table_like_mut() {
            let decor = t.get(key).and_then(Item::as_value).map(|o| o.decor().clone());
            let mut v = v;
            if let Some(d) = decor {
                *v.decor_mut() = d;
            }
            t.insert(key, Item::Value(v));
        }
    };
    set_sim(&mut doc, "name", Value::from(name));
    if let Some(s) = seed {
        set_sim(&mut doc, "seed", Value::from(s as i64));
        overrides.push(("simulation.seed".into(), s.to_string()));
    }
    repoint_files(doc.as_item_mut(), &study.scenario, &dir);
    let shown: Vec<String> = study
        .factors
        .iter()
        .zip(values)
        .filter_map(|(f, v)| {
            v.map(|v| {
                format!(
                    "{} = {}{}",
                    f.name,
                    keypath::fmt_number(v),
                    f.unit.as_ref().map_or(String::new(), |u| format!(" {u}"))
                )
            })
        })
        .collect();
    let header = format!(
        "# {name}: study {} ({}), written by `tilth study` from {}\n# {}\n",
        study.name,
        study.file.display(),
        study.scenario.display(),
        shown.join(", ")
    );
    let text = header + &doc.to_string();
    Ok(CasePlan {
        index,
        values: values.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
        seed,
        dir,
        hash: fnv1a(&text),
        scenario_text: text,
        overrides,
    })
}

/// Builds every case's scenario text in memory (nothing is written). Errors name the study
/// file, the factor, the key path and what exists there.
pub fn plan(study: &Study) -> Result<Vec<CasePlan>, StudyError> {
    let base = read_base(study)?;
    let out = study.out_dir();
    let n = study.runs.len();
    (0..n)
        .map(|index| {
            let values: Vec<Option<f64>> = study.runs[index].iter().map(|v| Some(*v)).collect();
            let name = format!("{}_{}", study.name, case_name(index, n));
            build(
                study,
                &base,
                index,
                &values,
                out.join("cases").join(case_name(index, n)),
                &name,
                study.case_seed(index),
            )
        })
        .collect()
}

/// A single extra case (a confirmation run) outside the design, in `dir`.
pub fn plan_one(
    study: &Study,
    values: &[Option<f64>],
    dir: PathBuf,
    name: &str,
    seed: Option<u64>,
) -> Result<CasePlan, StudyError> {
    let base = read_base(study)?;
    build(study, &base, study.runs.len(), values, dir, name, seed)
}

/// Parses and checks every case's scenario with the scene loader (nothing runs).
pub fn validate(plans: &[CasePlan]) -> Result<(), StudyError> {
    let mut errors = Vec::new();
    for p in plans {
        if let Err(e) = tilth_scene::parse(&p.scenario_text, &p.scenario_path().display().to_string()) {
            errors.push(format!("case {}: {e}", p.index));
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(StudyError::Invalid(format!(
            "{} case scenario(s) do not load:\n{}",
            errors.len(),
            errors.join("\n")
        )))
    }
}

pub fn read_status(dir: &Path) -> Option<CaseStatus> {
    let text = std::fs::read_to_string(dir.join("status.json")).ok()?;
    serde_json::from_str(&text).ok()
}

fn write_status(dir: &Path, s: &CaseStatus) -> Result<(), StudyError> {
    write_atomic(&dir.join("status.json"), serde_json::to_string_pretty(s).expect("serialisable").as_bytes())
}

fn fresh_status(study: &Study, p: &CasePlan, status: Status) -> CaseStatus {
    CaseStatus {
        case: p.index,
        status,
        values: study
            .factors
            .iter()
            .zip(&p.values)
            .filter(|(_, v)| v.is_finite())
            .map(|(f, v)| (f.name.clone(), *v))
            .collect(),
        seed: p.seed,
        scenario_hash: p.hash.clone(),
        error: None,
        wall_time_s: None,
        started_unix_s: None,
        finished_unix_s: None,
        threads: None,
        host: None,
    }
}

/// Whether the case has finished for exactly this scenario text.
pub fn is_done(p: &CasePlan) -> bool {
    read_status(&p.dir).is_some_and(|s| s.status == Status::Done && s.scenario_hash == p.hash)
        && p.dir.join("summary.json").exists()
}

/// Writes the case scenarios that are not done and the manifest. A done case whose
/// scenario changed (the study or base scenario was edited) is an error: its results would
/// no longer belong to the study.
pub fn prepare(study: &Study, plans: &[CasePlan]) -> Result<(), StudyError> {
    let mut stale = Vec::new();
    for p in plans {
        if let Some(s) = read_status(&p.dir) {
            if s.status == Status::Done && s.scenario_hash != p.hash {
                stale.push(format!("{} ({})", p.index, p.dir.display()));
            }
        }
    }
    if !stale.is_empty() {
        return Err(StudyError::Invalid(format!(
            "{}: the scenario of finished case(s) {} changed since they ran (the study file or its base \
             scenario was edited). Delete those case folders to run them again, or give the study a new name.",
            study.file.display(),
            stale.join(", ")
        )));
    }
    for p in plans {
        if !is_done(p) {
            let path = p.scenario_path();
            if std::fs::read_to_string(&path).ok().as_deref() != Some(p.scenario_text.as_str()) {
                write_atomic(&path, p.scenario_text.as_bytes())?;
            }
        }
    }
    write_manifest(study, plans)?;
    Ok(())
}

/// Runs one case unless it is done. Returns its status afterwards and whether it ran.
pub fn run_case(
    study: &Study,
    p: &CasePlan,
    threads: usize,
    runner: &Runner,
) -> Result<(CaseStatus, bool), StudyError> {
    if is_done(p) {
        return Ok((read_status(&p.dir).expect("done"), false));
    }
    std::fs::create_dir_all(&p.dir).map_err(io(&p.dir))?;
    let path = p.scenario_path();
    if std::fs::read_to_string(&path).ok().as_deref() != Some(p.scenario_text.as_str()) {
        write_atomic(&path, p.scenario_text.as_bytes())?;
    }
    let previous = read_status(&p.dir);
    let ckpt = p.dir.join("checkpoint.tcp");
    // cut off while running (crash, Ctrl-C, wall-time limit): continue from its checkpoint
    let resume = match &previous {
        Some(s)
            if s.scenario_hash == p.hash
                && matches!(s.status, Status::Running | Status::Interrupted)
                && ckpt.exists() =>
        {
            Some(ckpt.clone())
        }
        _ => None,
    };
    if resume.is_none() {
        let _ = std::fs::remove_file(p.dir.join("summary.json"));
    }
    let mut st = fresh_status(study, p, Status::Running);
    st.started_unix_s = Some(now_unix());
    st.threads = Some(threads);
    st.host = std::env::var("HOSTNAME")
        .ok()
        .or_else(|| std::fs::read_to_string("/etc/hostname").ok().map(|h| h.trim().to_string()));
    write_status(&p.dir, &st)?;
    let from = match (&resume, &study.fork_before) {
        (None, Some(_)) => Some(ensure_fork(study, p, threads, runner)?),
        _ => None,
    };
    let t0 = Instant::now();
    let job = CaseJob {
        index: p.index,
        scenario: path,
        dir: p.dir.clone(),
        threads,
        resume,
        from,
        ..Default::default()
    };
    let r = runner.run(&job);
    st.wall_time_s = Some(t0.elapsed().as_secs_f64());
    st.finished_unix_s = Some(now_unix());
    match r {
        Ok(()) if p.dir.join("summary.json").exists() => st.status = Status::Done,
        Ok(()) => {
            st.status = Status::Interrupted;
            st.error =
                Some("stopped before its end; run the study again to continue from the checkpoint".into());
        }
        Err(e) => {
            st.status = Status::Failed;
            st.error = Some(e.to_string());
        }
    }
    write_status(&p.dir, &st)?;
    Ok((st, true))
}

/// The folder of a forked study's shared run (`study.fork_before`): beside the case
/// folders, so the file names the study re-pointed into a case's scenario hold there too.
pub fn fork_dir(study: &Study) -> PathBuf {
    study.out_dir().join("cases").join("fork")
}

/// The fork's checkpoint when its run has stopped before the stage `study.fork_before`
/// with the scenario text `text`.
pub fn fork_ready(study: &Study, text: &str) -> Option<PathBuf> {
    let ckpt = fork_dir(study).join("checkpoint.tcp");
    let (h, _) = tilth_run::checkpoint::read(&ckpt).ok()?;
    let want = tilth_scene::parse(text, "fork.toml")
        .ok()?
        .stages
        .iter()
        .position(|s| Some(&s.name) == study.fork_before.as_ref())?;
    (!h.stage_started && h.stage == want && h.scenario_text == text).then_some(ckpt)
}

/// The checkpoint case `p` of a forked study starts from: the run of `p`'s own scenario up
/// to the stage `study.fork_before`, made once in [`fork_dir`] (continued when it was cut
/// off; made again when the scenario of its stages changed). Each case's start checks its
/// earlier stages against the fork's (`tilth_run::Start::Fork`), so a factor that changes
/// them fails that case by name instead of borrowing another setting's bed.
pub fn ensure_fork(
    study: &Study,
    p: &CasePlan,
    threads: usize,
    runner: &Runner,
) -> Result<PathBuf, StudyError> {
    let stage = study.fork_before.clone().expect("a forked study");
    let dir = fork_dir(study);
    let path = dir.join("scenario.toml");
    // the fork is the run of the first case that needs it; its text stays, so later cases
    // whose earlier stages agree with it start there
    let name = path.display().to_string();
    let key = |t: &str| {
        let sc = tilth_scene::parse(t, &name).ok()?;
        sc.stages.iter().position(|s| s.name == stage).map(|k| sc.fork_key(k))
    };
    let want = key(&p.scenario_text);
    let text = std::fs::read_to_string(&path).ok().filter(|t| want.is_some() && key(t) == want);
    if let Some(t) = &text {
        if let Some(ckpt) = fork_ready(study, t) {
            return Ok(ckpt);
        }
    }
    let ckpt = dir.join("checkpoint.tcp");
    // cut off while running: continue it; else (none, or of stages that changed) start afresh
    let resume = text.as_ref().filter(|_| ckpt.exists()).map(|_| ckpt.clone());
    if resume.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        write_atomic(&path, p.scenario_text.as_bytes())?;
    }
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    let job = CaseJob {
        index: p.index,
        scenario: path,
        dir: dir.clone(),
        threads,
        resume,
        stop_before: Some(stage.clone()),
        ..Default::default()
    };
    runner
        .run(&job)
        .map_err(|e| StudyError::Invalid(format!("the study's fork run ({}) failed: {e}", dir.display())))?;
    fork_ready(study, &text).ok_or_else(|| {
        StudyError::Invalid(format!(
            "the study's fork run ({}) did not stop before stage '{stage}' (see its log.txt); run the study again to continue it",
            dir.display()
        ))
    })
}

/// A forked study's cases must agree on everything the stages before `fork_before` depend
/// on (`Scenario::fork_key`); the error names the cases that do not and the stage.
pub fn check_fork(study: &Study, plans: &[CasePlan]) -> Result<(), StudyError> {
    let Some(stage) = &study.fork_before else { return Ok(()) };
    let mut first: Option<(usize, String)> = None;
    let mut differ = Vec::new();
    for p in plans {
        let Ok(sc) = tilth_scene::parse(&p.scenario_text, &p.scenario_path().display().to_string()) else {
            continue;
        };
        let Some(k) = sc.stages.iter().position(|s| &s.name == stage) else {
            let names: Vec<&str> = sc.stages.iter().map(|s| s.name.as_str()).collect();
            return Err(StudyError::Invalid(format!(
                "{}: study.fork_before = \"{stage}\": the scenario has no such stage (stages: {})",
                study.file.display(),
                names.join(", ")
            )));
        };
        if k == 0 {
            return Err(StudyError::Invalid(format!(
                "{}: study.fork_before = \"{stage}\" is the first stage: there is nothing to share; name a later stage",
                study.file.display()
            )));
        }
        let key = sc.fork_key(k);
        match &first {
            None => first = Some((p.index, key)),
            Some((_, k0)) if *k0 != key => differ.push(p.index.to_string()),
            Some(_) => {}
        }
    }
    if let (Some((i0, _)), false) = (&first, differ.is_empty()) {
        return Err(StudyError::Invalid(format!(
            "{}: study.fork_before = \"{stage}\": case(s) {} differ from case {i0} in what the stages before '{stage}' \
             depend on, so they cannot start from one run: a factor may set only what the stages from '{stage}' on use",
            study.file.display(),
            differ.join(", ")
        )));
    }
    Ok(())
}

/// The manifest entry of one case.
#[derive(Clone, Debug, Serialize)]
pub struct ManifestCase {
    pub case: usize,
    pub dir: String,
    pub values: BTreeMap<String, f64>,
    pub seed: Option<u64>,
    pub overrides: Vec<(String, String)>,
    pub status: Status,
    pub error: Option<String>,
    pub wall_time_s: Option<f64>,
}

/// Rebuilds `manifest.json` from the cases' status files.
pub fn write_manifest(study: &Study, plans: &[CasePlan]) -> Result<Vec<ManifestCase>, StudyError> {
    let out = study.out_dir();
    let mut cases = Vec::new();
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for p in plans {
        let s = read_status(&p.dir).filter(|s| s.scenario_hash == p.hash);
        let mut status = s.as_ref().map_or(Status::Pending, |s| s.status);
        if status == Status::Done && !p.dir.join("summary.json").exists() {
            status = Status::Pending;
        }
        *counts
            .entry(match status {
                Status::Pending => "pending",
                Status::Running => "running",
                Status::Done => "done",
                Status::Failed => "failed",
                Status::Interrupted => "interrupted",
            })
            .or_default() += 1;
        cases.push(ManifestCase {
            case: p.index,
            dir: relative_to(&out, &p.dir).display().to_string(),
            values: study.factors.iter().zip(&p.values).map(|(f, v)| (f.name.clone(), *v)).collect(),
            seed: p.seed,
            overrides: p.overrides.clone(),
            status,
            error: s.as_ref().and_then(|s| s.error.clone()),
            wall_time_s: s.as_ref().and_then(|s| s.wall_time_s),
        });
    }
    let factors: Vec<serde_json::Value> = study
        .factors
        .iter()
        .map(|f| {
            serde_json::json!({
                "name": f.name, "unit": f.unit, "transform": f.transform,
                "keys": f.sets.iter().map(|s| serde_json::json!({"key": s.path.text, "scale": s.scale})).collect::<Vec<_>>(),
            })
        })
        .collect();
    let m = serde_json::json!({
        "study": study.name,
        "study_file": study.file.display().to_string(),
        "scenario": study.scenario.display().to_string(),
        "design": format!("{:?}", study.design),
        "factors": factors,
        "counts": counts,
        "updated_unix_s": now_unix(),
        "cases": cases,
    });
    write_atomic(&out.join("manifest.json"), serde_json::to_string_pretty(&m).expect("json").as_bytes())?;
    Ok(cases)
}

/// A one-line description of a case's factor values: `K_s = 1e4 N/m, K_rs = 9.7 N/m`.
pub fn describe_values(study: &Study, values: &[f64]) -> String {
    study
        .factors
        .iter()
        .zip(values)
        .map(|(f, v)| {
            format!(
                "{} = {}{}",
                f.name,
                keypath::fmt_number(*v),
                f.unit.as_ref().map_or(String::new(), |u| format!(" {u}"))
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// What a local run did.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    pub ran: usize,
    pub skipped: usize,
    pub failed: Vec<(usize, String)>,
    pub interrupted: usize,
}

/// Runs the cases that are not done, `jobs` side by side, each with `threads` threads.
pub fn run_local(
    study: &Study,
    plans: &[CasePlan],
    jobs: usize,
    threads: usize,
    runner: &Runner,
    log: &(dyn Fn(&str) + Sync),
) -> Result<RunSummary, StudyError> {
    prepare(study, plans)?;
    let todo: Vec<&CasePlan> = plans.iter().filter(|p| !is_done(p)).collect();
    let skipped = plans.len() - todo.len();
    if skipped > 0 {
        log(&format!("{skipped} of {} case(s) already done: kept", plans.len()));
    }
    if let (Some(stage), Some(p)) = (&study.fork_before, todo.first()) {
        // once, before the jobs start (side by side they would each make it)
        check_fork(study, plans)?;
        let t0 = Instant::now();
        log(&format!("fork: the stages before '{stage}' run once → {}", fork_dir(study).display()));
        ensure_fork(study, p, threads * jobs.max(1).min(todo.len()), runner)?;
        log(&format!("fork ready in {:.1} s; every case starts from it", t0.elapsed().as_secs_f64()));
    }
    let next = AtomicUsize::new(0);
    let summary = Mutex::new(RunSummary { skipped, ..Default::default() });
    let manifest_lock = Mutex::new(());
    let first_error: Mutex<Option<StudyError>> = Mutex::new(None);
    let total = todo.len();
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(total.max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(p) = todo.get(k) else { break };
                log(&format!(
                    "case {} ({}/{total}) started: {}",
                    p.index,
                    k + 1,
                    describe_values(study, &p.values)
                ));
                match run_case(study, p, threads, runner) {
                    Ok((st, _)) => {
                        let mut sm = summary.lock().expect("lock");
                        let secs = st.wall_time_s.unwrap_or(0.0);
                        match st.status {
                            Status::Done => {
                                sm.ran += 1;
                                log(&format!("case {} done in {secs:.1} s", p.index));
                            }
                            Status::Interrupted => {
                                sm.interrupted += 1;
                                log(&format!("case {} stopped after {secs:.1} s (checkpoint kept)", p.index));
                            }
                            _ => {
                                let e = st.error.clone().unwrap_or_default();
                                log(&format!("case {} FAILED after {secs:.1} s: {e}", p.index));
                                sm.failed.push((p.index, e));
                            }
                        }
                    }
                    Err(e) => {
                        first_error.lock().expect("lock").get_or_insert(e);
                        break;
                    }
                }
                let _g = manifest_lock.lock().expect("lock");
                if let Err(e) = write_manifest(study, plans) {
                    first_error.lock().expect("lock").get_or_insert(e);
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().expect("lock") {
        return Err(e);
    }
    write_manifest(study, plans)?;
    Ok(summary.into_inner().expect("lock"))
}
