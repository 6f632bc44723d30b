//! Sphere–mesh contact (PHYSICS.md §6.4 and physics-checks/mesh_contact.py): one contact
//! per smooth surface, history handed over across triangles, two in a concave valley.

mod common;
use common::*;
use tilth_engine::body::MeshShape;
use tilth_engine::*;

fn mesh_wall(v: Vec<[f64; 3]>, t: Vec<[u32; 3]>, wm: MaterialId) -> Wall {
    let m = MeshShape::new(v.into_iter().map(DVec3::from).collect(), t, 0.05).unwrap();
    Wall::new("mesh", WallShape::Mesh(m), wm)
}

/// The unit square split on its diagonal (case A).
fn square(wm: MaterialId) -> Wall {
    mesh_wall(vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]], vec![[0, 1, 2], [0, 2, 3]], wm)
}

/// A sphere held at prescribed velocity (no gravity), for contact geometry checks.
fn kinematic(p: LinearParams, wall: impl Fn(MaterialId) -> Wall, r: f64, x: DVec3, v: DVec3) -> World {
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let mut w = World::new(t, settings(DVec3::ZERO, 1e-4));
    let mut s = SphereInit::at(x, r, b);
    s.velocity = v;
    w.add_sphere(s).unwrap();
    w.spheres.set_fixity(0, Fixity { translation: true, rotation: true });
    w.add_wall(wall(wm)).unwrap();
    w
}

#[test]
fn sphere_rests_on_a_two_triangle_plane_with_one_contact() {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.dp_nratio = 0.5;
    p.fric = 0.5;
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let m = mass();
    let mut w = World::new(t, settings(DVec3::new(0.0, 0.0, -9.81), 0.05 * (m / 1e5).sqrt()));
    // on the diagonal seam, where a per-triangle test would find two contacts
    w.add_sphere(SphereInit::at(DVec3::new(0.5, 0.5, R), R, b)).unwrap();
    w.add_wall(square(wm)).unwrap();
    w.run_steps(20_000).unwrap();
    let overlap = R - w.spheres.position[0].z;
    assert!((overlap - 1.3612e-7).abs() < 1e-11, "overlap {overlap}");
    assert_eq!(w.active_contacts(), (0, 1));
    assert!((w.walls[0].force.z + m * 9.81).abs() < 1e-9);
}

/// Case A: sliding across the diagonal seam keeps one contact, a constant normal force,
/// and a shear spring that grows without a jump (history handed from face to face).
#[test]
fn sliding_across_a_coplanar_seam_keeps_one_contact_and_its_history() {
    let mut p = LinearParams::stiff(1e3, 1e3);
    p.fric = 1e6; // sticks: |F_s| = k_s · travel
    let speed = 0.5;
    let dir = DVec3::new(1.0, -1.0, 0.0).normalize();
    let mut w = kinematic(p, square, 0.1, DVec3::new(0.3, 0.7, 0.09), dir * speed);
    let mut crossed = false;
    for _ in 0..8000 {
        w.step().unwrap();
        assert_eq!(w.active_contacts().1, 1, "at {:?}", w.spheres.position[0]);
        let f = w.walls[0].force;
        // normal: k_n · 0.01 on the wall, pointing down
        assert!((f.z + 1e3 * 0.01).abs() < 1e-12, "normal {}", f.z);
        let travel = speed * w.time;
        let fs = f.truncate().length();
        assert!((fs - 1e3 * travel).abs() < 1e-9 * (1.0 + fs), "shear {fs} vs {}", 1e3 * travel);
        // the wall is dragged along the sphere's motion
        assert!(f.truncate().dot(dir.truncate()) >= 0.0);
        crossed |= w.spheres.position[0].x > 0.5;
    }
    assert!(crossed, "the path must cross the seam");
}

fn hinge(angle_deg: f64, valley: bool) -> impl Fn(MaterialId) -> Wall {
    move |wm| {
        let a = angle_deg.to_radians();
        let low = -0.5 * a.tan() * if valley { -1.0 } else { 1.0 };
        mesh_wall(
            vec![[0., 0., low], [0.5, 0., 0.], [0.5, 1., 0.], [0., 1., low], [1., 0., low], [1., 1., low]],
            vec![[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]],
            wm,
        )
    }
}

