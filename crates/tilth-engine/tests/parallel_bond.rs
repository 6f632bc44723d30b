//! PHYSICS.md §3.9: two equal 5 mm balls bonded with λ̄ = 1, pb_emod = 1e8 (k̄_n = 1e10 Pa/m),
//! both held (velocities prescribed), quasi-static loading at 1e-3 m/s or rad/s rates.

mod common;
use common::*;
use tilth_engine::*;

const DT: f64 = 1e-6;

fn bond_params(kratio: f64, ten: f64, coh: f64, mcf: f64) -> BondParams {
    BondParams {
        stiffness: BondStiffness::Deformability { pb_emod: 1e8, pb_kratio: kratio },
        pb_rmul: 1.0,
        pb_mcf: mcf,
        pb_ten: ten,
        pb_coh: coh,
        pb_fa: 0.0,
    }
}

/// Two touching held balls along x, bonded. Linear part: k_n = 1e5, absolute mode (it
/// carries no force while the balls are apart).
fn bonded_pair(bond: BondParams) -> World {
    let mut lin = LinearParams::stiff(1e5, 0.0);
    lin.fric = 0.5;
    let model = ContactModel { linear: lin, bond: Some(bond) };
    let (t, b, _) = table(0.0, model, linear(lin));
    let mut w = World::new(t, settings(DVec3::ZERO, DT));
    w.add_sphere(SphereInit::at(DVec3::new(-R, 0.0, 0.0), R, b)).unwrap();
    w.add_sphere(SphereInit::at(DVec3::new(R, 0.0, 0.0), R, b)).unwrap();
    for s in 0..2 {
        w.spheres.set_fixity(s, Fixity { translation: true, rotation: true });
    }
    assert_eq!(w.install_bonds(f64::NEG_INFINITY, 0.0, true).unwrap(), 1);
    w
}

/// Steps until the bond breaks; returns the largest load seen (by `measure`) and the time.
fn load_to_failure(w: &mut World, measure: impl Fn(&World) -> f64) -> (f64, f64) {
    let mut peak: f64 = 0.0;
    for _ in 0..100_000 {
        w.step().unwrap();
        if w.bonds.status[0] != BondStatus::Bonded {
            return (peak, w.time);
        }
        peak = peak.max(measure(w));
    }
    panic!("bond never broke");
}

#[test]
fn tension_breaks_at_strength_times_area() {
    let mut w = bonded_pair(bond_params(1.0, 1e5, 1e9, 1.0));
    w.spheres.velocity[1] = DVec3::new(1e-3, 0.0, 0.0);
    let (peak, t) = load_to_failure(&mut w, |w| -w.bonds.load[0].normal);
    assert!((peak - 7.85398).abs() < 7.85398 * 2e-4, "peak tension {peak}");
    let du = 1e-3 * t;
    assert!((du - 1e-5).abs() < 1e-5 * 2e-3, "separation at break {du}");
    assert_eq!(w.bonds.status[0], BondStatus::BrokenTension);
    assert_eq!(w.bond_breaks.len(), 1);
    assert_eq!(w.bond_breaks[0].mode, Failure::Tension);
    assert!(w.bond_breaks[0].position.length() < 1e-4);

    // §3.9 test 6: reverts to the linear model — compression works, tension does not
    w.spheres.velocity[1] = DVec3::new(-1e-3, 0.0, 0.0);
    let closing = (w.spheres.position[1].x - w.spheres.position[0].x - 2.0 * R + 1e-6) / 1e-3;
    w.run_steps((closing / DT).round() as u64).unwrap();
    w.spheres.velocity[1] = DVec3::ZERO;
    w.step().unwrap();
    let overlap = 2.0 * R - (w.spheres.position[1].x - w.spheres.position[0].x);
    assert!((overlap - 1e-6).abs() < 2e-9, "overlap {overlap}");
    let f = w.spheres.force[1].x;
    assert!((f - 1e5 * overlap).abs() < 1e-9, "compressive force {f}");
    w.spheres.velocity[1] = DVec3::new(1e-3, 0.0, 0.0);
    w.run_steps(2000).unwrap();
    assert_eq!(w.spheres.force[1].x, 0.0, "no tension once broken");
}

