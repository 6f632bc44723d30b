//! PHYSICS.md §1.8: restitution, resting overlap, sliding and rolling on an incline.

mod common;
use common::*;
use glam::DQuat;
use tilth_engine::*;

/// Head-on collision of two 5 mm spheres at 0.5 m/s; returns the restitution coefficient
/// and the contact duration (steps with an active contact × Δt).
fn restitution(beta: f64, dp_mode: u8) -> (f64, f64) {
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
    let mut touched = 0u64;
    for _ in 0..200_000 {
        w.step().unwrap();
        let (active, _) = w.active_contacts();
        if active > 0 {
            touched += 1;
        } else if touched > 0 {
            break;
        }
    }
    assert!(touched > 0);
    let s = &w.spheres;
    let (i, j) = (w.slot_of(0).unwrap(), w.slot_of(1).unwrap());
    ((s.velocity[j].x - s.velocity[i].x) / 0.5, touched as f64 * dt)
}

#[test]
fn restitution_follows_the_damping_ratio_table() {
    let dt = 0.01 * (mass() / 2.0 / 1e5).sqrt();
    for (beta, e_discrete, tc_table) in
        [(0.1, 0.7300, 2.630e-4), (0.3, 0.3715, 2.743e-4), (0.5, 0.1623, 3.022e-4)]
    {
        let (e, tc) = restitution(beta, 0);
        let theory = (-std::f64::consts::PI * beta / (1.0 - beta * beta).sqrt()).exp();
        // t_c = π/ω_d, ω_d = ω_n √(1 − β²), ω_n = √(k_n/m_c)
        let omega_d = (1e5 / (mass() / 2.0)).sqrt() * (1.0 - beta * beta).sqrt();
        let tc_theory = std::f64::consts::PI / omega_d;
        eprintln!("beta {beta}: e = {e:.5} (table {e_discrete}, theory {theory:.5}), t_c = {tc:.4e} (table {tc_table}, theory {tc_theory:.4e})");
        assert!((e - e_discrete).abs() < 0.002, "β = {beta}: e = {e}, table {e_discrete}");
        assert!((e - theory).abs() < 0.002, "β = {beta}: e = {e}, theory {theory}");
        // the duration is counted in whole steps: within two steps of π/ω_d (0.6 %)
        assert!((tc - tc_theory).abs() < 2.0 * dt, "β = {beta}: t_c = {tc}, theory {tc_theory}");
        assert!((tc - tc_table).abs() < 2.0 * dt + 5e-8, "β = {beta}: t_c = {tc}, table {tc_table}");
    }
}

#[test]
fn dashpot_mode_one_cuts_tension_and_raises_restitution() {
    for (beta, e_mode1) in [(0.1, 0.7441), (0.3, 0.4508), (0.5, 0.2980)] {
        let (e, _) = restitution(beta, 1);
        eprintln!("dp_mode 1, beta {beta}: e = {e:.5} (table {e_mode1})");
        assert!((e - e_mode1).abs() < 0.002, "β = {beta}: e = {e}, table {e_mode1}");
    }
}

/// §1.4: mode 2 only drops the shear dashpot while sliding, so a head-on collision (no
/// shear) keeps the mode-0 column; mode 3 adds mode 1's tension cut-off, so it gives the
/// mode-1 column (the two Itasca variants agree on modes 0 and 3).
#[test]
fn dashpot_modes_two_and_three_in_a_head_on_collision() {
    for (beta, e_mode0, e_mode1) in [(0.1, 0.7300, 0.7441), (0.3, 0.3715, 0.4508), (0.5, 0.1623, 0.2980)] {
        let (e2, _) = restitution(beta, 2);
        let (e3, _) = restitution(beta, 3);
        eprintln!(
            "beta {beta}: dp_mode 2 e = {e2:.5} (table {e_mode0}), dp_mode 3 e = {e3:.5} (table {e_mode1})"
        );
        assert!((e2 - e_mode0).abs() < 0.002, "dp_mode 2, β = {beta}: e = {e2}, table {e_mode0}");
        assert!((e3 - e_mode1).abs() < 0.002, "dp_mode 3, β = {beta}: e = {e3}, table {e_mode1}");
    }
}

