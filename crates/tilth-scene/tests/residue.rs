//! Residue layers and tracers in scenarios (studies.md §2.4, §2.8): counts from a mass,
//! layout without overlap, tracer positions on a disc's contact contour, and errors.

use glam::DVec3;
use tilth_engine::body::segment::closest_segments;
use tilth_scene::residue::{contour_front, tracer_positions};
use tilth_scene::{build_world, parse, run_stage};

/// A bed of 20 mm spheres in a 0.6 m × 0.4 m box, a disc, and a residue layer.
fn scenario(residue: &str, tilt: &str, beta: &str) -> String {
    let materials =
        include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/residue_materials.toml"));
    format!(
        r#"
[simulation]
name = "residue_test"
seed = 7
timestep = "2e-5 s"

{materials}
[[wall]]
name = "bin"
material = "steel"
type = "box"
min = ["0 m", "0 m", "0 m"]
max = ["0.6 m", "0.4 m", "0.3 m"]
open_top = true

[[tool]]
name = "disc"
material = "steel"
type = "concave_disc"
segments = 48
rings = 6
tilt_angle = "{tilt}"
disc_angle = "{beta}"
depth = "80 mm"
soil_surface = "40 mm"
start = ["-0.27 m", "0.15 m"]
speed = "8 km/h"
rolling = "free"
stage = "cut"

[[spheres]]
material = "soil"
radius = "10 mm"
arrangement = "lattice"
min = ["0 m", "0 m", "0 m"]
max = ["0.6 m", "0.4 m", "0.04 m"]

{residue}

[[stage]]
name = "residue"
steps = 10

[[stage]]
name = "cut"
steps = 1
"#
    )
}

const LAYER: &str = r#"
[[residue]]
name = "corn"
material = "residue"
diameter = "17.7 mm"
length = "125 mm"
mass = "100 g"
min = ["0 m", "0 m"]
max = ["0.6 m", "0.4 m"]
stage = "residue"
"#;

/// A layer given by mass gets round(M / m_piece) pieces (within one piece of M), laid
/// horizontally inside the area, none overlapping another, just above the soil.
#[test]
fn a_residue_layer_hits_its_mass_without_overlaps() {
    let s = parse(&scenario(LAYER, "20 deg", "17 deg"), "r.toml").unwrap();
    let r = &s.residue[0];
    // 125 mm × Ø17.7 mm at 178.3 kg/m³ as a solid cylinder: 5.4840 g a piece → 18 pieces
    assert!((r.piece_mass - 5.4840e-3).abs() < 1e-7, "{}", r.piece_mass);
    assert_eq!(r.count, 18);
    let mut w = build_world(&s).unwrap();
    let top = (0..w.spheres.len()).map(|k| w.spheres.position[k].z + w.spheres.radius[k]).fold(0.0, f64::max);
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let c = &w.capsules;
    assert_eq!(c.len(), 18);
    let total: f64 = c.mass.iter().sum();
    assert!((total - 0.1).abs() <= 0.5 * r.piece_mass, "total {total} kg for 0.1 kg");
    for a in 0..c.len() {
        let (p, q) = c.ends(a);
        assert!(c.axis(a).z.abs() < 1e-3, "lying flat");
        for x in [p, q] {
            assert!(x.x >= r.radius && x.x <= 0.6 - r.radius && x.y >= r.radius && x.y <= 0.4 - r.radius);
        }
        // laid half a radius above the soil top (the default drop gap)
        assert!(
            (c.initial_position[a].z - (top + 1.5 * r.radius)).abs() < 1e-12,
            "{}",
            c.initial_position[a].z
        );
        for b in a + 1..c.len() {
            let (pb, qb) = c.ends(b);
            let (_, _, x, y) = closest_segments(p, q, pb, qb);
            assert!((y - x).length() >= 2.0 * r.radius, "pieces {a} and {b} overlap");
        }
    }
    // the same seed lays out the same layer
    let mut w2 = build_world(&s).unwrap();
    run_stage(&mut w2, &s, 0, &mut |_, _| {}).unwrap();
    assert_eq!(w.state_hash(), w2.state_hash());
}