#[test]
fn bending_breaks_at_the_peripheral_stress() {
    for (mcf, m_break) in [(1.0, 9.81748e-3), (0.5, 2.0 * 9.81748e-3)] {
        let mut w = bonded_pair(bond_params(1.0, 1e5, 1e9, mcf));
        // equal and opposite spins about y: pure relative rotation, no shear at the contact
        let rate = 0.5;
        w.spheres.spin[0] = DVec3::new(0.0, -rate, 0.0);
        w.spheres.spin[1] = DVec3::new(0.0, rate, 0.0);
        let (peak, t) = load_to_failure(&mut w, |w| w.bonds.load[0].bend.length());
        assert!((peak - m_break).abs() < m_break * 1e-3, "β̄ = {mcf}: bending moment {peak}");
        let theta = 2.0 * rate * t;
        assert!((theta - 2e-3 / mcf).abs() < 2e-3 / mcf * 2e-3, "rotation {theta}");
        assert_eq!(w.bonds.status[0], BondStatus::BrokenTension);
    }
}

#[test]
fn shear_breaks_at_the_cohesion() {
    let mut w = bonded_pair(bond_params(1.0, 1e9, 1e5, 1.0));
    w.spheres.velocity[1] = DVec3::new(0.0, 0.0, 1e-3);
    let (peak, _) = load_to_failure(&mut w, |w| w.bonds.load[0].shear.length());
    assert!((peak - 7.85398).abs() < 7.85398 * 1e-3, "peak shear {peak}");
    assert_eq!(w.bonds.status[0], BondStatus::BrokenShear);
    assert_eq!(w.bond_breaks[0].mode, Failure::Shear);
}

#[test]
fn twist_breaks_at_the_cohesion() {
    let mut w = bonded_pair(bond_params(2.0, 1e9, 1e5, 1.0));
    let rate = 1.0;
    w.spheres.spin[1] = DVec3::new(rate, 0.0, 0.0);
    let (peak, t) = load_to_failure(&mut w, |w| w.bonds.load[0].twist.abs());
    assert!((peak - 1.96350e-2).abs() < 1.96350e-2 * 1e-3, "twist moment {peak}");
    assert!((rate * t - 4e-3).abs() < 4e-3 * 2e-3, "twist angle {}", rate * t);
    assert_eq!(w.bonds.status[0], BondStatus::BrokenShear);
}

/// §3.9 test 7: gaps −1e-6, +5e-4, +2e-3; `bond gap 1e-3` bonds the first two,
/// `bond gap 1e-4 1e-3` only the second.
#[test]
fn bonds_are_installed_by_gap_interval() {
    let make = || {
        let model = ContactModel {
            linear: LinearParams::stiff(1e5, 1e5),
            bond: Some(bond_params(1.0, 1e5, 1e5, 1.0)),
        };
        let (t, b, _) = table(0.0, model, model);
        let mut w = World::new(t, settings(DVec3::ZERO, DT));
        for (k, gap) in [-1e-6, 5e-4, 2e-3].iter().enumerate() {
            let y = k as f64 * 0.1;
            w.add_sphere(SphereInit::at(DVec3::new(0.0, y, 0.0), R, b)).unwrap();
            w.add_sphere(SphereInit::at(DVec3::new(2.0 * R + gap, y, 0.0), R, b)).unwrap();
        }
        w
    };
    let bonded_pairs = |w: &World| -> Vec<u32> {
        let mut v: Vec<u32> =
            (0..w.bonds.len()).map(|k| w.spheres.id[w.bonds.end1[k] as usize] / 2).collect();
        v.sort();
        v
    };
    let mut w = make();
    assert_eq!(w.install_bonds(f64::NEG_INFINITY, 1e-3, false).unwrap(), 2);
    assert_eq!(bonded_pairs(&w), vec![0, 1]);
    // already bonded pairs are skipped
    assert_eq!(w.install_bonds(f64::NEG_INFINITY, 1e-3, false).unwrap(), 0);
    let mut w = make();
    assert_eq!(w.install_bonds(1e-4, 1e-3, false).unwrap(), 1);
    assert_eq!(bonded_pairs(&w), vec![1]);
}

/// A bond stretched far beyond the Verlet skin keeps its pair listed and keeps pulling:
/// F̄_n = −K̄_n Δu exactly for a pure separation.
#[test]
fn stretched_bond_stays_listed_beyond_the_skin() {
    let mut w = bonded_pair(bond_params(1.0, 1e12, 1e12, 1.0));
    w.settings.skin = Some(1e-6);
    w.prepare().unwrap();
    w.spheres.velocity[1] = DVec3::new(1e-2, 0.0, 0.0);
    w.run_steps(10_000).unwrap(); // Δu = 1e-4 m = 100 skins
    assert!(w.rebuilds() > 100, "rebuilds {}", w.rebuilds());
    let du = w.spheres.position[1].x - w.spheres.position[0].x - 2.0 * R;
    let kbar = 1e10 * std::f64::consts::PI * R * R;
    let f = w.bonds.load[0].normal;
    // each step's increment uses v(n−½), which the leapfrog counts as having moved the body
    // into x(n): after N steps the bond has seen the same N increments as the position
    assert!((f + kbar * du).abs() < 1e-9 * kbar * du, "F̄n = {f}, expected {}", -kbar * du);
    assert!((w.spheres.force[1].x + kbar * du).abs() < 1e-9 * kbar * du);
}

