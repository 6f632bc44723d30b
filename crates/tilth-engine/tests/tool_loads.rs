//! Tool loads through the whole engine, against answers worked by hand (PHYSICS.md §7.2,
//! §7.3, §7.4.2): the friction a sliding plate exerts and takes back, the friction torque
//! and power of a spinning disc face, and the axle torque of a free-rolling disc.
//! The moment of an off-axis contact is in tilth-measure (`tool_forces.rs`), the load of
//! a moving mesh pushing a sphere in `mesh_contact.rs`.

mod common;
use common::*;
use tilth_engine::body::MeshShape;
use tilth_engine::*;

const G: f64 = 9.81;

/// A flat disc of `n` fan triangles, radius `radius`, centred at the origin, in the plane
/// spanned by `a`, `b`.
fn disc(n: u32, radius: f64, a: DVec3, b: DVec3, wm: MaterialId) -> Wall {
    let mut v = vec![DVec3::ZERO];
    for k in 0..n {
        let phi = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
        v.push((a * phi.cos() + b * phi.sin()) * radius);
    }
    let t = (0..n).map(|k| [0, 1 + k, 1 + (k + 1) % n]).collect();
    Wall::new("disc", WallShape::Mesh(MeshShape::new(v, t, 0.01).unwrap()), wm)
}

/// PHYSICS.md §7.4 test 2: a ball (rotation held) at rest on a plate sliding at 0.1 m/s,
/// μ = 0.3. While it slips, the friction is μ·F_n = μ m g on the ball, forward, and the
/// same backward on the plate (equal and opposite, every step); the ball accelerates at
/// μ g = 2.943 m/s² and reaches the plate's speed at 0.1/2.943 = 0.03398 s; then the
/// friction vanishes (its mean over 40–60 ms, from the plate's impulse, is ~0).
#[test]
fn a_plate_sliding_under_a_ball_drags_it_with_mu_fn_and_takes_the_reaction() {
    let mu = 0.3;
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = mu;
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let dt = 1e-5;
    let mut w = World::new(t, settings(DVec3::new(0.0, 0.0, -G), dt));
    let m = mass();
    let shape = WallShape::Rect { center: DVec3::ZERO, u: DVec3::X, v: DVec3::Y, half_u: 1.0, half_v: 1.0 };
    let mut plate = Wall::new("plate", shape, wm);
    plate.velocity = DVec3::new(0.1, 0.0, 0.0);
    w.add_wall(plate).unwrap();
    // at its static overlap m g / k_n: F_n = m g from the first step
    w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, R - m * G / 1e5), R, b)).unwrap();
    w.spheres.set_fixity(0, Fixity { translation: false, rotation: true });
    let friction = mu * m * G;
    let mut caught_up = None;
    let mut marks = (DVec3::ZERO, 0.0);
    while w.time < 0.06 {
        w.step().unwrap();
        let plate = &w.walls[0];
        let on_ball = w.spheres.force[0] - DVec3::new(0.0, 0.0, -G) * m;
        assert!((plate.force + on_ball).length() < 1e-15, "not equal and opposite at {}", w.time);
        if w.time < 0.033 {
            assert!(
                (plate.force.x + friction).abs() < 1e-9 * friction,
                "F_s {} vs {friction}",
                plate.force.x
            );
            assert!((plate.force.z + m * G).abs() < 1e-9 * m * G, "F_n {}", -plate.force.z);
        }
        if caught_up.is_none() && w.spheres.velocity[0].x >= 0.1 {
            caught_up = Some(w.time);
        }
        if (w.time - 0.02).abs() < 0.5 * dt {
            let a = w.spheres.velocity[0].x / w.time;
            assert!((a - mu * G).abs() < 1e-3, "acceleration {a} vs μg = {}", mu * G);
        }
        if (w.time - 0.04).abs() < 0.5 * dt {
            marks = (plate.impulse, w.time);
        }
    }
    let t_up = caught_up.expect("the ball reaches the plate's speed");
    assert!((t_up - 0.1 / (mu * G)).abs() < 2e-5, "caught up at {t_up} s, expected 0.03398 s");
    let mean = (w.walls[0].impulse - marks.0) / (w.time - marks.1);
    assert!(mean.x.abs() < 0.03 * friction, "mean friction after sticking {} vs μmg {friction}", mean.x);
    assert!((mean.z + m * G).abs() < 1e-6 * m * G, "mean normal {}", -mean.z);
    assert!((w.spheres.velocity[0].x - 0.1).abs() < 1e-3, "ball speed {}", w.spheres.velocity[0].x);
}

