//! Verlet neighbour lists: rebuilt when a body has used up half the skin; contact history
//! is carried over by identity, so a rebuild never changes the physics.

use super::pairs::{PairHistory, PairOut, WallHistory, NO_BOND};
use crate::body::mesh::closest_point_triangle;
use crate::body::WallShape;
use crate::par::{prefix_sum, DisjointSlice};
use crate::world::World;
use glam::DVec3;
use rayon::prelude::*;

/// True when some sphere or wall has moved far enough that a sphere pair or sphere–wall
/// contact not in the lists could touch.
fn needs_rebuild(w: &World) -> bool {
    2.0 * w.max_displacement > w.skin || w.max_displacement + w.wall_travel > w.skin
}

/// Which lists the next step must renew.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Renewal {
    None,
    /// Every list (a full rebuild).
    All,
    /// The capsule lists alone.
    Capsules,
}

/// What is due. When the capsule lists are due and the spheres have used more than a
/// quarter of the skin, everything is rebuilt: renewed then, the capsule lists would carry
/// the spheres' drift `d_s(t₁)` in their budget and be due again within a few steps (with
/// `d_s(t₁) ≤ skin/4` a capsule may move at least half the skin, as before the split).
pub(crate) fn renewal_due(w: &World) -> Renewal {
    if needs_rebuild(w) {
        Renewal::All
    } else if capsules_need_rebuild(w) {
        if 4.0 * w.max_displacement > w.skin {
            Renewal::All
        } else {
            Renewal::Capsules
        }
    } else {
        Renewal::None
    }
}

/// True when a capsule–sphere, capsule–capsule or capsule–wall pair not in the capsule
/// lists could touch (see [`crate::world::CapsuleListClock`]); the sphere lists may still
/// hold.
fn capsules_need_rebuild(w: &World) -> bool {
    let c = &w.capsule_lists;
    !w.capsules.is_empty()
        && (c.displacement + w.max_displacement + c.sphere_drift_at_build > w.skin
            || 2.0 * c.displacement > w.skin
            || c.displacement + c.wall_travel > w.skin)
}

/// Renews the capsule lists alone. The sphere grid is made anew at the spheres' current
/// positions (the grid is not state: a restored world has none until its next rebuild,
/// and a list must not depend on it).
pub(crate) fn rebuild_capsules(w: &mut World) {
    let margin = w.skin + rgap_margin(w);
    let drift = w.max_displacement;
    w.levels.build(&w.spheres.position, &w.spheres.radius, margin);
    super::capsule::rebuild(w, None, margin);
    w.capsule_lists = crate::world::CapsuleListClock {
        displacement: 0.0,
        wall_travel: 0.0,
        sphere_drift_at_build: drift,
        rebuilds: w.capsule_lists.rebuilds + 1,
    };
}

/// Largest positive reference gap of any model: pairs that far apart may already act.
fn rgap_margin(w: &World) -> f64 {
    w.materials.models().iter().map(|m| m.law.rgap()).fold(0.0, f64::max)
}

