//! Hertz–Mindlin (no slip) against its closed forms: the force–overlap curve, the contact
//! duration of an undamped collision, the restitution set by the damping, the tangential
//! stiffness and the sliding limit (docs/physics.md).

mod common;
use common::*;
use tilth_engine::*;

const G: f64 = 1e7;
const NU: f64 = 0.25;

fn hm(restitution: f64, fric: f64) -> HertzMindlinParams {
    HertzMindlinParams { shear_modulus: G, poisson: NU, restitution, fric }
}

/// E* = E/(2(1−ν²)) with E = 2G(1+ν).
fn e_star() -> f64 {
    2.0 * G * (1.0 + NU) / (2.0 * (1.0 - NU * NU))
}

/// G* = G/(2(2−ν)) for equal materials.
fn g_star() -> f64 {
    G / (2.0 * (2.0 - NU))
}

/// Two balls and a wall material, every pair Hertz–Mindlin with `p`.
fn world(p: HertzMindlinParams, dt: f64) -> (World, MaterialId, MaterialId) {
    let mut t = MaterialTable::new();
    let b = t.add_material(Material { name: "ball".into(), density: RHO, local_damping: 0.0 }).unwrap();
    let w = t.add_material(Material { name: "wall".into(), density: 0.0, local_damping: 0.0 }).unwrap();
    t.set_model(b, b, p);
    t.set_model(b, w, p);
    (World::new(t, settings(DVec3::ZERO, dt)), b, w)
}

/// Force on a ball pressed by `overlap` onto the floor (one step, at rest).
fn wall_force(p: HertzMindlinParams, overlap: f64, velocity: DVec3) -> DVec3 {
    let (mut w, b, wm) = world(p, 1e-7);
    w.add_wall(Wall::new("floor", floor(), wm)).unwrap();
    let mut s = SphereInit::at(DVec3::new(0.0, 0.0, R - overlap), R, b);
    s.velocity = velocity;
    w.add_sphere(s).unwrap();
    w.step().unwrap();
    w.spheres.force[0]
}

#[test]
fn normal_force_follows_the_hertz_curve() {
    for overlap in [1e-7, 1e-6, 1e-5, 1e-4] {
        // ball–wall: R* = R
        let f = wall_force(hm(1.0, 0.5), overlap, DVec3::ZERO);
        let want = 4.0 / 3.0 * e_star() * R.sqrt() * overlap.powf(1.5);
        assert!((f.z - want).abs() < 1e-10 * want, "δ = {overlap}: {} vs {want}", f.z);
        // ball–ball: R* = R/2
        let (mut w, b, _) = world(hm(1.0, 0.5), 1e-7);
        w.add_sphere(SphereInit::at(DVec3::ZERO, R, b)).unwrap();
        w.add_sphere(SphereInit::at(DVec3::new(2.0 * R - overlap, 0.0, 0.0), R, b)).unwrap();
        w.step().unwrap();
        let want = 4.0 / 3.0 * e_star() * (R / 2.0).sqrt() * overlap.powf(1.5);
        let got = w.spheres.force[w.slot_of(1).unwrap()].x;
        assert!((got - want).abs() < 1e-10 * want, "pair δ = {overlap}: {got} vs {want}");
    }
}

/// Head-on collision of two balls closing at `v`: (contact time, restitution).
fn collision(e: f64, v: f64) -> (f64, f64) {
    let m_star = mass() / 2.0;
    let r_star = R / 2.0;
    let tc = 2.868 * (m_star * m_star / (r_star * e_star() * e_star() * v)).powf(0.2);
    let (mut w, b, _) = world(hm(e, 0.0), tc / 2000.0);
    let gap = 1e-9;
    let mut a = SphereInit::at(DVec3::new(-R - gap, 0.0, 0.0), R, b);
    a.velocity = DVec3::new(0.5 * v, 0.0, 0.0);
    let mut c = SphereInit::at(DVec3::new(R + gap, 0.0, 0.0), R, b);
    c.velocity = DVec3::new(-0.5 * v, 0.0, 0.0);
    w.add_sphere(a).unwrap();
    w.add_sphere(c).unwrap();
    let (mut steps_in_contact, mut touched) = (0u64, false);
    for _ in 0..100_000 {
        w.step().unwrap();
        if w.active_contacts().0 > 0 {
            touched = true;
            steps_in_contact += 1;
        } else if touched {
            break;
        }
    }
    assert!(touched);
    let s = &w.spheres;
    let (i, j) = (w.slot_of(0).unwrap(), w.slot_of(1).unwrap());
    (steps_in_contact as f64 * w.dt, (s.velocity[j].x - s.velocity[i].x) / v)
}

