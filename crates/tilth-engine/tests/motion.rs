//! PHYSICS.md §4.5 and §2.4: local damping, timestep estimate, leapfrog stability,
//! energy conservation, settling to equilibrium, deformability conversions.

mod common;
use common::*;
use tilth_engine::*;

fn free_ball(damp: f64, v0: DVec3, dt: f64) -> World {
    let p = LinearParams::stiff(1e5, 1e5);
    let (t, b, _) = table(damp, linear(p), linear(p));
    let mut w = World::new(t, settings(DVec3::new(0.0, 0.0, -9.81), dt));
    let mut s = SphereInit::at(DVec3::new(0.0, 0.0, 1.0), R, b);
    s.velocity = v0;
    w.add_sphere(s).unwrap();
    w
}

/// §4.5 test 1: α = 0.7 falls at (1 − α) g = 2.943 m/s² (−2.9437 from rest at Δt = 1e-5).
#[test]
fn free_fall_with_local_damping() {
    let mut w = free_ball(0.7, DVec3::ZERO, 1e-5);
    w.run_steps(10_000).unwrap();
    let a = w.spheres.velocity[0].z / w.time;
    assert!((a + 2.9437).abs() < 5e-4, "a = {a}");
    // thrown upward: decelerates at (1 + α) g
    let mut w = free_ball(0.7, DVec3::new(0.0, 0.0, 5.0), 1e-5);
    w.run_steps(1_000).unwrap();
    let a = (w.spheres.velocity[0].z - 5.0) / w.time;
    assert!((a + 1.7 * 9.81).abs() < 1e-9, "a = {a}");
}

fn resting_ball(kn: f64, ks: f64, beta: f64, dt: f64) -> World {
    let mut p = LinearParams::stiff(kn, ks);
    p.dp_nratio = beta;
    let (t, b, wm) = table(0.0, linear(p), linear(p));
    let mut w = World::new(t, settings(DVec3::new(0.0, 0.0, -9.81), dt));
    let overlap = mass() * 9.81 / kn;
    w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, R - overlap), R, b)).unwrap();
    w.add_wall(Wall::new("floor", floor(), wm)).unwrap();
    w
}

/// §4.5 test 3: one contact k_n = 1e5 → √(m/k) = 1.17794e-4 s; with β_n = 0.5 ×0.618.
#[test]
fn timestep_estimate_of_a_single_contact() {
    let mut w = resting_ball(1e5, 0.0, 0.0, 1e-6);
    w.step().unwrap();
    let dt = integrate::critical_timestep(&w).dt;
    assert!((dt - 1.17794e-4).abs() < 1e-9, "dt = {dt}");
    let mut w = resting_ball(1e5, 0.0, 0.5, 1e-6);
    w.step().unwrap();
    let ratio = integrate::critical_timestep(&w).dt / dt;
    assert!((ratio - 0.618034).abs() < 1e-5, "ratio {ratio}");
    // the auto mode applies the safety factor: 0.8 √(m/k) = 9.4235e-5 s
    let mut w = resting_ball(1e5, 0.0, 0.0, 1.0);
    w.settings.timestep = Timestep::Auto { safety: 0.8 };
    w.prepare().unwrap();
    w.step().unwrap();
    w.prepare().unwrap();
    assert!((w.dt - 9.4235e-5).abs() < 1e-9, "auto dt = {}", w.dt);
}

/// A ball held to a fixed ball by an unbreakable bond: a pure 1-DOF mass–spring.
fn bond_oscillator(dt_factor: f64) -> (World, f64) {
    let bond = BondParams {
        stiffness: BondStiffness::Fixed { pb_kn: 1e9, pb_ks: 1e9 },
        pb_rmul: 1.0,
        pb_mcf: 1.0,
        pb_ten: 1e30,
        pb_coh: 1e30,
        pb_fa: 0.0,
    };
    let model = ContactModel { linear: LinearParams::stiff(0.0, 0.0), bond: Some(bond) };
    let (t, b, _) = table(0.0, model, model);
    let k = 1e9 * std::f64::consts::PI * R * R;
    let period_dt = (mass() / k).sqrt();
    let mut w = World::new(t, settings(DVec3::ZERO, dt_factor * period_dt));
    w.add_sphere(SphereInit::at(DVec3::new(-R, 0.0, 0.0), R, b)).unwrap();
    w.add_sphere(SphereInit::at(DVec3::new(R, 0.0, 0.0), R, b)).unwrap();
    w.spheres.set_fixity(0, Fixity { translation: true, rotation: true });
    w.spheres.set_fixity(1, Fixity { translation: false, rotation: true });
    w.install_bonds(f64::NEG_INFINITY, 0.0, false).unwrap();
    w.spheres.velocity[1] = DVec3::new(1e-3, 0.0, 0.0);
    (w, period_dt)
}

