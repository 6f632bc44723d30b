//! Scenario → World: counts, masses, walls, model parameters, generators.

mod common;
use common::{edit, BASE};
use std::f64::consts::PI;
use tilth_engine::{BondStiffness, LinMode, LinearStiffness, Timestep, WallShape, World};
use tilth_scene::{build_world, parse, sample_interval};

fn world_of(text: &str) -> World {
    let s = parse(text, "test.toml").unwrap();
    build_world(&s).unwrap()
}

fn assert_no_overlap_and_inside(w: &World, lo: [f64; 3], hi: [f64; 3]) {
    let s = &w.spheres;
    for i in 0..s.len() {
        let (p, r) = (s.position[i], s.radius[i]);
        for a in 0..3 {
            assert!(
                p[a] - r >= lo[a] - 1e-12 && p[a] + r <= hi[a] + 1e-12,
                "sphere {i} at {p:?} (r {r}) leaves the region"
            );
        }
        for j in 0..i {
            let d = (s.position[j] - p).length();
            assert!(d >= r + s.radius[j] - 1e-12, "spheres {i} and {j} overlap: distance {d}");
        }
    }
}

#[test]
fn small_scenario_builds_the_expected_world() {
    let w = world_of(BASE);
    assert_eq!(w.spheres.len(), 50);
    let m = 2650.0 * 4.0 / 3.0 * PI * 0.005f64.powi(3);
    for k in 0..w.spheres.len() {
        assert_eq!(w.spheres.radius[k], 0.005);
        assert!((w.spheres.mass[k] - m).abs() < 1e-15, "{} vs {m}", w.spheres.mass[k]);
        assert!((w.spheres.inertia[k] - 0.4 * m * 0.005 * 0.005).abs() < 1e-18);
    }
    // open-top box: five planes
    let names: Vec<&str> = w.walls.iter().map(|w| w.name.as_str()).collect();
    assert_eq!(names, ["bin.xmin", "bin.xmax", "bin.ymin", "bin.ymax", "bin.zmin"]);
    let closed = world_of(&edit("open_top = true", "open_top = false"));
    assert_eq!(closed.walls.len(), 6);
    assert_eq!(closed.walls[5].name, "bin.zmax");
    assert_eq!(
        closed.walls[5].shape,
        WallShape::Plane { point: glam::DVec3::new(0.1, 0.1, 0.2), normal: -glam::DVec3::Z }
    );

    // materials and per-pair models
    let t = &w.materials;
    let (soil, steel) = (t.id("soil").unwrap(), t.id("steel").unwrap());
    assert_eq!(t.get(soil).density, 2650.0);
    assert_eq!(t.get(soil).local_damping, 0.7);
    assert_eq!(t.get(steel).local_damping, 0.0);
    let ss = t.model(t.model_index(soil, soil).unwrap());
    assert_eq!(ss.linear().unwrap().stiffness, LinearStiffness::Fixed { kn: 1e4, ks: 1e4 });
    assert_eq!(ss.linear().unwrap().fric, 0.5);
    assert_eq!(ss.linear().unwrap().lin_mode, LinMode::Absolute);
    assert!(ss.bond.is_none());
    let sw = t.model(t.model_index(steel, soil).unwrap());
    assert_eq!(sw.linear().unwrap().stiffness, LinearStiffness::Fixed { kn: 1e5, ks: 5e4 });
    assert_eq!(sw.linear().unwrap().fric, 0.3);
    assert!(t.model_index(steel, steel).is_none());

    assert_eq!(w.settings.timestep, Timestep::Fixed(1e-4));
    assert_eq!(w.settings.gravity, glam::DVec3::new(0.0, 0.0, -9.81));
    // no [output]: 1/200 of the 0.01 s run
    let s = parse(BASE, "test.toml").unwrap();
    assert!((sample_interval(&s) - 0.01 / 200.0).abs() < 1e-18);
}

const BONDED: &str = r#"
[[contact]]
materials = ["soil", "soil"]
model = "linearpbond"
kn = "8.73e3 N/m"
ks = "8.73e3 N/m"
fric = 0.36
lin_mode = 1
dp_nratio = 0.2
dp_mode = 3
rgap = "0.1 mm"
pb_kn = "4.95e7 Pa/m"
pb_ks = "4.95e7 Pa/m"
pb_rmul = 0.5
pb_mcf = 0.8
pb_ten = "3.82e4 Pa"
pb_coh = "1.39e4 Pa"
pb_fa = "20 deg"
"#;

fn bonded_base() -> String {
    edit(
        "[[contact]]\nmaterials = [\"soil\", \"soil\"]\nmodel = \"linear\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5\n",
        BONDED,
    )
}