/// §1.8 test 3 through the engine: two held balls 1e-4 m apart with rgap = 2e-4 are in
/// contact with F_n = k_n (g_r − g_c) = 10 N; with rgap = 0 there is no contact. The skin
/// is far smaller than the gap, so the neighbour list itself must reach across rgap. The
/// same for a ball 1e-4 m above a plane.
#[test]
fn reference_gap_decides_activity_in_the_engine() {
    for (rgap, force) in [(2e-4, 10.0), (0.0, 0.0)] {
        let mut p = LinearParams::stiff(1e5, 1e5);
        p.rgap = rgap;
        let (t, b, wm) = table(0.0, linear(p), linear(p));
        let mut s = settings(DVec3::ZERO, 1e-6);
        s.skin = Some(1e-6);
        let mut w = World::new(t, s);
        w.add_sphere(SphereInit::at(DVec3::new(-R - 0.5e-4, 0.0, 0.0), R, b)).unwrap();
        w.add_sphere(SphereInit::at(DVec3::new(R + 0.5e-4, 0.0, 0.0), R, b)).unwrap();
        w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, -0.1 + R + 1e-4), R, b)).unwrap();
        for k in 0..3 {
            w.spheres.set_fixity(k, Fixity { translation: true, rotation: true });
        }
        w.add_wall(Wall::new(
            "floor",
            WallShape::Plane { point: DVec3::new(0.0, 0.0, -0.1), normal: DVec3::Z },
            wm,
        ))
        .unwrap();
        w.step().unwrap();
        let expect_active = if rgap > 0.0 { (1, 1) } else { (0, 0) };
        assert_eq!(w.active_contacts(), expect_active, "rgap {rgap}");
        let (i, j, k) = (w.slot_of(0).unwrap(), w.slot_of(1).unwrap(), w.slot_of(2).unwrap());
        let f = &w.spheres.force;
        // F_n = 1e5 × 1e-4 = 10 N pushing the balls apart and the third off the floor
        assert!((f[j].x - force).abs() < 1e-9 && (f[i].x + force).abs() < 1e-9, "rgap {rgap}: {:?}", f);
        assert!((f[k].z - force).abs() < 1e-9, "rgap {rgap}: floor {:?}", f[k]);
        assert!((w.walls[0].force.z + force).abs() < 1e-9, "rgap {rgap}: {:?}", w.walls[0].force);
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

/// What an incline run saw: mean accelerations over the second window, the last shear
/// force, and the largest displacement along the slope and speed over the whole run.
struct Slope {
    a: f64,
    alpha: f64,
    shear: f64,
    max_travel: f64,
    max_speed: f64,
    travel: f64,
    speed: f64,
}

/// A sphere on a floor with gravity tilted by θ = 30° about y: the floor acts as an
/// incline. 0.01 s, then 0.05 s over which the mean accelerations are taken.
fn incline_with(mu: f64, fixed_rotation: bool, dp_sratio: f64, dp_mode: u8) -> Slope {
    let theta: f64 = 30f64.to_radians();
    let g = 9.81;
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = mu;
    p.dp_nratio = 0.5;
    p.dp_sratio = dp_sratio;
    p.dp_mode = dp_mode;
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
    let (mut max_travel, mut max_speed) = (0.0f64, 0.0f64);
    let mut watch = |w: &mut World, n: u64| {
        for _ in 0..n {
            w.step().unwrap();
            max_travel = max_travel.max(w.spheres.position[0].x.abs());
            max_speed = max_speed.max(w.spheres.velocity[0].x.abs());
        }
    };
    watch(&mut w, n1);
    let (v1, w1, t1) = (w.spheres.velocity[0].x, w.spheres.spin[0].y, w.time);
    watch(&mut w, n2);
    let (v2, w2, t2) = (w.spheres.velocity[0].x, w.spheres.spin[0].y, w.time);
    Slope {
        a: (v2 - v1) / (t2 - t1),
        alpha: (w2 - w1) / (t2 - t1),
        shear: w.walls[0].force.x.abs(),
        max_travel,
        max_speed,
        travel: w.spheres.position[0].x,
        speed: w.spheres.velocity[0].x,
    }
}

