//! A small tandem harrow (2 + 2 discs of 200 mm) through soil carrying residue: forces.csv
//! has one column group per disc D1 … D4, harrow_forces.csv their totals row by row, and
//! summary.json the steady per-disc means, F_t, I, I_b, the section measures and cover.

mod common;
use common::{temp_dir, tilth};

fn scenario_text() -> String {
    let materials =
        include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/residue_materials.toml"));
    format!(
        r#"
[simulation]
name = "harrow_small"
seed = 5
timestep = "auto"

{materials}
[[wall]]
name = "bin"
material = "steel"
type = "box"
min = ["0 m", "0 m", "0 m"]
max = ["0.8 m", "0.5 m", "0.3 m"]
open_top = true

[[tool]]
name = "harrow"
material = "steel"
type = "harrow"
discs_per_gang = 2
diameter = "200 mm"
spacing = "100 mm"
gang_distance = "250 mm"
rear_offset = "50 mm"
segments = 32
rings = 4
depth = "30 mm"
soil_surface = "60 mm"
start = ["-0.11 m", "0.35 m"]
speed = "4 km/h"
stage = "cut"

[[spheres]]
material = "soil"
radius = "10 mm"
arrangement = "lattice"
min = ["0 m", "0 m", "0 m"]
max = ["0.8 m", "0.5 m", "0.06 m"]

[[residue]]
name = "straw"
material = "residue"
diameter = "12 mm"
length = "80 mm"
count = 20
min = ["0 m", "0 m"]
max = ["0.8 m", "0.5 m"]
stage = "residue"

[[stage]]
name = "residue"
duration = "0.03 s"

[[stage]]
name = "cut"
duration = "0.6 s"

[output]
interval = "5 ms"
force_interval = "2 ms"
frame_interval = "1 s"
harrow = {{ section_behind = "100 mm", pixel = "2 mm", window = "100 mm" }}
"#
    )
}

fn table(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    (header, rows)
}

