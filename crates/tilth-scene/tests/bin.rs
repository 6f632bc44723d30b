//! Soil-bin preparation: particle density from a target bulk density (Eq. 6.2), depth
//! layers, the bin report, lateral zones of two sphere sizes.

use tilth_scene::{build_world, parse, run_stage, BinAreaDef};

const PI: f64 = std::f64::consts::PI;

/// A 100 mm × 100 mm box with `n` 10 mm spheres on a jittered lattice.
fn settle_bin(stages: &str, spheres: &str) -> String {
    format!(
        r#"[simulation]
seed = 3
timestep = "1e-4 s"

[[material]]
name = "soil"
density = "2650 kg/m3"
damp = 0.7

[[material]]
name = "steel"

[[contact]]
materials = ["soil", "soil"]
model = "linear"
kn = "1e4 N/m"
ks = "1e4 N/m"
fric = 0.5

[[contact]]
materials = ["soil", "steel"]
model = "linear"
kn = "1e5 N/m"
ks = "5e4 N/m"
fric = 0.3

[[wall]]
name = "bin"
material = "steel"
type = "box"
min = ["0 m", "0 m", "0 m"]
max = ["0.1 m", "0.1 m", "0.3 m"]
open_top = true

{spheres}

{stages}
"#
    )
}

const LATTICE: &str = r#"[[spheres]]
material = "soil"
radius = "5 mm"
arrangement = "lattice"
jitter = 0.5
min = ["0 m", "0 m", "0 m"]
max = ["0.1 m", "0.1 m", "0.2 m"]
count = 300"#;

#[test]
fn bulk_density_sets_the_particle_density_from_the_trimmed_bin() {
    let text = settle_bin(
        "[[stage]]\nname = \"settle\"\nduration = \"0.15 s\"\n\n[[stage]]\nname = \"trim\"\nsteps = 20\n\
         delete_above = \"25 mm\"\nbulk_density = { material = \"soil\", target = \"1458 kg/m3\" }\n",
        LATTICE,
    );
    let s = parse(&text, "bin.toml").unwrap();
    assert!(matches!(&s.bin, BinAreaDef::Box { wall, .. } if wall == "bin"));
    let mut w = build_world(&s).unwrap();
    let r0 = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    assert!(r0.bin.is_none(), "a plain settling stage has no bin report");
    let r = run_stage(&mut w, &s, 1, &mut |_, _| {}).unwrap();
    assert!(r.spheres_deleted > 0, "the trim removed spheres");
    let n = w.spheres.len();
    assert!(n > 100, "{n}");
    // V_d = 0.1 m × 0.1 m × (0.025 m − 0 m)
    let v_d = 0.1 * 0.1 * 0.025;
    let solid = n as f64 * 4.0 / 3.0 * PI * 0.005f64.powi(3);
    let rho_p = r.particle_density.unwrap();
    assert!((rho_p - 1458.0 * v_d / solid).abs() < 1e-9 * rho_p, "{rho_p}");
    assert_eq!(w.materials.get(w.materials.id("soil").unwrap()).density, rho_p);
    let mass: f64 = w.spheres.mass.iter().sum();
    let bulk = mass / v_d;
    assert!((bulk - 1458.0).abs() < 0.01 * 1458.0, "bulk density {bulk}");
    let b = r.bin.unwrap();
    assert_eq!(b.spheres, n);
    assert!((b.bulk_density - bulk).abs() < 1e-9 * bulk);
    assert!((b.packing_fraction - solid / v_d).abs() < 1e-12);
    assert!(b.packing_fraction > 0.4 && b.packing_fraction < 0.7, "{}", b.packing_fraction);
    assert!(b.coordination > 0.5 && b.coordination < 8.0, "{}", b.coordination);
    eprintln!(
        "N {n}, rho_p {rho_p:.1}, bulk {bulk:.2}, packing {:.4}, coordination {:.3}",
        b.packing_fraction, b.coordination
    );
}