/// (mean acceleration along the slope, mean angular acceleration, last shear force).
fn incline(mu: f64, fixed_rotation: bool) -> (f64, f64, f64) {
    let s = incline_with(mu, fixed_rotation, 0.0, 0);
    (s.a, s.alpha, s.shear)
}

#[test]
fn block_slides_on_an_incline_at_the_coulomb_rate() {
    let (a, _, fs) = incline(0.3, true);
    eprintln!("slide mu 0.3: a = {a:.5}, F_s = {fs:.5e}");
    assert!((a - 2.3563).abs() < 2.3563 * 2e-3, "a = {a}");
    assert!((fs - 3.5364e-3).abs() < 3.5364e-3 * 2e-3, "F_s = {fs}");
}

/// §1.8 test 4, μ = 0.7 > tan θ: the block sticks. Undamped shear spring: the spring may
/// slip once at its first peak (2 m g sin θ > μ F_n), but energy bounds the travel: with
/// F_c = μ m g cos θ and F_g = m g sin θ, gravity's work F_g x pays for at most the spring
/// energy (x_spring ≤ F_c/k_s) and the slip work F_c s, so s (F_c − F_g) ≤ F_g F_c/k_s and
/// x ≤ (F_c/k_s) F_c/(F_c − F_g) = 4.71e-7 m, and ½ m v² ≤ F_g x gives v ≤ 2.15e-3 m/s
/// (sliding at 2.36 m/s² would cover 4 mm in the same time).
#[test]
fn block_sticks_when_friction_exceeds_the_slope() {
    let theta: f64 = 30f64.to_radians();
    let (m, g, ks) = (mass(), 9.81, 1e5);
    let (fc, fg) = (0.7 * m * g * theta.cos(), m * g * theta.sin());
    let x_bound = fc / ks * fc / (fc - fg);
    let v_bound = (2.0 * fg * x_bound / m).sqrt();
    assert!((x_bound - 4.71e-7).abs() < 1e-9 && (v_bound - 2.15e-3).abs() < 1e-5, "{x_bound} {v_bound}");
    let s = incline_with(0.7, true, 0.0, 0);
    eprintln!("stick: max travel {:.3e} m, max speed {:.3e} m/s, a = {:.3e}", s.max_travel, s.max_speed, s.a);
    assert!(s.max_travel < x_bound, "travel {} beyond the energy bound {x_bound}", s.max_travel);
    assert!(s.max_speed < v_bound, "speed {} beyond {v_bound}", s.max_speed);
    assert!(s.a.abs() < 0.05, "a = {}", s.a);
    // the spring oscillates about m g sin θ = 6.8059e-3 N and stays under the Coulomb cap
    assert!(s.shear > 0.0 && s.shear <= fc * (1.0 + 1e-12), "F_s = {}", s.shear);
}

