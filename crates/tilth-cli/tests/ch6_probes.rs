//! The Chapter 6 probes on tiny runs: the vane (`vane.csv`, T_S and its RE in summary.json)
//! and the subsoiler's cross-sections (`sections.csv`, the per-section files and pictures,
//! the longitudinal section, the `sections` summary).

mod common;
use common::{temp_dir, tilth};
use std::path::Path;

fn table(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    (header, rows)
}

fn run(name: &str, text: &str) -> std::path::PathBuf {
    let dir = temp_dir(name);
    let scenario = dir.join(format!("{name}.toml"));
    std::fs::write(&scenario, text).unwrap();
    let out = dir.join("run");
    let st = tilth()
        .current_dir(&dir)
        .args(["run", scenario.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    out
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// 180 spheres of 2.5 mm in a 20 mm cup, a 4-blade vane 4 × 5 mm pushed in at 1 m/s until
/// its top edges are at the measured surface, then turned at 300 rpm for 10 ms (18°).
const VANE: &str = r#"
[simulation]
name = "vane_tiny"
seed = 3
timestep = "2e-6 s"

[[material]]
name = "soil"
density = "2650 kg/m3"
damp = 0.7

[[material]]
name = "steel"

[[contact]]
materials = ["soil", "soil"]
model = "linear"
kn = "2e4 N/m"
ks = "2e4 N/m"
fric = 0.5

[[contact]]
materials = ["soil", "steel"]
model = "linear"
kn = "1e5 N/m"
ks = "1e5 N/m"
fric = 0.5

[[wall]]
name = "cup"
material = "steel"
type = "cylinder"
center = ["0 m", "0 m", "0 m"]
radius = "10 mm"
height = "30 mm"
segments = 24

[[tool]]
name = "vane"
material = "steel"
type = "vane"
blade_width = "4 mm"
blade_height = "5 mm"
blade_thickness = "1 mm"
target_torque = "1e-4 N m"
position = ["0 m", "0 m", "19 mm"]
motion = [
  { stage = "insert", velocity = ["0 m/s", "0 m/s", "-1 m/s"], until = "top_at_surface" },
  { stage = "shear", spin = "300 rpm" },
]

[[spheres]]
material = "soil"
radius = "1.25 mm"
arrangement = "lattice"
spacing = "2.6 mm"
count = 180
region = "cylinder"
min = ["-10 mm", "-10 mm", "0 mm"]
max = ["10 mm", "10 mm", "13 mm"]

[[stage]]
name = "settle"
duration = "0.01 s"

[[stage]]
name = "insert"
duration = "0.012 s"

[[stage]]
name = "shear"
duration = "0.01 s"

[output]
interval = "1 ms"
force_interval = "0.5 ms"
frame_interval = "1 s"
"#;

#[test]
fn vane_torque_against_angle_and_t_s() {
    let out = run("vane_tiny", VANE);
    let (h, rows) = table(&std::fs::read_to_string(out.join("vane.csv")).unwrap());
    assert_eq!(h, ["time_s", "angle_deg", "torque_Nm"]);
    assert!(rows.len() > 40, "{} rows", rows.len());
    // the angle only grows, from 0 before the shear stage towards 300 rpm × 10 ms = 18°
    for w in rows.windows(2) {
        assert!(w[1][1] >= w[0][1] - 1e-9 && w[1][0] > w[0][0], "{w:?}");
    }
    let before: Vec<_> = rows.iter().filter(|r| r[0] <= 0.022 - 1e-9).collect();
    assert!(before.iter().all(|r| r[1].abs() < 1e-6), "the vane turned before the shear stage");
    let last = rows.last().unwrap();
    // (the last row closes the last whole force interval: within 0.9° of the end)
    assert!(last[1] <= 18.0 + 1e-6 && last[1] > 18.0 - 0.9 - 1e-6, "final angle {}", last[1]);
    // turning, at 1.8° a row (0.5 ms at 300 rpm)
    let turning: Vec<_> = rows.iter().filter(|r| r[1] > 0.0).collect();
    assert!(turning.len() >= 18, "{}", turning.len());
    // the soil resists: the torque against the turning sense is positive on average
    let mean = turning.iter().map(|r| r[2]).sum::<f64>() / turning.len() as f64;
    assert!(mean > 0.0, "mean resisting torque {mean}");
    let s = summary(&out);
    let v = &s["vane"];
    let t_s = v["t_s_nm"].as_f64().unwrap();
    let max = turning.iter().map(|r| r[2]).fold(f64::NEG_INFINITY, f64::max);
    // the CSV keeps 17 significant digits (or so); T_S is the largest row once turning
    assert!((t_s - max).abs() <= 1e-9 * max.abs(), "T_S {t_s} vs max {max}");
    let at = v["angle_at_t_s_deg"].as_f64().unwrap();
    assert!(turning.iter().any(|r| (r[1] - at).abs() < 1e-9 && (r[2] - max).abs() <= 1e-9 * max.abs()));
    // Eq. 6.5 against T_M = 1e-4 N·m
    let re = v["relative_error_pct"].as_f64().unwrap();
    assert!((re - 100.0 * (t_s - 1e-4).abs() / 1e-4).abs() < 1e-9 * re.max(1.0), "RE {re}");
    assert!((v["final_angle_deg"].as_f64().unwrap() - last[1]).abs() < 1e-6);
    assert_eq!(v["rows"].as_u64().unwrap() as usize, rows.len());
    // the break pictures, and the breaks counted by stage add up to bond_breaks.csv's rows
    for f in ["vane_breaks_section.png", "vane_breaks_radius.png"] {
        assert!(out.join("plots").join(f).exists(), "{f}");
    }
    let by_stage = v["breaks_by_stage"].as_object().unwrap();
    let counted: u64 = by_stage.values().map(|c| c.as_u64().unwrap()).sum();
    let csv = std::fs::read_to_string(out.join("bond_breaks.csv")).unwrap();
    assert_eq!(counted as usize, csv.lines().count() - 1, "{by_stage:?}");
}

/// A 600 × 200 mm bin of 20 mm spheres 100 mm deep in two depth layers (top 0–40 mm,
/// bottom 40–100 mm), a subsoiler at 60 mm depth pulled at 20 km/h until its shank's front
/// face is past mid-bin.
const SUBSOILER: &str = r#"
[simulation]
name = "subsoiler_tiny"
seed = 4
timestep = "2e-5 s"

[[material]]
name = "top"
density = "2650 kg/m3"
damp = 0.7

[[material]]
name = "bottom"
density = "2650 kg/m3"
damp = 0.7

[[material]]
name = "steel"

[[contact]]
materials = ["top", "top"]
model = "linear"
kn = "1e5 N/m"
ks = "1e5 N/m"
fric = 0.5

[[contact]]
materials = ["top", "bottom"]
model = "linear"
kn = "1e5 N/m"
ks = "1e5 N/m"
fric = 0.5

[[contact]]
materials = ["bottom", "bottom"]
model = "linear"
kn = "1e5 N/m"
ks = "1e5 N/m"
fric = 0.5

[[contact]]
materials = ["top", "steel"]
model = "linear"
kn = "1e6 N/m"
ks = "1e6 N/m"
fric = 0.5

[[contact]]
materials = ["bottom", "steel"]
model = "linear"
kn = "1e6 N/m"
ks = "1e6 N/m"
fric = 0.5

[[wall]]
name = "bin"
material = "steel"
type = "box"
min = ["0 m", "0 m", "0 m"]
max = ["0.6 m", "0.2 m", "0.3 m"]
open_top = true

[[tool]]
name = "subsoiler"
material = "steel"
type = "subsoiler"
share_length = "100 mm"
share_width = "40 mm"
share_thickness = "10 mm"
shank_chord = "40 mm"
shank_height = "200 mm"
shank_width = "10 mm"
soil_surface = "100 mm"
depth = "60 mm"
start = ["-0.01 m", "0.1 m"]
speed = "20 km/h"
stage = "till"

[[spheres]]
material = "bottom"
radius = "10 mm"
arrangement = "lattice"
min = ["0 m", "0 m", "0 m"]
max = ["0.6 m", "0.2 m", "0.1 m"]

[[stage]]
name = "layers"
layers = [{ material = "top", depth = ["0 mm", "40 mm"] }, { material = "bottom", depth = ["40 mm", "100 mm"] }]
duration = "0.002 s"

[[stage]]
name = "till"
duration = "0.085 s"

[output]
interval = "5 ms"
force_interval = "2 ms"
frame_interval = "1 s"
"#;

#[test]
fn sections_in_front_of_a_subsoiler() {
    let out = run("subsoiler_tiny", SUBSOILER);
    let (h, rows) = table(&std::fs::read_to_string(out.join("sections.csv")).unwrap());
    let col = |n: &str| h.iter().position(|c| c == n).unwrap_or_else(|| panic!("{n} not in {h:?}"));
    assert_eq!(rows.len(), 9);
    for (k, r) in rows.iter().enumerate() {
        let d = 0.05 * k as f64;
        assert!((r[col("d_m")] - d).abs() < 1e-12, "{r:?}");
        // one moment for every section, each slice d further ahead
        assert_eq!(r[col("time_s")], rows[0][col("time_s")]);
        // (the CSV holds 10 significant digits)
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (a.abs() + b.abs()) + 1e-15;
        assert!(near(r[col("x_m")] - rows[0][col("x_m")], d), "{r:?}");
        // A_T = A + A_D; q, y, w of Eqs. 6.6–6.8
        let (a, a_d, a_u, a_t) = (r[col("A_m2")], r[col("A_D_m2")], r[col("A_U_m2")], r[col("A_T_m2")]);
        assert!(near(a_t, a + a_d), "{r:?}");
        // A_U is the rest of the bin's section below the surface (0.2 m × 0.1 m)
        assert!(near(a_u + a_d, 0.02), "{r:?}");
        assert!((r[col("y_pct")] - 100.0 * a_d / (a_d + a_u)).abs() < 1e-6, "{r:?}");
        assert!((r[col("q_pct")] - 100.0 * a / (a_d + a_u)).abs() < 1e-6, "{r:?}");
        if a_d > 0.0 {
            assert!((r[col("w_pct")] - 100.0 * a / a_d).abs() < 1e-6 * (1.0 + r[col("w_pct")]), "{r:?}");
        }
        // F over the stations of a mound (the sample SD the larger); no mound, no F
        if r[col("W_m")] > 0.0 {
            assert!(r[col("F_sample_m")] >= r[col("F_pop_m")] && r[col("A_m2")] > 0.0, "{r:?}");
        } else {
            assert!(r[col("F_pop_m")].is_nan() && r[col("A_m2")] == 0.0, "{r:?}");
        }
    }
    // the slices in the bin hold particles; the shank front passed mid-bin (x ≥ 0.3 m)
    assert!(rows[0][col("x_m")] >= 0.3 && rows[0][col("particles")] > 5.0, "{:?}", rows[0]);
    // the soil right in front of the shank moves: some of the section is disturbed
    assert!(rows[0][col("A_D_m2")] > 0.0, "{:?}", rows[0]);
    // each section's particle file: its count and the two layer tags (materials 0 and 1)
    let (ph, parts) = table(&std::fs::read_to_string(out.join("sections/d0_particles.csv")).unwrap());
    assert_eq!(ph, ["y_m", "z_m", "radius_m", "speed_m_s", "material"]);
    assert_eq!(parts.len() as f64, rows[0][col("particles")]);
    assert!(
        parts.iter().any(|p| p[4] == 0.0) && parts.iter().any(|p| p[4] == 1.0),
        "both layers in the slice"
    );
    for p in &parts {
        assert!((p[0] - 0.0).abs() <= 0.2 && p[2] == 0.01);
    }
    for d in [0, 50, 400] {
        for f in ["particles.csv", "profile.csv", "heights.csv", "layers.png", "speed.png"] {
            assert!(out.join(format!("sections/d{d}_{f}")).is_file(), "d{d}_{f} missing");
        }
    }
    // the longitudinal section through the shank (y = 0.1 m, one diameter thick)
    let (lh, side) =
        table(&std::fs::read_to_string(out.join("sections/longitudinal_particles.csv")).unwrap());
    assert_eq!(lh, ["x_m", "z_m", "radius_m", "vx_m_s", "vz_m_s", "speed_m_s", "material"]);
    assert!(side.len() > 20, "{}", side.len());
    assert!(side.iter().any(|p| p[5] > 0.01), "something moves in the longitudinal section");
    for p in &side {
        assert!(p[5] * (1.0 + 1e-9) >= p[3].hypot(p[4]), "speed below the in-plane speed: {p:?}");
    }
    for f in ["longitudinal_velocity.png", "longitudinal_layers.png"] {
        assert!(out.join("sections").join(f).is_file(), "{f} missing");
    }
    // the summary: the d = 0 row and A_T against d
    let s = summary(&out);
    let sec = &s["sections"];
    for (k, name) in
        [("F_pop_m", "F_pop_m"), ("W_m", "W_m"), ("A_m2", "A_m2"), ("A_T_m2", "A_T_m2"), ("q_pct", "q_pct")]
    {
        let (x, y) = (sec[k].as_f64().unwrap(), rows[0][col(name)]);
        assert!((x - y).abs() <= 1e-9 * (x.abs() + y.abs()), "{k}: {x} vs {y}");
    }
    let against = sec["A_T_against_d"].as_array().unwrap();
    assert_eq!(against.len(), 9);
    assert_eq!(sec["longitudinal_particles"].as_u64().unwrap() as usize, side.len());
}

/// A speed study over the tiny subsoiler (16, 20, 24 km/h, the same travel): `tilth study
/// analyse` reports the linear regressions of F, A and W against speed, the least-squares
/// lines through the cases' d = 0 figures.
#[test]
fn speed_study_regressions_of_f_a_w() {
    let dir = temp_dir("ch6-speeds");
    std::fs::write(dir.join("subsoiler_tiny.toml"), SUBSOILER).unwrap();
    let mut study = String::from(
        r#"
[study]
name = "speeds"
scenario = "subsoiler_tiny.toml"
seed = 4
seeds = "common"

[[factor]]
name = "V"
unit = "km/h"
set = [{ key = "tool[name=subsoiler].speed" }]
levels = [16, 20, 24]

[[factor]]
name = "till_duration"
unit = "s"
set = [{ key = "stage[name=till].duration" }]
levels = [0.1058, 0.0846, 0.0705]

[design]
type = "list"
runs = [[16, 0.1058], [20, 0.0846], [24, 0.0705]]
"#,
    );
    for (name, path) in [("F", "sections.F_pop_m"), ("A", "sections.A_m2"), ("W", "sections.W_m")] {
        study.push_str(&format!(
            "\n[[output]]\nname = \"{name}\"\nunit = \"m\"\npath = \"{path}\"\n\n[[analysis]]\ntype = \"trend\"\n\
             name = \"{name}_V\"\noutput = \"{name}\"\nfactor = \"V\"\nmodels = [\"linear\"]\n"
        ));
    }
    let file = dir.join("speeds.toml");
    std::fs::write(&file, study).unwrap();
    for args in [
        vec!["study", "run", file.to_str().unwrap(), "--threads", "1"],
        vec!["study", "analyse", file.to_str().unwrap()],
    ] {
        let st = tilth().current_dir(&dir).args(&args).output().unwrap();
        assert!(st.status.success(), "{args:?}: {}", String::from_utf8_lossy(&st.stderr));
    }
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("speeds/analysis.json")).unwrap()).unwrap();
    let trends = a["trends"].as_array().unwrap();
    assert_eq!(trends.len(), 3);
    let report = std::fs::read_to_string(dir.join("speeds/study_report.md")).unwrap();
    for t in trends {
        let name = t["name"].as_str().unwrap();
        assert!(report.contains(name), "{name} not in the report");
        let x: Vec<f64> = t["x"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let y: Vec<f64> = t["y"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(x, [16.0, 20.0, 24.0], "{name}");
        // the least-squares line through the three points by hand
        let (mx, my) = (x.iter().sum::<f64>() / 3.0, y.iter().sum::<f64>() / 3.0);
        let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let (b, a0) = (sxy / sxx, my - sxy / sxx * mx);
        let fit = &t["fits"][0][1]["Ok"];
        let p: Vec<f64> = fit["params"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            (p[0] - a0).abs() <= 1e-9 * scale && (p[1] - b).abs() <= 1e-9 * scale / 8.0,
            "{name}: {p:?} vs {a0}, {b}"
        );
    }
}