/// t_c = 2.868 (m*²/(R* E*² v))^{1/5}; with Δt = t_c/2000 the count is good to 0.1 %.
#[test]
fn undamped_contact_lasts_the_hertz_time_and_returns_all_energy() {
    for v in [0.1, 1.0] {
        let m_star = mass() / 2.0;
        let tc = 2.868 * (m_star * m_star / (R / 2.0 * e_star() * e_star() * v)).powf(0.2);
        let (t, e) = collision(1.0, v);
        eprintln!("v = {v}: contact {t:.6e} s, theory {tc:.6e} s, e = {e:.6}");
        assert!((t - tc).abs() < 2e-3 * tc, "v = {v}: {t} vs {tc}");
        assert!((e - 1.0).abs() < 1e-3, "v = {v}: e = {e}");
    }
}

/// The damping β = ln e/√(ln²e + π²) with the factor 2√(5/6) gives back the target
/// restitution at any impact speed (measured: within 0.1 % for e = 0.9, 0.5, 0.2 at
/// 0.1 and 1 m/s with Δt = t_c/2000); the test allows 1 %.
#[test]
fn restitution_matches_the_target() {
    for target in [0.9, 0.5, 0.2] {
        for v in [0.1, 1.0] {
            let (_, e) = collision(target, v);
            eprintln!("target {target}, v = {v}: e = {e:.4}");
            assert!((e - target).abs() < RESTITUTION_TOL * target, "target {target}, v = {v}: e = {e}");
        }
    }
}

/// Relative tolerance of the restitution test.
const RESTITUTION_TOL: f64 = 0.01;

/// S_t = 8G*√(R*δ): the first shear increment Δs gives F_t = S_t Δs.
#[test]
fn tangential_stiffness_is_mindlins() {
    let overlap = 1e-5;
    let (v, dt) = (1e-3, 1e-7);
    let f = wall_force(hm(1.0, 10.0), overlap, DVec3::new(v, 0.0, 0.0));
    let st = 8.0 * g_star() * (R * overlap).sqrt();
    let want = -st * v * dt;
    assert!((f.x - want).abs() < 1e-9 * want.abs(), "{} vs {want}", f.x);
}

/// A fast slide caps the shear force at μ F_n.
#[test]
fn sliding_is_capped_by_coulomb() {
    let overlap = 1e-5;
    let f = wall_force(hm(1.0, 0.3), overlap, DVec3::new(100.0, 0.0, 0.0));
    let fn_ = 4.0 / 3.0 * e_star() * R.sqrt() * overlap.powf(1.5);
    assert!((f.z - fn_).abs() < 1e-12 * fn_);
    assert!((f.x + 0.3 * fn_).abs() < 1e-12 * fn_, "{} vs {}", f.x, -0.3 * fn_);
}

/// The automatic step stays below 0.2 Rayleigh times for a free cloud and a contact.
#[test]
fn automatic_timestep_respects_the_rayleigh_time() {
    let (mut w, b, _) = world(hm(0.5, 0.5), 1.0);
    w.settings.timestep = Timestep::Auto { safety: 0.8 };
    w.add_sphere(SphereInit::at(DVec3::ZERO, R, b)).unwrap();
    w.add_sphere(SphereInit::at(DVec3::new(3.0 * R, 0.0, 0.0), R, b)).unwrap();
    w.prepare().unwrap();
    let tr = std::f64::consts::PI * R * (RHO / G).sqrt() / (0.1631 * NU + 0.8766);
    assert!(w.dt > 0.0 && w.dt <= 0.2 * tr * (1.0 + 1e-12), "dt {} vs T_R {tr}", w.dt);
}