/// A held sphere (no spin) pressed with F_n = k_n·0.1 mm = 10 N on the face of a disc of
/// 16 fan triangles spinning at ω = 10 rad/s about its axle ẑ, at r = 0.1 m from it.
fn pressed_on_a_spinning_face(fric: f64) -> World {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = fric;
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let mut w = World::new(t, settings(DVec3::ZERO, 1e-5));
    let mut d = disc(16, 0.2, DVec3::X, DVec3::Y, wm);
    d.set_center_of_rotation(DVec3::ZERO);
    d.spin = DVec3::new(0.0, 0.0, 10.0);
    w.add_wall(d).unwrap();
    w.add_sphere(SphereInit::at(DVec3::new(0.1, 0.0, R - 1e-4), R, b)).unwrap();
    w.spheres.set_fixity(0, Fixity { translation: true, rotation: true });
    w
}

/// The spin adds ω × (x_c − x_cr) = 10 ẑ × 0.1 x̂ = 1 m/s ŷ at the contact: sticking,
/// after 10 steps of 1e-5 s the shear spring holds k_s·1 m/s·1e-4 s = 10 N, on the disc
/// along −ŷ (against its motion there).
#[test]
fn a_spinning_face_moves_its_contact_point_at_omega_cross_r() {
    let mut w = pressed_on_a_spinning_face(1e6);
    w.run_steps(10).unwrap();
    let f = w.walls[0].force;
    let shear = f.truncate();
    assert!((shear.length() - 10.0).abs() < 1e-6, "shear {shear:?}");
    assert!(shear.y / shear.length() < -0.9999, "shear {shear:?} is not along −ŷ");
    assert!((f.z + 10.0).abs() < 1e-9, "normal {}", -f.z);
}

/// Slipping (μ = 0.5), the face feels μ F_n = 5 N against its motion at the contact point
/// x_c = (0.1, 0, −5e-5) m, so about the axle (PHYSICS.md §7.2, F = (~0, −5, −10) N):
/// M = (x_c − x_cr) × F = (0·(−10) − (−5e-5)(−5), (−5e-5)·0 − 0.1·(−10), 0.1·(−5) − 0)
///   = (−2.5e-4, 1, −0.5) N·m;
/// axle torque T = M·ẑ = −μ F_n r = −0.5 N·m (it brakes the spin) and the power drawn
/// P = −(F·v_w + M·ω_w) = μ F_n r ω = 5 W, also as the interval mean from the work
/// integral. The contact crosses a triangle seam of the disc on the way (0.5 rad turned).
#[test]
fn a_spinning_face_pressed_by_a_sphere_feels_the_friction_torque_and_draws_power() {
    let mut w = pressed_on_a_spinning_face(0.5);
    w.run_steps(2000).unwrap();
    let (work0, time0, ang0) = (w.walls[0].work, w.time, w.walls[0].angular_impulse);
    w.run_steps(3000).unwrap();
    let d = &w.walls[0];
    let m = d.moment;
    assert!((m.z + 0.5).abs() < 1e-6, "axle torque {}", m.z);
    assert!((m.y - 1.0).abs() < 1e-6, "M_y {}", m.y);
    assert!((m.x + 2.5e-4).abs() < 1e-6, "M_x {}", m.x);
    let power = -(d.force.dot(d.velocity) + m.dot(d.spin));
    assert!((power - 5.0).abs() < 1e-5, "power {power}");
    let span = w.time - time0;
    let mean_power = -(d.work - work0) / span;
    assert!((mean_power - 5.0).abs() < 1e-5, "mean power {mean_power}");
    let mean_torque = (d.angular_impulse - ang0).z / span;
    assert!((mean_torque + 0.5).abs() < 1e-6, "mean axle torque {mean_torque}");
    let WallShape::Mesh(mesh) = &d.shape else { unreachable!() };
    let turned = 2.0 * mesh.rotation.z.atan2(mesh.rotation.w);
    assert!((turned - 10.0 * w.time).abs() < 1e-9 && turned > 2.0 * std::f64::consts::PI / 16.0);
}

