//! `type = "harrow"` (studies.md §4.6): the tandem half harrow as eight tools D1 … D8 on one
//! carriage, each disc rolling freely about its own axle; layout and errors.

mod common;
use common::{edit, error_of};
use tilth_engine::{DVec3, WallShape};
use tilth_scene::{build_world, parse, run_stage, Scenario};

const V: f64 = 4.0 / 3.6;
const R: f64 = 0.23;

/// The base scenario in a 2 m × 2 m bin with a harrow (`extra` keys added) and a stage "cut".
fn harrow(extra: &str) -> String {
    let s = edit("max = [\"0.1 m\", \"0.1 m\", \"0.2 m\"]", "max = [\"2 m\", \"2 m\", \"0.5 m\"]");
    let tool = format!(
        "[[tool]]\nname = \"harrow\"\nmaterial = \"steel\"\ntype = \"harrow\"\nsegments = 64\nrings = 8\n\
         depth = \"100 mm\"\nsoil_surface = \"200 mm\"\nspeed = \"4 km/h\"\n{extra}\n"
    );
    let s = s.replacen("[[spheres]]", &format!("{tool}\n[[spheres]]"), 1);
    format!("{s}\n[[stage]]\nname = \"cut\"\nsteps = 10\n")
}

fn parsed(text: &str) -> Scenario {
    parse(text, "test.toml").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Hand-computed layout for start (−0.2, 1.5) m, S = 190 mm, β = 20°, gang distance
/// 700 mm, rear offset 95 mm: S tan β = 0.0691543 m; front Dk at x = −0.2 − (k−1)·0.0691543,
/// y = 1.5 − 0.19 (k−1); rear gang centre 0.7 m behind the front one (x = −0.3037315 −
/// 0.7); D5 at y = 1.5 − 0.57 − 0.095 = 0.835 leading the rear gang, D6 … D8 stepping
/// +0.19 m in y and 0.0691543 m back; all centres at z = 0.2 − 0.1 + 0.23 = 0.33 m.
#[test]
fn half_harrow_layout_axles_and_rolling() {
    let s = parsed(&harrow("start = [\"-0.2 m\", \"1.5 m\"]"));
    assert_eq!(s.tools.len(), 8);
    let world = build_world(&s).unwrap();
    let step = 0.19 * 20f64.to_radians().tan();
    let rear_centre = -0.2 - 1.5 * step - 0.7;
    for (k, t) in s.tools.iter().enumerate() {
        let number = k + 1;
        assert_eq!(t.name, format!("D{number}"));
        assert_eq!(t.wall_index, 5 + k, "after the bin's five planes");
        assert_eq!(world.walls[t.wall_index].name, t.name);
        let part = t.implement.as_ref().unwrap();
        assert_eq!((part.name.as_str(), part.gang, part.number), ("harrow", k / 4, number));
        let want = if k < 4 {
            DVec3::new(-0.2 - k as f64 * step, 1.5 - 0.19 * k as f64, 0.33)
        } else {
            let j = (k - 4) as f64;
            DVec3::new(rear_centre + (1.5 - j) * step, 0.835 + 0.19 * j, 0.33)
        };
        let c = world.walls[t.wall_index].center_of_rotation;
        assert!((c - want).length() < 1e-9, "D{number}: centre {c}, want {want}");
        // notched front, plain rear
        let notched = matches!(t.shape, tilth_scene::ToolShapeDef::NotchedDisc { .. });
        assert_eq!(notched, k < 4, "D{number}");
        // axles: front (sin β, cos β, 0), rear (sin β, −cos β, 0)
        let b = 20f64.to_radians();
        let n = t.axis_vec().unwrap();
        let sign = if k < 4 { 1.0 } else { -1.0 };
        assert!((n - DVec3::new(b.sin(), sign * b.cos(), 0.0)).length() < 1e-12, "D{number}: {n}");
        let WallShape::Mesh(m) = &world.walls[t.wall_index].shape else { panic!() };
        assert!(((m.rotation * DVec3::Z) - n).length() < 1e-12);
        // the rim's lowest point: 100 mm below the surface (the 64-gon's sagitta aside)
        let r = t.radius.unwrap();
        assert!((r - R).abs() < 1e-12);
        let lowest = (0..64)
            .map(|a| {
                let a = a as f64 * std::f64::consts::TAU / 64.0;
                (m.rotation * DVec3::new(r * a.cos(), r * a.sin(), 0.0) + m.translation).z
            })
            .fold(f64::INFINITY, f64::min);
        assert!((lowest - 0.1).abs() < 1e-9, "D{number}: lowest rim point at z = {lowest}");
        // free rolling: |ω| = V/R = 4.831 rad/s about the disc's own axle, the lowest rim
        // point moving backward relative to the centre at speed V
        let w = DVec3::from_array(t.spin);
        assert!((w.length() - 4.830917874).abs() < 1e-8, "D{number}: |ω| = {}", w.length());
        assert!(w.cross(n).length() < 1e-12);
        let rim = w.cross(DVec3::new(0.0, 0.0, -R));
        assert!((rim.length() - V).abs() < 1e-12 && rim.x < 0.0, "D{number}: lowest point moves {rim}");
        assert_eq!(t.velocity, [V, 0.0, 0.0]);
    }
}

/// On the carriage: every disc moves with the carriage velocity and turns by ω t about its
/// own axle (which stays put relative to the others).
#[test]
fn the_discs_move_as_one_carriage() {
    let s = parsed(&harrow("start = [\"-0.2 m\", \"1.5 m\"]"));
    let mut world = build_world(&s).unwrap();
    let before: Vec<DVec3> = s.tools.iter().map(|t| world.walls[t.wall_index].center_of_rotation).collect();
    let q0: Vec<_> = s
        .tools
        .iter()
        .map(|t| match &world.walls[t.wall_index].shape {
            WallShape::Mesh(m) => m.rotation,
            _ => panic!(),
        })
        .collect();
    run_stage(&mut world, &s, 0, &mut |_, _| {}).unwrap();
    let steps0 = world.steps;
    run_stage(&mut world, &s, 1, &mut |_, _| {}).unwrap();
    let t_run = (world.steps - steps0) as f64 * 1e-4;
    for (k, t) in s.tools.iter().enumerate() {
        let moved = world.walls[t.wall_index].center_of_rotation - before[k];
        assert!((moved - DVec3::new(V * t_run, 0.0, 0.0)).length() < 1e-12, "{}: {moved}", t.name);
        let WallShape::Mesh(m) = &world.walls[t.wall_index].shape else { panic!() };
        let (axis, angle) = (m.rotation * q0[k].inverse()).to_axis_angle();
        assert!((angle - V / R * t_run).abs() < 1e-12, "{}: {angle}", t.name);
        assert!((axis - DVec3::from_array(t.spin).normalize()).length() < 1e-9);
    }
}

#[test]
fn one_gang_mirrored_and_renamed() {
    let s = parsed(&harrow(
        "start = [\"-0.2 m\", \"0.5 m\"]\ngangs = 1\ndiscs_per_gang = 3\nfront_concave = \"right\"\n\
         front_edge = \"plain\"\ndisc_prefix = \"G\"\ngang_angle = \"15 deg\"\nspacing = \"200 mm\"",
    ));
    let names: Vec<&str> = s.tools.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["G1", "G2", "G3"]);
    let b = 15f64.to_radians();
    for (k, t) in s.tools.iter().enumerate() {
        let c = DVec3::from_array(t.center);
        let want = DVec3::new(-0.2 - k as f64 * 0.2 * b.tan(), 0.5 + 0.2 * k as f64, 0.33);
        assert!((c - want).length() < 1e-12, "{c}");
        assert!((t.axis_vec().unwrap() - DVec3::new(b.sin(), -b.cos(), 0.0)).length() < 1e-12);
        assert!(matches!(t.shape, tilth_scene::ToolShapeDef::ConcaveDisc(_)));
    }
}

