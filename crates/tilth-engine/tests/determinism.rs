//! Thread-count determinism, history across neighbour rebuilds and reorders, mixed sizes.

mod common;
use common::*;
use tilth_engine::*;

/// A few thousand frictional spheres dropped into a box, bonded after a short settle,
/// with a plate pushed through: exercises pairs, walls, bonds, breakage and reordering.
fn busy_world() -> World {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = 0.5;
    p.dp_nratio = 0.2;
    let bond = BondParams {
        stiffness: BondStiffness::Fixed { pb_kn: 4.95e8, pb_ks: 4.95e8 },
        pb_rmul: 0.5,
        pb_mcf: 1.0,
        pb_ten: 3.82e4,
        pb_coh: 1.39e4,
        pb_fa: 0.0,
    };
    let (t, b, wm) = table(0.3, ContactModel { linear: p, bond: Some(bond) }, linear(p));
    let mut w =
        World::new(t, Settings { timestep: Timestep::Fixed(2e-5), reorder_every: 2, ..Settings::default() });
    let side = 0.12;
    for (name, shape) in box_planes(DVec3::ZERO, DVec3::new(side, side, 0.5), true) {
        w.add_wall(Wall::new(name, shape, wm)).unwrap();
    }
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 0..3000 {
        let (i, j, l) = (k % 10, (k / 10) % 10, k / 100);
        let r = R * (0.8 + 0.2 * rnd());
        let x = DVec3::new(
            (i as f64 + 0.5) * 0.012 + 0.001 * (rnd() - 0.5),
            (j as f64 + 0.5) * 0.012 + 0.001 * (rnd() - 0.5),
            (l as f64 + 0.5) * 0.012,
        );
        w.add_sphere(SphereInit::at(x, r, b)).unwrap();
    }
    w
}

/// Settles the busy world, bonds it and sets a plate moving through it.
fn bond_and_push(w: &mut World) {
    w.run_steps(1500).unwrap();
    w.install_bonds(f64::NEG_INFINITY, 1e-4, true).unwrap();
    let mut wall = plate(w);
    wall.velocity = DVec3::new(2.0, 0.0, 0.0);
    w.add_wall(wall).unwrap();
}

fn plate(w: &World) -> Wall {
    let shape = WallShape::Rect {
        center: DVec3::new(0.01, 0.06, 0.03),
        u: DVec3::Y,
        v: DVec3::Z,
        half_u: 0.03,
        half_v: 0.03,
    };
    Wall::new("plate", shape, w.materials.id("wall").unwrap())
}

fn run_busy(threads: usize) -> (u64, usize, u64) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut w = busy_world();
        bond_and_push(&mut w);
        w.run_steps(1000).unwrap();
        (w.state_hash(), w.bond_breaks.len(), w.rebuilds())
    })
}

#[test]
fn state_hash_is_equal_for_one_two_and_four_threads() {
    let one = run_busy(1);
    let two = run_busy(2);
    let four = run_busy(4);
    assert!(one.1 > 0, "the plate must break bonds for the test to cover breakage");
    assert!(one.2 > 10, "several rebuilds and reorders expected, got {}", one.2);
    assert_eq!(one, two);
    assert_eq!(one, four);
}

/// A ball sticking on a held ball under tilted gravity keeps a loaded shear spring. A
/// far-away falling ball forces rebuilds (tiny skin) and reorders every rebuild: the
/// result must equal, bit for bit, a run with a skin so large nothing is ever rebuilt.
fn sticking_pair(skin: f64, reorder_every: u32) -> World {
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = 0.7;
    p.dp_nratio = 0.3;
    p.dp_sratio = 0.3;
    let (t, b, _) = table(0.0, linear(p), linear(p));
    let g = DVec3::new(9.81 * 0.3f64.sin(), 0.0, -9.81 * 0.3f64.cos());
    let mut w = World::new(
        t,
        Settings {
            gravity: g,
            timestep: Timestep::Fixed(2e-6),
            skin: Some(skin),
            reorder_every,
            max_speed: None,
        },
    );
    w.add_sphere(SphereInit::at(DVec3::ZERO, R, b)).unwrap();
    w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, 2.0 * R - 1e-7), R, b)).unwrap();
    let mut far = SphereInit::at(DVec3::new(1.0, 0.0, 0.0), R, b);
    far.velocity = DVec3::new(0.0, 3.0, 0.0);
    w.add_sphere(far).unwrap();
    w.spheres.set_fixity(0, Fixity { translation: true, rotation: true });
    w.spheres.set_fixity(1, Fixity { translation: false, rotation: true });
    w
}

#[test]
fn contact_history_survives_rebuilds_and_reorders() {
    let mut often = sticking_pair(1e-6, 1);
    let mut never = sticking_pair(10.0, 0);
    often.run_steps(20_000).unwrap();
    never.run_steps(20_000).unwrap();
    assert!(often.rebuilds() > 1000, "rebuilds {}", often.rebuilds());
    assert_eq!(never.rebuilds(), 1);
    // the shear spring is loaded: the upper ball sticks at a tilt of 0.3 rad
    let upper = often.slot_of(1).unwrap();
    assert!(often.spheres.velocity[upper].length() < 1e-3);
    let fs = often.spheres.force[upper];
    assert!(fs.length() < 1e-6, "in equilibrium: {fs:?}");
    assert_eq!(often.state_hash(), never.state_hash());
}