/// The same block with a critically damped shear spring (β_s = 1, as Chapter 6 uses):
/// no overshoot, so no slip, and it settles at |F_s| = m g sin θ = 6.8059e-3 N with the
/// steady spring displacement m g sin θ/k_s = 6.8059e-8 m.
#[test]
fn block_sticks_at_the_steady_spring_displacement_with_a_shear_dashpot() {
    let s = incline_with(0.7, true, 1.0, 0);
    eprintln!(
        "stick β_s 1: F_s = {:.6e}, travel {:.6e}, max {:.6e}, v {:.3e}",
        s.shear, s.travel, s.max_travel, s.speed
    );
    assert!((s.shear - 6.8059e-3).abs() < 6.8059e-3 * 1e-4, "F_s = {}", s.shear);
    assert!((s.travel - 6.8059e-8).abs() < 6.8059e-8 * 1e-3, "displacement {}", s.travel);
    assert!(s.max_travel < 6.8059e-8 * 1.002, "overshoot: {}", s.max_travel);
    assert!(s.speed.abs() < 1e-9, "v = {}", s.speed);
}

/// §1.4 dashpot modes on a sliding contact (μ = 0.3, β_s = 1, rotation fixed). Modes 0
/// and 1 keep the shear dashpot while sliding: c_s = 2 β_s √(m k_s) adds c_s v to the
/// Coulomb force, so the block reaches v_t = m g (sin θ − μ cos θ)/c_s = 1.3878e-4 m/s.
/// Modes 2 and 3 drop it while sliding: the block accelerates at g(sin θ − μ cos θ) =
/// 2.3563 m/s².
#[test]
fn shear_dashpot_modes_on_a_sliding_block() {
    let theta: f64 = 30f64.to_radians();
    let m = mass();
    let cs = 2.0 * (m * 1e5).sqrt();
    let vt = m * 9.81 * (theta.sin() - 0.3 * theta.cos()) / cs;
    assert!((vt - 1.3878e-4).abs() < 1e-8, "v_t = {vt}");
    for mode in 0..4u8 {
        let s = incline_with(0.3, true, 1.0, mode);
        eprintln!("dp_mode {mode}: a = {:.5}, v = {:.5e}", s.a, s.speed);
        if mode < 2 {
            assert!((s.speed - vt).abs() < vt * 1e-6, "dp_mode {mode}: v = {}, v_t {vt}", s.speed);
            assert!(s.a.abs() < 1e-6, "dp_mode {mode}: a = {}", s.a);
        } else {
            assert!((s.a - 2.3563).abs() < 2.3563 * 2e-3, "dp_mode {mode}: a = {}", s.a);
        }
    }
}

