//! A bond in a layered bed takes the layer of its contact point (studies.md §5.6), not the
//! model of the pair of sphere materials: two held 5 mm spheres straddle the boundary
//! z = 0 between layer materials "L1" (above, σ = c = 1e5 Pa) and "L2" (below, 3e5 Pa),
//! whose pair model L1–L2 has 2e5 Pa. Pulled apart, the bond breaks in tension at
//! σ·Ā with Ā = π(λ̄R)² = π(2.5 mm)² = 1.9635e-5 m² of the contact point's layer:
//! 5.890 N when that point lies below z = 0, 1.963 N when above.

mod common;
use common::*;
use tilth_engine::*;

fn bond(ten: f64) -> BondParams {
    BondParams {
        stiffness: BondStiffness::Deformability { pb_emod: 1e8, pb_kratio: 1.0 },
        pb_rmul: 0.5,
        pb_mcf: 1.0,
        pb_ten: ten,
        pb_coh: 1e9,
        pb_fa: 0.0,
    }
}

/// Sphere "L1" at z = `z1`, sphere "L2" 9.8 mm below it (0.2 mm overlap): the contact
/// point is 4.9 mm below the upper centre.
fn straddling(z1: f64) -> (World, [MaterialId; 2]) {
    let mut t = MaterialTable::new();
    let mat = |n: &str| Material { name: n.into(), density: RHO, local_damping: 0.0 };
    let l1 = t.add_material(mat("L1")).unwrap();
    let l2 = t.add_material(mat("L2")).unwrap();
    let lin = LinearParams::stiff(1e5, 0.0);
    for (a, b, ten) in [(l1, l1, 1e5), (l2, l2, 3e5), (l1, l2, 2e5)] {
        t.set_model(a, b, ContactModel { linear: lin, bond: Some(bond(ten)) });
    }
    let mut w = World::new(t, settings(DVec3::ZERO, 1e-6));
    w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, z1), R, l1)).unwrap();
    w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, z1 - 0.0098), R, l2)).unwrap();
    for s in 0..2 {
        w.spheres.set_fixity(s, Fixity { translation: true, rotation: true });
    }
    (w, [l1, l2])
}

fn break_force(mut w: World) -> f64 {
    let upper = (0..2).find(|&k| w.spheres.id[k] == 0).unwrap();
    w.spheres.velocity[upper] = DVec3::new(0.0, 0.0, 1e-3);
    let mut peak: f64 = 0.0;
    for _ in 0..200_000 {
        w.step().unwrap();
        if w.bonds.status[0] != BondStatus::Bonded {
            return peak;
        }
        peak = peak.max(-w.bonds.load[0].normal);
    }
    panic!("the bond never broke");
}

#[test]
fn a_straddling_bond_takes_the_layer_of_its_contact_point() {
    let pick = |l: [MaterialId; 2]| move |p: DVec3| Some(if p.z > 0.0 { l[0] } else { l[1] });
    // upper centre 4 mm above the boundary: contact point at z = −0.9 mm, layer L2
    let (mut w, l) = straddling(0.004);
    assert_eq!(w.install_bonds_at(f64::NEG_INFINITY, 0.0, true, pick(l)).unwrap(), 1);
    assert_eq!(w.bonds.model[0], w.materials.model_index(l[1], l[1]).unwrap());
    let f = break_force(w);
    assert!((f - 5.890486).abs() < 5.89 * 2e-3, "L2 bond broke at {f} N");
    // upper centre 6 mm above: contact point at z = +1.1 mm, layer L1
    let (mut w, l) = straddling(0.006);
    w.install_bonds_at(f64::NEG_INFINITY, 0.0, true, pick(l)).unwrap();
    assert_eq!(w.bonds.model[0], w.materials.model_index(l[0], l[0]).unwrap());
    let f = break_force(w);
    assert!((f - 1.963495).abs() < 1.963 * 2e-3, "L1 bond broke at {f} N");
    // without a pick the pair's own model (L1–L2, 2e5 Pa): 3.927 N
    let (mut w, l) = straddling(0.004);
    w.install_bonds(f64::NEG_INFINITY, 0.0, true).unwrap();
    assert_eq!(w.bonds.model[0], w.materials.model_index(l[0], l[1]).unwrap());
    let f = break_force(w);
    assert!((f - 3.926991).abs() < 3.927 * 2e-3, "pair bond broke at {f} N");
}