/// A bond compressed to σ_n = −5e4 Pa (Δu = σ/k̄_n = 5e-6 m at 1e-3 m/s), then loaded
/// at 1e-3 m/s or rad/s. Returns the world, ready for the second load.
fn compressed_pair(bond: BondParams) -> World {
    let mut w = bonded_pair(bond);
    w.spheres.velocity[1] = DVec3::new(-1e-3, 0.0, 0.0);
    w.run_steps(5000).unwrap();
    w.spheres.velocity[1] = DVec3::ZERO;
    w.step().unwrap();
    let area = std::f64::consts::PI * R * R;
    let sigma = -w.bonds.load[0].normal / area;
    assert!((sigma + 5e4).abs() < 5e4 * 1e-9, "σ_n = {sigma}");
    assert_eq!(w.bonds.status[0], BondStatus::Bonded);
    w
}

/// §3.5 under compression with φ̄ = 30°: the shear strength rises to τ̄_c = c̄ − σ_n tan φ̄
/// = 1.288675e5 Pa (§3.9 test 5), so pure shear breaks at τ̄_c Ā = 10.1212 N (7.854 N
/// uncompressed), and twist at M̄_t = τ̄_c J̄/(β̄R̄) = 2.53024e-2 N·m for β̄ = 1, twice that
/// for β̄ = 0.5. Bending breaks in tension when −F̄_n/Ā + β̄|M̄_b|R̄/Ī reaches σ̄_c, i.e. at
/// M̄_b = (σ̄_c − σ_n)Ī/(β̄R̄) = 1.47262e-2 N·m (9.81748e-3 uncompressed).
#[test]
fn compressed_bond_fails_by_mohr_coulomb_and_peripheral_stress() {
    let fa = 30f64.to_radians();
    let with_fa = |kratio: f64, ten: f64, coh: f64, mcf: f64| BondParams {
        pb_fa: fa,
        ..bond_params(kratio, ten, coh, mcf)
    };
    let tau_c = 1e5 + 5e4 * fa.tan();
    assert!((tau_c - 1.288675e5).abs() < 0.1);

    let mut w = compressed_pair(with_fa(1.0, 1e9, 1e5, 1.0));
    w.spheres.velocity[1] = DVec3::new(0.0, 0.0, 1e-3);
    let (peak, _) = load_to_failure(&mut w, |w| w.bonds.load[0].shear.length());
    eprintln!("compressed shear: {peak:.5} N");
    assert!((peak - 10.1212).abs() < 10.1212 * 1e-3, "peak shear {peak}");
    assert_eq!(w.bonds.status[0], BondStatus::BrokenShear);

    for (mcf, m_break) in [(1.0, 2.53024e-2), (0.5, 2.0 * 2.53024e-2)] {
        let mut w = compressed_pair(with_fa(2.0, 1e9, 1e5, mcf));
        w.spheres.spin[1] = DVec3::new(1.0, 0.0, 0.0);
        let (peak, _) = load_to_failure(&mut w, |w| w.bonds.load[0].twist.abs());
        eprintln!("compressed twist, β̄ {mcf}: {peak:.5e} N·m");
        assert!((peak - m_break).abs() < m_break * 1e-3, "β̄ = {mcf}: twist {peak}");
        assert_eq!(w.bonds.status[0], BondStatus::BrokenShear);
    }

    let mut w = compressed_pair(with_fa(1.0, 1e5, 1e9, 1.0));
    w.spheres.spin[0] = DVec3::new(0.0, -0.5, 0.0);
    w.spheres.spin[1] = DVec3::new(0.0, 0.5, 0.0);
    let (peak, _) = load_to_failure(&mut w, |w| w.bonds.load[0].bend.length());
    eprintln!("compressed bending: {peak:.5e} N·m");
    assert!((peak - 1.47262e-2).abs() < 1.47262e-2 * 1e-3, "bending moment {peak}");
    assert_eq!(w.bonds.status[0], BondStatus::BrokenTension);
}
