//! The checkpoint encoding on a settled, bonded granular bed: a save, restore and save
//! again gives the same bytes (bit-exact restore), and its size and speed against the
//! version-4 layout (hand-written little-endian bytes, no compression) are printed
//! (`cargo test --release -p tilth-engine --test state_encoding -- --nocapture`).

mod common;
use common::*;
use std::time::Instant;
use tilth_engine::*;

/// Bytes the version-4 layout took for this world (its fixed sizes per entry), not counting
/// the sphere–wall entries (212 bytes each), whose count is private: a lower bound.
fn v4_size_at_least(w: &World) -> usize {
    let (s, p, b) = (&w.spheres, w.neighbour_pairs(), &w.bonds);
    let walls: usize = w
        .walls
        .iter()
        .map(|w| 1 + 120 + if matches!(w.shape, WallShape::Rect { .. }) { 88 } else { 48 })
        .sum();
    let fixed = 85 + 16 * w.materials.len() + 8 * 9 + 4 + 4 + 4 + 8 * 6 + 8;
    fixed + 225 * s.len() + walls + 49 * p + 4 * (s.len() + 1) + 77 * b.len() + 41 * w.bond_breaks.len()
}

/// 3000 bondable spheres in a box.
fn bed() -> World {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = 0.5;
    let bond = BondParams {
        stiffness: BondStiffness::Fixed { pb_kn: 4.95e8, pb_ks: 4.95e8 },
        pb_rmul: 0.5,
        pb_mcf: 1.0,
        pb_ten: 3.82e4,
        pb_coh: 1.39e4,
        pb_fa: 0.0,
    };
    let (t, b, wm) = table(0.3, ContactModel { linear: p, bond: Some(bond) }, linear(p));
    let g = DVec3::new(0.0, 0.0, -9.81);
    let mut w = World::new(t, settings(g, 2e-5));
    for (name, shape) in box_planes(DVec3::ZERO, DVec3::new(0.1, 0.1, 0.5), true) {
        w.add_wall(Wall::new(name, shape, wm)).unwrap();
    }
    let mut seed: u64 = 7;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 0..3000 {
        let (i, j, l) = (k % 10, (k / 10) % 10, k / 100);
        let x = DVec3::new((i as f64 + 0.5) * 0.01, (j as f64 + 0.5) * 0.01, (l as f64 + 0.5) * 0.01);
        let mut s = SphereInit::at(x, R * (0.8 + 0.19 * rnd()), b);
        s.velocity = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.2;
        w.add_sphere(s).unwrap();
    }
    w
}

#[test]
fn state_round_trips_bit_exactly_and_is_smaller_than_v4() {
    let mut w = bed();
    w.run_steps(3000).unwrap();
    w.install_bonds(f64::NEG_INFINITY, 1e-4, true).unwrap();
    w.run_steps(200).unwrap();

    let t0 = Instant::now();
    let saved = w.save_state();
    let encode = t0.elapsed();
    let mut again = bed();
    let t0 = Instant::now();
    again.restore_state(&saved).unwrap();
    let decode = t0.elapsed();
    assert_eq!(again.save_state(), saved, "restore → save must give the same bytes");
    assert_eq!(again.state_hash(), w.state_hash());
    let old = v4_size_at_least(&w);
    println!(
        "{} spheres, {} pairs, {} bonds: v4 ≥ {old} B, v{} {} B ({:.2}×), encode {encode:?}, decode {decode:?}",
        w.spheres.len(),
        w.neighbour_pairs(),
        w.bonds.len(),
        checkpoint::STATE_VERSION,
        saved.len(),
        old as f64 / saved.len() as f64
    );
    assert!(saved.len() < old);
    // for comparing compressors by hand: the bytes, whose body (after 20 bytes) is a zstd frame
    if let Some(out) = std::env::var_os("TILTH_STATE_OUT") {
        std::fs::write(out, &saved).unwrap();
    }
}