/// Rebuilds sphere pairs, wall contacts and adjacency. `perm` (new slot → old slot) is
/// given when the spheres were just reordered or thinned, so that history is found under
/// the old slots. `extra` widens the list (bond installation across gaps).
pub(crate) fn rebuild(w: &mut World, perm: Option<&[u32]>, extra: f64) {
    let margin = w.skin + rgap_margin(w) + extra;
    let n = w.spheres.len();
    w.levels.build(&w.spheres.position, &w.spheres.radius, margin);

    // pass 1: count the pairs each slot is responsible for
    let pos = &w.spheres.position;
    let rad = &w.spheres.radius;
    let levels = &w.levels;
    w.counts.resize(n, 0);
    w.counts.par_iter_mut().enumerate().for_each(|(i, c)| {
        let (p, r) = (pos[i], rad[i]);
        let mut k = 0u32;
        levels.candidates(i, p, r, margin, |j| {
            let cut = r + rad[j as usize] + margin;
            if (pos[j as usize] - p).length_squared() < cut * cut {
                k += 1;
            }
        });
        *c = k;
    });
    prefix_sum(&w.counts, &mut w.starts);
    let total = *w.starts.last().unwrap_or(&0) as usize;

    // pass 2: fill, end 1 = lower stable id
    let new = &mut w.spare_pairs;
    new.clear();
    new.end1.resize(total, 0);
    new.end2.resize(total, 0);
    {
        let ids = &w.spheres.id;
        let starts = &w.starts;
        let e1 = DisjointSlice::new(&mut new.end1);
        let e2 = DisjointSlice::new(&mut new.end2);
        (0..n).into_par_iter().for_each(|i| {
            let (p, r) = (pos[i], rad[i]);
            let mut at = starts[i] as usize;
            levels.candidates(i, p, r, margin, |j| {
                let cut = r + rad[j as usize] + margin;
                if (pos[j as usize] - p).length_squared() < cut * cut {
                    let (a, b) = if ids[i] < ids[j as usize] { (i as u32, j) } else { (j, i as u32) };
                    // SAFETY: slot i owns starts[i]..starts[i+1]
                    unsafe {
                        e1.write(at, a);
                        e2.write(at, b);
                    }
                    at += 1;
                }
            });
        });
    }

    // grouped by end 1 before models and history are looked up in that order
    new.group_ends(n);
    // models, bonds and history by identity
    new.model.resize(total, 0);
    new.bond.resize(total, NO_BOND);
    new.history.resize(total, PairHistory::default());
    {
        let mat = &w.spheres.material;
        let materials = &w.materials;
        let old = &w.pairs;
        let bonds = &w.bonds;
        let (e1, e2) = (&new.end1, &new.end2);
        (&mut new.model, &mut new.bond, &mut new.history).into_par_iter().enumerate().for_each(
            |(k, (model, bond, hist))| {
                let (a, b) = (e1[k], e2[k]);
                *model = materials
                    .model_index(mat[a as usize], mat[b as usize])
                    .expect("contact models validated in prepare");
                *bond = bonds.adjacency.find(a, b, &bonds.end1, &bonds.end2).map_or(NO_BOND, |x| x as u32);
                let (oa, ob) = match perm {
                    Some(p) => (p[a as usize], p[b as usize]),
                    None => (a, b),
                };
                *hist = old.find(oa, ob).map(|o| old.history[o]).filter(|h| h.active).unwrap_or_default();
            },
        );
    }
    // an intact bond may have stretched beyond the list's reach: its pair must stay listed
    if !w.bonds.is_empty() {
        let listed = &mut w.bond_listed;
        listed.clear();
        listed.resize(w.bonds.len(), false);
        for &b in &new.bond {
            if b != NO_BOND {
                listed[b as usize] = true;
            }
        }
        for b in 0..w.bonds.len() {
            if listed[b] || w.bonds.status[b] != crate::bonds::BondStatus::Bonded {
                continue;
            }
            let (a, c) = (w.bonds.end1[b], w.bonds.end2[b]);
            let (oa, oc) = match perm {
                Some(p) => (p[a as usize], p[c as usize]),
                None => (a, c),
            };
            let hist =
                w.pairs.find(oa, oc).map(|o| w.pairs.history[o]).filter(|h| h.active).unwrap_or_default();
            new.end1.push(a);
            new.end2.push(c);
            new.model.push(w.bonds.model[b]);
            new.bond.push(b as u32);
            new.history.push(hist);
        }
    }
    // the old list's loads are not needed any more: free them before the new ones are made
    w.pairs.release_loads();
    new.group(n);
    std::mem::swap(&mut w.pairs, &mut w.spare_pairs);

    rebuild_wall_contacts(w, perm, margin);
    super::capsule::rebuild(w, perm, margin);

    w.spheres.position_at_build.clone_from(&w.spheres.position);
    w.max_displacement = 0.0;
    w.wall_travel = 0.0;
    w.capsule_lists =
        crate::world::CapsuleListClock { rebuilds: w.capsule_lists.rebuilds, ..Default::default() };
    w.rebuilds += 1;
}

