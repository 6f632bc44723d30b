//! `tilth study` with the real simulator on the tiny study (studies/tiny.toml, seconds):
//! local jobs, resuming, the Slurm array run task by task, collect and analyse.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::tilth;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// studies/tiny.toml and its scenario copied to a fresh folder; returns the study file.
fn tiny(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tilth-cli-study-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("tiny")).unwrap();
    std::fs::copy(repo().join("studies/tiny/drop.toml"), d.join("tiny/drop.toml")).unwrap();
    std::fs::copy(repo().join("studies/tiny.toml"), d.join("tiny.toml")).unwrap();
    d.join("tiny.toml")
}

fn ok(c: &mut Command) -> String {
    let o = c.output().unwrap();
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr)
}

#[test]
fn local_jobs_and_slurm_tasks_give_the_same_results_and_reruns_skip_done_cases() {
    // serial-ish: two jobs of one thread
    let a = tiny("local");
    let out = ok(tilth().args(["study", "run", a.to_str().unwrap(), "--jobs", "2", "--threads", "2"]));
    assert!(out.contains("ran 6 case(s)"), "{out}");
    let dir_a = a.parent().unwrap().join("tiny_drop");
    let csv_a = std::fs::read_to_string(dir_a.join("results.csv")).unwrap();
    assert_eq!(csv_a.lines().count(), 7, "{csv_a}");
    assert!(csv_a.lines().skip(1).all(|l| l.contains(",done,") && !l.ends_with(',')), "{csv_a}");
    let case0 = dir_a.join("cases/case_000");
    for f in ["scenario.toml", "summary.json", "status.json", "log.txt"] {
        assert!(case0.join(f).is_file(), "{f}");
    }
    // a rerun repeats nothing; after deleting one case's status it reruns just that one
    let out = ok(tilth().args(["study", "run", a.to_str().unwrap()]));
    assert!(out.contains("6 of 6 case(s) already done") && out.contains("ran 0 case(s)"), "{out}");
    std::fs::remove_file(dir_a.join("cases/case_004/status.json")).unwrap();
    let before = std::fs::metadata(case0.join("summary.json")).unwrap().modified().unwrap();
    let out = ok(tilth().args(["study", "run", a.to_str().unwrap()]));
    assert!(out.contains("5 of 6 case(s) already done") && out.contains("case 4 done"), "{out}");
    assert_eq!(std::fs::metadata(case0.join("summary.json")).unwrap().modified().unwrap(), before);
    assert_eq!(
        std::fs::read_to_string(dir_a.join("results.csv")).unwrap(),
        csv_a,
        "same seeds, same results"
    );

    // the Slurm array: emit, then run each task's command as Slurm would
    let b = tiny("slurm");
    let script_path = ok(tilth().args(["study", "emit-slurm", b.to_str().unwrap(), "--cpus-per-task", "1"]));
    let script_path = PathBuf::from(script_path.lines().next().unwrap().trim());
    let script = std::fs::read_to_string(&script_path).unwrap();
    assert!(
        script.contains("#SBATCH --array=0-5\n") && script.contains("#SBATCH --cpus-per-task=1\n"),
        "{script}"
    );
    let cmd = script.lines().find(|l| l.contains(" study run-case ")).unwrap();
    let manifest = b.parent().unwrap().join("tiny_drop/manifest.json");
    assert!(manifest.is_file(), "emit-slurm writes the manifest");
    for task in 0..6 {
        let st = Command::new("bash")
            .args(["-c", cmd])
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_CPUS_PER_TASK", "1")
            .current_dir(b.parent().unwrap())
            .output()
            .unwrap();
        assert!(st.status.success(), "task {task}: {}", String::from_utf8_lossy(&st.stderr));
    }
    ok(tilth().args(["study", "collect", b.to_str().unwrap()]));
    let csv_b = std::fs::read_to_string(b.parent().unwrap().join("tiny_drop/results.csv")).unwrap();
    assert_eq!(csv_a, csv_b, "Slurm tasks and local jobs agree");
    // a task for a finished case does nothing; one past the end is a clear error
    let out = ok(tilth().args(["study", "run-case", b.to_str().unwrap(), "--case", "2"]));
    assert!(out.contains("already done"), "{out}");
    let o = tilth().args(["study", "run-case", b.to_str().unwrap(), "--case", "6"]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("the study has 6 cases (0 to 5)"));

    // analyse writes the report
    let out = ok(tilth().args(["study", "analyse", b.to_str().unwrap()]));
    let report = PathBuf::from(out.lines().last().unwrap().trim());
    let md = std::fs::read_to_string(report).unwrap();
    assert!(md.contains("## Surface floor_load") && md.contains("| residual | 2 |"), "{md}");
}