#[test]
fn bulk_density_errors() {
    let e = |stage: &str| match parse(&settle_bin(stage, LATTICE), "bin.toml") {
        Ok(_) => panic!("accepted: {stage}"),
        Err(e) => e.to_string(),
    };
    let m = e("[[stage]]\nsteps = 1\nbulk_density = { material = \"soil\", target = \"1458 kg/m3\" }\n");
    assert!(m.starts_with("bin.toml:46: stage[0].bulk_density: V_d needs the trim height"), "{m}");
    let m = e("[[stage]]\nsteps = 1\ndelete_above = \"4 cm\"\nbulk_density = { material = \"steel\", target = \"1458 kg/m3\" }\n");
    assert!(m.contains("stage[0].bulk_density.material") && m.contains("has no density"), "{m}");
    let m = e("[[stage]]\nsteps = 1\ndelete_above = \"4 cm\"\nbulk_density = { material = \"soil\", target = \"1458 kg\" }\n");
    assert!(m.contains("stage[0].bulk_density.target") && m.contains("density"), "{m}");
    let m = e("[[stage]]\nsteps = 1\ndelete_above = \"4 cm\"\nbulk_density = { material = \"soil\", target = \"1458 kg/m3\", wall = \"pit\" }\n");
    assert!(m.contains("no box wall named 'pit'; box walls: bin"), "{m}");
    let m = e("[[stage]]\nsteps = 1\nlayers = [{ material = \"soil\", above = \"10 mm\" }, { material = \"soil\", above = \"20 mm\" }]\n");
    assert!(m.contains("stage[0].layers[1].above") && m.contains("strictly descending"), "{m}");
    let m = e("[[stage]]\nsteps = 1\nlayers = [{ material = \"clay\", above = \"10 mm\" }]\n");
    assert!(m.contains("stage[0].layers[0].material") && m.contains("no material named 'clay'"), "{m}");
}

/// A simple-cubic lattice of 4 × 4 × 4 touching 10 mm spheres in a 40 mm box, no gravity,
/// contacts active from a 0.01 mm reference gap; two soil materials bonded with their own
/// models and a cross-layer model.
fn cubic(stage: &str) -> String {
    let pb = |ten: &str| {
        format!(
            "model = \"linearpbond\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nrgap = \"0.01 mm\"\n\
             pb_kn = \"1e8 Pa/m\"\npb_ks = \"1e8 Pa/m\"\npb_ten = \"{ten}\"\npb_coh = \"1e5 Pa\""
        )
    };
    format!(
        r#"[simulation]
timestep = "1e-5 s"
gravity = "0 m/s2"

[[material]]
name = "topsoil"
density = "1800 kg/m3"

[[material]]
name = "subsoil"
density = "2650 kg/m3"

[[material]]
name = "steel"

[[contact]]
materials = ["topsoil", "topsoil"]
{}

[[contact]]
materials = ["subsoil", "subsoil"]
{}

[[contact]]
materials = ["topsoil", "subsoil"]
{}

[[contact]]
materials = ["topsoil", "steel"]
model = "linear"
kn = "1e5 N/m"
ks = "1e5 N/m"

[[contact]]
materials = ["subsoil", "steel"]
model = "linear"
kn = "1e5 N/m"
ks = "1e5 N/m"

[[wall]]
name = "bin"
material = "steel"
type = "box"
min = ["0 m", "0 m", "0 m"]
max = ["0.04 m", "0.04 m", "0.1 m"]
open_top = true

[[spheres]]
material = "subsoil"
radius = "5 mm"
arrangement = "lattice"
spacing = "10 mm"
min = ["0 m", "0 m", "0 m"]
max = ["0.04 m", "0.04 m", "0.04 m"]
count = 64

[[stage]]
steps = 1
{stage}
"#,
        pb("1e5 Pa"),
        pb("2e5 Pa"),
        pb("3e5 Pa")
    )
}

