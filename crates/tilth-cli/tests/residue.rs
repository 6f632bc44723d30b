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