/// D0 sits at the front point A of the contour where the rim circle meets the soil
/// surface; the others follow toward the throw (concave) side. Checked against a dense
/// walk around the rim circle for several tilt and disc angles.
#[test]
fn tracers_start_on_the_contact_contour() {
    for (tilt, beta) in [(20.0, 17.0), (10.0, 25.0), (25.0, 5.0), (15.0, 30.0)] {
        let tracers = r#"
[tracers]
residue = "corn"
tool = "disc"
distances = ["0 mm", "60 mm", "120 mm"]
at_travel = "0.3 m"
"#;
        let text = scenario(&format!("{LAYER}{tracers}"), &format!("{tilt} deg"), &format!("{beta} deg"));
        let s = parse(&text, "t.toml").unwrap();
        let tool = &s.tools[0];
        let a = contour_front(tool, 0.3).unwrap();
        let n = DVec3::from_array(tool.axis.unwrap());
        let c = DVec3::from_array(tool.center) + DVec3::X * 0.3;
        let r = tool.radius.unwrap();
        assert!(((a - c).length() - r).abs() < 1e-12, "on the rim circle");
        assert!((a - c).dot(n).abs() < 1e-12, "in the rim plane");
        assert!((a.z - 0.04).abs() < 1e-12, "at the soil surface");
        // brute force: the rim points below the surface, and the frontmost crossing
        let u = n.cross(DVec3::Z).normalize();
        let v = n.cross(u);
        let mut front = f64::NEG_INFINITY;
        let k = 200_000;
        for i in 0..k {
            let phi = i as f64 / k as f64 * std::f64::consts::TAU;
            let x = c + (u * phi.cos() + v * phi.sin()) * r;
            let phi2 = (i + 1) as f64 / k as f64 * std::f64::consts::TAU;
            let x2 = c + (u * phi2.cos() + v * phi2.sin()) * r;
            if (x.z - 0.04) * (x2.z - 0.04) <= 0.0 {
                front = front.max(x.x);
            }
        }
        assert!((a.x - front).abs() < 1e-4, "α {tilt} β {beta}: A.x {} vs {front}", a.x);
        // the concave face looks to +y here, so the tracers step toward +y
        assert!(n.y > 0.0);
        let p = tracer_positions(&s).unwrap();
        for (k, d) in [0.0, 0.06, 0.12].iter().enumerate() {
            assert!((p[k] - (a + DVec3::Y * *d)).length() < 1e-12);
        }
        // laid out: the tracers come first, tagged 1…3, lying along x at those positions
        let mut w = build_world(&s).unwrap();
        run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
        assert_eq!(w.capsules.len(), 3 + 18);
        for k in 0..3 {
            assert_eq!(w.capsules.tag[k], k as u32 + 1);
            let x0 = w.capsules.initial_position[k];
            assert!((x0.x - p[k].x).abs() < 1e-12 && (x0.y - p[k].y).abs() < 1e-12);
            assert!((w.capsules.axis(k) - DVec3::X).length() < 1e-3);
        }
    }
}

#[test]
fn residue_errors_name_the_key() {
    let err =
        |residue: &str| parse(&scenario(residue, "20 deg", "17 deg"), "e.toml").unwrap_err().to_string();
    let e = err(&LAYER.replace("mass = \"100 g\"", "mass = \"100 g\"\ncount = 5"));
    assert!(e.contains("residue[0].count") && e.contains("not both"), "{e}");
    let e = err(&LAYER.replace("mass = \"100 g\"\n", ""));
    assert!(e.contains("count = 85"), "{e}");
    let e = err(&LAYER.replace("stage = \"residue\"", "stage = \"later\""));
    assert!(e.contains("no stage named 'later'"), "{e}");
    let e = err(&LAYER.replace("material = \"residue\"", "material = \"straw\""));
    assert!(e.contains("no material named 'straw'"), "{e}");
    let e =
        err(&format!("{LAYER}\n[tracers]\nresidue = \"wheat\"\ntool = \"disc\"\ndistances = [\"0 mm\"]\n"));
    assert!(e.contains("tracers.residue") && e.contains("no [[residue]] named 'wheat'"), "{e}");
    // too many pieces for the area: a clear error when laying out, not an endless search
    let s =
        parse(&scenario(&LAYER.replace("mass = \"100 g\"", "count = 4000"), "20 deg", "17 deg"), "d.toml")
            .unwrap();
    let mut w = build_world(&s).unwrap();
    let e = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("could lay out only") && e.contains("of 4000 pieces"), "{e}");
}

/// Standing stubble in three lateral rows 150 mm apart, centred in x over 0.1 … 0.5 m
/// (lines at x = 0.15, 0.30, 0.45 m), 30 pieces: ten a row, upright, their bases 10 mm below
/// the lattice bed's top, a tracer line T0 … T3 every 95 mm toward −y from
/// (0.3, 0.35) first (tags 1 … 4); and lying straw within ±20 mm of three rows along travel.
/// A layer of `count` standing 3.62 × 210 mm stubbles over x 0.1 … 0.5 m, with `extra` keys.
fn stubble(count: u32, extra: &str) -> String {
    format!(
        "[[residue]]\nname = \"stubble\"\nmaterial = \"residue\"\ndiameter = \"3.62 mm\"\nlength = \"210 mm\"\n\
         count = {count}\nmin = [\"0.1 m\", \"0.0 m\"]\nmax = [\"0.5 m\", \"0.4 m\"]\nstanding = true\n{extra}\
         stage = \"residue\"\n"
    )
}