fn rebuild_wall_contacts(w: &mut World, perm: Option<&[u32]>, margin: f64) {
    let n = w.spheres.len();
    let old = std::mem::take(&mut w.wall_contacts);
    let new = &mut w.spare_walls;
    new.clear();
    new.start.push(0);
    new.tri_start.push(0);
    let seen = &mut w.mesh_scratch;
    for s in 0..n {
        let x = w.spheres.position[s];
        let r = w.spheres.radius[s];
        let os = perm.map_or(s, |p| p[s] as usize);
        for (k, wall) in w.walls.iter().enumerate() {
            let near = match &wall.shape {
                WallShape::Mesh(m) => {
                    let p = m.to_local(x);
                    let before = new.tris.len();
                    m.data.near(p, r + margin, seen, |t| {
                        let [a, b, c] = m.data.triangle(t);
                        let (q, _) = closest_point_triangle(p, a, b, c);
                        if (q - p).length() - r < margin {
                            new.tris.push(t);
                        }
                    });
                    new.tris.len() > before
                }
                shape => shape.normal_and_distance(x).1 - r < margin,
            };
            if !near {
                continue;
            }
            let hist = if os + 1 < old.start.len() {
                (old.start[os] as usize..old.start[os + 1] as usize)
                    .find(|&c| old.wall[c] as usize == k)
                    .map(|c| old.history[c])
                    .unwrap_or_default()
            } else {
                WallHistory::default()
            };
            new.sphere.push(s as u32);
            new.wall.push(k as u16);
            new.model.push(
                w.materials
                    .model_index(w.spheres.material[s], wall.material)
                    .expect("contact models validated in prepare"),
            );
            new.history.push(hist);
            new.out.push(PairOut::default());
            new.tri_start.push(new.tris.len() as u32);
        }
        new.start.push(new.sphere.len() as u32);
    }
    new.crossings = old.crossings;
    w.wall_contacts = std::mem::replace(&mut w.spare_walls, old);
}

/// Slab order of the sphere slots: cells one mean diameter wide, sorted with the bed's
/// longest axis slowest and its shortest fastest (slabs across the longest axis, rows along
/// the middle one); ties by stable id. A pair's end 2 then lies within about one slab of
/// end 1 in slot order, so the pair kernel's one-thread sweep works in a window of two
/// slabs (a few hundred kB for the 100k bench bed, inside the L2). A Morton curve puts the
/// pairs across its high-level blocks far apart in memory; on beds larger than the L3 it
/// was clearly slower (docs/benchmarks.md, 2026-12-25).
pub(crate) fn slab_order(pos: &[DVec3], radius: &[f64], ids: &[u32]) -> Vec<u32> {
    let (lo, hi) =
        pos.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let mean_diameter = 2.0 * radius.iter().sum::<f64>() / radius.len().max(1) as f64;
    let extent = (hi - lo).max(DVec3::ZERO);
    let cell = mean_diameter.max(extent.max_element() * 1e-6).max(1e-300);
    // axes from the longest extent to the shortest (ties: x before y before z)
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&a, &b| extent[b].total_cmp(&extent[a]));
    // cells per axis, capped so that the code fits in 60 bits
    let cells = axes.map(|a| ((extent[a] / cell) as u64 + 1).min(1 << 20));
    let mut keyed: Vec<(u64, u32, u32)> = pos
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let c = |i: usize| (((p[axes[i]] - lo[axes[i]]) / cell) as u64).min(cells[i] - 1);
            let code = (c(0) * cells[1] + c(1)) * cells[2] + c(2);
            (code, ids[k], k as u32)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, _, k)| k).collect()
}

#[cfg(test)]
mod tests {
    use crate::body::{box_planes, CapsuleInit, MeshShape, SphereInit, Wall, WallShape};
    use crate::material::{ContactModel, LinearParams, Material, MaterialTable};
    use crate::world::{Settings, Timestep, World};
    use glam::DVec3;