/// Mean axle torque, mean vertical force on a vertical disc (radius 0.1 m, 256 fan
/// triangles, axle ŷ) travelling +x at 0.5 m/s over a row of fixed spheres 0.5 mm into
/// it, with spin `spin` about ŷ; μ = 0.5.
fn disc_over_a_bed(spin: f64) -> (f64, f64) {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = 0.5;
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let mut w = World::new(t, settings(DVec3::ZERO, 1e-5));
    let radius = 0.1;
    let mut d = disc(256, radius, DVec3::X, DVec3::Z, wm);
    let centre = DVec3::new(0.02, 0.0, R + radius - 5e-4);
    if let WallShape::Mesh(m) = &mut d.shape {
        m.translation = centre;
    }
    d.set_center_of_rotation(centre);
    d.velocity = DVec3::new(0.5, 0.0, 0.0);
    d.spin = DVec3::new(0.0, spin, 0.0);
    w.add_wall(d).unwrap();
    for k in 0..25 {
        w.add_sphere(SphereInit::at(DVec3::new(0.011 * k as f64, 0.0, 0.0), R, b)).unwrap();
        w.spheres.set_fixity(k, Fixity { translation: true, rotation: true });
    }
    w.run_steps(5000).unwrap(); // 25 mm: the disc is over the bed
    let (l0, i0, t0) = (w.walls[0].angular_impulse, w.walls[0].impulse, w.time);
    w.run_steps(40_000).unwrap(); // 0.2 m more, over 18 spheres
    let span = w.time - t0;
    ((w.walls[0].angular_impulse - l0).y / span, (w.walls[0].impulse - i0).z / span)
}

/// PHYSICS.md §7.3: a disc rolling freely (ω = V/R ŷ, the lowest rim point at rest) over
/// a flat bed does not slide on it, so its mean axle torque is ~0; locked (ω = 0), the
/// same disc slides and its axle carries about μ·F_V·R.
#[test]
fn a_free_rolling_disc_on_a_flat_bed_has_no_axle_torque() {
    let (mu, radius) = (0.5, 0.1);
    let (t_free, fv_free) = disc_over_a_bed(0.5 / radius);
    let (t_locked, fv_locked) = disc_over_a_bed(0.0);
    let braking = mu * fv_locked.abs() * radius;
    assert!(fv_free > 10.0 && fv_locked > 10.0, "the bed pushes the disc up: {fv_free} N, {fv_locked} N");
    // measured: 0.032 N·m free (1.0 % of μ F_V R, from the faceted rim), 3.046 locked
    assert!(t_free.abs() < 0.02 * mu * fv_free * radius, "free rolling: axle torque {t_free} N·m");
    assert!(t_locked.abs() > 0.5 * braking, "locked: axle torque {t_locked} N·m vs μ F_V R = {braking}");
}

/// A held sphere 0.5 mm under the lowest vertex of a vertical disc rim of `n` segments
/// (radius 0.1 m): one contact, F_n = k_n·0.5 mm = 50 N.
fn under_a_rim(n: u32) -> (DVec3, usize) {
    let p = LinearParams::stiff(1e5, 1e5);
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let mut w = World::new(t, settings(DVec3::ZERO, 1e-5));
    let radius = 0.1;
    let mut d = disc(n, radius, DVec3::X, DVec3::Z, wm);
    let centre = DVec3::new(0.0, 0.0, R + radius - 5e-4);
    if let WallShape::Mesh(m) = &mut d.shape {
        m.translation = centre;
        // a vertex at the bottom
        m.rotation = glam::DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2);
    }
    d.set_center_of_rotation(centre);
    w.add_wall(d).unwrap();
    w.add_sphere(SphereInit::at(DVec3::ZERO, R, b)).unwrap();
    w.spheres.set_fixity(0, Fixity { translation: true, rotation: true });
    w.run_steps(1).unwrap();
    (w.walls[0].force, w.active_contacts().1)
}

#[test]
fn a_sphere_under_a_256_segment_rim_has_one_contact() {
    let (f, n) = under_a_rim(256);
    assert_eq!(n, 1);
    assert!((f - DVec3::new(0.0, 0.0, 50.0)).length() < 1e-9, "{f:?}");
}

/// Found while writing the rolling test: with rim segments (0.61 mm) much shorter than
/// the contact's footprint, the sphere got three contacts and 88 N instead of 50 N
/// (PHYSICS.md §6.4 wants one per smooth surface): the vertices beside the lowest one were
/// each the closest point of their own triangle. Now a triangle that comes closer beats
/// the vertices and edges it contains.
#[test]
fn a_sphere_under_a_1024_segment_rim_has_one_contact() {
    let (f, n) = under_a_rim(1024);
    assert_eq!(n, 1, "{f:?}");
    assert!((f - DVec3::new(0.0, 0.0, 50.0)).length() < 1e-6, "{f:?}");
}