#[test]
fn dry_run_lists_the_cases_and_checks_their_scenarios() {
    let a = tiny("dry");
    let out = ok(tilth().args(["study", "run", a.to_str().unwrap(), "--dry-run"]));
    assert!(
        out.contains("6 cases") && out.contains("case_005 [to run]: kn = 80000 N/m, damp = 0.7"),
        "{out}"
    );
    assert!(
        out.contains("contact[materials=soil,soil].ks = \"80000 N/m\"\n")
            && out.contains("all 6 case scenarios load"),
        "{out}"
    );
    assert!(!a.parent().unwrap().join("tiny_drop/cases").exists(), "a dry run writes no cases");
    // a level the scene loader refuses (damping must be below 1) is reported per case
    let t = std::fs::read_to_string(&a).unwrap().replace("levels = [0.2, 0.7]", "levels = [0.2, 1.5]");
    std::fs::write(&a, t).unwrap();
    let o = tilth().args(["study", "run", a.to_str().unwrap(), "--dry-run"]).output().unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("3 case scenario(s) do not load") && e.contains("case 1:") && e.contains("damp"),
        "{e}"
    );
}

#[test]
fn analyse_before_any_case_has_run_says_so() {
    let a = tiny("no-results");
    let o = tilth().args(["study", "analyse", a.to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("no case has results yet (0 of 6 done)") && e.contains("tilth study run"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
}

/// `study.fork_before`: the stages before the named one run once in `cases/fork/`, every
/// case starts from its checkpoint and ends in the state of its own scenario run from the
/// start; a factor of the shared stages is refused by name before anything runs.
#[test]
fn a_forked_study_runs_the_shared_stages_once_and_each_case_ends_as_its_own_run() {
    let file = tiny("fork");
    let d = file.parent().unwrap().to_path_buf();
    // the drop in two stages; the factor is the second stage's damping
    let drop = std::fs::read_to_string(d.join("tiny/drop.toml")).unwrap().replace(
        "duration = \"0.25 s\"",
        "duration = \"0.03 s\"\n\n[[stage]]\nname = \"rest\"\nduration = \"0.01 s\"\ndamp = [{ material = \"soil\", damp = 0.7 }]",
    );
    std::fs::write(d.join("tiny/drop.toml"), drop).unwrap();
    let study = |factor_key: &str| {
        format!(
            "[study]\nname = \"forked\"\nscenario = \"tiny/drop.toml\"\nseed = 11\nseeds = \"common\"\nfork_before = \"rest\"\n\n\
             [[factor]]\nname = \"damp\"\nset = [{{ key = \"{factor_key}\" }}]\nlevels = [0.1, 0.9]\n\n\
             [design]\ntype = \"full_factorial\"\n\n[[output]]\nname = \"KE\"\nunit = \"J\"\npath = \"kinetic_energy_j\"\n"
        )
    };
    std::fs::write(&file, study("stage[name=rest].damp[0].damp")).unwrap();
    let f = file.to_str().unwrap();
    let out = ok(tilth().args(["study", "run", "--dry-run", f]));
    assert!(out.contains("every case starts from one run of the stages before 'rest'"), "{out}");
    let out = ok(tilth().args(["study", "run", f, "--jobs", "2", "--threads", "2"]));
    assert!(out.contains("fork ready") && out.contains("ran 2 case(s)"), "{out}");
    let cases = d.join("forked/cases");
    let fork_log = std::fs::read_to_string(cases.join("fork/log.txt")).unwrap();
    assert!(fork_log.contains("stopped before stage 'rest'"), "{fork_log}");
    let hash = |dir: &Path| {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        s["state_hash"].as_str().unwrap().to_string()
    };
    let mut hashes = Vec::new();
    for c in ["case_000", "case_001"] {
        let log = std::fs::read_to_string(cases.join(c).join("log.txt")).unwrap();
        assert!(log.contains("fork/checkpoint.tcp") && !log.contains("stage 'drop'"), "{log}");
        // the same case scenario from the start, in one run
        let whole = d.join(format!("whole_{c}"));
        ok(tilth()
            .args(["run", cases.join(c).join("scenario.toml").to_str().unwrap(), "--quiet", "--out"])
            .arg(&whole));
        assert_eq!(hash(&cases.join(c)), hash(&whole), "{c}");
        hashes.push(hash(&whole));
    }
    assert_ne!(hashes[0], hashes[1], "the factor acts after the fork");
    // a factor of the shared stage: refused before anything runs, naming the cases and stage
    std::fs::write(&file, study("material[0].damp")).unwrap();
    let o = tilth().args(["study", "run", "--dry-run", f]).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("case(s) 1 differ from case 0 in what the stages before 'rest'"),
        "{e}"
    );
}