#[test]
fn parallel_bond_parameters_reach_the_engine() {
    let w = world_of(&bonded_base());
    let t = &w.materials;
    let soil = t.id("soil").unwrap();
    let m = t.model(t.model_index(soil, soil).unwrap());
    assert_eq!(m.linear().unwrap().stiffness, LinearStiffness::Fixed { kn: 8.73e3, ks: 8.73e3 });
    assert_eq!(m.linear().unwrap().fric, 0.36);
    assert_eq!(m.linear().unwrap().lin_mode, LinMode::Incremental);
    assert_eq!(m.linear().unwrap().dp_nratio, 0.2);
    assert_eq!(m.linear().unwrap().dp_mode, 3);
    assert!((m.linear().unwrap().rgap - 1e-4).abs() < 1e-18);
    let b = m.bond.expect("bond parameters");
    assert_eq!(b.stiffness, BondStiffness::Fixed { pb_kn: 4.95e7, pb_ks: 4.95e7 });
    assert_eq!((b.pb_rmul, b.pb_mcf, b.pb_ten, b.pb_coh), (0.5, 0.8, 3.82e4, 1.39e4));
    assert!((b.pb_fa - 20f64.to_radians()).abs() < 1e-15);
}

#[test]
fn plane_and_rect_walls() {
    let text = edit(
        "[[spheres]]",
        r#"[[wall]]
name = "floor"
material = "steel"
type = "plane"
point = ["0 m", "0 m", "-1 cm"]
normal = [0, 0, 2]

[[wall]]
name = "plate"
material = "steel"
type = "rect"
center = ["50 mm", "50 mm", "150 mm"]
u = [0, 1, 0]
v = [0, 1, 1]
size = ["80 mm", "40 mm"]
velocity = ["1 m/s", "0 m/s", "0 m/s"]

[[spheres]]"#,
    );
    let w = world_of(&text);
    assert_eq!(w.walls.len(), 7);
    let floor = &w.walls[w.wall_index("floor").unwrap()];
    assert_eq!(
        floor.shape,
        WallShape::Plane { point: glam::DVec3::new(0.0, 0.0, -0.01), normal: glam::DVec3::Z }
    );
    let plate = &w.walls[w.wall_index("plate").unwrap()];
    let WallShape::Rect { center, u, v, half_u, half_v } = plate.shape else { panic!("rect expected") };
    assert!((center - glam::DVec3::new(0.05, 0.05, 0.15)).length() < 1e-15);
    assert_eq!(u, glam::DVec3::Y);
    assert!((v - glam::DVec3::Z).length() < 1e-12, "v is orthonormalised: {v:?}");
    assert!((half_u - 0.04).abs() < 1e-15 && (half_v - 0.02).abs() < 1e-15);
    assert_eq!(plate.velocity, glam::DVec3::new(1.0, 0.0, 0.0));
}

const LATTICE: &str = r#"[[spheres]]
material = "soil"
radius_min = "3 mm"
radius_max = "5 mm"
arrangement = "lattice"
min = ["0 m", "0 m", "0 m"]
max = ["0.1 m", "0.1 m", "0.1 m"]
spacing = "12 mm"
jitter = 0.9
"#;

fn with_generator(gen: &str, seed: u64) -> String {
    let base = edit("seed = 7", &format!("seed = {seed}"));
    let start = base.find("[[spheres]]").unwrap();
    let end = base.find("[[stage]]").unwrap();
    format!("{}{}\n{}", &base[..start], gen, &base[end..])
}

#[test]
fn lattice_generator() {
    let w = world_of(&with_generator(LATTICE, 5));
    // sites per axis: floor((0.1 − 0.01) / 0.012) + 1 = 8
    assert_eq!(w.spheres.len(), 512);
    assert_no_overlap_and_inside(&w, [0.0; 3], [0.1; 3]);
    assert!(w.spheres.radius.iter().all(|&r| (0.003..=0.005).contains(&r)));
    let spread = w.spheres.radius.iter().cloned().fold(0.0, f64::max)
        - w.spheres.radius.iter().cloned().fold(1.0, f64::min);
    assert!(spread > 0.0015, "radii are drawn from the range");
    // deterministic for a seed, different for another
    let again = world_of(&with_generator(LATTICE, 5));
    assert_eq!(w.spheres.position, again.spheres.position);
    assert_eq!(w.spheres.radius, again.spheres.radius);
    let other = world_of(&with_generator(LATTICE, 6));
    assert_ne!(w.spheres.position, other.spheres.position);
    // bottom layer first, centred in x and y
    let plain = world_of(&with_generator(&LATTICE.replace("jitter = 0.9\n", "count = 10\n"), 5));
    assert_eq!(plain.spheres.len(), 10);
    assert!(plain.spheres.position.iter().all(|p| (p.z - 0.005).abs() < 1e-12));
    assert!((plain.spheres.position[0].x - (0.005 + 0.5 * (0.09 - 7.0 * 0.012))).abs() < 1e-12);
}

#[test]
fn lattice_count_beyond_the_sites_is_an_error() {
    let s =
        parse(&with_generator(&LATTICE.replace("jitter = 0.9\n", "count = 600\n"), 5), "test.toml").unwrap();
    let e = build_world(&s).err().expect("too many").to_string();
    assert_eq!(
        e,
        "test.toml:36: spheres[0]: count = 600, but the region holds only 512 lattice sites (8 × 8 × 8 at spacing 0.012 m); \
         enlarge the region or lower count"
    );
}