/// 2 mm spheres among 10 mm ones (10 small per large): the listed pairs per sphere stay
/// bounded, as they would for one size (no quadratic blow-up of the candidate lists).
#[test]
fn mixed_sizes_list_only_near_pairs() {
    let p = LinearParams::stiff(1e5, 1e5);
    let (t, b, _) = table(0.0, linear(p), linear(p));
    let mut w = World::new(t, settings(DVec3::ZERO, 1e-6));
    let mut seed: u64 = 7;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    // large spheres on a 10.5 mm lattice, small ones in the voids
    for k in 0..1000 {
        let (i, j, l) = (k % 10, (k / 10) % 10, k / 100);
        let c = DVec3::new(i as f64, j as f64, l as f64) * 0.0105;
        w.add_sphere(SphereInit::at(c, 5e-3, b)).unwrap();
        for _ in 0..10 {
            let off = DVec3::new(rnd(), rnd(), rnd()) * 0.0105;
            w.add_sphere(SphereInit::at(c + off, 1e-3, b)).unwrap();
        }
    }
    w.prepare().unwrap();
    let per_sphere = w.neighbour_pairs() as f64 / w.spheres.len() as f64;
    assert!(per_sphere < 15.0, "pairs per sphere {per_sphere}");
    assert!(per_sphere > 0.5, "pairs per sphere {per_sphere}");
}

/// A world restored from a saved state continues bit-identically (same state hash as an
/// uninterrupted run), including bonds, breakage, walls and the rebuild schedule.
#[test]
fn restored_state_continues_bit_identically() {
    let mut a = busy_world();
    bond_and_push(&mut a);
    a.run_steps(300).unwrap();
    let saved = a.save_state();
    a.run_steps(700).unwrap();

    // a fresh world with the same definition (materials, walls), then the saved state
    let mut b = busy_world();
    b.add_wall(plate(&b)).unwrap();
    b.restore_state(&saved).unwrap();
    b.run_steps(700).unwrap();
    assert!(a.bond_breaks.len() > 0);
    assert_eq!(a.bond_breaks.len(), b.bond_breaks.len());
    assert_eq!(a.state_hash(), b.state_hash());

    // damaged or foreign states are refused, and the world is left as it was
    let mut c = busy_world();
    c.add_wall(plate(&c)).unwrap();
    let before = c.state_hash();
    assert!(c.restore_state(&saved[..saved.len() / 2]).is_err());
    let mut wrong = saved.clone();
    wrong[0] ^= 0xff;
    let e = c.restore_state(&wrong).unwrap_err().to_string();
    assert!(e.contains("version"), "{e}");
    assert_eq!(c.state_hash(), before);
    let mut other = busy_world(); // no plate wall: does not fit
    let e = other.restore_state(&saved).unwrap_err().to_string();
    assert!(e.contains("wall counts"), "{e}");
}

/// The loads kept on a few steps only (as a run keeps them for its outputs: pair forces,
/// each sphere's unbalanced force and moment) are the ones a run keeping them on every
/// step shows at those steps, bit for bit, also for pairs that opened in between; the
/// motion does not depend on them at all.
#[test]
fn loads_kept_on_some_steps_equal_those_kept_on_every_step() {
    let (mut every, mut some) = (busy_world(), busy_world());
    let forces = |w: &World| {
        let mut v = Vec::new();
        w.for_each_pair_force(|a, b, f| {
            v.push((w.spheres.id[a], w.spheres.id[b], f.to_array().map(f64::to_bits)))
        });
        v.sort_unstable();
        v
    };
    let mut before: Vec<(u32, u32, [u64; 3])> = Vec::new();
    let (mut opened, mut kept) = (0, 0);
    for step in 1..=3000u64 {
        every.step().unwrap();
        let keep = step % 7 == 0;
        some.step_keeping_loads_if(|_, _| keep).unwrap();
        assert_eq!(some.loads_kept(), keep);
        if !keep {
            continue;
        }
        kept += 1;
        let now = forces(&some);
        assert_eq!(now, forces(&every), "step {step}: pair forces");
        let bits = |m: Vec<f64>| m.into_iter().map(f64::to_bits).collect::<Vec<_>>();
        assert_eq!(
            bits(some.contact_force_magnitudes()),
            bits(every.contact_force_magnitudes()),
            "step {step}"
        );
        let unbalanced = |w: &World| {
            w.spheres.force.iter().chain(&w.spheres.torque).flat_map(|v| v.to_array()).collect::<Vec<_>>()
        };
        assert_eq!(bits(unbalanced(&some)), bits(unbalanced(&every)), "step {step}: unbalanced loads");
        // pairs that carried a force at the last kept step and none now: they opened
        // while the forces were not kept, and must not show the old force
        opened +=
            before.iter().filter(|p| now.binary_search_by(|q| (q.0, q.1).cmp(&(p.0, p.1))).is_err()).count();
        before = now;
    }
    assert_eq!(kept, 428);
    assert!(opened > 100, "the drop must open contacts between kept steps, {opened} opened");
    assert_eq!(some.state_hash(), every.state_hash());
}
