//! Studies end to end with a stand-in runner (a known function of the factor values
//! instead of a simulation): case scenarios, seeds, resuming, stale cases, errors,
//! results, analysis and report, the Slurm script.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tilth_study::{cases, results, spec::Study, CaseJob};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A copy of studies/tiny.toml and its scenario in a fresh temporary folder.
fn tiny(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tilth-study-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("tiny")).unwrap();
    std::fs::copy(repo().join("studies/tiny/drop.toml"), d.join("tiny/drop.toml")).unwrap();
    let text = std::fs::read_to_string(repo().join("studies/tiny.toml")).unwrap();
    std::fs::write(d.join("tiny.toml"), edit(text)).unwrap();
    d.join("tiny.toml")
}

/// The stand-in's "physics": outputs as exact functions of kn (log10) and damp.
fn truth(kn: f64, damp: f64) -> (f64, f64) {
    let x = kn.log10();
    (0.5 + 0.25 * x - 0.75 * damp, -3.0 + 0.4 * x + 1.5 * damp - 0.2 * x * damp)
}

/// Reads the case's scenario like the simulator would and writes a summary.json.
fn fake_run(job: &CaseJob) -> Result<(), String> {
    let text = std::fs::read_to_string(&job.scenario).map_err(|e| e.to_string())?;
    let sc = tilth_scene::parse(&text, &job.scenario.display().to_string()).map_err(|e| e.to_string())?;
    let v: toml::Value = toml::from_str(&text).unwrap();
    let kn: f64 = v["contact"][0]["kn"].as_str().unwrap().trim_end_matches(" N/m").parse().unwrap();
    let ks: f64 = v["contact"][0]["ks"].as_str().unwrap().trim_end_matches(" N/m").parse().unwrap();
    assert_eq!(kn, ks, "both keys of the factor are set");
    let damp = v["material"][0]["damp"].as_float().unwrap();
    let (ke, f) = truth(kn, damp);
    let summary = serde_json::json!({
        "scenario": sc.simulation.name, "seed": sc.simulation.seed,
        "kinetic_energy_j": ke, "contacts": 7,
        "final_walls": [{"name": "bin.xmin", "force_n": [0.0, 0.0, 0.0]}, {"name": "bin.zmin", "force_n": [0.0, 0.0, f]}],
    });
    std::fs::write(job.dir.join("summary.json"), serde_json::to_string(&summary).unwrap())
        .map_err(|e| e.to_string())
}

fn quiet(_: &str) {}

/// The KE surface of the stand-in (exact: KE is linear in x and damp).
const KE_SURFACE: &str = r#"
[[analysis]]
type = "surface"
name = "ke"
output = "KE"
terms = ["1", "kn", "damp"]
"#;

/// The inverse `calib` of the floor_load and ke surfaces against the targets F_floor, KE.
fn calib_inverse(floor: f64, ke: f64) -> String {
    format!(
        "\n[[analysis]]\ntype = \"inverse\"\nname = \"calib\"\nsurfaces = [\"floor_load\", \"ke\"]\ntargets = [{floor:?}, {ke:?}]\n"
    )
}

/// Runs every case of a study with the stand-in and collects the results.
fn run_all(file: &Path) -> (Study, tilth_study::results::Results) {
    let study = Study::load(file).unwrap();
    let plans = cases::plan(&study).unwrap();
    cases::run_local(&study, &plans, 2, 1, &fake_run, &quiet).unwrap();
    let res = results::collect(&study, &plans).unwrap();
    (study, res)
}

#[test]
fn case_scenarios_carry_overrides_distinct_seeds_and_load() {
    let file = tiny("plan", |t| t);
    let study = Study::load(&file).unwrap();
    assert_eq!(study.runs.len(), 6, "3 × 2 full factorial");
    let plans = cases::plan(&study).unwrap();
    cases::validate(&plans).unwrap();
    let p = &plans[1]; // kn = 5e3, damp = 0.7
    assert_eq!(p.values, vec![5e3, 0.7]);
    assert!(p.scenario_text.contains("kn = \"5000 N/m\"") && p.scenario_text.contains("ks = \"5000 N/m\""));
    assert!(p.scenario_text.contains("damp = 0.7"));
    // the comments of the base scenario survive
    assert!(p.scenario_text.contains("# a factor of the study (kn and ks together)"));
    let sc = tilth_scene::parse(&p.scenario_text, "x.toml").unwrap();
    assert_eq!(sc.simulation.name, "tiny_drop_case_001");
    let seeds: Vec<u64> = plans.iter().map(|p| p.seed.unwrap()).collect();
    let mut u = seeds.clone();
    u.sort();
    u.dedup();
    assert_eq!(u.len(), 6, "{seeds:?}");
    assert_eq!(sc.simulation.seed, seeds[1]);
    // the same study plans the same seeds
    let again: Vec<u64> = cases::plan(&study).unwrap().iter().map(|p| p.seed.unwrap()).collect();
    assert_eq!(seeds, again);
    // the other contact is untouched
    assert!(p.scenario_text.contains("kn = \"1e5 N/m\""));
}

