//! A small disc run through soil carrying residue and tracers: the run directory holds
//! tracer trajectories, top views before and after, R_I and capsule frames, and a run
//! stopped mid-pass and resumed ends bit-identically with the same residue results.

use std::path::Path;

mod common;
use common::{temp_dir, tilth};

/// The residue scenario: a small bin, a disc, twelve pieces and three tracers.
fn scenario_text() -> String {
    let materials =
        include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/residue_materials.toml"));
    format!(
        r#"
[simulation]
name = "residue_small"
seed = 5
timestep = "auto"

{materials}
[[wall]]
name = "bin"
material = "steel"
type = "box"
min = ["0 m", "0 m", "0 m"]
max = ["0.5 m", "0.4 m", "0.3 m"]
open_top = true

[[tool]]
name = "disc"
material = "steel"
type = "concave_disc"
segments = 48
rings = 6
tilt_angle = "20 deg"
disc_angle = "17 deg"
depth = "30 mm"
soil_surface = "60 mm"
start = ["-0.2 m", "0.12 m"]
speed = "8 km/h"
rolling = "free"
stage = "cut"

[[spheres]]
material = "soil"
radius = "10 mm"
arrangement = "lattice"
min = ["0 m", "0 m", "0 m"]
max = ["0.5 m", "0.4 m", "0.06 m"]

[[residue]]
name = "corn"
material = "residue"
diameter = "17.7 mm"
length = "75 mm"
count = 12
min = ["0 m", "0 m"]
max = ["0.5 m", "0.4 m"]
stage = "residue"

[tracers]
residue = "corn"
tool = "disc"
distances = ["0 mm", "60 mm", "120 mm"]
at_travel = "0.2 m"

[[stage]]
name = "residue"
duration = "0.04 s"

[[stage]]
name = "cut"
duration = "0.2 s"

[output]
interval = "2 ms"
frame_interval = "0.1 s"
topview = {{ pixel = "2 mm" }}
"#
    )
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn run(args: &[&str]) {
    let st = tilth().args(args).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
}

#[test]
fn residue_outputs_and_restart() {
    let dir = temp_dir("residue-run");
    let scenario = dir.join("residue_small.toml");
    std::fs::write(&scenario, scenario_text()).unwrap();
    let whole = dir.join("whole");
    run(&["run", scenario.to_str().unwrap(), "--quiet", "--out", whole.to_str().unwrap()]);
    let s = summary(&whole);
    let r = &s["residue"];
    assert_eq!(r["pieces"], 15, "12 pieces and 3 tracers");
    assert_eq!(r["tracers"], 3);
    // 250 × 200 pixels of 2 mm
    assert_eq!(r["before"]["total_pixels"], 50_000);
    let before = r["before"]["residue_pixels"].as_u64().unwrap();
    let after = r["after"]["residue_pixels"].as_u64().unwrap();
    assert!(before > 0, "residue is seen before the pass");
    let rate = r["incorporation_rate_percent"].as_f64().unwrap();
    assert!((rate - (before as f64 - after as f64) / 50_000.0 * 100.0).abs() < 1e-12, "R_I {rate}");
    let d = r["tracer_displacements"].as_array().unwrap();
    assert_eq!(d.len(), 3);
    assert_eq!(d[1]["name"], "D60");
    assert!((d[1]["distance_m"].as_f64().unwrap() - 0.06).abs() < 1e-12);
    for t in d {
        let (i, f) = (&t["initial_m"], &t["final_m"]);
        let dx = f[0].as_f64().unwrap() - i[0].as_f64().unwrap();
        assert!((t["forward_m"].as_f64().unwrap() - dx).abs() < 1e-15);
    }
    for f in [
        "tracers.csv",
        "plots/tracers_dx.png",
        "plots/tracers_dy.png",
        "plots/tracers_dz.png",
        "images/topview_before.png",
        "images/topview_before_binary.png",
        "images/topview_after.png",
        "images/topview_after_binary.png",
        "vtk/residue_00000.vtu",
        "vtk/residue_surface_00000.vtp",
    ] {
        assert!(whole.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(whole.join("tracers.csv")).unwrap();
    assert!(csv.starts_with("tracer_id,name,time_s,travel_m,x_m,y_m,z_m"));
    // travel is measured from the tracers' line: it starts at −at_travel
    let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert!((first[3].parse::<f64>().unwrap() + 0.2).abs() < 1e-9, "{first:?}");

    // stopped half-way through the pass, resumed with another thread count
    let part = dir.join("part");
    run(&[
        "run",
        scenario.to_str().unwrap(),
        "--quiet",
        "--threads",
        "2",
        "--out",
        part.to_str().unwrap(),
        "--stop-at",
        "0.15",
    ]);
    run(&["run", "--resume", part.join("checkpoint.tcp").to_str().unwrap(), "--quiet", "--threads", "1"]);
    let p = summary(&part);
    assert_eq!(p["state_hash"], s["state_hash"]);
    assert_eq!(p["residue"]["incorporation_rate_percent"], r["incorporation_rate_percent"]);
    assert_eq!(p["residue"]["tracer_displacements"], r["tracer_displacements"]);
    assert_eq!(
        std::fs::read_to_string(part.join("tracers.csv")).unwrap(),
        csv,
        "the resumed tracer log equals the uninterrupted one"
    );
    // forces.csv rows are interval averages: the checkpoint carries where the open
    // interval began, so the resumed history is the uninterrupted one, row for row
    assert_eq!(
        std::fs::read_to_string(part.join("forces.csv")).unwrap(),
        std::fs::read_to_string(whole.join("forces.csv")).unwrap(),
        "the resumed force history equals the uninterrupted one"
    );
    // the summary of the resumed run reads the rows before the checkpoint back from the
    // CSV (10 digits), so its steady values agree to that precision
    for q in ["draft_n", "lateral_n", "vertical_n", "torque_nm", "power_w"] {
        let (a, b) = (p["tools"][0][q]["mean"].as_f64().unwrap(), s["tools"][0][q]["mean"].as_f64().unwrap());
        assert!((a - b).abs() < 1e-8 * b.abs(), "{q}: resumed {a} vs uninterrupted {b}");
    }
}

/// With `lift` on the disc and a rest stage after the cut, "after" (top view, R_I, the
/// tracers' final positions) is taken at the end of the rest stage, and the end of the
/// pass is kept as `pass_end`: the same numbers as a run that ends with the cut, bit for
/// bit. A run stopped in the rest stage and resumed gives the same results.
#[test]
fn residue_measured_after_the_lift_stage() {
    let dir = temp_dir("residue-lift");
    let plain = dir.join("plain.toml");
    std::fs::write(&plain, scenario_text()).unwrap();
    let text = scenario_text()
        .replace(
            "stage = \"cut\"\n",
            "stage = \"cut\"\nlift = { stage = \"rest\", height = \"60 mm\", speed = \"1.5 m/s\" }\n",
        )
        .replace("[output]", "[[stage]]\nname = \"rest\"\nduration = \"0.06 s\"\n\n[output]");
    let lifted = dir.join("lifted.toml");
    std::fs::write(&lifted, text).unwrap();
    let (a, b) = (dir.join("plain"), dir.join("lifted"));
    run(&["run", plain.to_str().unwrap(), "--quiet", "--out", a.to_str().unwrap()]);
    run(&["run", lifted.to_str().unwrap(), "--quiet", "--out", b.to_str().unwrap()]);
    let (sa, sb) = (summary(&a), summary(&b));
    let (ra, rb) = (&sa["residue"], &sb["residue"]);
    let stage_end = |s: &serde_json::Value, name: &str| {
        s["stages"].as_array().unwrap().iter().find(|x| x["name"] == name).unwrap()["sim_time"]
            .as_f64()
            .unwrap()
    };
    // without a lift: measured at the end of the cut, no pass_end
    assert_eq!(ra["after_stage"], "cut");
    assert!(ra["pass_end"].is_null());
    assert_eq!(ra["after"]["time_s"].as_f64().unwrap(), stage_end(&sa, "cut"));
    assert_eq!(ra["after_motion"]["time_s"].as_f64().unwrap(), stage_end(&sa, "cut"));
    // with a lift: "after" at the end of the rest stage, 0.06 s later
    let (cut_end, rest_end) = (stage_end(&sb, "cut"), stage_end(&sb, "rest"));
    assert!((rest_end - cut_end - 0.06).abs() < 1e-3, "{cut_end} → {rest_end}");
    assert_eq!(rb["after_stage"], "rest");
    assert_eq!(rb["after"]["time_s"].as_f64().unwrap(), rest_end);
    assert_eq!(rb["after_motion"]["time_s"].as_f64().unwrap(), rest_end);
    // tracers are sampled to the end of the rest stage, and their final positions are the last rows
    let csv = std::fs::read_to_string(b.join("tracers.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .rev()
        .take(3)
        .map(|l| l.split(',').skip(2).map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    for (k, t) in rb["tracer_displacements"].as_array().unwrap().iter().enumerate() {
        let row = &rows[2 - k];
        assert_eq!(row[0], rest_end, "tracer {k} sampled at the end of the rest stage");
        for c in 0..3 {
            assert_eq!(t["final_m"][c].as_f64().unwrap(), row[2 + c], "tracer {k}");
        }
    }
    // R_I and the displacements are those of the "after" view and the last sample
    let before = rb["before"]["residue_pixels"].as_f64().unwrap();
    let after = rb["after"]["residue_pixels"].as_f64().unwrap();
    let total = rb["after"]["total_pixels"].as_f64().unwrap();
    assert_eq!(rb["incorporation_rate_percent"].as_f64().unwrap(), (before - after) / total * 100.0);
    // the pass end of the lifted run is the plain run's "after", exactly
    let p = &rb["pass_end"];
    assert_eq!(p["stage"], "cut");
    assert_eq!(p["time_s"].as_f64().unwrap(), cut_end);
    assert_eq!(cut_end, stage_end(&sa, "cut"));
    assert_eq!(p["view"], ra["after"]);
    assert_eq!(p["incorporation_rate_percent"], ra["incorporation_rate_percent"]);
    assert_eq!(p["tracer_displacements"], ra["tracer_displacements"]);
    assert_eq!(p["motion"], ra["after_motion"]);
    assert_eq!(rb["before"], ra["before"]);
    for f in ["images/topview_pass_end.png", "images/topview_pass_end_binary.png", "images/topview_after.png"]
    {
        assert!(b.join(f).is_file(), "{f} missing");
    }
    // the speeds at the "after" instant (the disc's rise itself is tested in tilth-scene, tests/tool.rs)
    for q in ["residue_max_speed_m_s", "residue_mean_speed_m_s", "tracer_max_speed_m_s", "soil_max_speed_m_s"]
    {
        assert!(rb["after_motion"][q].as_f64().unwrap() >= 0.0, "{q}");
    }

    // stopped in the rest stage and resumed: the same results
    let part = dir.join("part");
    let stop = format!("{}", 0.5 * (cut_end + rest_end));
    run(&["run", lifted.to_str().unwrap(), "--quiet", "--out", part.to_str().unwrap(), "--stop-at", &stop]);
    run(&["run", "--resume", part.join("checkpoint.tcp").to_str().unwrap(), "--quiet"]);
    let sp = summary(&part);
    assert_eq!(sp["state_hash"], sb["state_hash"]);
    assert_eq!(sp["residue"]["pass_end"], rb["pass_end"]);
    assert_eq!(sp["residue"]["incorporation_rate_percent"], rb["incorporation_rate_percent"]);
    assert_eq!(sp["residue"]["tracer_displacements"], rb["tracer_displacements"]);
    assert_eq!(sp["residue"]["after_motion"], rb["after_motion"]);
}
