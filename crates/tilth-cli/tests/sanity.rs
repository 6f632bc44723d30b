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
    let stiff = drop_text().replace("kn = \"1e4 N/m\"", "kn = \"1e30 N/m\"");
    let o = check(&dir, &stiff);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains(
            "warning: [[contact]] materials [\"soil\", \"soil\"]: kn = 1.000e30 N/m is above any real contact"
        ),
        "{}",
        err(&o)
    );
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

fn quickstart_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/quickstart.toml"))
        .unwrap()
}

#[test]
fn a_tool_inside_the_soil_at_the_start_is_refused() {
    let dir = temp_dir("sanity-inside");
    let o = check(
        &dir,
        &quickstart_text().replace("start = [\"-0.27 m\", \"0.3 m\"]", "start = [\"0.6 m\", \"0.3 m\"]"),
    );
    assert!(!o.status.success());
    assert!(
        err(&o).contains(
            "tool 'disc' (line 56) overlaps 321 sphere(s) at the start (the deepest by 1.00 × radius): it starts \
             inside the soil"
        ),
        "{}",
        err(&o)
    );
}

#[test]
fn a_tool_across_a_bin_wall_and_tools_that_cross_are_flagged() {
    let dir = temp_dir("sanity-across");
    // the disc waits before the bin (x < 0) but straddles its side wall y = 0.6 m
    let o = check(
        &dir,
        &quickstart_text().replace("start = [\"-0.27 m\", \"0.3 m\"]", "start = [\"-0.27 m\", \"0.6 m\"]"),
    );
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains("warning: tool 'disc' (line 56) starts across wall 'bin.ymax' (")
            && err(&o).contains("walls do not stop tools and the part beyond meets no soil"),
        "{}",
        err(&o)
    );
    // a second disc 100 mm behind the first: the two 508 mm discs cut through each other
    let q = quickstart_text();
    let tool = &q[q.find("[[tool]]").unwrap()..q.find("[[spheres]]").unwrap()];
    let second = tool
        .replace("name = \"disc\"", "name = \"disc2\"")
        .replace("[\"-0.27 m\", \"0.3 m\"]", "[\"-0.37 m\", \"0.3 m\"]");
    let twin = tool.replace("name = \"disc\"", "name = \"disc2\"");
    let o = check(&dir, &q.replace("[[spheres]]", &format!("{twin}[[spheres]]")));
    assert!(o.status.success(), "{}", err(&o));
    assert!(err(&o).contains("warning: tools 'disc' and 'disc2' are at the same pose"), "{}", err(&o));
    let o = check(&dir, &q.replace("[[spheres]]", &format!("{second}[[spheres]]")));
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains(
            "warning: tools 'disc' (line 56) and 'disc2' (line 71) overlap at the start: tools pass through each other"
        ),
        "{}",
        err(&o)
    );
}

#[test]
fn spheres_made_outside_the_walls_are_refused() {
    let dir = temp_dir("sanity-outside");
    let t = drop_text().replace(
        "min = [\"0 m\", \"0 m\", \"0 m\"]\nmax = [\"0.1 m\", \"0.1 m\", \"0.12 m\"]",
        "min = [\"0.2 m\", \"0 m\", \"0 m\"]\nmax = [\"0.3 m\", \"0.1 m\", \"0.12 m\"]",
    );
    let o = check(&dir, &t);
    assert!(!o.status.success());
    assert!(
        err(&o).contains("spheres[0] (line 42): 300 of its spheres start behind plane 'bin.xmax' (up to")
            && err(&o).contains("outside the walls: keep the generator's min/max inside them"),
        "{}",
        err(&o)
    );
    assert!(!err(&o).contains("timestep"), "no timestep diagnosis: {}", err(&o));
}