    /// Straws flying at 3 m/s (vertical part `climb` × 3 m/s) over a sphere bed (still, or
    /// its spheres moving at `sphere_speed` in varied directions), under a tilted mesh plate.
    fn straws_over_a_bed(sphere_speed: f64, climb: f64) -> World {
        let mut t = MaterialTable::new();
        let mat = |t: &mut MaterialTable, name: &str, density| {
            t.add_material(Material { name: name.into(), density, local_damping: 0.0 }).unwrap()
        };
        let (soil, steel, straw) =
            (mat(&mut t, "soil", 2650.0), mat(&mut t, "steel", 7800.0), mat(&mut t, "straw", 150.0));
        for (a, b) in [(soil, soil), (soil, steel), (straw, soil), (straw, straw), (straw, steel)] {
            t.set_model(a, b, ContactModel { linear: LinearParams::stiff(1e4, 1e4), bond: None });
        }
        let settings = Settings {
            gravity: DVec3::ZERO,
            timestep: Timestep::Fixed(2e-5),
            max_speed: Some(50.0),
            ..Default::default()
        };
        let mut w = World::new(t, settings);
        for (name, shape) in box_planes(DVec3::ZERO, DVec3::new(0.3, 0.3, 0.3), true) {
            w.add_wall(Wall::new(name, shape, steel)).unwrap();
        }
        let rot = glam::DQuat::from_rotation_x(0.2);
        let v = [[0.0, 0.0, 0.06], [0.3, 0.0, 0.06], [0.3, 0.3, 0.06], [0.0, 0.3, 0.06]]
            .map(|p| rot * DVec3::from(p))
            .to_vec();
        let plate = MeshShape::new(v, vec![[0, 1, 2], [0, 2, 3]], 0.05).unwrap();
        w.add_wall(Wall::new("plate", WallShape::Mesh(plate), steel)).unwrap();
        for i in 0..14 {
            for j in 0..14 {
                let x = DVec3::new(0.011 + 0.021 * i as f64, 0.011 + 0.021 * j as f64, 0.0101);
                let mut init = SphereInit::at(x, 0.01, soil);
                let a = (i * 14 + j) as f64 * 2.4;
                init.velocity = DVec3::new(a.cos(), a.sin(), 0.3 * (a * 0.7).sin()) * sphere_speed;
                w.add_sphere(init).unwrap();
            }
        }
        for c in 0..24 {
            let a = c as f64 * 0.9;
            let x = DVec3::new(
                0.04 + 0.045 * (c % 6) as f64,
                0.06 + 0.05 * (c / 6) as f64,
                0.025 + 0.008 * (c % 2) as f64,
            );
            let mut init = CapsuleInit::at(x, DVec3::new(a.cos(), a.sin(), 0.05), 0.0018, 0.04, straw);
            init.velocity = DVec3::new((a * 1.3).cos(), (a * 1.3).sin(), climb) * 3.0;
            w.add_capsule(init).unwrap();
        }
        w
    }

    /// The capsule lists renewed alone are exactly the lists a full rebuild makes at the
    /// same moment, and the step renews them alone far more often than it rebuilds all.
    #[test]
    fn capsule_lists_renewed_alone_equal_those_of_a_full_rebuild() {
        let key = |w: &World| postcard::to_allocvec(&w.capsule_contacts).unwrap();
        let mut w = straws_over_a_bed(0.0, 0.1);
        let (mut checked, mut touched) = (0, [0; 3]);
        for _ in 0..2500 {
            if w.prepared && super::renewal_due(&w) == super::Renewal::Capsules {
                super::rebuild_capsules(&mut w);
                let renewed = key(&w);
                super::rebuild(&mut w, None, 0.0);
                assert!(renewed == key(&w), "capsule lists renewed alone differ from a full rebuild's");
                checked += 1;
            }
            w.step().unwrap();
            let (spheres, pairs, walls) = w.capsule_contact_counts();
            for (t, c) in touched.iter_mut().zip([spheres, pairs, walls]) {
                *t += c;
            }
        }
        assert!(checked >= 20, "{checked} renewals compared");
        assert!(touched.iter().all(|&t| t > 0), "contact-steps with spheres, straws, walls: {touched:?}");
        let mut w = straws_over_a_bed(0.0, 0.1);
        w.run_steps(2500).unwrap();
        let (alone, full) = (w.capsule_list_rebuilds(), w.rebuilds());
        assert!(alone >= 20 && alone > 5 * full, "{alone} renewals alone, {full} full rebuilds");
    }

