//! `[[tool]]`: disc placement and rolling (studies.md §1.5, PHYSICS.md §7.3), mesh files,
//! plates, validation messages, and tools resting until their stage.

mod common;
use common::{edit, error_of};
use tilth_engine::{DVec3, WallShape, World};
use tilth_geometry::{ConcaveDisc, TriMesh};
use tilth_scene::{build_world, parse, run_stage, tool_axis, RollingDef, Scenario, StageEnd, ToolDef};

/// The base scenario with `tool` (a `[[tool]]` table) added before the spheres and a
/// second stage "cut".
fn with_tool(tool: &str) -> String {
    let s = edit("[[spheres]]", &format!("{tool}\n[[spheres]]"));
    format!("{s}\n[[stage]]\nname = \"cut\"\nsteps = 5\n")
}

/// A 508 mm disc outside the bin (x < 0), clear of the spheres.
fn disc(extra: &str) -> String {
    with_tool(&format!(
        "[[tool]]\nname = \"disc\"\nmaterial = \"steel\"\ntype = \"concave_disc\"\n\
         soil_surface = \"160 mm\"\ndepth = \"80 mm\"\nstart = [\"-0.4 m\", \"0.05 m\"]\n\
         speed = \"8 km/h\"\n{extra}\n"
    ))
}

fn angles(alpha: f64, beta: f64, extra: &str) -> String {
    disc(&format!("tilt_angle = \"{alpha} deg\"\ndisc_angle = \"{beta} deg\"\n{extra}"))
}