#[test]
fn layers_by_height_and_cross_layer_bonds() {
    let text = cubic(
        "delete_above = \"40 mm\"\nlayers = [{ material = \"topsoil\", above = \"22 mm\" }, { material = \"subsoil\", above = \"0 mm\" }]\n\
         install_bonds = { gap = \"0.5 mm\" }",
    );
    let s = parse(&text, "cubic.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    assert_eq!(w.spheres.len(), 64);
    let r = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let (top, sub) = (w.materials.id("topsoil").unwrap(), w.materials.id("subsoil").unwrap());
    for k in 0..w.spheres.len() {
        let z = w.spheres.position[k].z;
        let want = if z > 0.022 { top } else { sub };
        assert_eq!(w.spheres.material[k], want, "sphere at z = {z}");
        let m = w.materials.get(want).density * 4.0 / 3.0 * PI * 0.005f64.powi(3);
        assert!((w.spheres.mass[k] - m).abs() < 1e-12 * m);
    }
    assert_eq!(w.spheres.material.iter().filter(|&&m| m == top).count(), 32);
    // 3 × 16 × 3 = 144 lattice edges, 16 of them across the layer boundary; a bond takes
    // the layer of its contact point (studies.md §5.6): the 16 straddling pairs (centres at
    // 15 and 25 mm) touch at z = 20 mm, below the boundary at 22 mm, so they take the
    // subsoil's model (2e5 Pa), not the topsoil–subsoil pair's (3e5 Pa)
    assert_eq!(r.bonds_installed, 144);
    check_layer_bonds(&w, top, sub, |z| z > 0.022);
}

/// Every bond has the self-model of the layer its contact point lies in (`upper(z)`: the
/// topsoil), and 16 of them join spheres of the two layers.
fn check_layer_bonds(
    w: &tilth_engine::World,
    top: tilth_engine::MaterialId,
    sub: tilth_engine::MaterialId,
    upper: impl Fn(f64) -> bool,
) {
    let mut n_cross = 0;
    for b in 0..w.bonds.len() {
        let (i, j) = (w.bonds.end1[b] as usize, w.bonds.end2[b] as usize);
        let (mi, mj) = (w.spheres.material[i], w.spheres.material[j]);
        let point = 0.5 * (w.spheres.position[i] + w.spheres.position[j]);
        let layer = if upper(point.z) { top } else { sub };
        assert_eq!(w.bonds.model[b], w.materials.model_index(layer, layer).unwrap(), "bond at {point}");
        if mi != mj {
            assert_eq!(layer, sub);
            assert_eq!(w.materials.model(w.bonds.model[b]).bond.as_ref().unwrap().pb_ten, 2e5);
            n_cross += 1;
        }
    }
    assert_eq!(n_cross, 16);
}

/// Layers by depth below the surface (the trim height, 40 mm): topsoil 0–18 mm, subsoil
/// 18–40 mm: centres at 25 and 35 mm (depths 15 and 5 mm) are topsoil; the straddling
/// pairs touch at depth 20 mm and take the subsoil.
#[test]
fn layers_by_depth_below_the_surface() {
    let text = cubic(
        "delete_above = \"40 mm\"\nlayers = [{ material = \"topsoil\", depth = [\"0 mm\", \"18 mm\"] }, \
         { material = \"subsoil\", depth = [\"18 mm\", \"40 mm\"] }]\ninstall_bonds = { gap = \"0.5 mm\" }",
    );
    let s = parse(&text, "cubic.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let r = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let (top, sub) = (w.materials.id("topsoil").unwrap(), w.materials.id("subsoil").unwrap());
    for k in 0..w.spheres.len() {
        let z = w.spheres.position[k].z;
        assert_eq!(w.spheres.material[k], if 0.040 - z < 0.018 { top } else { sub }, "z = {z}");
    }
    assert_eq!(w.spheres.material.iter().filter(|&&m| m == top).count(), 32);
    assert_eq!(r.bonds_installed, 144);
    check_layer_bonds(&w, top, sub, |z| 0.040 - z < 0.018);
}

#[test]
fn a_depth_layer_table_with_gaps_or_overlaps_is_refused() {
    let e = |layers: &str| match parse(
        &cubic(&format!("delete_above = \"40 mm\"\nlayers = [{layers}]")),
        "cubic.toml",
    ) {
        Ok(_) => panic!("accepted: {layers}"),
        Err(e) => e.to_string(),
    };
    let m = e("{ material = \"topsoil\", depth = [\"0 mm\", \"18 mm\"] }, { material = \"subsoil\", depth = [\"20 mm\", \"40 mm\"] }");
    assert!(
        m.contains("stage[0].layers[1].depth")
            && m.contains("a gap: this layer starts at 20.000 mm but the one above ends at 18.000 mm"),
        "{m}"
    );
    let m = e("{ material = \"topsoil\", depth = [\"0 mm\", \"18 mm\"] }, { material = \"subsoil\", depth = [\"15 mm\", \"40 mm\"] }");
    assert!(m.contains("stage[0].layers[1].depth") && m.contains("an overlap"), "{m}");
    let m = e("{ material = \"topsoil\", depth = [\"5 mm\", \"18 mm\"] }");
    assert!(m.contains("stage[0].layers[0].depth") && m.contains("must start at the surface"), "{m}");
    let m = e("{ material = \"topsoil\", depth = [\"18 mm\", \"10 mm\"] }");
    assert!(m.contains("stage[0].layers[0].depth") && m.contains("to > from"), "{m}");
    let m = e("{ material = \"topsoil\", depth = [\"0 mm\", \"18 mm\"] }, { material = \"subsoil\", above = \"10 mm\" }");
    assert!(m.contains("stage[0].layers[1].above") && m.contains("every layer by depth"), "{m}");
}

#[test]
fn bin_report_of_a_simple_cubic_lattice() {
    let text = cubic("delete_above = \"40 mm\"\ninstall_bonds = { gap = \"0.5 mm\" }");
    let s = parse(&text, "cubic.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let r = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let b = r.bin.unwrap();
    assert_eq!(b.spheres, 64);
    assert!((b.domain_volume - 0.04f64.powi(3)).abs() < 1e-15);
    assert!((b.packing_fraction - PI / 6.0).abs() < 1e-9, "{}", b.packing_fraction);
    let rho = 2650.0 * PI / 6.0;
    assert!((b.bulk_density - rho).abs() < 1e-6 * rho, "{}", b.bulk_density);
    // 144 contacts over 64 spheres: 2 × 144 / 64 = 4.5 (6 inside, fewer at the faces)
    assert!((b.coordination - 4.5).abs() < 1e-12, "{}", b.coordination);
    assert!((b.bonds_per_particle - 4.5).abs() < 1e-12, "{}", b.bonds_per_particle);
    // the 8 interior spheres have 6 bonds each
    let mut per = vec![0; w.spheres.len()];
    for k in 0..w.bonds.len() {
        per[w.bonds.end1[k] as usize] += 1;
        per[w.bonds.end2[k] as usize] += 1;
    }
    let inside = |v: f64| v > 0.01 && v < 0.03;
    let interior: Vec<usize> = (0..w.spheres.len())
        .filter(|&k| {
            let p = w.spheres.position[k];
            inside(p.x) && inside(p.y) && inside(p.z)
        })
        .collect();
    assert_eq!(interior.len(), 8);
    assert!(interior.iter().all(|&k| per[k] == 6));
}

#[test]
fn lateral_zones_of_two_sphere_sizes_settle() {
    // studies.md §4.3 in miniature: a 40 mm strip of 10 mm spheres between two 60 mm strips
    // of 20 mm spheres
    let zone = |r: &str, y0: &str, y1: &str, count: u32| {
        format!(
            "[[spheres]]\nmaterial = \"soil\"\nradius = \"{r}\"\narrangement = \"lattice\"\njitter = 0.3\n\
             min = [\"0 m\", \"{y0}\", \"0 m\"]\nmax = [\"0.2 m\", \"{y1}\", \"0.1 m\"]\ncount = {count}\n"
        )
    };
    let spheres = format!(
        "{}\n{}\n{}",
        zone("10 mm", "0 m", "0.06 m", 60),
        zone("5 mm", "0.06 m", "0.1 m", 250),
        zone("10 mm", "0.1 m", "0.16 m", 60)
    );
    let text = settle_bin("[[stage]]\nname = \"settle\"\nduration = \"0.05 s\"\n", &spheres)
        .replace("max = [\"0.1 m\", \"0.1 m\", \"0.3 m\"]", "max = [\"0.2 m\", \"0.16 m\", \"0.3 m\"]");
    let s = parse(&text, "zones.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let n = w.spheres.len();
    let big = w.spheres.radius.iter().filter(|&&r| r > 0.007).count();
    assert!(big > 20 && n - big > 100, "{big} big of {n}");
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let sp = &w.spheres;
    for k in 0..n {
        let (p, r) = (sp.position[k], sp.radius[k]);
        assert!(p.is_finite() && sp.velocity[k].length() < 1.0, "sphere {k} at {p:?}");
        assert!(p.x > -0.1 * r && p.x < 0.2 + 0.1 * r && p.y > -0.1 * r && p.y < 0.16 + 0.1 * r, "{p:?}");
        assert!(p.z > 0.9 * r && p.z < 0.11, "{p:?}");
        // the small spheres stay in the centre strip (give or take a diameter)
        if r < 0.007 {
            assert!(p.y > 0.05 && p.y < 0.11, "{p:?}");
        }
    }
    // only near pairs are listed: a few per sphere, not all pairs of the two sizes
    let pairs = w.neighbour_pairs();
    assert!(pairs < 10 * n, "{pairs} pairs for {n} spheres");
    eprintln!("zones: {n} spheres ({big} of 20 mm), {pairs} listed pairs");
}

/// The zoned bin of issue 15 in miniature: a 300 × 200 mm bin of 10 mm-radius spheres with a
/// zone of 5 mm-radius spheres (x 90–210 mm, y 50–150 mm, from z = 30 mm up), settled,
/// trimmed at 90 mm and bonded (gap 1 mm, linear parallel bond).
fn zoned_bin(zone: &str) -> String {
    let spheres = format!(
        "[[spheres]]\nmaterial = \"soil\"\nradius = \"10 mm\"\narrangement = \"lattice\"\njitter = 0.5\n\
         min = [\"0 m\", \"0 m\", \"0 m\"]\nmax = [\"0.3 m\", \"0.2 m\", \"0.14 m\"]\n{zone}\n"
    );
    settle_bin(
        "[[stage]]\nname = \"settle\"\nduration = \"0.4 s\"\n\n[[stage]]\nname = \"bond\"\nsteps = 10\n\
         delete_above = \"90 mm\"\ninstall_bonds = { gap = \"1 mm\" }\nreset_linear_force = true\n",
        &spheres,
    )
    .replace("max = [\"0.1 m\", \"0.1 m\", \"0.3 m\"]", "max = [\"0.3 m\", \"0.2 m\", \"0.3 m\"]")
    .replace(
        "model = \"linear\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5",
        "model = \"linearpbond\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5\nlin_mode = 1\n\
         pb_kn = \"4.95e7 Pa/m\"\npb_ks = \"4.95e7 Pa/m\"\npb_rmul = 0.5\npb_ten = \"3.82e4 Pa\"\npb_coh = \"1.39e4 Pa\"",
    )
}

const ZONE: &str = "zone = { min = [\"90 mm\", \"50 mm\", \"30 mm\"], max = [\"210 mm\", \"150 mm\", \"140 mm\"], radius = \"5 mm\" }";

/// Solid fraction of the box `lo`–`hi`, from a 24³ grid of sample points (no centre-count bias).
fn solid_fraction(w: &tilth_engine::World, lo: [f64; 3], hi: [f64; 3], fine: Option<bool>) -> f64 {
    let n = 24;
    let sp = &w.spheres;
    let mut hit = 0;
    for a in 0..n {
        for b in 0..n {
            for c in 0..n {
                let t = |k: usize, i: usize| lo[k] + (i as f64 + 0.5) / n as f64 * (hi[k] - lo[k]);
                let p = tilth_engine::DVec3::new(t(0, a), t(1, b), t(2, c));
                let covered = (0..sp.len()).any(|k| {
                    fine.is_none_or(|f| (sp.radius[k] < 0.007) == f)
                        && (sp.position[k] - p).length_squared() < sp.radius[k] * sp.radius[k]
                });
                hit += covered as usize;
            }
        }
    }
    hit as f64 / (n * n * n) as f64
}

#[test]
fn a_zoned_bin_has_fine_spheres_in_its_zone_and_bonds_across_the_interface() {
    let s = parse(&zoned_bin(ZONE), "zoned.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let (zlo, zhi) = ([0.09, 0.05, 0.03], [0.21, 0.15, 0.14]);
    // distance from a point to the zone box (0 inside)
    let dist = |p: tilth_engine::DVec3, lo: [f64; 3], hi: [f64; 3]| {
        let d = |k: usize| (lo[k] - p[k]).max(p[k] - hi[k]).max(0.0);
        (d(0).powi(2) + d(1).powi(2) + d(2).powi(2)).sqrt()
    };
    // as generated: every centre inside the box is fine; every coarse centre lies at least
    // one coarse radius (10 mm) outside it; fine centres lie within one coarse lattice
    // spacing (20.4 mm) of it; no two spheres overlap
    let sp = &w.spheres;
    let n = sp.len();
    let fine = sp.radius.iter().filter(|&&r| r < 0.007).count();
    assert!(fine > 1000 && n - fine > 400, "{fine} fine of {n}");
    for k in 0..n {
        let (p, r) = (sp.position[k], sp.radius[k]);
        let d = dist(p, zlo, zhi);
        if r < 0.007 {
            assert!(d <= 0.0204 + 1e-9, "fine sphere {k} at {p:?}, {d} m from the zone");
        } else {
            assert!(
                (r - 0.01).abs() < 1e-12 && d >= 0.01 - 1e-12,
                "coarse sphere {k} at {p:?}, {d} m from the zone"
            );
        }
        for j in 0..k {
            let gap = (sp.position[j] - p).length() - sp.radius[j] - r;
            assert!(gap > -1e-12, "spheres {j} and {k} overlap by {}", -gap);
        }
    }
    // settle, trim at 90 mm, bond
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let r = run_stage(&mut w, &s, 1, &mut |_, _| {}).unwrap();
    let sp = &w.spheres;
    let n = sp.len();
    // after settling (the packing collapses by about a sixth of its height) the two sizes
    // keep to their sides within one coarse diameter (20 mm) more than the generation's
    // transition: fine centres within 40.4 mm of the zone box, coarse centres not deeper than
    // 20 mm inside it (10 mm of sinking allowed at its floor)
    let (mut worst_fine, mut worst_coarse) = (0.0f64, 0.0f64);
    for k in 0..n {
        let (p, r) = (sp.position[k], sp.radius[k]);
        if r < 0.007 {
            worst_fine = worst_fine.max(dist(p, zlo, zhi));
        } else {
            // depth inside the box (≤ 0 outside), the floor lowered by 10 mm
            let depth = (0..3)
                .map(|a| (p[a] - if a == 2 { zlo[a] - 0.01 } else { zlo[a] }).min(zhi[a] - p[a]))
                .fold(f64::INFINITY, f64::min);
            worst_coarse = worst_coarse.max(depth);
        }
    }
    eprintln!("zoned: fine centres up to {worst_fine:.4} m outside the zone, coarse up to {worst_coarse:.4} m inside");
    assert!(worst_fine <= 0.0404, "a fine sphere settled {worst_fine} m outside the zone");
    assert!(worst_coarse <= 0.02, "a coarse sphere settled {worst_coarse} m inside the zone");
    // bulk density of each part: the solid fraction of an interior box of each (sampled on
    // a point grid) lies in 0.45–0.66, and the two differ by less than 0.06 (measured: fine
    // 0.519, coarse beside the zone 0.483, coarse under it 0.506; this short settle with
    // friction 0.5 jams near the lattice's 0.49)
    let phi_fine = solid_fraction(&w, [0.12, 0.08, 0.04], [0.18, 0.12, 0.08], Some(true));
    let phi_coarse_side = solid_fraction(&w, [0.02, 0.03, 0.01], [0.06, 0.17, 0.08], Some(false));
    let phi_coarse_bed = solid_fraction(&w, [0.1, 0.06, 0.0], [0.2, 0.14, 0.02], Some(false));
    eprintln!(
        "zoned: {n} spheres after trimming, solid fraction fine {phi_fine:.3}, coarse side {phi_coarse_side:.3}, \
         coarse bed {phi_coarse_bed:.3}"
    );
    for phi in [phi_fine, phi_coarse_side, phi_coarse_bed] {
        assert!((0.45..0.66).contains(&phi), "solid fraction {phi}");
    }
    assert!((phi_fine - phi_coarse_side).abs() < 0.06, "{phi_fine} vs {phi_coarse_side}");
    assert!((phi_fine - phi_coarse_bed).abs() < 0.06, "{phi_fine} vs {phi_coarse_bed}");
    // bonds across the interface: many, with the section of the smaller sphere
    assert!(r.bonds_installed > n, "{} bonds for {n} spheres", r.bonds_installed);
    let mut cross = 0;
    for b in 0..w.bonds.len() {
        let (i, j) = (w.bonds.end1[b] as usize, w.bonds.end2[b] as usize);
        let (ri, rj) = (sp.radius[i], sp.radius[j]);
        if (ri < 0.007) != (rj < 0.007) {
            cross += 1;
            let bond = w.materials.model(w.bonds.model[b]).bond.as_ref().unwrap();
            let sec = bond.section(ri, rj);
            assert!((sec.radius - 0.5 * 0.005).abs() < 1e-12, "{}", sec.radius);
        }
    }
    eprintln!("zoned: {} bonds, {cross} across the interface", r.bonds_installed);
    assert!(cross > 50, "{cross} bonds across the interface");
}

#[test]
fn zone_errors() {
    let e = |zone: &str| match parse(&zoned_bin(zone), "zoned.toml") {
        Ok(_) => panic!("accepted: {zone}"),
        Err(e) => e.to_string(),
    };
    let m = e(&ZONE.replace("\"5 mm\"", "\"10 mm\""));
    assert!(m.starts_with("zoned.toml:") && m.contains("spheres[0].zone.radius = \"10 mm\""), "{m}");
    assert!(m.contains("smaller than the generator's radius (0.01 m)"), "{m}");
    let m = e(&ZONE.replace("\"140 mm\"", "\"150 mm\""));
    assert!(
        m.contains("spheres[0].zone.max")
            && m.contains("max z = 0.15 m is above the region's max z = 0.14 m"),
        "{m}"
    );
    let m = e(&ZONE.replace("\"90 mm\"", "\"-1 mm\""));
    assert!(m.contains("spheres[0].zone.min") && m.contains("below the region's min x"), "{m}");
    let m = e(&ZONE.replace("\"5 mm\"", "5"));
    assert!(m.contains("spheres[0].zone") || m.contains("zone.radius"), "{m}");
    let m = e(&ZONE.replace("radius", "size"));
    assert!(m.contains("unknown key") && m.contains("size"), "{m}");
    let m = e(&format!("{ZONE}\ncount = 100"));
    assert!(m.contains("spheres[0].count") && m.contains("does not apply with a zone"), "{m}");
    let m = e(&ZONE.replace("\"210 mm\"", "\"95 mm\""));
    assert!(m.contains("spheres[0].zone.max") && m.contains("too small along x"), "{m}");
    // a larger zone radius than the generator's
    let m = e(&ZONE.replace("\"5 mm\"", "\"20 mm\""));
    assert!(m.contains("spheres[0].zone.radius = \"20 mm\"") && m.contains("must be smaller"), "{m}");
    // only a lattice fills a region, so only a lattice takes a zone
    let random = zoned_bin(ZONE)
        .replace("arrangement = \"lattice\"\njitter = 0.5", "arrangement = \"random\"\ncount = 500");
    let m = parse(&random, "zoned.toml").map(|_| ()).unwrap_err().to_string();
    assert!(m.starts_with("zoned.toml:") && m.contains("spheres[0].zone"), "{m}");
    assert!(m.contains("a zone needs arrangement = \"lattice\""), "{m}");
    // nor a radius range
    let range = zoned_bin(ZONE).replace(
        "radius = \"10 mm\"\narrangement",
        "radius_min = \"9 mm\"\nradius_max = \"10 mm\"\narrangement",
    );
    let m = parse(&range, "zoned.toml").map(|_| ()).unwrap_err().to_string();
    assert!(m.contains("spheres[0].zone") && m.contains("fixed radius"), "{m}");
}

/// The shipped zoned Chapter 3 scenario and its reduced pair: the residue area and every
/// tracer (with its half length along travel and its radius) lie on the fine zone's plan
/// and away from its edges by at least a tracer radius; the rim's track below the surface
/// (y 0.30-0.41 m at the working pose, 0.20-0.31 m in the reduced bin) lies inside the zone
/// with 100 mm to spare on the open side; the top view is the whole bin.
#[test]
fn the_zoned_ch3_scenarios_keep_residue_and_tracers_on_the_fine_zone() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/ch3");
    for (file, rim_y, bin) in
        [("zoned_L125.toml", (0.30, 0.41), [1.2, 0.9]), ("reduced_zoned.toml", (0.20, 0.31), [0.6, 0.52])]
    {
        let path = root.join(file);
        let s = parse(&std::fs::read_to_string(&path).unwrap(), path.to_str().unwrap()).unwrap();
        let z = s.spheres[0].zone.expect("a zone");
        assert_eq!(z.radius, 0.005, "{file}");
        let res = &s.residue[0];
        for a in 0..2 {
            assert!(res.min[a] >= z.min[a] - 1e-12 && res.max[a] <= z.max[a] + 1e-12, "{file}: residue area");
        }
        let tracers = tilth_scene::residue::tracer_positions(&s).expect("tracers");
        let half = 0.5 * res.length;
        for (k, p) in tracers.iter().enumerate() {
            assert!(p.x - half >= z.min[0] && p.x + half <= z.max[0], "{file}: tracer {k} at x {}", p.x);
            assert!(
                p.y - res.radius >= z.min[1] + res.radius && p.y + res.radius <= z.max[1] - res.radius,
                "{file}: tracer {k} at y {}",
                p.y
            );
        }
        // the rim's track: the first tracer (D0) is the contour's front point, on the rim
        assert!((tracers[0].y - rim_y.0).abs() < 0.005, "{file}: D0 at y {}", tracers[0].y);
        assert!(rim_y.0 - z.min[1] >= 0.1 - 1e-9 && z.max[1] - rim_y.1 >= 0.1, "{file}: lateral margin");
        // the zone's floor lies at least 20 mm below the disc's lowest point as generated (the
        // fine lattice's fill band and settling put the lowest fine centres 30-40 mm below it)
        let disc = s.tools[0].disc.as_ref().unwrap();
        assert!(disc.soil_surface - disc.depth - z.min[2] >= 0.02 - 1e-9, "{file}: zone floor {}", z.min[2]);
        let tv = s.output.topview.as_ref().unwrap();
        assert_eq!((tv.min, tv.max), ([0.0, 0.0], bin), "{file}");
    }
}