    /// No contact is missed under the capsule lists' own schedule: with straws diving at 3 m/s
    /// into a bed whose spheres move at 0.6 m/s, at every step every capsule–sphere and capsule–capsule
    /// pair that touches (found by testing all pairs) is in the lists the step evaluates.
    /// It fails when the capsule lists are never renewed alone; the skin bounds are worst
    /// cases seldom reached, so a bound loosened by a factor (dropping the spheres' share)
    /// still passes here: that the bound holds is shown in `CapsuleListClock`'s docs.
    #[test]
    fn every_touching_capsule_pair_is_listed() {
        use crate::body::segment::{closest_on_segment, closest_segments};
        let mut w = straws_over_a_bed(0.6, -0.5);
        let (mut touching, mut alone) = (0, 0);
        for _ in 0..3000 {
            if !w.prepared {
                w.prepare().unwrap();
            }
            // what the step would renew, done here so the lists can be read before the contacts
            match super::renewal_due(&w) {
                super::Renewal::All => super::rebuild(&mut w, None, 0.0),
                super::Renewal::Capsules => {
                    super::rebuild_capsules(&mut w);
                    alone += 1;
                }
                super::Renewal::None => {}
            }
            let (caps, s, cc) = (&w.capsules, &w.spheres, &w.capsule_contacts);
            for c in 0..caps.len() {
                let (p, q) = caps.ends(c);
                for j in 0..s.len() {
                    let (_, on) = closest_on_segment(s.position[j], p, q);
                    if (s.position[j] - on).length() < caps.radius[c] + s.radius[j] {
                        touching += 1;
                        let listed = (cc.spheres.start[j] as usize..cc.spheres.start[j + 1] as usize)
                            .any(|e| cc.spheres.capsule[e] as usize == c);
                        assert!(listed, "capsule {c} touches sphere {j} at t = {} but is not listed", w.time);
                    }
                }
                for b in c + 1..caps.len() {
                    let (pb, qb) = caps.ends(b);
                    let (_, _, x, y) = closest_segments(p, q, pb, qb);
                    if (y - x).length() < caps.radius[c] + caps.radius[b] {
                        touching += 1;
                        let listed = (0..cc.pairs.a.len())
                            .any(|e| cc.pairs.a[e] as usize == c && cc.pairs.b[e] as usize == b);
                        assert!(listed, "capsules {c} and {b} touch at t = {} but are not listed", w.time);
                    }
                }
            }
            w.step().unwrap();
        }
        assert!(touching > 100 && alone > 20, "{touching} touching pair-steps, {alone} renewals alone");
    }

    /// The slab order: a permutation; the longest axis slowest, then the middle one, then
    /// the shortest; spheres of one cell by stable id; slots that come in any order give
    /// the same spheres in the same order.
    #[test]
    fn the_slab_order_sorts_cells_longest_axis_slowest() {
        use super::slab_order;
        // a 12 × 6 × 3 lattice of 12 mm spheres at 24 mm (x longest, z shortest), each in
        // the middle of its cell; a second sphere in each cell of the first row, and one at
        // the origin (which sets the cell grid's corner)
        let mut pos = Vec::new();
        let mut ids = Vec::new();
        for k in 0..12 * 6 * 3 {
            let (i, j, l) = (k % 12, (k / 12) % 6, k / 72);
            pos.push(DVec3::new(i as f64, j as f64, l as f64) * 0.024 + DVec3::splat(0.006));
            ids.push(k as u32);
        }
        for i in 0..12 {
            pos.push(DVec3::new(0.024 * i as f64 + 0.009, 0.009, 0.009));
            ids.push(1000 + i as u32);
        }
        pos.push(DVec3::ZERO);
        ids.push(5000);
        let n = pos.len();
        let shuffle: Vec<usize> = (0..n).map(|k| (k * 37) % n).collect();
        let (pos_s, ids_s): (Vec<DVec3>, Vec<u32>) = shuffle.iter().map(|&k| (pos[k], ids[k])).unzip();
        let radius = vec![0.006; n];
        let perm = slab_order(&pos_s, &radius, &ids_s);
        let mut sorted = perm.clone();
        sorted.sort();
        assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>(), "a permutation");
        let order: Vec<u32> = perm.iter().map(|&k| ids_s[k as usize]).collect();
        // lattice sphere (i, j, l) comes before (i', j', l') iff (i, j, l) < (i', j', l')
        let key = |id: u32| {
            let k = id as usize % 1000;
            let (i, j, l) = if id >= 1000 { (k % 12, 0, 0) } else { (k % 12, (k / 12) % 6, k / 72) };
            (i, j, l, id)
        };
        let keys: Vec<_> = order.iter().map(|&id| key(id)).collect();
        assert!(keys.windows(2).all(|w| w[0] < w[1]), "{keys:?}");
        // the same spheres in another slot order: the same sequence of ids
        let order2: Vec<u32> = slab_order(&pos, &radius, &ids).iter().map(|&k| ids[k as usize]).collect();
        assert_eq!(order, order2);
    }
}