#[test]
fn bad_key_path_names_the_file_factor_path_and_what_exists() {
    let file = tiny("badpath", |t| t.replace("contact[materials=soil,soil].ks", "contact[5].ks"));
    let study = Study::load(&file).unwrap();
    let e = cases::plan(&study).unwrap_err().to_string();
    assert!(e.contains("tiny.toml") && e.contains("factor kn"), "{e}");
    assert!(e.contains("contact[5].ks") && e.contains("no element [5]"), "{e}");
    assert!(e.contains("an array of 2 tables") && e.contains("materials = [\"soil\", \"steel\"]"), "{e}");
    let file = tiny("badkey", |t| t.replace("material[0].damp", "material[0].dampp"));
    let e = cases::plan(&Study::load(&file).unwrap()).unwrap_err().to_string();
    assert!(e.contains("material[0] has no key \"dampp\"") && e.contains("keys name, density, damp"), "{e}");
    // study-file errors: the key and the allowed values
    let file = tiny("baddesign", |t| t.replace("full_factorial", "fractional"));
    let e = Study::load(&file).unwrap_err().to_string();
    assert!(e.contains("design.type = \"fractional\"") && e.contains("\"orthogonal\", \"lhs\""), "{e}");
    let file = tiny("badterm", |t| t.replace("\"kn*damp\"", "\"kn*speed\""));
    let e = Study::load(&file).unwrap_err().to_string();
    assert!(
        e.contains("floor_load") && e.contains("\"speed\" is not a factor") && e.contains("kn, damp"),
        "{e}"
    );
    let file = tiny("unknownkey", |t| t.replace("[design]\n", "[design]\nsamples_n = 3\n"));
    let e = Study::load(&file).unwrap_err().to_string();
    assert!(e.contains("unknown field `samples_n`"), "{e}");
}