fn parsed(text: &str) -> Scenario {
    parse(text, "test.toml").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn mesh_of(world: &World, t: &ToolDef) -> tilth_engine::body::MeshShape {
    let w = &world.walls[t.wall_index];
    assert_eq!(w.name, t.name);
    match &w.shape {
        WallShape::Mesh(m) => m.clone(),
        other => panic!("tool wall is not a mesh: {other:?}"),
    }
}

const V: f64 = 8.0 / 3.6;
const R: f64 = 0.254;

/// Rim band height of the thesis disc (concave rim to back rim along the axis).
fn band() -> f64 {
    let mut d = ConcaveDisc::thesis_508();
    d.segments_around = 128;
    d.rings = 16;
    d.profile().unwrap().rim_band_height()
}

fn check_disc_pose(alpha_deg: f64, beta_deg: f64, sa: f64, sb: f64) {
    let extra = format!("tilt_sign = {sa}\ndisc_angle_sign = {sb}\n");
    let s = parsed(&angles(alpha_deg, beta_deg, &extra));
    let t = &s.tools[0];
    let world = build_world(&s).unwrap();
    // the bin's five planes come first
    assert_eq!(t.wall_index, 5);
    let m = mesh_of(&world, t);
    let (a, b) = ((sa * alpha_deg).to_radians(), (sb * beta_deg).to_radians());
    let z_s = 0.16;
    let d = 0.08;

    // concave-face normal = rotation · +z = (sin β cos α, cos β cos α, sin α)
    let n = m.rotation * DVec3::Z;
    let expected = DVec3::new(b.sin() * a.cos(), b.cos() * a.cos(), a.sin());
    assert!((n - expected).length() < 1e-12, "α {alpha_deg} β {beta_deg}: n = {n}, expected {expected}");
    assert!((t.axis_vec().unwrap() - expected).length() < 1e-12);
    assert!((tool_axis(&s, "disc").unwrap() - expected).length() < 1e-12);

    // centre (axle) = rim-circle centre at z_s − D + R cos α
    let c = world.walls[t.wall_index].center_of_rotation;
    let zc = z_s - d + R * a.cos();
    assert!((c - DVec3::new(-0.4, 0.05, zc)).length() < 1e-12, "centre {c}");
    assert!((m.translation - c).length() < 1e-15);

    // the concave face's rim vertices (local r = R, z = 0): the lowest lies D below z_s,
    // up to the polygon's sagitta R (1 − cos π/N)
    let sag = R * (1.0 - (std::f64::consts::PI / 128.0).cos());
    let rim_low = m
        .data
        .vertices
        .iter()
        .filter(|v| ((v.x * v.x + v.y * v.y).sqrt() - R).abs() < 1e-9 && v.z.abs() < 1e-12)
        .map(|v| m.to_world(*v).z)
        .fold(f64::INFINITY, f64::min);
    let below = z_s - rim_low;
    assert!(below <= d + 1e-12 && below >= d - sag - 1e-12, "lowest rim vertex {below} m below z_s");
    // the whole mesh: the back edge of the rim is lower by band · sin α when the concave face
    // looks up (α > 0); with α < 0 the concave rim is the lowest point
    let low = m.world_vertices().iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
    let extra_depth = band() * a.sin().max(0.0);
    let below_all = z_s - low;
    assert!(
        (below_all - (d + extra_depth)).abs() <= sag + 1e-9,
        "lowest vertex {below_all} m below z_s, expected {} ± {sag}",
        d + extra_depth
    );

    // free rolling: |ω| = V/R about the axis, in the sense that moves the lowest rim point
    // backward relative to the centre (PHYSICS.md §7.3): there it moves at speed V along the
    // rim's tangent t̂ = n × ĥ = (cos β, −sin β, 0), so relative to the ground its x-velocity
    // is V (1 − cos β) (zero only for β = 0) and its lateral one V sin β
    let w = DVec3::from_array(t.spin);
    assert!((w.length() - V / R).abs() < 1e-12);
    assert!((w.length() - 8.749).abs() < 5e-4, "|ω| = {}", w.length());
    assert!(w.cross(n).length() < 1e-12, "spin along the axis");
    assert!((t.angular_speed.abs() - V / R).abs() < 1e-12);
    let h = (DVec3::Z - n * n.z).normalize();
    let p_low = c - h * R;
    let v = DVec3::from_array(t.velocity);
    assert_eq!(v, DVec3::new(V, 0.0, 0.0));
    let rel = w.cross(p_low - c);
    let tangent = DVec3::new(b.cos(), -b.sin(), 0.0);
    assert!((rel + tangent * V).length() < 1e-12, "relative to the centre: {rel}, expected −V t̂");
    assert!(rel.x < 0.0, "backward");
    let ground = v + rel;
    assert!((ground.x - V * (1.0 - b.cos())).abs() < 1e-12, "ground velocity {ground}");
    assert!((ground.y - V * b.sin()).abs() < 1e-12, "ground velocity {ground}");
    assert!(ground.z.abs() < 1e-12);
    // the same point through the engine wall's velocity field
    let mut wall = world.walls[t.wall_index].clone();
    wall.velocity = v;
    wall.spin = w;
    assert!((wall.velocity_at(p_low) - ground).length() < 1e-12);
    println!(
        "α = {alpha_deg}·{sa}, β = {beta_deg}·{sb}: n = {n:.6}, |ω| = {:.6} rad/s, rim vertex {:.6} m and \
         lowest vertex {:.6} m below z_s, lowest rim point ground speed x {:.2e}",
        w.length(),
        below,
        below_all,
        ground.x
    );
}

#[test]
fn disc_pose_and_free_rolling() {
    check_disc_pose(20.0, 17.0, 1.0, 1.0);
    check_disc_pose(10.0, 25.0, 1.0, 1.0);
    check_disc_pose(30.0, 5.0, 1.0, 1.0);
    check_disc_pose(20.0, 17.0, -1.0, -1.0);
    check_disc_pose(25.0, 10.0, -1.0, 1.0);
    check_disc_pose(15.0, 20.0, 1.0, -1.0);
}

/// With β = 0 the lowest rim point is at rest relative to the ground (PHYSICS.md §7.4
/// test 1, here tilted by α); with `free_cos` the ground velocity along the rim's tangent
/// vanishes for any β (only the lateral slip V sin β is left).
#[test]
fn rolling_without_slip_along_the_rim() {
    for (alpha, beta, rolling) in [(0.0, 0.0, "free"), (20.0, 0.0, "free"), (20.0, 17.0, "free_cos")] {
        let s = parsed(&angles(alpha, beta, &format!("rolling = \"{rolling}\"")));
        let t = &s.tools[0];
        let (n, c) = (t.axis_vec().unwrap(), DVec3::from_array(t.center));
        let h = (DVec3::Z - n * n.z).normalize();
        let ground = DVec3::from_array(t.velocity) + DVec3::from_array(t.spin).cross(-h * R);
        let b = beta.to_radians();
        let tangent = DVec3::new(b.cos(), -b.sin(), 0.0);
        assert!(ground.dot(tangent).abs() < 1e-12, "α {alpha} β {beta} {rolling}: {ground}");
        if beta == 0.0 {
            assert!(ground.length() < 1e-12, "{ground}");
            // the top of the rim moves at 2V
            let top = DVec3::from_array(t.velocity) + DVec3::from_array(t.spin).cross(h * R);
            assert!((top - DVec3::new(2.0 * V, 0.0, 0.0)).length() < 1e-12, "{top}");
        }
        assert!(c.z > 0.0);
    }
}

#[test]
fn depth_to_the_lowest_point() {
    let s = parsed(&angles(20.0, 17.0, "depth_reference = \"lowest_point\""));
    let world = build_world(&s).unwrap();
    let m = mesh_of(&world, &s.tools[0]);
    let low = m.world_vertices().iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
    assert!((0.16 - low - 0.08).abs() < 1e-12, "{}", 0.16 - low);
}

#[test]
fn rolling_choices() {
    let beta = 17f64.to_radians();
    let free = parsed(&angles(20.0, 17.0, ""));
    let cos = parsed(&angles(20.0, 17.0, "rolling = \"free_cos\""));
    let w_free = DVec3::from_array(free.tools[0].spin);
    let w_cos = DVec3::from_array(cos.tools[0].spin);
    assert_eq!(cos.tools[0].rolling, RollingDef::FreeCos);
    assert!((w_cos.length() - V * beta.cos() / R).abs() < 1e-12);
    assert!((w_cos - w_free * beta.cos()).length() < 1e-12, "same sense");
    println!("free {:.6} rad/s, free_cos {:.6} rad/s", w_free.length(), w_cos.length());

    let fixed = parsed(&angles(20.0, 17.0, "rolling = \"-3 rad/s\""));
    let t = &fixed.tools[0];
    assert_eq!(t.rolling, RollingDef::Fixed { omega: -3.0 });
    assert!((DVec3::from_array(t.spin) - t.axis_vec().unwrap() * -3.0).length() < 1e-12);
    assert!((t.angular_speed + 3.0).abs() < 1e-12);
    let rpm = parsed(&angles(20.0, 17.0, "rolling = \"60 rpm\""));
    assert!((rpm.tools[0].angular_speed - 2.0 * std::f64::consts::PI).abs() < 1e-12);

    let none = parsed(&angles(20.0, 17.0, "rolling = \"none\""));
    assert_eq!(none.tools[0].spin, [0.0; 3]);
}

#[test]
fn disc_geometry_keys() {
    let s = parsed(&angles(20.0, 17.0, "concavity = \"38 mm\"\nsegments = 64\nrings = 8"));
    let t = &s.tools[0];
    let tilth_scene::ToolShapeDef::ConcaveDisc(g) = &t.shape else { panic!("{:?}", t.shape) };
    assert!((g.depth_of_dish - 0.038).abs() < 1e-12);
    assert!(g.sphere_radius > 0.8 && g.sphere_radius < 0.83, "{}", g.sphere_radius);
    assert_eq!((g.segments, g.rings), (64, 8));
    assert_eq!(t.mesh_cell, 0.02, "default: 2 × the largest sphere diameter");
    // default geometry: the thesis disc, 40.9 mm deep
    let s = parsed(&angles(20.0, 17.0, ""));
    let tilth_scene::ToolShapeDef::ConcaveDisc(g) = &s.tools[0].shape else { panic!() };
    assert!((g.depth_of_dish - 0.0409).abs() < 1e-4, "{}", g.depth_of_dish);
    assert_eq!(
        (g.diameter, g.sphere_radius, g.thickness, g.flat_centre_diameter),
        (0.508, 0.76, 0.0065, 0.13)
    );

    let s = parsed(
        &angles(20.0, 17.0, "mesh_cell = \"15 mm\"")
            .replace("type = \"concave_disc\"", "type = \"notched_disc\""),
    );
    let t = &s.tools[0];
    let tilth_scene::ToolShapeDef::NotchedDisc { notches, notch_chord, notch_min_radius, .. } = &t.shape
    else {
        panic!("{:?}", t.shape)
    };
    assert_eq!((*notches, *notch_chord), (10, 0.079));
    assert!(*notch_min_radius < R - 0.029);
    assert_eq!(t.mesh_cell, 0.015);
    build_world(&s).unwrap();
}

#[test]
fn resolved_json_has_tools_without_the_mesh() {
    let s = parsed(&angles(20.0, 17.0, ""));
    let j = serde_json::to_value(&s).unwrap();
    let t = &j["tools"][0];
    assert_eq!(t["name"], "disc");
    assert_eq!(t["wall_index"], 5);
    assert_eq!(t["shape"]["type"], "concave_disc");
    assert_eq!(t["rolling"]["kind"], "free");
    assert_eq!(t["stage"], "cut");
    assert!(t.get("mesh").is_none());
    assert!(t["triangles"].as_u64().unwrap() > 1000);
    assert!(serde_json::to_string(&s).unwrap().len() < 20_000);
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("tilth-scene-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("tools")).unwrap();
    d
}

#[test]
fn mesh_tool_from_an_stl_in_millimetres() {
    let dir = temp_dir("mesh");
    // a 200 × 100 × 10 mm blade, written in millimetres
    let blade: TriMesh = tilth_geometry::plate(DVec3::ZERO, DVec3::Y, DVec3::Z, 200.0, 100.0, 10.0).unwrap();
    tilth_geometry::write_stl_binary(dir.join("tools/blade.stl"), &blade).unwrap();
    let text = with_tool(
        "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"mesh\"\nfile = \"tools/blade.stl\"\n\
         scale = 0.001\nposition = [\"-0.2 m\", \"0.05 m\", \"0.1 m\"]\n\
         rotation = { axis = [0, 0, 1], angle = \"90 deg\" }\nspeed = \"1 m/s\"\nstage = \"settle\"\n",
    );
    let path = dir.join("scenario.toml");
    std::fs::write(&path, &text).unwrap();
    let s = tilth_scene::load(&path).unwrap();
    let t = &s.tools[0];
    assert_eq!((t.vertices, t.triangles), (8, 12));
    assert_eq!(t.rolling, RollingDef::None);
    assert_eq!(t.spin, [0.0; 3]);
    assert!(t.axis.is_none() && t.radius.is_none());
    let world = build_world(&s).unwrap();
    let m = mesh_of(&world, t);
    let (lo, hi) = m
        .world_vertices()
        .iter()
        .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    // local y (200 mm) turned onto −x, local x (10 mm) onto +y
    let size = hi - lo;
    assert!((size - DVec3::new(0.2, 0.01, 0.1)).length() < 1e-6, "{size}");
    assert!((0.5 * (lo + hi) - DVec3::new(-0.2, 0.05, 0.1)).length() < 1e-6);
    assert_eq!(world.walls[t.wall_index].center_of_rotation, DVec3::new(-0.2, 0.05, 0.1));

    // a missing file: the path as written and where it was looked for
    std::fs::write(&path, text.replace("tools/blade.stl", "tools/missing.stl")).unwrap();
    let e = tilth_scene::load(&path).unwrap_err().to_string();
    let resolved = dir.join("tools/missing.stl").display().to_string();
    assert!(
        e.contains(":39: tool[0].file = \"tools/missing.stl\": mesh file 'tools/missing.stl' not found"),
        "{e}"
    );
    assert!(e.contains(&format!("{resolved} does not exist")), "{e}");
    println!("{e}");

    // a broken file: the geometry error passes through with the file name
    std::fs::write(dir.join("tools/empty.stl"), b"").unwrap();
    std::fs::write(&path, text.replace("tools/blade.stl", "tools/empty.stl")).unwrap();
    let e = tilth_scene::load(&path).unwrap_err().to_string();
    assert!(e.contains("cannot use the mesh:") && e.contains("empty.stl: the file is empty"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plate_tool() {
    let s = parsed(&with_tool(
        "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"plate\"\nsize = [\"80 mm\", \"100 mm\"]\n\
         thickness = \"10 mm\"\nnormal = [1, 0, 0]\nposition = [\"-0.1 m\", \"0.05 m\", \"0.09 m\"]\n\
         axis = [0, 1, 0]\nrolling = \"2 rad/s\"\n",
    ));
    let t = &s.tools[0];
    assert_eq!(t.spin, [0.0, 2.0, 0.0]);
    let world = build_world(&s).unwrap();
    let m = mesh_of(&world, t);
    let (lo, hi) = m
        .world_vertices()
        .iter()
        .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    assert!((hi - lo - DVec3::new(0.01, 0.08, 0.1)).length() < 1e-12, "{}", hi - lo);
}

#[test]
fn tool_errors_name_the_key_and_the_allowed_values() {
    let e = error_of(&angles(20.0, 17.0, "").replace("\"concave_disc\"", "\"disk\""));
    assert_eq!(
        e,
        "test.toml:38: tool[0].type = \"disk\": unknown value \"disk\"; allowed: \"concave_disc\", \
         \"notched_disc\", \"mesh\", \"plate\", \"notched_blade\", \"harrow\", \"vane\", \"subsoiler\""
    );
    let e = error_of(&with_tool(
        "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"mesh\"\nfile = \"b.stl\"\n\
         diameter = \"508 mm\"\nposition = [\"0 m\", \"0 m\", \"0 m\"]\n",
    ));
    assert!(
        e.starts_with(
            "test.toml:40: tool[0].diameter = \"508 mm\": 'diameter' does not apply to a tool of type \"mesh\", \
             which takes: file, scale, one_sided, position, rotation, axis"
        ),
        "{e}"
    );
    let e = error_of(&angles(20.0, 17.0, "file = \"disc.stl\""));
    assert!(e.contains("'file' does not apply to a tool of type \"concave_disc\""), "{e}");
    let e = error_of(&angles(95.0, 17.0, ""));
    assert_eq!(
        e,
        "test.toml:43: tool[0].tilt_angle = \"95 deg\": the tilt angle α (between the rim plane and the vertical) \
         must lie strictly between -90 deg and 90 deg"
    );
    let e = error_of(&angles(20.0, -90.0, ""));
    assert!(e.contains("tool[0].disc_angle = \"-90 deg\": the disc angle β"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "").replace("\"80 mm\"", "\"-80 mm\""));
    assert!(
        e.starts_with("test.toml:40: tool[0].depth = \"-80 mm\": the working depth must not be negative"),
        "{e}"
    );
    let e = error_of(&angles(20.0, 17.0, "").replace("\"80 mm\"", "\"80 cm\""));
    assert!(e.contains("the whole disc would be below the soil surface"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "enter = \"plunge\""));
    assert!(e.contains("tool[0].enter = \"plunge\": unknown entry mode; allowed: \"at_depth\""), "{e}");
    let e = error_of(&angles(20.0, 17.0, "stage = \"cutting\""));
    assert!(e.contains("tool[0].stage = \"cutting\": no stage named 'cutting'; stages: settle, cut"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "rolling = \"fast\""));
    assert!(e.contains("tool[0].rolling = \"fast\": expected \"free\" (|ω| = V/R), \"free_cos\""), "{e}");
    let e = error_of(&angles(20.0, 17.0, "tilt_sign = 2"));
    assert!(e.contains("tool[0].tilt_sign = 2: must be 1 or -1"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "").replace("start = [\"-0.4 m\", \"0.05 m\"]\n", ""));
    assert!(e.contains("tool[0]: a tool of type \"concave_disc\" needs 'start'"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "sphere_radius = \"100 mm\""));
    assert!(e.contains("tool[0].sphere_radius = \"100 mm\": invalid concave disc: sphere_radius"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "").replace("name = \"disc\"", "name = \"bin.xmin\""));
    assert!(e.contains("already taken by wall 'bin'"), "{e}");
    // a tool material that meets the spheres without a contact model
    let text = angles(20.0, 17.0, "").replace(
        "[[material]]\nname = \"steel\"",
        "[[material]]\nname = \"steel\"\n\n[[material]]\nname = \"iron\"",
    );
    let e = error_of(&text.replace(
        "material = \"steel\"\ntype = \"concave_disc\"",
        "material = \"iron\"\ntype = \"concave_disc\"",
    ));
    assert!(
        e.contains("tool[0].material = \"iron\": materials 'soil' and 'iron' meet (spheres[0] and tool 'disc') but no [[contact]]"),
        "{e}"
    );
    let e = error_of(&with_tool(
        "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"plate\"\nsize = [\"8 mm\", \"10 mm\"]\n\
         thickness = \"1 mm\"\nposition = [\"0 m\", \"0 m\", \"0 m\"]\nrolling = \"free\"\n",
    ));
    assert!(e.contains("free rolling needs a disc radius"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "").replace("[[stage]]\nname = \"cut\"", "[[stage]]\nname = \"cut\"\nwall_velocity = [{ wall = \"disc\", velocity = [\"1 m/s\", \"0 m/s\", \"0 m/s\"] }]"));
    assert!(e.contains("'disc' is a [[tool]]"), "{e}");
}

#[test]
fn tools_rest_until_their_stage() {
    let s = parsed(&angles(20.0, 17.0, ""));
    let t = s.tools[0].clone();
    assert_eq!((t.stage.as_str(), t.stage_index), ("cut", 1));
    let mut world = build_world(&s).unwrap();
    let k = t.wall_index;
    let x0 = mesh_of(&world, &t).translation;
    let q0 = mesh_of(&world, &t).rotation;
    run_stage(&mut world, &s, 0, &mut |_, _| {}).unwrap();
    assert_eq!(world.walls[k].velocity, DVec3::ZERO);
    assert_eq!(world.walls[k].spin, DVec3::ZERO);
    assert_eq!(mesh_of(&world, &t).translation, x0, "at rest during 'settle'");
    assert_eq!(mesh_of(&world, &t).rotation, q0);
    let steps0 = world.steps;
    run_stage(&mut world, &s, 1, &mut |_, _| {}).unwrap();
    let dt = 1e-4;
    let n = (world.steps - steps0) as f64;
    assert_eq!(n, 5.0);
    assert_eq!(world.walls[k].velocity, DVec3::new(V, 0.0, 0.0));
    assert_eq!(world.walls[k].spin, DVec3::from_array(t.spin));
    let moved = mesh_of(&world, &t).translation - x0;
    assert!((moved - DVec3::new(V * n * dt, 0.0, 0.0)).length() < 1e-12, "moved {moved}");
    assert!((world.walls[k].center_of_rotation - (DVec3::from_array(t.center) + moved)).length() < 1e-15);
    // turned by |ω| n Δt about its axis, which stays put
    let turned = mesh_of(&world, &t).rotation * q0.inverse();
    let (axis, angle) = turned.to_axis_angle();
    assert!((angle - V / R * n * dt).abs() < 1e-12, "{angle}");
    assert!((axis - DVec3::from_array(t.spin).normalize()).length() < 1e-9);

    // stage = "settle": moving from the first stage
    let s = parsed(&angles(20.0, 17.0, "stage = \"settle\""));
    let mut world = build_world(&s).unwrap();
    run_stage(&mut world, &s, 0, &mut |_, _| {}).unwrap();
    assert_eq!(world.walls[k].velocity, DVec3::new(V, 0.0, 0.0));
}

/// enter = "ramp": the disc starts with its rim's lowest point at the soil surface,
/// descends by the working depth over `ramp_length` of travel, then runs level at depth.
#[test]
fn disc_ramps_in_to_its_working_depth() {
    let mut s = parsed(&angles(20.0, 17.0, "enter = \"ramp\"\nramp_length = \"1 mm\""));
    let t = s.tools[0].clone();
    assert_eq!(t.ramp, Some((1e-3, 0.08)));
    let at_depth = parsed(&angles(20.0, 17.0, "")).tools[0].center;
    assert!((t.center[2] - (at_depth[2] + 0.08)).abs() < 1e-12, "starts raised by the depth");
    // a cut stage long enough for the 1 mm ramp: 0.08 m down at V·0.08/0.001 m/s
    s.stages[1].end = StageEnd::Steps(400);
    let mut world = build_world(&s).unwrap();
    let k = t.wall_index;
    run_stage(&mut world, &s, 0, &mut |_, _| {}).unwrap();
    let mut descending = None;
    run_stage(&mut world, &s, 1, &mut |_, w| {
        descending.get_or_insert(w.walls[k].velocity);
    })
    .unwrap();
    let v0 = descending.unwrap();
    assert!((v0.z + V * 0.08 / 1e-3).abs() < 1e-9 && (v0.x - V).abs() < 1e-12, "descending at {v0}");
    // levelled off at depth: within one step of descent below the target
    let z = world.walls[k].center_of_rotation.z;
    let vz = V * 0.08 / 1e-3;
    assert!(
        z <= at_depth[2] + 1e-12 && z > at_depth[2] - vz * world.dt - 1e-12,
        "z = {z}, target {}",
        at_depth[2]
    );
    assert_eq!(world.walls[k].velocity, DVec3::new(V, 0.0, 0.0));
    // ramp errors
    let e = error_of(&angles(20.0, 17.0, "enter = \"ramp\""));
    assert!(e.contains("tool[0].enter = \"ramp\": \"ramp\" needs ramp_length"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "ramp_length = \"1 mm\""));
    assert!(e.contains("only applies with enter = \"ramp\""), "{e}");
}

#[test]
fn keys_on_the_wrong_kind_of_tool_are_refused() {
    let every_tool =
        "(and, as every tool: name, material, type, speed, rolling, enter, ramp_length, stage, mesh_cell, motion, lift)";
    let e = error_of(&angles(20.0, 17.0, "notches = 8"));
    assert_eq!(
        e,
        format!(
            "test.toml:45: tool[0].notches = 8: 'notches' does not apply to a tool of type \"concave_disc\", \
             which takes: diameter, sphere_radius, thickness, flat_centre_diameter, concavity, segments, rings, \
             tilt_angle, disc_angle, depth, depth_reference, soil_surface, start, tilt_sign, disc_angle_sign \
             {every_tool}"
        )
    );
    let e = error_of(&angles(20.0, 17.0, "position = [\"0 m\", \"0 m\", \"0 m\"]"));
    assert!(e.starts_with("test.toml:45: tool[0].position = [\"0 m\", \"0 m\", \"0 m\"]: 'position' does not apply to a tool of type \"concave_disc\""), "{e}");
    let plate =
        "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"plate\"\nsize = [\"8 mm\", \"10 mm\"]\n\
                 thickness = \"1 mm\"\nposition = [\"0 m\", \"0 m\", \"0 m\"]\n";
    let e = error_of(&with_tool(&format!("{plate}tilt_angle = \"20 deg\"\n")));
    assert_eq!(
        e,
        format!(
            "test.toml:42: tool[0].tilt_angle = \"20 deg\": 'tilt_angle' does not apply to a tool of type \"plate\", \
             which takes: size, thickness, normal, position, rotation, axis {every_tool}"
        )
    );
    let mesh = "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"mesh\"\nfile = \"b.stl\"\n\
                position = [\"0 m\", \"0 m\", \"0 m\"]\n";
    let e = error_of(&with_tool(&format!("{mesh}size = [\"8 mm\", \"10 mm\"]\n")));
    assert!(e.starts_with("test.toml:41: tool[0].size = [\"8 mm\", \"10 mm\"]: 'size' does not apply to a tool of type \"mesh\", which takes: file, scale, one_sided, position, rotation, axis"), "{e}");
    let e = error_of(&with_tool(&format!("{mesh}notch_phase = \"10 deg\"\n")));
    assert!(e.contains("'notch_phase' does not apply to a tool of type \"mesh\""), "{e}");
    // a disc key is fine on a notched disc, a notch key too
    let notched = angles(20.0, 17.0, "notches = 8\nnotch_phase = \"5 deg\"")
        .replace("\"concave_disc\"", "\"notched_disc\"");
    assert_eq!(parsed(&notched).tools[0].name, "disc");
}

#[test]
fn unknown_tool_keys_and_bad_values_name_the_key() {
    let e = error_of(&angles(20.0, 17.0, "diametr = \"508 mm\""));
    assert!(
        e.starts_with("test.toml:45: tool[0]: unknown key 'diametr'; allowed keys: name, material, type, speed, rolling, enter, ramp_length, stage, mesh_cell, motion, lift, diameter,"),
        "{e}"
    );
    assert!(e.ends_with("tilt_sign, disc_angle_sign"), "{e}");
    let e = error_of(&angles(20.0, 17.0, "diameter = \"508 kg\""));
    assert!(e.starts_with("test.toml:45: tool[0].diameter = \"508 kg\": "), "{e}");
    let e = error_of(
        &angles(20.0, 17.0, "notch_profile = \"round\"").replace("\"concave_disc\"", "\"notched_disc\""),
    );
    assert_eq!(
        e,
        "test.toml:45: tool[0].notch_profile = \"round\": unknown value \"round\"; allowed: \"arc\", \"v\", \"trapezoid\""
    );
    let mesh = "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"mesh\"\nfile = \"b.stl\"\n\
                position = [\"0 m\", \"0 m\", \"0 m\"]\nrotation = { axis = [0, 0, 1], angel = \"30 deg\" }\n";
    let e = error_of(&with_tool(mesh));
    assert_eq!(e, "test.toml:41: tool[0].rotation: unknown key 'angel'; allowed keys: axis, angle");
}

/// `one_sided = true` on a mesh tool: a closed solid with outward normals reaches the
/// engine as a one-sided mesh; an inside-out one is refused at the key.
#[test]
fn one_sided_mesh_tools() {
    let dir = temp_dir("one-sided");
    let blade: TriMesh = tilth_geometry::plate(DVec3::ZERO, DVec3::Y, DVec3::Z, 200.0, 100.0, 10.0).unwrap();
    tilth_geometry::write_stl_binary(dir.join("tools/blade.stl"), &blade).unwrap();
    let mut flipped = blade.clone();
    for t in flipped.triangles.iter_mut() {
        t.swap(1, 2);
    }
    tilth_geometry::write_stl_binary(dir.join("tools/flipped.stl"), &flipped).unwrap();
    let text = with_tool(
        "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"mesh\"\nfile = \"tools/blade.stl\"\n\
         scale = 0.001\none_sided = true\nposition = [\"-0.2 m\", \"0.05 m\", \"0.1 m\"]\nspeed = \"1 m/s\"\n\
         stage = \"settle\"\n",
    );
    let path = dir.join("scenario.toml");
    std::fs::write(&path, &text).unwrap();
    let s = tilth_scene::load(&path).unwrap();
    assert!(s.tools[0].one_sided());
    let world = build_world(&s).unwrap();
    assert!(mesh_of(&world, &s.tools[0]).one_sided);
    // two-sided by default
    std::fs::write(&path, text.replace("one_sided = true\n", "")).unwrap();
    let s = tilth_scene::load(&path).unwrap();
    assert!(!s.tools[0].one_sided() && !mesh_of(&build_world(&s).unwrap(), &s.tools[0]).one_sided);
    std::fs::write(&path, text.replace("tools/blade.stl", "tools/flipped.stl")).unwrap();
    let e = tilth_scene::load(&path).unwrap_err().to_string();
    assert!(
        e.contains(
            ":41: tool[0].one_sided = true: a one-sided tool must be a closed solid with outward normals"
        ),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `disc(..)` moving from "cut" with `lift` and two more stages: "rest" (the lift's,
/// `rest` long) and "after" (20 steps).
fn lifted(lift: &str, rest: &str) -> String {
    format!(
        "{}\n[[stage]]\nname = \"rest\"\n{rest}\n\n[[stage]]\nname = \"after\"\nsteps = 20\n",
        angles(20.0, 17.0, &format!("lift = {lift}\nstage = \"cut\""))
    )
}

/// `lift = { stage, height, speed }`: from its stage the disc stops travelling and spinning,
/// rises straight up at the lift speed until its centre is `height` above its working
/// height, and then rests there, in the later stages too.
#[test]
fn disc_lifts_clear_after_its_pass() {
    let (h, v) = (2e-3, 0.1);
    let s = parsed(&lifted(
        "{ stage = \"rest\", height = \"2 mm\", speed = \"0.1 m/s\" }",
        "duration = \"0.03 s\"",
    ));
    let t = s.tools[0].clone();
    let l = t.lift.clone().expect("a lift");
    assert_eq!((l.stage.as_str(), l.stage_index), ("rest", 2));
    assert_eq!((l.height, l.speed), (h, v));
    assert!((l.to_z - (t.center[2] + h)).abs() < 1e-15, "to_z {} centre {}", l.to_z, t.center[2]);
    let mut world = build_world(&s).unwrap();
    let k = t.wall_index;
    run_stage(&mut world, &s, 0, &mut |_, _| {}).unwrap();
    run_stage(&mut world, &s, 1, &mut |_, _| {}).unwrap();
    // travelling during the cut, at working height
    assert_eq!(world.walls[k].velocity, DVec3::new(V, 0.0, 0.0));
    let c0 = world.walls[k].center_of_rotation;
    assert!((c0.z - t.center[2]).abs() < 1e-15);
    let q0 = mesh_of(&world, &t).rotation;
    let t0 = world.time;
    let dt = world.dt;
    let mut seen = Vec::new();
    run_stage(&mut world, &s, 2, &mut |_, w| {
        seen.push((w.time, w.walls[k].center_of_rotation, w.walls[k].velocity, w.walls[k].spin));
    })
    .unwrap();
    assert!(seen.len() > 20, "{} reports", seen.len());
    let mut rising = 0;
    for (time, c, vel, spin) in &seen {
        // straight up, without spin: x and y stay where the pass ended
        assert_eq!((c.x, c.y), (c0.x, c0.y), "at t = {time}");
        assert_eq!(*spin, DVec3::ZERO);
        let risen = c.z - c0.z;
        let expected = (v * (time - t0)).min(h);
        assert!((risen - expected).abs() <= v * dt + 1e-12, "t − t0 = {}: risen {risen}", time - t0);
        if risen < h {
            assert_eq!(*vel, DVec3::new(0.0, 0.0, v), "rising at the lift speed");
            rising += 1;
        } else {
            assert_eq!(*vel, DVec3::ZERO, "at rest once up");
        }
    }
    assert!(rising > 5 && rising < seen.len() - 5, "{rising} of {} reports rising", seen.len());
    // at the end: risen by the height (the last step overshoots by at most v Δt), not turned
    let c1 = world.walls[k].center_of_rotation;
    assert!(c1.z >= l.to_z && c1.z <= l.to_z + v * dt + 1e-15, "z {} to_z {}", c1.z, l.to_z);
    assert_eq!(mesh_of(&world, &t).rotation, q0);
    assert_eq!(world.walls[k].velocity, DVec3::ZERO);
    // and stays there in the next stage
    run_stage(&mut world, &s, 3, &mut |_, _| {}).unwrap();
    assert_eq!(world.walls[k].center_of_rotation, c1);
    assert_eq!(world.walls[k].velocity, DVec3::ZERO);
    assert_eq!(world.walls[k].spin, DVec3::ZERO);

    // a ramping disc lifts from its working height, not from its raised start
    let s = parsed(
        &lifted("{ stage = \"rest\", height = \"2 mm\", speed = \"0.1 m/s\" }", "duration = \"0.03 s\"")
            .replace("lift = {", "enter = \"ramp\"\nramp_length = \"1 mm\"\nlift = {"),
    );
    let t = &s.tools[0];
    assert!((t.lift.as_ref().unwrap().to_z - (t.center[2] - 0.08 + h)).abs() < 1e-12);
}

#[test]
fn bad_lifts_are_refused() {
    let ok = "{ stage = \"rest\", height = \"2 mm\", speed = \"0.1 m/s\" }";
    let rest = "duration = \"0.03 s\"";
    let e = error_of(&lifted(&ok.replace("\"rest\"", "\"rst\""), rest));
    assert_eq!(
        e,
        "test.toml:45: tool[0].lift.stage = \"rst\": no stage named 'rst'; stages: settle, cut, rest, after \
         (the tool stops and rises when that stage begins)"
    );
    let e = error_of(&lifted(&ok.replace("\"rest\"", "\"cut\""), rest));
    assert_eq!(
        e,
        "test.toml:45: tool[0].lift.stage = \"cut\": the tool lifts after its pass, so its lift stage must come \
         after the stage it starts moving at ('cut', stage 2 of 4); allowed: rest, after"
    );
    let e = error_of(&lifted(&ok.replace("}", ", hold = \"1 s\" }"), rest));
    assert!(e.starts_with("test.toml:45: tool[0].lift"), "{e}");
    assert!(e.contains("unknown key 'hold'") && e.contains("stage, height, speed"), "{e}");
    let e = error_of(&lifted(&ok.replace("\"2 mm\"", "\"2 kg\""), rest));
    assert!(e.starts_with("test.toml:45: tool[0].lift.height = \"2 kg\": "), "{e}");
    assert!(e.contains("length"), "{e}");
    let e = error_of(&lifted(&ok.replace("\"2 mm\"", "\"-2 mm\""), rest));
    assert!(e.starts_with("test.toml:45: tool[0].lift.height = \"-2 mm\": "), "{e}");
    assert!(e.contains("positive") || e.contains("> 0"), "{e}");
    let e = error_of(&lifted(&ok.replace("\"0.1 m/s\"", "\"0 m/s\""), rest));
    assert!(e.starts_with("test.toml:45: tool[0].lift.speed = \"0 m/s\": "), "{e}");
    let e = error_of(&lifted("{ stage = \"rest\", height = \"2 mm\" }", rest));
    assert!(e.starts_with("test.toml:45: tool[0].lift") && e.contains("speed"), "{e}");
    // the lift stage must outlast the rise (2 mm at 0.1 m/s: 0.02 s)
    let e = error_of(&lifted(ok, "duration = \"0.01 s\""));
    assert_eq!(
        e,
        "test.toml:45: tool[0].lift.height = \"2 mm\": rising 2.0 mm at 0.1 m/s takes 0.0200 s but stage 'rest' \
         lasts 0.0100 s: the residue would be measured with the tool still rising; lengthen the stage to at \
         least 0.0200 s, lift less or faster"
    );
    // in steps at the fixed 1e-4 s timestep: 150 steps are 0.015 s
    let e = error_of(&lifted(ok, "steps = 150"));
    assert!(e.contains("lasts 0.0150 s"), "{e}");
    assert!(parse(&lifted(ok, "steps = 200"), "test.toml").is_ok());
    let e = error_of(&lifted(ok, "duration = \"0.03 s\"\nuntil_ratio_average = 1e-3"));
    assert!(e.starts_with("test.toml:45: tool[0].lift.stage = \"rest\": stage 'rest' may end early"), "{e}");
    // a lift goes with travel, not with motion phases
    let vane =
        "[[tool]]\nname = \"blade\"\nmaterial = \"steel\"\ntype = \"plate\"\nsize = [\"8 mm\", \"10 mm\"]\n\
                thickness = \"1 mm\"\nposition = [\"0 m\", \"0 m\", \"0.3 m\"]\n\
                motion = [{ stage = \"cut\", velocity = [\"0 m/s\", \"0 m/s\", \"-0.1 m/s\"] }]\n";
    let e = error_of(&format!(
        "{}\n[[stage]]\nname = \"rest\"\n{rest}\n",
        with_tool(&format!("{vane}lift = {ok}\n"))
    ));
    assert!(e.contains("tool[0].lift") && e.contains("does not go with 'motion'"), "{e}");
}