/// Case B: over a 10° convex ridge the sphere keeps a single contact.
#[test]
fn convex_ridge_gives_one_contact() {
    let p = LinearParams::stiff(1.0, 0.0);
    let mut w = kinematic(p, hinge(10.0, false), 0.1, DVec3::new(0.3, 0.5, 0.0), DVec3::new(1.0, 0.0, 0.0));
    for _ in 0..4000 {
        w.step().unwrap();
        assert_eq!(w.active_contacts().1, 1, "at x = {}", w.spheres.position[0].x);
    }
    assert!(w.spheres.position[0].x > 0.69);
}

/// Case C: in a 10° concave valley two face contacts act near the valley line (|x − 0.5|
/// ≤ 0.01 here), one further out, where the far face is reached only through the shared
/// edge, which the near face covers (the same counts as physics-checks/mesh_contact.py).
#[test]
fn concave_valley_gives_two_contacts() {
    let p = LinearParams::stiff(1.0, 0.0);
    for (x, expected) in [(0.49, 2), (0.5, 2), (0.51, 2), (0.47, 1), (0.53, 1), (0.2, 1), (0.8, 1)] {
        let mut w = kinematic(p, hinge(10.0, true), 0.1, DVec3::new(x, 0.5, 0.095), DVec3::ZERO);
        w.step().unwrap();
        assert_eq!(w.active_contacts().1, expected, "x = {x}");
    }
}

/// A translating mesh pushes a free sphere: the load it reports is the contact force
/// every step, its impulse over the bounce is −m·Δv, and it moves rigidly.
#[test]
fn moving_mesh_pushes_a_sphere_and_reports_its_load() {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = 0.3;
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let mut w = World::new(t, settings(DVec3::ZERO, 1e-5));
    // a vertical plate (two triangles in the y–z plane at x = 0) moving +x at 0.1 m/s
    let plate = mesh_wall(
        vec![[0., -0.05, -0.05], [0., 0.05, -0.05], [0., 0.05, 0.05], [0., -0.05, 0.05]],
        vec![[0, 1, 2], [0, 2, 3]],
        wm,
    );
    let mut plate = plate;
    plate.velocity = DVec3::new(0.1, 0.0, 0.0);
    w.add_wall(plate).unwrap();
    w.add_sphere(SphereInit::at(DVec3::new(R + 1e-3, 0.0, 0.0), R, b)).unwrap();
    let m = mass();
    let mut touched = 0;
    for _ in 0..5000 {
        w.step().unwrap();
        // the load the plate reports is the contact force, equal and opposite to the
        // sphere's (no gravity: its unbalanced force is the contact force)
        let (load, on_sphere) = (w.walls[0].force, w.spheres.force[0]);
        assert!((load + on_sphere).length() < 1e-12 * (1.0 + load.length()), "{load:?} vs {on_sphere:?}");
        if load.x < 0.0 {
            touched += 1;
            assert!(load.truncate().y.abs() < 1e-12 && load.z.abs() < 1e-12, "a head-on push: {load:?}");
        }
    }
    // an elastic bounce off a wall of infinite mass: the sphere leaves at twice its speed,
    // and the plate's impulse is −m·Δv = −m·0.2 m/s; it lasts π√(m/k_n) = 0.37 ms
    let v = w.spheres.velocity[0];
    assert!((v.x - 0.2).abs() < 1e-4 && v.y.abs() < 1e-12, "rebound velocity {v:?}");
    let impulse = w.walls[0].impulse;
    assert!((impulse.x + m * 0.2).abs() < 1e-3 * m * 0.2, "plate impulse {impulse:?} vs {}", -m * 0.2);
    let duration = touched as f64 * 1e-5;
    let expected = std::f64::consts::PI * (m / 1e5).sqrt();
    assert!((duration - expected).abs() < 2e-5, "contact lasted {duration} s vs {expected}");
    // the sphere is pushed ahead: faster than the plate after the bounce
    assert!(w.spheres.position[0].x > 0.1 * w.time, "{:?}", w.spheres.position[0]);
    let WallShape::Mesh(m) = &w.walls[0].shape else { unreachable!() };
    assert!((m.translation.x - 0.1 * w.time).abs() < 1e-12);
}