#[test]
fn interrupted_study_resumes_without_repeating_finished_cases() {
    let file = tiny("resume", |t| t);
    let study = Study::load(&file).unwrap();
    let plans = cases::plan(&study).unwrap();
    // first attempt: cases 0–2 finish, 3 is cut off (no summary), 4 fails, then the
    // process "crashes" while 5 runs (status running with a checkpoint left behind)
    let first = |job: &CaseJob| -> Result<(), String> {
        match job.index {
            0..=2 => fake_run(job),
            3 => Ok(()),
            4 => Err("blow-up at t = 0.01 s".into()),
            _ => unreachable!(),
        }
    };
    let todo: Vec<_> = plans[..5].to_vec();
    let s = cases::run_local(&study, &todo, 2, 1, &first, &quiet).unwrap();
    assert_eq!((s.ran, s.interrupted, s.failed.len()), (3, 1, 1), "{s:?}");
    std::fs::create_dir_all(&plans[5].dir).unwrap();
    let running = serde_json::json!({
        "case": 5, "status": "running", "values": {"kn": 8e4, "damp": 0.7}, "seed": plans[5].seed,
        "scenario_hash": plans[5].hash, "error": null, "wall_time_s": null, "started_unix_s": 1.0,
        "finished_unix_s": null, "threads": 1, "host": "x"
    });
    std::fs::write(plans[5].dir.join("status.json"), running.to_string()).unwrap();
    std::fs::write(plans[5].dir.join("checkpoint.tcp"), b"ckpt").unwrap();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study.out_dir().join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["counts"]["done"], 3);
    assert_eq!(m["cases"][4]["status"], "failed");
    assert_eq!(m["cases"][4]["error"], "blow-up at t = 0.01 s");

    // second attempt: only the unfinished cases run; the crashed one resumes
    let calls = Mutex::new(Vec::new());
    let second = |job: &CaseJob| -> Result<(), String> {
        calls.lock().unwrap().push((job.index, job.resume.clone()));
        fake_run(job)
    };
    let s = cases::run_local(&study, &plans, 2, 1, &second, &quiet).unwrap();
    assert_eq!((s.ran, s.skipped), (3, 3));
    let mut calls = calls.into_inner().unwrap();
    calls.sort();
    assert_eq!(calls.iter().map(|c| c.0).collect::<Vec<_>>(), vec![3, 4, 5]);
    assert_eq!(calls[0].1, None, "an interrupted case without a checkpoint starts over");
    assert_eq!(calls[1].1, None, "a failed case starts over");
    assert_eq!(calls[2].1.as_deref(), Some(plans[5].dir.join("checkpoint.tcp").as_path()));
    // a third run does nothing
    let none = |_: &CaseJob| -> Result<(), String> { panic!("nothing is left to run") };
    let s = cases::run_local(&study, &plans, 2, 1, &none, &quiet).unwrap();
    assert_eq!((s.ran, s.skipped), (0, 6));

    let r = results::collect(&study, &plans).unwrap();
    assert!(r.missing.is_empty(), "{:?}", r.missing);
    for row in &r.rows {
        let (ke, f) = truth(row.factors["kn"], row.factors["damp"]);
        assert_eq!(row.outputs["KE"], Some(ke));
        assert_eq!(row.outputs["F_floor"], Some(f));
    }
    let csv = std::fs::read_to_string(study.out_dir().join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(csv.starts_with("case,seed,status,kn [N/m],damp,KE [J],F_floor [N],contacts\n"), "{csv}");

    // editing the base scenario makes the finished cases stale: refused, with the way out
    let base = file.parent().unwrap().join("tiny/drop.toml");
    let t = std::fs::read_to_string(&base).unwrap().replace("fric = 0.5", "fric = 0.4");
    std::fs::write(&base, t).unwrap();
    let e = cases::prepare(&study, &cases::plan(&study).unwrap()).unwrap_err().to_string();
    assert!(e.contains("changed since they ran") && e.contains("Delete those case folders"), "{e}");
}

#[test]
fn analysis_of_a_known_response_recovers_it_and_writes_the_report() {
    let file = tiny("analyse", |t| t);
    let study = Study::load(&file).unwrap();
    let plans = cases::plan(&study).unwrap();
    cases::run_local(&study, &plans, 3, 1, &fake_run, &quiet).unwrap();
    let res = results::collect(&study, &plans).unwrap();
    let a = tilth_study::analysis::run(&study, &results::read(&study).unwrap(), None).unwrap();
    assert_eq!(res.rows.len(), 6);
    let s = &a.surfaces[0];
    // F = −3 + 0.4 x + 1.5 d − 0.2 x d exactly, x = log10 kn
    for (c, e) in s.fit.coef.iter().zip([-3.0, 0.4, 1.5, -0.2]) {
        assert!((c - e).abs() < 1e-9, "{:?}", s.fit.coef);
    }
    assert!((s.fit.r2 - 1.0).abs() < 1e-12);
    // trend at damp = 0.7: F linear in log10 kn with slope 0.4 − 0.14 = 0.26
    let t = &a.trends[0];
    assert_eq!(t.x.len(), 3);
    let lin = t.fits[0].1.as_ref().unwrap();
    assert!((lin.params[1] - 0.26).abs() < 1e-12 && (lin.r2 - 1.0).abs() < 1e-12, "{lin:?}");
    let report = tilth_study::report::write(&study, &res, &a).unwrap();
    let md = std::fs::read_to_string(&report).unwrap();
    assert!(md.contains("## Surface floor_load: F_floor") && md.contains("| kn*damp |"), "{md}");
    assert!(md.contains("ANOVA (sequential, type I"));
    assert!(md.contains("## Trend floor_vs_kn"));
    if tilth_study::plot::font().is_ok() {
        for p in ["parity_floor_load.png", "contour_floor_load.png", "trend_floor_vs_kn.png"] {
            let bytes = std::fs::read(study.out_dir().join("plots").join(p)).unwrap();
            assert_eq!(&bytes[1..4], b"PNG", "{p}");
        }
    }
}

