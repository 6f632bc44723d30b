//! Sphere–wall contacts (planes, rectangles, meshes). A contact keeps its history while
//! it stays on the same mesh feature, or hands it on when a sphere's single contact
//! moves to a neighbouring feature (`resolve::inherited`).

use crate::body::mesh::FeatureKey;
use crate::body::{Spheres, Wall};
use crate::contact::narrow::{sphere_wall, Touch};
use crate::contact::resolve::{hand_over, resolve_slot, Features, Pieces};
use crate::contact::{PairOut, WallContacts, WallHistory, WallSlot, MAX_WALL_CONTACTS};
use crate::material::MaterialTable;
use glam::DVec3;
use rayon::prelude::*;

/// Every sphere is one body part for the hand-over rule.
const ONE_PART: [u8; MAX_WALL_CONTACTS] = [0; MAX_WALL_CONTACTS];

/// The gaps of wall-contact entry `c`'s contacts at the current positions (timestep);
/// returns their count.
pub fn gaps_now(
    s: &Spheres,
    walls: &[Wall],
    materials: &MaterialTable,
    wc: &WallContacts,
    c: usize,
    gaps: &mut [f64; MAX_WALL_CONTACTS],
) -> usize {
    let i = wc.sphere[c] as usize;
    let rgap = materials.model(wc.model[c]).law.rgap();
    let tris = &wc.tris[wc.tri_start[c] as usize..wc.tri_start[c + 1] as usize];
    let mut hits = [sphere_wall::WallHit::default(); MAX_WALL_CONTACTS];
    let n = sphere_wall::hits(&walls[wc.wall[c] as usize], s.position[i], s.radius[i], rgap, tris, &mut hits);
    for k in 0..n {
        gaps[k] = hits[k].distance - s.radius[i];
    }
    n
}

/// Evaluates every sphere–wall entry; its output holds the force on the wall, the torque
/// on the sphere and the moment on the wall about its centre of rotation. Returns how
/// many contacts saw their sphere's centre cross the surface this step.
///
/// A crossing: a contact that carries on from the last step (same slot, active) with its
/// normal turned by more than 90° in one step. Sliding round an edge turns the normal a
/// little each step; a centre passing through the mid-plane of a thin two-sided shell (a
/// disc, a rectangle) flips it at once, and the shell then pushes the sphere out of the far
/// side. A one-sided mesh rejects contacts from behind, so it never counts one.
pub fn evaluate(
    s: &Spheres,
    materials: &MaterialTable,
    walls: &[Wall],
    dt: f64,
    c: &mut WallContacts,
) -> u64 {
    let (sphere, wall, model, tri_start, tris) = (&c.sphere, &c.wall, &c.model, &c.tri_start, &c.tris);
    (&mut c.history, &mut c.out)
        .into_par_iter()
        .enumerate()
        .map(|(k, (hist, out))| {
            let i = sphere[k] as usize;
            let wl = &walls[wall[k] as usize];
            let (x, r) = (s.position[i], s.radius[i]);
            let law = &materials.model(model[k]).law;
            let mut hits = [sphere_wall::WallHit::default(); MAX_WALL_CONTACTS];
            let list = &tris[tri_start[k] as usize..tri_start[k + 1] as usize];
            let n = sphere_wall::hits(wl, x, r, law.rgap(), list, &mut hits);
            if n == 0 {
                if hist.count > 0 {
                    *hist = WallHistory::default();
                    *out = PairOut::default();
                }
                return 0;
            }
            let (mut force, mut torque, mut moment) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
            let wi = s.spin[i];
            let mut crossed = 0;
            let mut contact = |slot: &mut WallSlot, hit: &sphere_wall::WallHit| {
                crossed += (slot.history.active && slot.normal_prev.dot(hit.normal) < 0.0) as u64;
                let gap = hit.distance - r;
                let t = Touch { normal: hit.normal, gap, point: x + hit.normal * (r + 0.5 * gap) };
                let u1 = s.velocity[i] + wi.cross(t.point - x);
                let u2 = wl.velocity_at(t.point);
                let pieces = Pieces { r1: r, r2: f64::INFINITY, inertial_mass: s.mass[i] };
                let f2 = resolve_slot(law, pieces, &t, u2 - u1, wi + wl.spin, dt, slot);
                force += f2;
                torque += (t.point - x).cross(-f2);
                moment += (t.point - wl.center_of_rotation).cross(f2);
            };
            let old_n = hist.count as usize;
            if n == old_n && (0..n).all(|h| hist.keys[h] == hits[h].key) {
                // the common case, every contact on the feature it was on: the hand-over
                // keeps each slot where it is, so the history is updated in place
                for (slot, hit) in hist.slots.iter_mut().zip(&hits[..n]) {
                    contact(slot, hit);
                }
            } else {
                let old = *hist;
                let mut new = WallHistory { count: n as u8, ..Default::default() };
                let mut keys = [FeatureKey::default(); MAX_WALL_CONTACTS];
                let (mut normals, mut old_normals) =
                    ([DVec3::ZERO; MAX_WALL_CONTACTS], [DVec3::ZERO; MAX_WALL_CONTACTS]);
                for h in 0..n {
                    (keys[h], normals[h]) = (hits[h].key, hits[h].normal);
                }
                for o in 0..old_n {
                    old_normals[o] = old.slots[o].normal_prev;
                }
                let from = hand_over(
                    Features {
                        keys: &old.keys[..old_n],
                        parts: &ONE_PART[..old_n],
                        normals: &old_normals[..old_n],
                    },
                    Features { keys: &keys[..n], parts: &ONE_PART[..n], normals: &normals[..n] },
                );
                for (h, hit) in hits[..n].iter().enumerate() {
                    let mut slot = match from[h] {
                        Some(o) => old.slots[o],
                        None => WallSlot::default(),
                    };
                    contact(&mut slot, hit);
                    new.keys[h] = hit.key;
                    new.slots[h] = slot;
                }
                *hist = new;
            }
            *out = PairOut { force2: force, torque1: torque, torque2: moment };
            crossed
        })
        .sum()
}
