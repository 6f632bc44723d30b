//! Verlet neighbour lists: rebuilt when a body has used up half the skin; contact history
//! is carried over by identity, so a rebuild never changes the physics.

use super::pairs::{PairHistory, PairOut, WallHistory, NO_BOND};
use crate::body::mesh::closest_point_triangle;
use crate::body::WallShape;
use crate::par::{prefix_sum, DisjointSlice};
use crate::world::World;
use glam::DVec3;
use rayon::prelude::*;

/// True when some sphere or wall has moved far enough that a pair not in the list could
/// touch.
pub(crate) fn needs_rebuild(w: &World) -> bool {
    2.0 * w.max_displacement > w.skin || w.max_displacement + w.wall_travel > w.skin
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

/// Morton (Z-order) permutation of the sphere slots, ties by stable id.
pub(crate) fn morton_order(pos: &[DVec3], ids: &[u32]) -> Vec<u32> {
    let (lo, hi) =
        pos.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let scale = (hi - lo).max_element().max(1e-300);
    fn spread(mut x: u64) -> u64 {
        x &= 0x1f_ffff;
        x = (x | x << 32) & 0x1f00000000ffff;
        x = (x | x << 16) & 0x1f0000ff0000ff;
        x = (x | x << 8) & 0x100f00f00f00f00f;
        x = (x | x << 4) & 0x10c30c30c30c30c3;
        x = (x | x << 2) & 0x1249249249249249;
        x
    }
    let mut keyed: Vec<(u64, u32, u32)> = pos
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let q = ((*p - lo) / scale * 2_097_151.0).clamp(DVec3::ZERO, DVec3::splat(2_097_151.0));
            let code = spread(q.x as u64) | spread(q.y as u64) << 1 | spread(q.z as u64) << 2;
            (code, ids[k], k as u32)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, _, k)| k).collect()
}