#[test]
fn harrow_forces_section_and_cover() {
    let dir = temp_dir("harrow-run");
    let scenario = dir.join("harrow_small.toml");
    std::fs::write(&scenario, scenario_text()).unwrap();
    let out = dir.join("run");
    let st = tilth()
        .args(["run", scenario.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let (h, rows) = table(&std::fs::read_to_string(out.join("forces.csv")).unwrap());
    let col = |n: &str| h.iter().position(|c| c == n).unwrap_or_else(|| panic!("{n} not in {h:?}"));
    let (th, totals) = table(&std::fs::read_to_string(out.join("harrow_forces.csv")).unwrap());
    assert_eq!(th, ["time_s", "travel_m", "Ft_N", "sum_lateral_N", "sum_vertical_N", "sum_torque_Nm"]);
    assert_eq!(rows.len(), totals.len());
    // the implement total of each interval is the sum of the four discs' interval averages
    let mut loaded = 0;
    for (r, t) in rows.iter().zip(&totals) {
        assert_eq!(r[0], t[0]);
        for (q, k) in [("draft_N", 2), ("lateral_N", 3), ("vertical_N", 4), ("torque_Nm", 5)] {
            let sum: f64 = (1..=4).map(|d| r[col(&format!("D{d}_{q}"))]).sum();
            assert!((sum - t[k]).abs() <= 1e-8 * (1.0 + sum.abs()), "{q} at {}: {sum} vs {}", t[0], t[k]);
        }
        if t[2].abs() > 0.0 {
            loaded += 1;
        }
    }
    assert!(loaded > 10, "the discs cut soil ({loaded} loaded rows)");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let hs = &s["harrow"];
    let discs = hs["discs"].as_array().unwrap();
    assert_eq!(discs.len(), 4);
    let names: Vec<&str> = discs.iter().map(|d| d["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["D1", "D2", "D3", "D4"]);
    // the steady total is the sum of the discs' steady means
    let sum: f64 = discs.iter().map(|d| d["draft_n"].as_f64().unwrap()).sum();
    let ft = hs["total_draft_n"].as_f64().unwrap();
    assert!((sum - ft).abs() < 1e-9 * (1.0 + ft.abs()), "{sum} vs {ft}");
    assert!(ft > 0.0, "the harrow draws: F_t {ft}");
    let i = hs["imbalance_per_disc"].as_f64().unwrap();
    let ib = hs["imbalance_between_discs"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&i) && (0.0..=1.0).contains(&ib), "I {i}, I_b {ib}");
    assert!(hs["section_particles"].as_u64().unwrap() > 10);
    let a = hs["by_displacement"]["disturbed_area_m2"].as_f64().unwrap();
    assert!(a > 0.0, "A_h {a}");
    let eta = hs["by_displacement"]["efficiency_raw"].as_f64().unwrap();
    assert!((eta - a * 1e6 / ft).abs() < 1e-9 * eta, "η {eta}");
    // the velocity rule: the highest speed sampled while the rear gang passed, per particle
    let rule = hs["by_velocity"]["rule"].as_str().unwrap();
    assert!(rule.contains("while the rear gang passed"), "{rule}");
    let (sh, sec) = table(&std::fs::read_to_string(out.join("harrow_section.csv")).unwrap());
    let (pass, dv) = (
        sh.iter().position(|c| c == "pass_speed_m_s").unwrap(),
        sh.iter().position(|c| c == "disturbed_velocity").unwrap(),
    );
    let fast = sec.iter().filter(|r| r[pass] > 0.01).count();
    for r in &sec {
        assert_eq!(r[dv] == 1.0, r[pass] > 0.01, "{r:?}");
    }
    assert_eq!(fast as u64, hs["by_velocity"]["disturbed_particles"].as_u64().unwrap());
    assert!(fast > 0 && hs["by_velocity"]["disturbed_area_m2"].as_f64().unwrap() > 0.0, "{fast}");
    for c in ["cover_window", "cover_strip"] {
        let v = hs[c].as_f64().unwrap_or_else(|| panic!("{c}: {}", hs[c]));
        assert!((0.0..=1.0).contains(&v), "{c} {v}");
    }
    for f in ["harrow_section.csv", "harrow_profile.csv", "images/cover_window.png", "images/cover_strip.png"]
    {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    report_of_the_run(&out, &rows, &col, &totals, hs);
}

/// `tilth report` on the same run: the window's means recomputed from forces.csv, the
/// run's section and cover carried over, RE of the cover before tillage against 45.7 %.
fn report_of_the_run(
    out: &std::path::Path,
    rows: &[Vec<f64>],
    col: &dyn Fn(&str) -> usize,
    totals: &[Vec<f64>],
    hs: &serde_json::Value,
) {
    let st = tilth().args(["report", out.to_str().unwrap()]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let md = String::from_utf8_lossy(&st.stdout).to_string();
    assert_eq!(md, std::fs::read_to_string(out.join("harrow_report.md")).unwrap());
    for d in ["| D1 |", "| D2 |", "| D3 |", "| D4 |", "F_t = Σ F_D", "I (Eq. 5.1 per disc)", "45.7"] {
        assert!(md.contains(d), "{d} not in the report:\n{md}");
    }
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("harrow_report.json")).unwrap()).unwrap();
    let f = &r["forces"];
    let (lo, hi) = (f["window_travel_m"][0].as_f64().unwrap(), f["window_travel_m"][1].as_f64().unwrap());
    // the window: from the last disc (D4, 250 + 50·tan β mm behind D1) wholly in the bin
    assert!(lo > 0.25 && hi > lo, "window {lo} … {hi}");
    let inside: Vec<usize> = (0..rows.len())
        .filter(|&r| rows[r][col("D1_travel_m")] >= lo && rows[r][col("D1_travel_m")] <= hi)
        .collect();
    assert_eq!(f["samples"].as_u64().unwrap() as usize, inside.len());
    assert!(inside.len() > 10, "{} intervals in the window", inside.len());
    // F_t is the mean of harrow_forces.csv's Ft over the window, and the sum of the discs' means
    let ft = inside.iter().map(|&r| totals[r][2]).sum::<f64>() / inside.len() as f64;
    let got = f["total_draft_n"][0].as_f64().unwrap();
    assert!((got - ft).abs() < 1e-9 * (1.0 + ft.abs()), "{got} vs {ft}");
    let sum: f64 = f["discs"].as_array().unwrap().iter().map(|d| d["draft_n"][0].as_f64().unwrap()).sum();
    assert!((sum - ft).abs() < 1e-9 * (1.0 + ft.abs()), "{sum} vs {ft}");
    let d2 = inside.iter().map(|&r| rows[r][col("D2_lateral_N")]).sum::<f64>() / inside.len() as f64;
    let got = f["discs"][1]["lateral_n"][0].as_f64().unwrap();
    assert!((got - d2).abs() < 1e-9 * (1.0 + d2.abs()), "{got} vs {d2}");
    for k in ["imbalance_per_disc", "imbalance_between_discs"] {
        let v = f[k].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&v), "{k} {v}");
    }
    assert_eq!(&r["run_harrow"], hs);
    // the comparison: the cover before tillage against 45.7 %, and no standing stubble here
    let c = &r["comparisons"][0];
    let before = c["model"].as_f64().unwrap();
    let re = (before - 45.7).abs() / 45.7 * 100.0;
    assert!((c["relative_error_pct"].as_f64().unwrap() - re).abs() < 1e-9, "{c}");
    assert!(r["comparisons"][1]["note"].as_str().unwrap().contains("no standing residue"));
    assert!(r["cover_from_frame"].is_null(), "the run's own cover views are used");
    assert!(r["section_from_frame"].is_null(), "no --section-behind, no section from the frame");
    // the section measured again from the last VTK frame at the run's own distance (100 mm)
    // is the run's: same slice, particles and displacement-rule figures
    let st = tilth().args(["report", out.to_str().unwrap(), "--section-behind", "0.1"]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("harrow_report.json")).unwrap()).unwrap();
    let x = &r["section_from_frame"];
    let close = |a: &serde_json::Value, b: &serde_json::Value, what: &str| {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{what}: {a} from the frame, {b} in the run");
    };
    close(&x["x_m"], &hs["section_x_m"], "section x");
    assert_eq!(x["particles"], hs["section_particles"]);
    let hd = &hs["by_displacement"];
    assert!(hd["disturbed_particles"].as_u64().unwrap() > 0, "the small harrow disturbs its section");
    assert_eq!(x["disturbed_particles"], hd["disturbed_particles"]);
    close(&x["surface_roughness_m"], &hs["surface_roughness_m"], "surface roughness");
    close(&x["furrow_bottom_roughness_m"], &hd["furrow_bottom_roughness_m"], "furrow-bottom roughness");
    close(&x["disturbed_area_m2"], &hd["disturbed_area_m2"], "A_h");
    // η with the report window's F_t
    let eta =
        hd["disturbed_area_m2"].as_f64().unwrap() * 1e6 / r["forces"]["total_draft_n"][0].as_f64().unwrap();
    close(&x["efficiency_raw"], &serde_json::json!(eta), "η_raw");
    let md = String::from_utf8_lossy(&st.stdout).to_string();
    assert!(md.contains("Section 100 mm behind the rear gang's centre from the last VTK frame"), "{md}");
    let st = tilth().args(["report", out.to_str().unwrap(), "--section-behind=-1"]).output().unwrap();
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("--section-behind -1"));
    // a section outside the soil is an error, not a section of nothing
    let st = tilth().args(["report", out.to_str().unwrap(), "--section-behind", "50"]).output().unwrap();
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("no soil particle lies in the section"));
    // a summary without the views' areas (an older run): the cover is measured from the last
    // VTK frame over the same areas, and equals the run's own
    let mut old: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let hm = old["harrow"].as_object_mut().unwrap();
    hm.remove("cover_window_area_m");
    hm.remove("cover_strip_area_m");
    std::fs::write(out.join("summary.json"), serde_json::to_string(&old).unwrap()).unwrap();
    let st = tilth().args(["report", out.to_str().unwrap()]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("harrow_report.json")).unwrap()).unwrap();
    let c = &r["cover_from_frame"];
    for (k, a) in [("window", "cover_window_area_m"), ("strip", "cover_strip_area_m")] {
        let got = c[k].as_f64().unwrap();
        let want = hs[format!("cover_{k}")].as_f64().unwrap();
        assert!((got - want).abs() < 1e-12, "{k}: {got} from the frame, {want} in the run");
        for j in 0..4 {
            let (g, w) = (c[format!("{k}_area_m")][j].as_f64().unwrap(), hs[a][j].as_f64().unwrap());
            assert!((g - w).abs() < 1e-9, "{k} area {j}: {g} vs {w}");
        }
    }
    assert!(out.join("images/cover_window_report.png").is_file());
    // a window that holds no interval is named
    let st = tilth().args(["report", out.to_str().unwrap(), "--window", "5,4"]).output().unwrap();
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("--window"));
}