#[test]
fn harrow_errors_name_the_key() {
    // the gangs too close: D4 (front) and D5 (rear) footprints cross
    let e = error_of(&harrow("start = [\"-0.2 m\", \"1.5 m\"]\ngang_distance = \"150 mm\""));
    assert!(e.contains("tool[0].gang_distance") && e.contains("overlap"), "{e}");
    // discs of one gang closer than their dish: 30 mm apart laterally
    let e = error_of(&harrow("start = [\"-0.2 m\", \"1.5 m\"]\nspacing = \"30 mm\""));
    assert!(e.contains("tool[0].spacing") && e.contains("D1 and D2") && e.contains("overlap"), "{e}");
    // wider than the 2 m bin: 6 discs at 400 mm and the rear offset span more than 2 m
    let e = error_of(&harrow("start = [\"-0.2 m\", \"1.9 m\"]\nspacing = \"400 mm\"\ndiscs_per_gang = 6\ngang_distance = \"1.5 m\""));
    assert!(e.contains("tool[0].spacing") && e.contains("wide"), "{e}");
    // inside in width but off the bin's side
    let e = error_of(&harrow("start = [\"-0.2 m\", \"0.3 m\"]"));
    assert!(e.contains("tool[0].start") && e.contains("inside the bin"), "{e}");
    let e = error_of(&harrow("start = [\"-0.2 m\", \"1.5 m\"]\nfront_edge = \"wavy\""));
    assert!(e.contains("tool[0].front_edge"), "{e}");
    let e = error_of(&harrow("start = [\"-0.2 m\", \"1.5 m\"]\ndisc_angle = \"20 deg\""));
    assert!(e.contains("disc_angle") && e.contains("harrow"), "{e}");
    let e = error_of(&harrow(""));
    assert!(e.contains("needs 'start'"), "{e}");
    let e = error_of(&harrow("start = [\"-0.2 m\", \"1.5 m\"]\ngangs = 3"));
    assert!(e.contains("tool[0].gangs"), "{e}");
}

/// `travel = "1.78 m"` on the harrow's stage: duration 1.78 m / (4 km/h) = 1.602 s.
#[test]
fn a_stage_by_travel() {
    let text = harrow("start = [\"-0.2 m\", \"1.5 m\"]").replace("steps = 10", "travel = \"1.78 m\"");
    let s = parsed(&text);
    match s.stages[1].end {
        tilth_scene::StageEnd::Duration(d) => assert!((d - 1.78 / V).abs() < 1e-12, "{d}"),
        e => panic!("{e:?}"),
    }
    let moving_earlier = harrow("start = [\"-0.2 m\", \"1.5 m\"]\nstage = \"settle\"")
        .replace("steps = 10", "travel = \"1.78 m\"");
    let e = error_of(&moving_earlier);
    assert!(e.contains("stage[1].travel"), "{e}");
    let e = error_of(&text.replace("travel = \"1.78 m\"", "travel = \"1.78 m\"\nduration = \"1 s\""));
    assert!(e.contains("stage[1].travel") && e.contains("one of"), "{e}");
}