/// The inverse and two-objective analyses from a study file, on a stand-in whose surfaces
/// are known: F_floor = −3 + 0.4x + 1.5d − 0.2xd and KE = 0.5 + 0.25x − 0.75d.
#[test]
fn inverse_and_pareto_from_the_study_file() {
    let extra = calib_inverse(-1.5, 1.2)
        + r#"
[[analysis]]
type = "optimise"
name = "best"
objectives = [{ surface = "floor_load", goal = "max" }, { surface = "ke", goal = "min" }]
grid = 81
"#;
    let file = tiny("inverse", |t| t + KE_SURFACE + &extra);
    let (study, res) = run_all(&file);
    let a = tilth_study::analysis::run(&study, &res, None).unwrap();
    let inv = &a.inverses[0];
    // every root satisfies both equations; solve the linear one for d and check the other
    assert!(!inv.roots.is_empty());
    for r in &inv.roots {
        let (x, d) = (r.root.x[0], r.root.x[1]);
        assert!((0.5 + 0.25 * x - 0.75 * d - 1.2).abs() < 1e-8, "{r:?}");
        assert!((-3.0 + 0.4 * x + 1.5 * d - 0.2 * x * d + 1.5).abs() < 1e-8, "{r:?}");
        assert!((r.raw["kn"] - 10f64.powf(x)).abs() < 1e-6 * r.raw["kn"]);
    }
    let two = a.optimisations[0].two.as_ref().unwrap();
    assert!(two.front.len() >= 2);
    let md = std::fs::read_to_string(tilth_study::report::write(&study, &res, &a).unwrap()).unwrap();
    assert!(md.contains("## Inverse solution calib") && md.contains("## Optimisation best"), "{md}");
    assert!(md.contains("normalised weighted sum") && md.contains("**chosen**"));
}

#[test]
fn slurm_script_has_one_array_task_per_case() {
    let file = tiny("slurm", |t| t);
    let study = Study::load(&file).unwrap();
    let o = tilth_study::slurm::SlurmOptions {
        exe: "/opt/tilth/bin/tilth".into(),
        cpus_per_task: 4,
        time: Some("02:00:00".into()),
        partition: None,
        mem: None,
        workdir: "/scratch/me".into(),
    };
    let s = tilth_study::slurm::script(&study, &file, 6, &o);
    assert!(s.starts_with("#!/bin/bash\n"));
    for line in [
        "#SBATCH --array=0-5\n",
        "#SBATCH --cpus-per-task=4\n",
        "#SBATCH --time=02:00:00\n",
        "cd /scratch/me\n",
    ] {
        assert!(s.contains(line), "{line} missing in\n{s}");
    }
    assert!(s.contains(&format!(
        "/opt/tilth/bin/tilth study run-case {} --case \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-4}}\"",
        file.display()
    )));
    assert!(!s.contains("--partition"));
}

