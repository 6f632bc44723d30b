//! A short beam of bonded stalk spheres (studies.md §3.5, §3.6) under tension breaks at
//! the load the bond strength predicts, and `install_bonds_among` bonds only the chosen
//! ids (a stalk laid beside other spheres).
//!
//! Derivation: five 2 mm spheres (r = 1 mm) touching in a line along x, bonded with the
//! Table 4.3 run-11 set (k̄_n = k̄_s = 2e9 Pa/m, σ_c = c = 8e6 Pa, λ = 0.5), so R̄ = 0.5 mm,
//! Ā = πR̄² = 7.85398e-7 m². The end spheres are held and pulled apart slowly; the inner
//! spheres are free, so in quasi-static equilibrium the four bonds in series carry the
//! same tension F and no moment (the line stays straight). A bond breaks when
//! σ̄ = F/Ā ≥ σ_c, i.e. at F = σ_c·Ā = 6.28319 N, whichever bond goes first. Each bond then has opened by
//! σ_c/k̄_n = 4 mm, so the ends have moved 16 mm apart in all.

mod common;
use common::settings;
use tilth_engine::*;

const RS: f64 = 1e-3;

fn stalk_table() -> (MaterialTable, MaterialId) {
    let mut t = MaterialTable::new();
    let s = t.add_material(Material { name: "stalk".into(), density: 450.0, local_damping: 0.7 }).unwrap();
    let mut lin = LinearParams::stiff(5e4, 5e4);
    lin.fric = 0.5;
    let bond = BondParams {
        stiffness: BondStiffness::Fixed { pb_kn: 2e9, pb_ks: 2e9 },
        pb_rmul: 0.5,
        pb_mcf: 1.0,
        pb_ten: 8e6,
        pb_coh: 8e6,
        pb_fa: 0.0,
    };
    t.set_model(s, s, ContactModel { linear: lin, bond: Some(bond) });
    (t, s)
}

#[test]
fn a_bonded_stalk_beam_breaks_in_tension_at_strength_times_bond_area() {
    let (t, s) = stalk_table();
    let mut w = World::new(t, settings(DVec3::ZERO, 2e-6));
    for k in 0..5 {
        w.add_sphere(SphereInit::at(DVec3::new(2.0 * RS * k as f64, 0.0, 0.0), RS, s)).unwrap();
    }
    // a sixth sphere touching the beam's side, outside the id range: it must stay unbonded
    w.add_sphere(SphereInit::at(DVec3::new(4.0 * RS, 2.0 * RS, 0.0), RS, s)).unwrap();
    assert_eq!(w.install_bonds_among(0..5, 1e-9, true).unwrap(), 4);
    for k in [0, 4] {
        w.spheres.set_fixity(k, Fixity { translation: true, rotation: true });
    }
    let slot = |w: &World, id: u32| w.slot_of(id).unwrap();
    let pull = 2e-2; // m/s on each end: slow against the beam's elastic wave, so quasi-static
    let (a, b) = (slot(&w, 0), slot(&w, 4));
    w.spheres.velocity[a] = DVec3::new(-pull, 0.0, 0.0);
    w.spheres.velocity[b] = DVec3::new(pull, 0.0, 0.0);
    let mut peak: f64 = 0.0;
    let mut opened = 0.0;
    for _ in 0..400_000 {
        w.step().unwrap();
        if w.bonds.intact() < 4 {
            break;
        }
        let a = slot(&w, 0);
        // tension in the bonds, all four (they carry the same force in series)
        peak = (0..4).map(|k| -w.bonds.load[k].normal).fold(peak, f64::max);
        opened = w.spheres.position[slot(&w, 4)].x - w.spheres.position[a].x - 8.0 * RS;
    }
    // the pull is symmetric, so the two outer bonds may go in the same step
    assert!(w.bonds.intact() < 4, "a bond broke");
    assert!(w.bond_breaks.iter().all(|b| b.mode == Failure::Tension));
    let predicted = 8e6 * std::f64::consts::PI * (0.5 * RS).powi(2);
    assert!((predicted - 6.28319).abs() < 1e-5);
    assert!((peak - predicted).abs() < 0.01 * predicted, "peak tension {peak} N, predicted {predicted} N");
    assert!((opened - 0.016).abs() < 0.016 * 0.01, "ends opened {opened} m, predicted 0.016 m");
}