#[test]
fn standing_stubble_in_rows_with_a_tracer_line() {
    let rows = "rows = { count = 3, spacing = \"150 mm\", along = \"lateral\" }\n\
                tracer_line = { start = [\"0.3 m\", \"0.35 m\"], count = 4 }\n";
    let layers = stubble(30, rows)
        + r#"
[[residue]]
name = "straw"
material = "residue"
diameter = "3.62 mm"
length = "100 mm"
count = 40
min = ["0 m", "0 m"]
max = ["0.6 m", "0.4 m"]
rows = { count = 3, spacing = "100 mm", along = "travel", width = "40 mm" }
stage = "residue"
"#;
    let s = parse(&scenario(&layers, "20 deg", "17 deg"), "r.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let before = w.spheres.len();
    let top = (0..w.spheres.len()).map(|k| w.spheres.position[k].z + w.spheres.radius[k]).fold(0.0, f64::max);
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let c = &w.capsules;
    assert_eq!(c.len(), 4 + 30 + 40);
    let r = 0.5 * 3.62e-3;
    // the sockets: no soil sphere overlaps a stubble's embedded base; some were removed
    assert!(
        w.spheres.len() < before && w.spheres.len() + 34 * 4 >= before,
        "{} of {before}",
        w.spheres.len()
    );
    for k in 0..34 {
        let (p, _) = c.ends(k);
        for j in 0..w.spheres.len() {
            let x = w.spheres.position[j];
            let (_, on) = tilth_engine::body::segment::closest_on_segment(x, p, p + DVec3::Z * 0.01);
            assert!(
                (x - on).length() >= w.spheres.radius[j] + r - 1e-3,
                "sphere {j} in stubble {k}'s socket"
            );
        }
    }
    let mut per_row = [0; 3];
    for k in 0..34 {
        let p = c.initial_position[k];
        // laid upright; ten steps of 2e-5 s later still within 1e-4 rad of it
        assert!((c.axis(k) - DVec3::Z).length() < 1e-4, "upright: {}", c.axis(k));
        // base (centre − L/2) 10 mm below the top of the lattice bed
        assert!((p.z - 0.105 - (top - 0.01)).abs() < 1e-12, "piece {k} at z {} (top {top})", p.z);
        if k < 4 {
            assert_eq!(c.tag[k], k as u32 + 1);
            assert!((p.x - 0.3).abs() < 1e-15 && (p.y - (0.35 - 0.095 * k as f64)).abs() < 1e-12, "{p}");
        } else {
            assert_eq!(c.tag[k], 0);
            let row = [0.15, 0.30, 0.45].iter().position(|x| (p.x - x).abs() < 1e-12).expect("on a row line");
            per_row[row] += 1;
            assert!(p.y >= r && p.y <= 0.4 - r);
        }
    }
    assert_eq!(per_row, [10, 10, 10]);
    for k in 34..c.len() {
        let p = c.initial_position[k];
        assert!(c.axis(k).z.abs() < 1e-4, "lying");
        let d = [0.1, 0.2, 0.3].iter().map(|y| (p.y - y).abs()).fold(f64::INFINITY, f64::min);
        assert!(d <= 0.02, "straw {k} at y {} is outside its row band", p.y);
    }
    // no two pieces overlap
    for a in 0..c.len() {
        let (p, q) = c.ends(a);
        for b in a + 1..c.len() {
            let (pb, qb) = c.ends(b);
            let (_, _, x, y) = closest_segments(p, q, pb, qb);
            assert!((y - x).length() >= 2.0 * r, "pieces {a} and {b} overlap");
        }
    }
}

#[test]
fn stubble_rows_errors_name_the_key() {
    let layer = |extra: &str, min: &str, max: &str| {
        format!(
            "[[residue]]\nname = \"stubble\"\nmaterial = \"residue\"\ndiameter = \"3.62 mm\"\nlength = \"210 mm\"\n\
             count = 10\nmin = {min}\nmax = {max}\nstanding = true\n{extra}\nstage = \"residue\"\n"
        )
    };
    let err = |text: String| match parse(&scenario(&text, "20 deg", "17 deg"), "r.toml") {
        Ok(_) => panic!("expected an error:\n{text}"),
        Err(e) => e.to_string(),
    };
    let inside = ("[\"0 m\", \"0 m\"]", "[\"0.6 m\", \"0.4 m\"]");
    // five rows 285 mm apart span 1.14 m: more than the 0.6 m area
    let e = err(layer("rows = { count = 5, spacing = \"285 mm\", along = \"lateral\" }", inside.0, inside.1));
    assert!(e.contains("residue[0].rows") && e.contains("5 rows"), "{e}");
    // the area itself outside the 0.6 m × 0.4 m bin
    let e = err(layer(
        "rows = { count = 2, spacing = \"100 mm\", along = \"travel\" }",
        inside.0,
        "[\"0.6 m\", \"0.9 m\"]",
    ));
    assert!(e.contains("residue[0].max") && e.contains("outside bin 'bin'"), "{e}");
    let e =
        err(layer("rows = { count = 2, spacing = \"100 mm\", along = \"diagonal\" }", inside.0, inside.1));
    assert!(e.contains("residue[0].rows.along"), "{e}");
    let e = err(layer("tracer_line = { start = [\"0.3 m\", \"0.35 m\"], count = 8 }", inside.0, inside.1));
    assert!(e.contains("residue[0].tracer_line") && e.contains("T4"), "{e}");
    let e = err(layer("embed = \"300 mm\"", inside.0, inside.1));
    assert!(e.contains("residue[0].embed"), "{e}");
}

/// `anchor = "spring"`: each standing piece's base (the lower end of its axis segment) is
/// tied to its three nearest soil spheres, a third of the stiffness and strength each,
/// with the critical-share dashpot; the socket is made as with "socket".
#[test]
fn spring_anchors_tie_each_standing_base_to_its_nearest_spheres() {
    let layers = stubble(
        6,
        "rows = { count = 2, spacing = \"150 mm\", along = \"lateral\" }\nanchor = \"spring\"\n\
         spring = { stiffness = \"300 N/m\", strength = \"3 N\", damping = 0.5 }\n",
    );
    let s = parse(&scenario(&layers, "20 deg", "17 deg"), "r.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let (c, a) = (&w.capsules, &w.anchors);
    assert_eq!((c.len(), a.len()), (6, 18));
    for k in 0..a.len() {
        let cap = a.capsule[k] as usize;
        assert_eq!(cap, k / 3, "three anchors a piece, in laying order");
        assert_eq!(a.stiffness[k], 100.0);
        assert_eq!(a.strength[k], 1.0);
        assert!(a.intact[k]);
        // the base: the lower end of the axis segment
        assert_eq!(a.local[k], DVec3::new(0.0, 0.0, -c.half_length[cap]));
        let m_eff = c.mass[cap] * w.spheres.mass[a.sphere[k] as usize]
            / (c.mass[cap] + w.spheres.mass[a.sphere[k] as usize]);
        assert!((a.damping[k] - 0.5 * 2.0 * (100.0 * m_eff).sqrt()).abs() < 1e-15);
        // the three spheres are the nearest of all
        let p = a.point(k, c);
        let d = |j: usize| (w.spheres.position[j] - p).length();
        let own: Vec<usize> = (0..3).map(|i| a.sphere[3 * (k / 3) + i] as usize).collect();
        let farthest = own.iter().map(|&j| d(j)).fold(0.0, f64::max);
        let closer = (0..w.spheres.len()).filter(|j| !own.contains(j) && d(*j) < farthest).count();
        assert_eq!(closer, 0, "piece {cap}: a sphere nearer than its anchors");
    }
    // a hundred more steps: held, nothing broke
    w.run_steps(100).unwrap();
    assert_eq!(w.anchors.intact_count(), 18);
    // errors name the key
    let err = |extra: &str| {
        let text = layers
            .replace("spring = { stiffness = \"300 N/m\", strength = \"3 N\", damping = 0.5 }\n", extra);
        match parse(&scenario(&text, "20 deg", "17 deg"), "r.toml") {
            Ok(_) => panic!("expected an error:\n{text}"),
            Err(e) => e.to_string(),
        }
    };
    let e = err("");
    assert!(e.contains("residue[0].anchor") && e.contains("needs spring"), "{e}");
    let e = err("spring = { stiffness = \"300 N/m\", spheres = 0 }\n");
    assert!(e.contains("residue[0].spring.spheres"), "{e}");
    let e = err("spring = { stiffness = \"-3 N/m\" }\n");
    assert!(e.contains("stiffness"), "{e}");
    let text = layers.replace("anchor = \"spring\"\n", "");
    let e = parse(&scenario(&text, "20 deg", "17 deg"), "r.toml").unwrap_err().to_string();
    assert!(e.contains("residue[0].spring") && e.contains("anchor = \"spring\""), "{e}");
}