const RANDOM: &str = r#"[[spheres]]
material = "soil"
radius_min = "2 mm"
radius_max = "4 mm"
arrangement = "random"
min = ["0 m", "0 m", "0 m"]
max = ["0.1 m", "0.1 m", "0.1 m"]
count = 1500
"#;

#[test]
fn random_generator() {
    let w = world_of(&with_generator(RANDOM, 11));
    assert_eq!(w.spheres.len(), 1500);
    assert_no_overlap_and_inside(&w, [0.0; 3], [0.1; 3]);
    let again = world_of(&with_generator(RANDOM, 11));
    assert_eq!(w.spheres.position, again.spheres.position);
    assert_eq!(w.spheres.radius, again.spheres.radius);
    let other = world_of(&with_generator(RANDOM, 12));
    assert_ne!(w.spheres.position, other.spheres.position);
}

#[test]
fn generators_avoid_each_other() {
    let two = format!("{LATTICE}\n{}", RANDOM.replace("count = 1500", "count = 300"));
    let w = world_of(&with_generator(&two, 3));
    assert_eq!(w.spheres.len(), 512 + 300);
    assert_no_overlap_and_inside(&w, [0.0; 3], [0.1; 3]);
}

#[test]
fn random_with_an_impossible_count_is_a_clear_error() {
    // beyond what random insertion can reach: refused at once
    let s = parse(&with_generator(&RANDOM.replace("count = 1500", "count = 20000"), 1), "test.toml").unwrap();
    let e = build_world(&s).err().expect("impossible").to_string();
    assert!(e.starts_with("test.toml:36: spheres[0]: 20000 spheres would fill "), "{e}");
    assert!(e.contains("random insertion jams at about 38 %"), "{e}");
    // below that bound in volume, but the walls leave too little room: the attempts run out
    let tight = RANDOM
        .replace("radius_min = \"2 mm\"\nradius_max = \"4 mm\"", "radius = \"4 mm\"")
        .replace("count = 1500", "count = 1300");
    let s = parse(&with_generator(&tight, 1), "test.toml").unwrap();
    let e = build_world(&s).err().expect("impossible").to_string();
    assert!(e.starts_with("test.toml:36: spheres[0]: could place only "), "{e}");
    assert!(e.contains("of count = 1300 spheres at random"), "{e}");
}

#[test]
fn resolved_scenario_serializes_in_si() {
    let s = parse(&bonded_base(), "runs/test.toml").unwrap();
    let j = serde_json::to_value(&s).unwrap();
    assert_eq!(j["source_path"], "runs/test.toml");
    assert!(j.get("text").is_none());
    assert_eq!(j["simulation"]["name"], "test");
    assert_eq!(j["simulation"]["timestep"]["kind"], "fixed");
    assert_eq!(j["simulation"]["timestep"]["dt"], 1e-4);
    assert_eq!(j["materials"][0]["density"], 2650.0);
    assert_eq!(j["contacts"][0]["model"], "linearpbond");
    assert_eq!(j["contacts"][0]["bond"]["pb_ten"], 3.82e4);
    assert_eq!(j["spheres"][0]["radius"]["radius"], 0.005);
    assert_eq!(j["walls"][0]["shape"]["type"], "box");
    assert_eq!(j["stages"][0]["end"]["duration"], 0.01);
}

/// PFC property inheritance (PHYSICS.md §1.6, §1.8 test 6): material surface properties
/// combine in series with the smaller friction; a property one material lacks keeps the
/// pair's value; off (the default) the pair values stand.
#[test]
fn property_inheritance_combines_material_surface_properties() {
    let text = edit("seed = 7\n", "seed = 7\nproperty_inheritance = true\n")
        .replace("damp = 0.7\n", "damp = 0.7\nkn = \"1e6 N/m\"\nfric = 0.3\n")
        .replace("name = \"steel\"\n", "name = \"steel\"\nkn = \"1e8 N/m\"\nks = \"1e8 N/m\"\nfric = 0.5\n");
    let w = world_of(&text);
    let t = &w.materials;
    let (soil, steel) = (t.id("soil").unwrap(), t.id("steel").unwrap());
    let wall = t.model(t.model_index(soil, steel).unwrap()).linear().unwrap();
    let LinearStiffness::Fixed { kn, ks } = wall.stiffness else { panic!() };
    assert!((kn - 9.90099e5).abs() < 0.01, "soil–steel kn {kn}");
    assert_eq!(ks, 5e4, "soil has no ks: the pair's value");
    assert_eq!(wall.fric, 0.3);
    let soil_soil = t.model(t.model_index(soil, soil).unwrap()).linear().unwrap();
    assert_eq!(soil_soil.stiffness, LinearStiffness::Fixed { kn: 5e5, ks: 1e4 });
    assert_eq!(soil_soil.fric, 0.3);
    // off by default
    let w = world_of(BASE);
    let t = &w.materials;
    assert!(!t.inheritance());
    let wall = t.model(t.model_index(soil, steel).unwrap()).linear().unwrap();
    assert_eq!((wall.stiffness, wall.fric), (LinearStiffness::Fixed { kn: 1e5, ks: 5e4 }, 0.3));
}