/// A closed 0.1 m cube with outward normals ((b − a) × (c − a) points out).
fn cube(wm: MaterialId, one_sided: bool) -> Wall {
    let v = [
        [0., 0., 0.],
        [1., 0., 0.],
        [1., 1., 0.],
        [0., 1., 0.],
        [0., 0., 1.],
        [1., 0., 1.],
        [1., 1., 1.],
        [0., 1., 1.],
    ]
    .map(|p| DVec3::from(p) * 0.1);
    let t = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [3, 7, 6],
        [3, 6, 2],
        [0, 4, 7],
        [0, 7, 3],
        [1, 2, 6],
        [1, 6, 5],
    ];
    let mut m = MeshShape::new(v.to_vec(), t, 0.05).unwrap();
    m.one_sided = one_sided;
    Wall::new("cube", WallShape::Mesh(m), wm)
}

/// PHYSICS.md §6.3, one-sided CAD tools: a sphere overlapping the top face by 1e-4 m from
/// outside gets F_n = k_n δ = 10 N either way; the same overlap from inside (its centre
/// behind the face) is a contact of a two-sided mesh (pushing the sphere further in, out
/// of the far side of the face) and no contact of a one-sided one.
#[test]
fn one_sided_mesh_rejects_contacts_from_behind() {
    let p = LinearParams::stiff(1e5, 1e5);
    let outside = DVec3::new(0.05, 0.05, 0.1 + R - 1e-4);
    let inside = DVec3::new(0.05, 0.05, 0.1 - R + 1e-4);
    for one_sided in [false, true] {
        let mut w = kinematic(p, |wm| cube(wm, one_sided), R, outside, DVec3::ZERO);
        w.step().unwrap();
        assert_eq!(w.active_contacts().1, 1);
        assert!((w.walls[0].force - DVec3::new(0.0, 0.0, -10.0)).length() < 1e-9, "{:?}", w.walls[0].force);
        let mut w = kinematic(p, |wm| cube(wm, one_sided), R, inside, DVec3::ZERO);
        w.step().unwrap();
        if one_sided {
            assert_eq!(w.active_contacts().1, 0, "one-sided: no contact from behind");
            assert_eq!(w.walls[0].force, DVec3::ZERO);
        } else {
            assert_eq!(w.active_contacts().1, 1);
            assert!(
                (w.walls[0].force - DVec3::new(0.0, 0.0, 10.0)).length() < 1e-9,
                "{:?}",
                w.walls[0].force
            );
        }
    }
}

/// The thin-shell guard: a sphere driven down through a two-sided square (mesh) or
/// rectangle at 1 m/s crosses the mid-plane once: one crossing is counted, in the step the
/// normal flips. A one-sided mesh has no contact from behind and counts none; nor does a
/// sphere that only dips into the surface and leaves on its own side.
#[test]
fn spheres_crossing_a_thin_shell_are_counted() {
    let p = LinearParams::stiff(1e3, 1e3);
    let rect = |wm| {
        Wall::new(
            "rect",
            WallShape::Rect {
                center: DVec3::new(0.5, 0.5, 0.0),
                u: DVec3::X,
                v: DVec3::Y,
                half_u: 0.5,
                half_v: 0.5,
            },
            wm,
        )
    };
    let one_sided_square = |wm| {
        let Wall { shape: WallShape::Mesh(mut m), .. } = square(wm) else { unreachable!() };
        m.one_sided = true;
        Wall::new("square", WallShape::Mesh(m), wm)
    };
    let through = |wall: &dyn Fn(MaterialId) -> Wall| {
        let mut w = kinematic(p, wall, R, DVec3::new(0.3, 0.6, R + 1e-3), DVec3::new(0.0, 0.0, -1.0));
        w.run_steps(200).unwrap(); // 2e-2 m: through the plane and clear of it
        assert!(w.spheres.position[0].z < -R - 1e-3);
        w.shell_crossings()
    };
    assert_eq!(through(&square), 1, "two-sided mesh");
    assert_eq!(through(&rect), 1, "rectangle");
    assert_eq!(through(&one_sided_square), 0, "one-sided mesh");
    // a dip to half the radius and back: no crossing
    let mut w = kinematic(p, square, R, DVec3::new(0.3, 0.6, R + 1e-3), DVec3::new(0.0, 0.0, -1.0));
    w.run_steps(40).unwrap();
    assert!(w.active_contacts().1 == 1 && w.spheres.position[0].z > 0.0);
    w.spheres.velocity[0] = DVec3::new(0.0, 0.0, 1.0);
    w.run_steps(60).unwrap();
    assert_eq!(w.active_contacts().1, 0);
    assert_eq!(w.shell_crossings(), 0);
}