/// Every shipped study loads, plans and passes the scene loader (what `--dry-run` does),
/// with the case counts of §2.10.
#[test]
fn shipped_studies_plan_and_their_case_scenarios_load() {
    for (name, n) in [
        ("tiny", 6),
        ("ch3_calibration", 25),
        ("ch3_angles", 11),
        ("ch3_ofat", 10),
        ("ch4_blade_speed", 16),
        ("ch4_blade_speed_brittle", 16),
        ("ch4_calibration", 20),
        ("ch4_calibration_brittle", 20),
        ("ch4_calibration_scaled", 11),
        ("ch6_vane_L1", 21),
        ("ch6_vane_L1_rate_check", 2),
        ("ch6_vane_small_rate", 4),
        ("ch6_vane_small_stiffness", 3),
        ("ch6_vane_small_setting", 1),
    ] {
        let file = repo().join(format!("studies/{name}.toml"));
        let study = Study::load(&file).unwrap_or_else(|e| panic!("{e}"));
        let plans = cases::plan(&study).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(plans.len(), n, "{name}");
        cases::validate(&plans).unwrap_or_else(|e| panic!("{name}: {e}"));
        // a forked study's factors act only from its fork stage on
        cases::check_fork(&study, &plans).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    // Table 3.4 run 3 is (α, β) = (10°, 25°)
    let study = Study::load(&repo().join("studies/ch3_angles.toml")).unwrap();
    let p = &cases::plan(&study).unwrap()[2];
    assert!(
        p.scenario_text.contains("tilt_angle = \"10 deg\"")
            && p.scenario_text.contains("disc_angle = \"25 deg\"")
    );
    // each blade speed runs the stroke of its scenario: 31.5 mm at 0.42 m/s is 0.075 s
    // (case 12); the brittle check's 12 mm stroke at 0.042 m/s is 0.2857 s (case 8)
    let study = Study::load(&repo().join("studies/ch4_blade_speed.toml")).unwrap();
    let p = &cases::plan(&study).unwrap()[12];
    assert!(
        p.scenario_text.contains("speed = \"0.42 m/s\"")
            && p.scenario_text.contains("duration = \"0.075 s\"")
    );
    let study = Study::load(&repo().join("studies/ch4_blade_speed_brittle.toml")).unwrap();
    let p = &cases::plan(&study).unwrap()[8];
    assert!(
        p.scenario_text.contains("speed = \"0.042 m/s\"")
            && p.scenario_text.contains("duration = \"0.2857 s\"")
    );
    // the brittle blade-speed check keeps the σ = c its recorded figures were run with
    assert!(
        p.scenario_text.contains("pb_ten = \"8e6 Pa\"") && p.scenario_text.contains("pb_coh = \"8e6 Pa\"")
    );
    // K_rs sets the residue–soil pair, ks at half of kn
    let study = Study::load(&repo().join("studies/ch3_calibration.toml")).unwrap();
    let p = &cases::plan(&study).unwrap()[0];
    assert!(
        p.overrides.contains(&("contact[materials=residue,soil].ks".into(), "\"4.85 N/m\"".into())),
        "{:?}",
        p.overrides
    );
}

#[test]
fn study_file_errors_name_values_as_written_not_internal_types() {
    // was "min = Some(0.7), max = None" and "transform Log10"
    let file = tiny("minonly", |t| t.replace("levels = [0.2, 0.7]", "min = 0.7"));
    let e = Study::load(&file).unwrap_err().to_string();
    assert!(e.contains("min = 0.7, max = (not given): give both, finite, with min < max"), "{e}");
    assert!(!e.contains("Some(") && !e.contains("None"), "{e}");
    let file = tiny("logzero", |t| t.replace("levels = [5e3, 2e4, 8e4]", "levels = [0, 2e4, 8e4]"));
    let e = Study::load(&file).unwrap_err().to_string();
    assert!(e.contains("transform = \"log10\" needs positive values; 0 is not"), "{e}");
}

#[test]
fn an_analysis_of_an_output_whose_path_matches_nothing_says_how_many_runs_it_needs() {
    // was `index out of bounds` in fit.rs: every case done, none with a value for the output
    let file = tiny("nopath", |t| {
        t.replace(
            "path = \"final_walls[name=bin.zmin].force_n[2]\"",
            "path = \"final_walls[name=bin.top].force_n[2]\"",
        )
    });
    let study = Study::load(&file).unwrap();
    let plans = cases::plan(&study).unwrap();
    cases::run_local(&study, &plans, 3, 1, &fake_run, &quiet).unwrap();
    results::collect(&study, &plans).unwrap();
    let e =
        tilth_study::analysis::run(&study, &results::read(&study).unwrap(), None).unwrap_err().to_string();
    assert!(
        e.contains(
            "surface floor_load (F_floor): 4 terms need at least 4 runs with results, but there are 0"
        ),
        "{e}"
    );
}

/// `type = "calibrate"`: per damping level the case of the lowest |F_floor| gives kn,
/// written with its |F_floor| into the named layers of the parameters file; the rest of
/// the file stays, and the report says the picks lie at the sweep's bound.
#[test]
fn calibration_writes_the_best_level_per_group_into_the_parameters_file() {
    let file = tiny("calibrate", |t| {
        t + "\n[[analysis]]\ntype = \"calibrate\"\nname = \"stiffness\"\nminimise = \"F_floor\"\nfactor = \"kn\"\n\
             group = \"damp\"\nlayers = [\"soft\", \"firm\"]\nfile = \"cal.toml\"\n"
    });
    let cal = file.parent().unwrap().join("cal.toml");
    std::fs::write(
        &cal,
        "# kept\n[[layer]]\nname = \"soft\"\nkn = \"1 N/m\"\n\n[[layer]]\nname = \"firm\"\nkn = \"1 N/m\"\nother = 3\n",
    )
    .unwrap();
    let (study, res) = run_all(&file);
    let a = tilth_study::analysis::run(&study, &res, None).unwrap();
    let c = &a.calibrations[0];
    // F = −2.7 + 0.36 x (damp 0.2) and −1.95 + 0.26 x (0.7), x = log10 kn: |F| falls with
    // kn over the levels, so both groups pick the highest, 8e4 N/m
    for (p, damp) in c.picks.iter().zip([0.2, 0.7]) {
        assert_eq!((p.value, p.done, p.cases, p.at_bound, p.written), (Some(8e4), 3, 3, true, true), "{p:?}");
        assert!((p.output.unwrap() - truth(8e4, damp).1).abs() < 1e-12, "{p:?}");
    }
    let v: toml::Value = toml::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    let l = v["layer"].as_array().unwrap();
    assert_eq!(l[0]["kn"].as_str(), Some("80000 N/m"));
    assert!((l[1]["re_pct"].as_float().unwrap() - truth(8e4, 0.7).1.abs()).abs() < 1e-12);
    assert_eq!(l[1]["other"].as_integer(), Some(3));
    assert!(std::fs::read_to_string(&cal).unwrap().starts_with("# kept\n"));
    let md = std::fs::read_to_string(tilth_study::report::write(&study, &res, &a).unwrap()).unwrap();
    assert!(md.contains("## Calibration stiffness") && md.contains("at the sweep's bound"), "{md}");
    // one layer name per group level
    let bad = tiny("calibrate-bad", |t| {
        t + "\n[[analysis]]\ntype = \"calibrate\"\nname = \"c\"\nminimise = \"F_floor\"\nfactor = \"kn\"\n\
             group = \"damp\"\nlayers = [\"soft\"]\nfile = \"cal.toml\"\n"
    });
    let e = Study::load(&bad).unwrap_err().to_string();
    assert!(e.contains("layers: 1 name(s) for 2 group(s)"), "{e}");
}

/// An inverse whose targets the surfaces cannot both reach (KE = 10 J: the stand-in's KE is
/// at most 1.9 J in the search box) has no root; its best compromise is the point of the
/// sampled box with the least mean relative error of the surfaces (Eq. 3.1). Here F_floor's
/// target −1 N is reached along a curve through the box, so the compromise is interior to
/// the box's x range; it is checked against a brute-force search, and `--confirm` runs it.
#[test]
fn an_inverse_without_a_root_confirms_its_best_compromise() {
    let file = tiny("compromise", |t| t + KE_SURFACE + &calib_inverse(-1.0, 10.0));
    let (study, res) = run_all(&file);
    let a = tilth_study::analysis::run(&study, &res, Some((&fake_run, 1))).unwrap();
    let inv = &a.inverses[0];
    assert!(inv.roots.is_empty() && inv.chosen.is_none(), "{:?}", inv.roots);
    let c = inv.compromise.as_ref().expect("a compromise without a root");
    // brute force over the sampled box (x = log10 kn in [log10 5e3, log10 8e4], d in
    // [0.2, 0.7]) on the exact surfaces
    let re = |x: f64, d: f64| {
        let (ke, floor) = (0.5 + 0.25 * x - 0.75 * d, -3.0 + 0.4 * x + 1.5 * d - 0.2 * x * d);
        0.5 * ((floor + 1.0).abs() / 1.0 + (ke - 10.0).abs() / 10.0) * 100.0
    };
    let (x0, x1) = (5e3f64.log10(), 8e4f64.log10());
    let n = 2000;
    let (mut best, mut at) = (f64::INFINITY, (0.0, 0.0));
    for i in 0..=n {
        for j in 0..=n {
            let (x, d) = (x0 + (x1 - x0) * i as f64 / n as f64, 0.2 + 0.5 * j as f64 / n as f64);
            if re(x, d) < best {
                (best, at) = (re(x, d), (x, d));
            }
        }
    }
    assert!(at.0 > x0 + 0.05 && at.0 < x1 - 0.05, "the optimum lies inside the x range: {at:?}");
    assert!((c.x[0] - at.0).abs() < 2e-3 && (c.x[1] - at.1).abs() < 2e-3, "{:?} vs {at:?}", c.x);
    assert!(c.re_percent <= best + 1e-9 && (c.re_percent - re(c.x[0], c.x[1])).abs() < 1e-9, "{c:?}");
    assert!((c.raw["kn"] - 10f64.powf(c.x[0])).abs() < 1e-9 * c.raw["kn"] && c.raw["damp"] == c.x[1]);
    // the confirmation runs at the compromise; the surfaces are exact, so it gives their RE
    let conf = inv.confirmation.as_ref().expect("the compromise is confirmed");
    assert_eq!(conf.values, c.raw);
    assert!(
        (conf.re_percent.unwrap() - c.re_percent).abs() < 1e-6,
        "{:?} vs {}",
        conf.re_percent,
        c.re_percent
    );
    let md = std::fs::read_to_string(tilth_study::report::write(&study, &res, &a).unwrap()).unwrap();
    assert!(md.contains("No root found") && md.contains("Best compromise"), "{md}");
    assert!(md.contains(&format!("Predicted overall RE: {:.2} %", c.re_percent)), "{md}");
}

/// `analyse --confirm`: the chosen root of an inverse runs as one extra case at the root's
/// factor values (back-transformed from log10), and its RE (Eq. 3.1) is the mean of the
/// outputs' |sim − meas| / |meas|. The F_floor surface here leaves out the stand-in's
/// kn·damp term, so the root of the fitted surfaces misses the truth and the confirmation's
/// RE is a known non-zero number; a second analysis reuses the finished case.
#[test]
fn inverse_confirmation_runs_the_root_and_reports_its_relative_error() {
    let extra = r#"
[[analysis]]
type = "surface"
name = "floor_lin"
output = "F_floor"
terms = ["1", "kn", "damp"]

[[analysis]]
type = "inverse"
name = "calib"
surfaces = ["floor_lin", "ke"]
targets = [-1.5, 1.2]
"#;
    let file = tiny("confirm", |t| t + KE_SURFACE + extra);
    let (study, res) = run_all(&file);
    let calls = Mutex::new(Vec::<PathBuf>::new());
    let counting = |job: &CaseJob| {
        calls.lock().unwrap().push(job.dir.clone());
        fake_run(job)
    };
    let a = tilth_study::analysis::run(&study, &res, Some((&counting, 1))).unwrap();
    let inv = &a.inverses[0];
    let k = inv.chosen.expect("a root is chosen");
    let root = &inv.roots[k];
    let c = inv.confirmation.as_ref().expect("confirmation ran");
    assert_eq!(calls.lock().unwrap().len(), 1, "one confirmation case");
    assert!(c.status.starts_with("done"), "{}", c.status);
    let (kn, damp) = (root.raw["kn"], root.raw["damp"]);
    assert_eq!(c.values, root.raw);
    // the case's scenario carries the root's values, kn back in N/m
    let text = std::fs::read_to_string(Path::new(&c.dir).join("scenario.toml")).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let set_kn: f64 = v["contact"][0]["kn"].as_str().unwrap().trim_end_matches(" N/m").parse().unwrap();
    assert!((set_kn - kn).abs() <= 1e-9 * kn, "{set_kn} vs {kn}");
    assert!((v["material"][0]["damp"].as_float().unwrap() - damp).abs() < 1e-12);
    // the simulated outputs are the truth at the root, the RE their mean relative error
    let (ke, floor) = truth(kn, damp);
    let (sim_floor, sim_ke) = (c.compared[0].1.unwrap(), c.compared[1].1.unwrap());
    assert!((sim_floor - floor).abs() < 1e-9 && (sim_ke - ke).abs() < 1e-9, "{:?}", c.compared);
    let re = 0.5 * ((floor + 1.5).abs() / 1.5 + (ke - 1.2).abs() / 1.2) * 100.0;
    assert!((c.re_percent.unwrap() - re).abs() < 1e-9, "{:?} vs {re}", c.re_percent);
    assert!(re > 0.1, "the left-out term makes the root miss the truth: RE {re} %");
    // the KE surface is exact, so its output matches its target
    assert!(c.compared[1].3.unwrap() < 1e-6, "{:?}", c.compared[1]);
    let md = std::fs::read_to_string(tilth_study::report::write(&study, &res, &a).unwrap()).unwrap();
    assert!(md.contains(&format!("{:.2}", c.re_percent.unwrap())), "{md}");
    // analysing again reuses the finished confirmation case
    let b = tilth_study::analysis::run(&study, &res, Some((&counting, 1))).unwrap();
    assert_eq!(calls.lock().unwrap().len(), 1, "no second run");
    assert_eq!(b.inverses[0].confirmation.as_ref().unwrap().re_percent, c.re_percent);
}