/// §4.5 test 4: Δt = 1.9 √(m/k) stays bounded, 2.1 √(m/k) diverges (the guard stops it).
#[test]
fn leapfrog_stability_boundary() {
    let (mut w, _) = bond_oscillator(1.9);
    let mut peak: f64 = 0.0;
    for _ in 0..20_000 {
        w.step().unwrap();
        peak = peak.max(w.spheres.velocity[1].x.abs());
    }
    assert!(peak < 1e-2, "bounded oscillation, peak speed {peak}");
    let (mut w, _) = bond_oscillator(2.1);
    let mut blew_up = None;
    for _ in 0..20_000 {
        if let Err(e) = w.step() {
            blew_up = Some(e);
            break;
        }
    }
    let e = blew_up.expect("Δt = 2.1 √(m/k) must diverge");
    let msg = e.to_string();
    assert!(msg.contains("blew up") && msg.contains("too large for the contact stiffness"), "{msg}");
    assert!(msg.contains("sphere id 1"), "{msg}");
}

/// §4.5 test 2: undamped oscillation on a facet, Δt = 0.05 √(m/k): the energy error
/// oscillates with amplitude ≈ (ωΔt)²/4 and does not drift.
#[test]
fn leapfrog_conserves_energy_without_drift() {
    let kn = 1e5;
    let m = mass();
    let g = 9.81;
    let dt = 0.05 * (m / kn).sqrt();
    let mut w = resting_ball(kn, 0.0, 0.0, dt);
    let static_overlap = m * g / kn;
    w.spheres.position[0].z = R - 1.5 * static_overlap;
    let energy = |w: &World| {
        // full-step velocity v(n) = v(n−½) + ½Δt a(n): use the last force
        let s = &w.spheres;
        let v = s.velocity[0].z - 0.5 * dt * s.force[0].z / m;
        let z = s.position[0].z - s.velocity[0].z * dt; // x(n)
        let ov = (R - z).max(0.0);
        0.5 * m * v * v + 0.5 * kn * ov * ov + m * g * z
    };
    let steps_per_period = (2.0 * std::f64::consts::PI / 0.05).round() as u64;
    w.step().unwrap();
    let e0 = energy(&w);
    let spread = |w: &mut World, periods: u64| {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for _ in 0..periods * steps_per_period {
            w.step().unwrap();
            let e = energy(w);
            lo = lo.min(e);
            hi = hi.max(e);
        }
        (lo, hi)
    };
    let first = spread(&mut w, 10);
    w.run_steps(9_980 * steps_per_period).unwrap();
    let last = spread(&mut w, 10);
    let amp = 0.5 * 0.5 * kn * (0.5 * static_overlap).powi(2);
    let rel = |x: (f64, f64)| (x.1 - x.0) / 2.0 / amp;
    assert!(rel(first) < 2.0 * 6.25e-4, "first {}", rel(first));
    assert!((rel(first) - rel(last)).abs() < 1e-4, "drift: {} vs {}", rel(first), rel(last));
    let mid = (last.0 + last.1) / 2.0;
    assert!(((mid - e0) / amp).abs() < 2e-3, "energy moved by {}", (mid - e0) / amp);
}