/// A critically damped shear spring (β_s = 1): a ball resting on a plane (rotation
/// fixed, no slip) kicked sideways at v₀ moves as x = v₀ t e^{−ωt}, ω = √(k_s/m): it
/// peaks at t = 1/ω with x = v₀/(e ω) and never crosses back. β_s = 0.3 rebounds with
/// the peak ratio exp(−πβ/√(1−β²)) = 0.3723 per half period.
#[test]
fn shear_dashpot_damps_a_tangential_oscillation() {
    let m = mass();
    let (ks, v0) = (1e5, 1e-3);
    let omega = (ks / m).sqrt();
    let run = |beta_s: f64| {
        let mut p = LinearParams::stiff(1e5, ks);
        p.fric = 1.0;
        p.dp_sratio = beta_s;
        let (t, b, wm) = table(0.0, linear(p), linear(p));
        // a velocity-dependent force is first order in Δt under the leapfrog: ≈ 0.1 % here
        let dt = 0.0005 / omega;
        let mut w = World::new(t, settings(DVec3::new(0.0, 0.0, -9.81), dt));
        let mut s = SphereInit::at(DVec3::new(0.0, 0.0, R - m * 9.81 / 1e5), R, b);
        s.velocity = DVec3::new(v0, 0.0, 0.0);
        w.add_sphere(s).unwrap();
        w.spheres.set_fixity(0, Fixity { translation: false, rotation: true });
        w.add_wall(Wall::new("floor", floor(), wm)).unwrap();
        let mut xs = Vec::new();
        for _ in 0..(10.0 / omega / dt) as usize {
            w.step().unwrap();
            xs.push((w.time, w.spheres.position[0].x));
        }
        xs
    };
    let xs = run(1.0);
    let (t_peak, x_peak) =
        xs.iter().cloned().fold((0.0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    let want = v0 / (std::f64::consts::E * omega);
    eprintln!("β_s 1: peak {x_peak:.6e} at {t_peak:.4e} (want {want:.6e} at {:.4e})", 1.0 / omega);
    assert!((x_peak - want).abs() < want * 5e-3, "peak {x_peak}, want {want}");
    assert!((t_peak * omega - 1.0).abs() < 0.02, "peak at ωt = {}", t_peak * omega);
    // no rebound: at most a trace below zero from the discrete lag (β_s = 0.3 gives −0.37)
    let low = xs.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    eprintln!("β_s 1: lowest {low:.3e}");
    assert!(low > -1e-3 * x_peak, "critical damping must not cross back: {low}");
    // underdamped: first maximum and first minimum
    let beta: f64 = 0.3;
    let xs = run(beta);
    let max = xs.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let min = xs.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let ratio = -min / max;
    let want = (-std::f64::consts::PI * beta / (1.0 - beta * beta).sqrt()).exp();
    eprintln!("β_s 0.3: peak ratio {ratio:.5} (want {want:.5})");
    assert!((ratio - want).abs() < 0.005, "ratio {ratio}, want {want}");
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

/// §1.8 test 5 inside a World: two touching balls carrying a shear force of about 1 N,
/// the whole pair turned rigidly at ω = 10 rad/s about z (⟂ n̂ and ⟂ F_s) for 0.1 s with
/// Δt = 1e-6. The stored shear vector turns with the pair (1 rad) and keeps |F_s| to 1e-9
/// (the first-order rotation would drift by (1 + (ωΔt)²)^{N/2} − 1 ≈ 5e-6). Each step the
/// balls get the chord velocity of an exact rotation by ωΔt and the spin sin(ωΔt)/Δt that
/// makes the contact point's relative motion vanish, so the law sees no increment.
#[test]
fn shear_force_turns_with_a_rigidly_rotating_pair() {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = 100.0;
    let (t, b, _) = table(0.0, linear(p), linear(p));
    let dt = 1e-6;
    let mut w = World::new(t, settings(DVec3::ZERO, dt));
    // overlap 1e-5 → F_n = 1 N
    w.add_sphere(SphereInit::at(DVec3::new(-R + 0.5e-5, 0.0, 0.0), R, b)).unwrap();
    w.add_sphere(SphereInit::at(DVec3::new(R - 0.5e-5, 0.0, 0.0), R, b)).unwrap();
    for k in 0..2 {
        w.spheres.set_fixity(k, Fixity { translation: true, rotation: true });
    }
    // shear the pair: ball 1 moves 1e-5 m along y → |F_s| ≈ k_s · 1e-5 = 1 N
    let (i, j) = (w.slot_of(0).unwrap(), w.slot_of(1).unwrap());
    w.spheres.velocity[j] = DVec3::new(0.0, 1e-2, 0.0);
    w.run_steps(1000).unwrap();
    w.spheres.velocity[j] = DVec3::ZERO;
    w.run_steps(2).unwrap();
    let shear_of = |w: &World, n: DVec3| {
        let f = w.spheres.force[w.slot_of(1).unwrap()];
        f - n * f.dot(n)
    };
    let normal = |w: &World| {
        let s = &w.spheres;
        (s.position[w.slot_of(1).unwrap()] - s.position[w.slot_of(0).unwrap()]).normalize()
    };
    let n0 = normal(&w);
    w.step().unwrap();
    let fs0 = shear_of(&w, n0);
    assert!((fs0.length() - 1.0).abs() < 2e-3, "loaded shear {}", fs0.length());
    let _ = (i, j);
    let omega = 10.0;
    let rot = DQuat::from_rotation_z(omega * dt);
    let spin = DVec3::new(0.0, 0.0, (omega * dt).sin() / dt);
    let steps = 100_000;
    let mut fs = fs0;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        let s = &mut w.spheres;
        let c = (s.position[0] + s.position[1]) * 0.5;
        for k in 0..2 {
            let r = s.position[k] - c;
            s.velocity[k] = (rot * r - r) / dt;
            s.spin[k] = spin;
        }
        let n = normal(&w);
        w.step().unwrap();
        fs = shear_of(&w, n);
        worst = worst.max((fs.length() - fs0.length()).abs());
    }
    eprintln!("|F_s| {:.12} → {:.12}, worst change {worst:.3e}", fs0.length(), fs.length());
    assert!(worst < 1e-9 * fs0.length(), "|F_s| changed by {worst}");
    // 1 rad about z, to within the one step at the switch of prescribed velocities
    let want = DQuat::from_rotation_z(omega * dt * steps as f64) * fs0;
    let angle = (fs.normalize().dot(want.normalize())).clamp(-1.0, 1.0).acos();
    assert!(angle < 2.0 * omega * dt, "shear direction off by {angle} rad");
}

/// §1.8 test 6 through the engine: ball kn = ks = 1e6, fric 0.3, wall kn = ks = 1e8,
/// fric 0.5, pair values kn = ks = 1e5, fric 0.9. Inheritance off: the pair values (rests
/// at δ = m g/1e5; μ = 0.9 sticks on the 30° slope). On: k_n = 9.90099e5 N/m (δ = m g/k_n
/// = 1.37477e-8 m) and μ = 0.3 (slides at 2.3563 m/s²).
#[test]
fn inherited_surface_properties_set_the_contact() {
    let run = |inherit: bool, theta: f64| {
        let mut p = LinearParams::stiff(1e5, 1e5);
        p.fric = 0.9;
        p.dp_nratio = 0.5;
        let (mut t, b, wm) = table(0.0, linear(p), linear(p));
        let props = |k: f64, f: f64| SurfaceProperties { kn: Some(k), ks: Some(k), fric: Some(f) };
        t.set_surface(b, props(1e6, 0.3)).unwrap();
        t.set_surface(wm, props(1e8, 0.5)).unwrap();
        t.set_inheritance(inherit);
        let m = mass();
        let dt = 0.02 * (m / 1e6).sqrt();
        let g = 9.81;
        let grav = DVec3::new(g * theta.sin(), 0.0, -g * theta.cos());
        let mut w = World::new(t, settings(grav, dt));
        w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, R), R, b)).unwrap();
        w.spheres.set_fixity(0, Fixity { translation: false, rotation: true });
        w.add_wall(Wall::new("floor", floor(), wm)).unwrap();
        w.run_steps((0.01 / dt) as u64).unwrap();
        let (v1, t1) = (w.spheres.velocity[0].x, w.time);
        w.run_steps((0.02 / dt) as u64).unwrap();
        let a = (w.spheres.velocity[0].x - v1) / (w.time - t1);
        (R - w.spheres.position[0].z, a)
    };
    let mg = mass() * 9.81;
    let (overlap, _) = run(false, 0.0);
    assert!((overlap - mg / 1e5).abs() < 1e-3 * mg / 1e5, "pair values: overlap {overlap}");
    let (overlap, _) = run(true, 0.0);
    let kn: f64 = 1e6 * 1e8 / (1e6 + 1e8);
    assert!((kn - 9.90099e5).abs() < 0.01);
    assert!((overlap - mg / kn).abs() < 1e-3 * mg / kn, "inherited: overlap {overlap}, want {}", mg / kn);
    let theta = 30f64.to_radians();
    let (_, a) = run(false, theta);
    assert!(a.abs() < 0.05, "μ = 0.9 sticks: a = {a}");
    let (_, a) = run(true, theta);
    assert!((a - 2.3563).abs() < 2.3563 * 2e-3, "inherited μ = 0.3 slides: a = {a}");
}
