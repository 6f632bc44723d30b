//! PHYSICS.md §1.8: restitution, resting overlap, sliding and rolling on an incline.

mod common;
use common::*;
use tilth_engine::*;

/// Head-on collision of two 5 mm spheres at 0.5 m/s; returns the restitution coefficient.
fn restitution(beta: f64, dp_mode: u8) -> f64 {
    let mut p = LinearParams::stiff(1e5, 0.0);
    p.dp_nratio = beta;
    p.dp_mode = dp_mode;
    let (t, b, _) = table(0.0, linear(p), linear(p));
    let mc = mass() / 2.0;
    let dt = 0.01 * (mc / 1e5).sqrt();
    let mut w = World::new(t, settings(DVec3::ZERO, dt));
    let mut a = SphereInit::at(DVec3::new(-R - 1e-6, 0.0, 0.0), R, b);
    a.velocity = DVec3::new(0.25, 0.0, 0.0);
    let mut c = SphereInit::at(DVec3::new(R + 1e-6, 0.0, 0.0), R, b);
    c.velocity = DVec3::new(-0.25, 0.0, 0.0);
    w.add_sphere(a).unwrap();
    w.add_sphere(c).unwrap();
    let mut touched = false;
    for _ in 0..200_000 {
        w.step().unwrap();
        let (active, _) = w.active_contacts();
        if active > 0 {
            touched = true;
        } else if touched {
            break;
        }
    }
    assert!(touched);
    let s = &w.spheres;
    let (i, j) = (w.slot_of(0).unwrap(), w.slot_of(1).unwrap());
    (s.velocity[j].x - s.velocity[i].x) / 0.5
}

#[test]
fn restitution_follows_the_damping_ratio_table() {
    for (beta, e_discrete) in [(0.1, 0.7300), (0.3, 0.3715), (0.5, 0.1623)] {
        let e = restitution(beta, 0);
        let theory = (-std::f64::consts::PI * beta / (1.0 - beta * beta).sqrt()).exp();
        eprintln!("beta {beta}: e = {e:.5} (table {e_discrete}, theory {theory:.5})");
        assert!((e - e_discrete).abs() < 0.002, "β = {beta}: e = {e}, table {e_discrete}");
        assert!((e - theory).abs() < 0.002, "β = {beta}: e = {e}, theory {theory}");
    }
}

#[test]
fn dashpot_mode_one_cuts_tension_and_raises_restitution() {
    for (beta, e_mode1) in [(0.1, 0.7441), (0.3, 0.4508), (0.5, 0.2980)] {
        let e = restitution(beta, 1);
        eprintln!("dp_mode 1, beta {beta}: e = {e:.5} (table {e_mode1})");
        assert!((e - e_mode1).abs() < 0.002, "β = {beta}: e = {e}, table {e_mode1}");
    }
}

/// §1.8 test 2: δ = m g/k_n = 1.3612e-7 m, F_n = m g on the wall, no shear.
#[test]
fn sphere_at_rest_on_a_plane() {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.dp_nratio = 0.5;
    p.fric = 0.5;
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let m = mass();
    let dt = 0.05 * (m / 1e5).sqrt();
    let mut w = World::new(t, settings(DVec3::new(0.0, 0.0, -9.81), dt));
    w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, R), R, b)).unwrap();
    w.add_wall(Wall::new("floor", floor(), wm)).unwrap();
    w.track_equilibrium = true;
    w.run_steps(20_000).unwrap();
    let overlap = R - w.spheres.position[0].z;
    assert!((overlap - 1.3612e-7).abs() < 1e-11, "overlap {overlap}");
    assert!((w.walls[0].force.z + m * 9.81).abs() < 1e-9, "{:?}", w.walls[0].force);
    assert!(w.walls[0].force.truncate().length() < 1e-12);
    assert_eq!(w.active_contacts(), (0, 1));
    // §4.5 test 6: a single static ball has all ratios ≈ 0
    let r = w.equilibrium_ratios();
    assert!(r.average < 1e-9 && r.maximum < 1e-9 && r.local < 1e-9, "{r:?}");
}

/// A sphere on a floor with gravity tilted by θ about y: the floor acts as an incline.
/// Returns (mean acceleration along the slope, mean angular acceleration, last shear force).
fn incline(mu: f64, fixed_rotation: bool) -> (f64, f64, f64) {
    let theta: f64 = 30f64.to_radians();
    let g = 9.81;
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = mu;
    p.dp_nratio = 0.5;
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let m = mass();
    let dt = 0.02 * (m / 1e5).sqrt();
    let grav = DVec3::new(g * theta.sin(), 0.0, -g * theta.cos());
    let mut w = World::new(t, settings(grav, dt));
    let static_overlap = m * g * theta.cos() / 1e5;
    w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, R - static_overlap), R, b)).unwrap();
    w.spheres.set_fixity(0, Fixity { translation: false, rotation: fixed_rotation });
    w.add_wall(Wall::new("slope", floor(), wm)).unwrap();
    let n1 = (0.01 / dt) as u64;
    let n2 = (0.05 / dt) as u64;
    w.run_steps(n1).unwrap();
    let (v1, w1, t1) = (w.spheres.velocity[0].x, w.spheres.spin[0].y, w.time);
    w.run_steps(n2).unwrap();
    let (v2, w2, t2) = (w.spheres.velocity[0].x, w.spheres.spin[0].y, w.time);
    let shear = w.walls[0].force.x.abs();
    ((v2 - v1) / (t2 - t1), (w2 - w1) / (t2 - t1), shear)
}

#[test]
fn block_slides_on_an_incline_at_the_coulomb_rate() {
    let (a, _, fs) = incline(0.3, true);
    eprintln!("slide mu 0.3: a = {a:.5}, F_s = {fs:.5e}");
    assert!((a - 2.3563).abs() < 2.3563 * 2e-3, "a = {a}");
    assert!((fs - 3.5364e-3).abs() < 3.5364e-3 * 2e-3, "F_s = {fs}");
}

#[test]
fn block_sticks_when_friction_exceeds_the_slope() {
    let (a, _, fs) = incline(0.7, true);
    // undamped shear spring: the mean acceleration over many periods vanishes
    assert!(a.abs() < 0.05, "a = {a}");
    // the spring oscillates about m g sin θ = 6.8059e-3 N (amplitude up to 2×)
    assert!(fs > 0.0 && fs < 2.0 * 6.8059e-3 * 1.001, "F_s = {fs}");
}

#[test]
fn ball_rolls_without_slip_at_five_sevenths_g_sin_theta() {
    let (a, alpha, _) = incline(0.5, false);
    eprintln!("roll mu 0.5: a = {a:.5}, alpha = {alpha:.3}");
    assert!((a - 3.5036).abs() < 3.5036 * 5e-3, "a = {a}");
    // rolling: angular acceleration a/R about +y (x forward, z up)
    assert!((alpha - a / R).abs() < 0.01 * a / R, "α = {alpha}");
}

#[test]
fn ball_rolls_and_slips_on_low_friction() {
    let (a, alpha, _) = incline(0.1, false);
    eprintln!("roll+slip mu 0.1: a = {a:.5}, alpha = {alpha:.3}");
    assert!((a - 4.0554).abs() < 4.0554 * 2e-3, "a = {a}");
    assert!((alpha - 424.79).abs() < 424.79 * 5e-3, "α = {alpha}");
}