/// §4.5 test 6: a 10×10×10 column of the test spheres settled with α = 0.7 reaches
/// ratio-average < 1e-5.
#[test]
fn settled_column_reaches_equilibrium() {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = 0.5;
    let (t, b, wm) = table(0.7, linear(p), linear(p));
    let mut w = World::new(t, Settings { timestep: Timestep::Auto { safety: 0.8 }, ..Settings::default() });
    let side = 10.0 * 2.0 * R;
    for (name, shape) in box_planes(DVec3::ZERO, DVec3::new(side, side, 4.0 * side), true) {
        w.add_wall(Wall::new(name, shape, wm)).unwrap();
    }
    for k in 0..1000 {
        let (i, j, l) = (k % 10, (k / 10) % 10, k / 100);
        let x =
            DVec3::new((i as f64 + 0.5) * 2.0 * R, (j as f64 + 0.5) * 2.0 * R, (l as f64 + 0.5) * 2.02 * R);
        w.add_sphere(SphereInit::at(x, R, b)).unwrap();
    }
    w.track_equilibrium = true;
    let mut reached = None;
    for chunk in 0..400 {
        w.run_steps(100).unwrap();
        let r = w.equilibrium_ratios();
        if chunk % 20 == 0 {
            eprintln!("step {} dt {:.3e} ratio {:?} ke {:.3e}", w.steps, w.dt, r, w.kinetic_energy());
        }
        if r.average < 1e-5 {
            reached = Some((chunk, r));
            break;
        }
    }
    let (chunk, r) = reached.expect("column never reached ratio-average < 1e-5");
    assert!(r.average < 1e-5);
    // the ratios from their definitions (§4.4), recomputed here from each sphere's
    // unbalanced force and Σ|F_c| + |m g|
    let applied: Vec<f64> =
        w.contact_force_magnitudes().iter().zip(&w.spheres.mass).map(|(c, m)| c + m * 9.81).collect();
    let unbalanced: Vec<f64> = w.spheres.force.iter().map(|f| f.length()).collect();
    let n = unbalanced.len() as f64;
    let mean_a = applied.iter().sum::<f64>() / n;
    let average = unbalanced.iter().sum::<f64>() / n / mean_a;
    let maximum = unbalanced.iter().cloned().fold(0.0, f64::max) / mean_a;
    let local = unbalanced.iter().zip(&applied).map(|(u, a)| u / a).fold(0.0, f64::max);
    for (got, want) in [(r.average, average), (r.maximum, maximum), (r.local, local)] {
        assert!((got - want).abs() <= 1e-9 * want, "ratios {r:?} vs ({average}, {maximum}, {local})");
    }
    // an A-weighted mean of F_u/A never exceeds its largest term, and |ΣF| ≤ Σ|F|
    assert!(r.average <= r.maximum && r.average <= r.local && r.local <= 1.0, "{r:?}");
    assert!(chunk > 0, "must not be in equilibrium from the start");
    // the column rests on the floor: the floor carries the whole weight
    let weight = 1000.0 * mass() * 9.81;
    let floor = &w.walls[w.wall_index("zmin").unwrap()];
    assert!((floor.force.z + weight).abs() < 0.02 * weight, "floor {} vs weight {weight}", floor.force.z);
}

/// §2.4: deformability conversions.
#[test]
fn deformability_conversions() {
    let lp = LinearParams {
        stiffness: LinearStiffness::Deformability { emod: 1e8, kratio: 1.5 },
        ..LinearParams::stiff(0.0, 0.0)
    };
    let (kn, ks) = lp.stiffness_for(5e-3, 5e-3);
    assert!((kn - 7.85398e5).abs() < 1.0 && (ks - 5.23599e5).abs() < 1.0, "{kn} {ks}");
    let (kn, _) = lp.stiffness_for(5e-3, 10e-3);
    assert!((kn - 5.23599e5).abs() < 1.0, "{kn}");
    let (kn, _) = lp.stiffness_for(5e-3, f64::INFINITY);
    assert!((kn - 1.570796e6).abs() < 1.0, "{kn}");
    // thesis Table 6.1 soil, 10 mm balls
    let soil =
        LinearParams { stiffness: LinearStiffness::Deformability { emod: 5.692e7, kratio: 1.0 }, ..lp };
    let (kn, ks) = soil.stiffness_for(5e-3, 5e-3);
    assert!((kn - 4.4705e5).abs() < 10.0 && kn == ks, "{kn}");
    let (kn, _) = soil.stiffness_for(1.25e-3, 1.25e-3);
    assert!((kn - 1.1176e5).abs() < 10.0, "{kn}");
    let bond = BondParams {
        stiffness: BondStiffness::Deformability { pb_emod: 2.5e7, pb_kratio: 1.0 },
        pb_rmul: 0.5,
        pb_mcf: 1.0,
        pb_ten: 0.0,
        pb_coh: 0.0,
        pb_fa: 0.0,
    };
    let (kbn, kbs) = bond.stiffness_for(5e-3, 5e-3);
    assert!((kbn - 2.5e9).abs() < 1.0 && kbn == kbs);
    let sec = bond.section(5e-3, 5e-3);
    assert!((sec.radius - 2.5e-3).abs() < 1e-15);
    assert!((kbn * sec.area - 4.909e4).abs() < 10.0, "{}", kbn * sec.area);
}
