//! `tilth check` (and every run) does the physics sanity checks that need no stepping:
//! errors where the run cannot be meaningful, warnings — on the terminal, in `log.txt` and
//! in `summary.json` — where it may not mean what was intended. Variants of the tiny drop.

use std::path::Path;
use std::process::Output;

mod common;
use common::{temp_dir, tilth};

fn drop_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies/tiny/drop.toml"))
        .unwrap()
}

fn check(dir: &Path, text: &str) -> Output {
    let sc = dir.join("s.toml");
    std::fs::write(&sc, text).unwrap();
    tilth().args(["check", sc.to_str().unwrap()]).output().unwrap()
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

#[test]
fn a_stage_shorter_than_a_timestep_is_refused() {
    let dir = temp_dir("sanity-stage");
    let o = check(&dir, &drop_text().replace("duration = \"0.25 s\"", "duration = \"1 us\""));
    assert!(!o.status.success());
    assert!(
        err(&o).contains("stage 'drop' (line 50): duration 1.000e-6 s is shorter than one timestep"),
        "{}",
        err(&o)
    );
    assert!(!String::from_utf8_lossy(&o.stdout).contains("ok"), "no 'ok' before a failure");
}

#[test]
fn a_wall_without_stiffness_is_refused() {
    let dir = temp_dir("sanity-kn");
    let t = drop_text().replace("kn = \"1e5 N/m\"", "kn = \"0 N/m\"");
    let o = check(&dir, &t);
    assert!(!o.status.success());
    assert!(
        err(&o).contains("materials [\"soil\", \"steel\"]: kn = 0, so the bodies pass through"),
        "{}",
        err(&o)
    );
}

#[test]
fn an_empty_scenario_is_refused() {
    let dir = temp_dir("sanity-empty");
    let text = drop_text();
    let (a, b) = (text.find("[[spheres]]").unwrap(), text.find("[[stage]]").unwrap());
    let o = check(&dir, &format!("{}{}", &text[..a], &text[b..]));
    assert!(!o.status.success(), "{}", err(&o));
    assert!(err(&o).contains("makes no spheres and no residue: there is nothing to simulate"), "{}", err(&o));
}

#[test]
fn doubtful_values_are_run_but_flagged_everywhere() {
    let dir = temp_dir("sanity-warn");
    let fixed = drop_text()
        .replace("timestep = \"auto\"", "timestep = \"2e-3 s\"")
        .replace("timestep_safety = 0.8\n", "");
    let o = check(&dir, &fixed);
    assert!(o.status.success(), "{}", err(&o));
    let e = err(&o);
    assert!(
        e.contains("warning: simulation.timestep = 2.000e-3 s is") && e.contains("critical timestep"),
        "{e}"
    );
    let dense = drop_text()
        .replace("density = \"2650 kg/m3\"", "density = \"3e4 kg/m3\"")
        .replace("duration = \"0.25 s\"", "duration = \"0.01 s\"");
    let o = check(&dir, &dense);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains("warning: material 'soil': density 3.000e4 kg/m³ is above any real material"),
        "{}",
        err(&o)
    );
    let out = dir.join("run");
    let o = tilth()
        .args(["run", dir.join("s.toml").to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(log.contains("warning: material 'soil': density"), "{log}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["warnings"].as_array().unwrap().len(), 1, "{}", v["warnings"]);
}

#[test]
fn a_tool_below_the_floor_is_refused_and_one_above_the_soil_is_flagged() {
    let dir = temp_dir("sanity-tool");
    let quick = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/quickstart.toml"),
    )
    .unwrap();
    let o = check(&dir, &quick.replace("depth = \"80 mm\"", "depth = \"400 mm\""));
    assert!(!o.status.success());
    assert!(
        err(&o).contains("tool 'disc' reaches 242.4 mm below the floor 'bin.zmin' at the start"),
        "{}",
        err(&o)
    );
    let air = quick
        .replace("soil_surface = \"160 mm\"", "soil_surface = \"300 mm\"")
        .replace("depth = \"80 mm\"", "depth = \"0 mm\"");
    let o = check(&dir, &air);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains("warning: tool 'disc' starts 137.6 mm above the trimmed soil surface"),
        "{}",
        err(&o)
    );
}

#[test]
fn bodies_that_stages_lay_out_later_count() {
    // the blade calibration has no [[spheres]]: its stalk is laid out by a stage
    let sc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/ch4/blade_calibration_scaled.toml");
    let o = tilth().args(["check", sc.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", err(&o));
}