#[test]
fn a_layer_that_takes_no_sphere_is_flagged_before_and_during_the_run() {
    let dir = temp_dir("sanity-layer");
    let t = drop_text().replace(
        "duration = \"0.25 s\"",
        "duration = \"0.05 s\"\nlayers = [{ material = \"soil\", above = \"10 m\" }, { material = \"soil\", above = \"0 m\" }]",
    );
    let o = check(&dir, &t);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains(
            "warning: stage 'drop' (line 50): layers[0] (material 'soil', above = 10000.0 mm) is above every sphere"
        ),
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
    let said =
        "warning: stage 'drop' (line 50): layers[0] (material 'soil', above = 10000.0 mm) takes no sphere";
    assert!(log.contains(said), "{log}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let w = v["warnings"].as_array().unwrap();
    assert!(w.iter().any(|w| w.as_str().unwrap().contains("takes no sphere")), "{w:?}");
}

#[test]
fn a_bulk_density_the_packing_cannot_carry_is_flagged_before_and_during_the_run() {
    let dir = temp_dir("sanity-bulk");
    // 300 spheres of 5 mm fill 1.57e-4 m³ of the 0.1 × 0.1 × 0.1 m domain: φ ≤ 0.157
    let t = drop_text().replace(
        "duration = \"0.25 s\"",
        "duration = \"0.02 s\"\ndelete_above = \"100 mm\"\nbulk_density = { material = \"soil\", target = \"1458 kg/m3\" }",
    );
    let o = check(&dir, &t);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains(
            "warning: stage 'drop' (line 50): bulk_density target 1458 kg/m³ needs a particle density of at least \
             9282 kg/m³: the spheres of soil fill at most φ = 0.157 of V_d = 1.0000e-3 m³, less than any settled bed (0.45–0.64)"
        ),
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
    // the trim at 100 mm took the spheres generated above it: φ = 0.136 after it
    assert!(
        log.contains("needs a particle density of 10751 kg/m³: the spheres of soil fill φ = 0.136"),
        "{log}"
    );
}

#[test]
fn mesh_problems_are_printed_and_logged_not_only_stored() {
    let dir = temp_dir("sanity-mesh");
    let facet = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        let v = |p: [f64; 3]| format!("vertex {} {} {}\n", p[0], p[1], p[2]);
        format!("facet normal 0 0 0\nouter loop\n{}{}{}endloop\nendfacet\n", v(a), v(b), v(c))
    };
    // an open square plate and a zero-area sliver
    let (o, x, xz, z) = ([0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.05, 0.0, 0.05], [0.0, 0.0, 0.05]);
    let stl = format!(
        "solid p\n{}{}{}endsolid p\n",
        facet(o, x, xz),
        facet(o, xz, z),
        facet(o, x, [0.025, 0.0, 0.0])
    );
    std::fs::write(dir.join("plate.stl"), stl).unwrap();
    let t = drop_text().replace("duration = \"0.25 s\"", "duration = \"0.01 s\"").replace(
        "[[spheres]]",
        "[[tool]]\nname = \"plate\"\nmaterial = \"steel\"\ntype = \"mesh\"\nfile = \"plate.stl\"\n\
         position = [\"-0.2 m\", \"0.02 m\", \"0.02 m\"]\n\n[[spheres]]",
    );
    let o = check(&dir, &t);
    assert!(o.status.success(), "{}", err(&o));
    let e = err(&o);
    assert!(
        e.contains("warning: tool 'plate' (line 42): ") && e.contains("dropped 1 degenerate triangle(s)"),
        "{e}"
    );
    assert!(e.contains("4 open boundary edge(s): the surface is not a closed shell"), "{e}");
    let out = dir.join("run");
    let o = tilth()
        .args(["run", dir.join("s.toml").to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(
        log.contains("warning: tool 'plate' (line 42): ") && log.contains("degenerate triangle"),
        "{log}"
    );
    // the plate exported in millimetres and read as metres: 70.7 m across
    let (o, x, xz, z) = ([0.0, 0.0, 0.0], [50.0, 0.0, 0.0], [50.0, 0.0, 50.0], [0.0, 0.0, 50.0]);
    let stl = format!("solid p\n{}{}endsolid p\n", facet(o, x, xz), facet(o, xz, z));
    std::fs::write(dir.join("plate.stl"), stl).unwrap();
    let o = check(
        &dir,
        &t.replace("[\"-0.2 m\", \"0.02 m\", \"0.02 m\"]", "[\"-0.2 m\", \"-0.2 m\", \"0.02 m\"]"),
    );
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains(
            "warning: tool 'plate' (line 42) is 7.071e1 m across and the soil 1.676e-1 m: check the mesh units \
             (a file in millimetres needs scale = 0.001)"
        ),
        "{}",
        err(&o)
    );
}

#[test]
fn residue_that_cannot_lie_side_by_side_is_refused_before_the_settling() {
    let dir = temp_dir("sanity-residue");
    let sc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/ch3/scaled_L125.toml");
    let text = std::fs::read_to_string(&sc).unwrap();
    let o = check(&dir, &text.replace("count = 49 ", "count = 49000 "));
    let e = err(&o);
    assert!(!o.status.success());
    assert!(
        e.contains(
            "residue 'corn' (line 125): 49000 pieces cover 97.33 × the area of 1.0800 m² in plan, so they cannot \
             lie side by side"
        ),
        "{e}"
    );
    let o = check(&dir, &text.replace("count = 49 ", "count = 400 "));
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains("warning: residue 'corn' (line 125): 400 pieces cover 0.79 × the area"),
        "{}",
        err(&o)
    );
}

#[test]
fn a_sphere_zone_that_selects_nothing_is_refused() {
    let dir = temp_dir("sanity-zone");
    // a second lattice over the first one's box: every site is taken
    let t = drop_text()
        .replace("arrangement = \"random\"", "arrangement = \"lattice\"")
        .replace("count = 300\n", "");
    let zone = &t[t.find("[[spheres]]").unwrap()..t.find("[[stage]]").unwrap()];
    let o = check(&dir, &t.replace("[[stage]]", &format!("{zone}[[stage]]")));
    assert!(!o.status.success());
    assert!(
        err(&o).contains(
            "s.toml:49: spheres[1]: no lattice site is free (inside the region, clear of earlier generators' \
             spheres): this generator would make no sphere"
        ),
        "{}",
        err(&o)
    );
}

#[test]
fn a_layer_material_without_a_contact_model_is_refused_by_check() {
    let dir = temp_dir("sanity-layer-model");
    let t = drop_text()
        .replace(
            "[[material]]\nname = \"steel\"",
            "[[material]]\nname = \"top\"\ndensity = \"2000 kg/m3\"\n\n[[material]]\nname = \"steel\"",
        )
        .replace(
            "duration = \"0.25 s\"",
            "duration = \"0.25 s\"\nlayers = [{ material = \"top\", above = \"50 mm\" }]",
        );
    let o = check(&dir, &t);
    assert!(!o.status.success());
    let e = err(&o);
    assert!(e.contains("s.toml: the scenario cannot give a meaningful result:"), "{e}");
    for pair in ["[\"soil\", \"top\"]", "[\"top\", \"top\"]", "[\"top\", \"steel\"]"] {
        assert!(
            e.contains(&format!("no [[contact]] for materials {pair}, which meet in this scenario: add one")),
            "{e}"
        );
    }
}
