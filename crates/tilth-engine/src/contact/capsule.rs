//! Contact lists of capsules (crop residue) with spheres, other capsules and walls. They
//! are rebuilt together with the sphere lists (same skin), and history is carried over by
//! identity: (capsule, sphere id), (capsule, capsule), (capsule, wall, end, feature).

use super::pairs::{PairOut, WallSlot};
use crate::body::mesh::FeatureKey;
use crate::body::segment::{closest_on_segment, closest_segment_triangle, closest_segments};
use crate::body::{Capsules, Spheres, Wall, WallShape};
use crate::contact::grid::SizeLevels;
use crate::material::MaterialTable;
use crate::world::World;
use rayon::prelude::*;

/// Most simultaneous contacts of one capsule with one wall: each end sphere may touch a
/// concave corner, plus one interior contact on an edge. Beyond this the nearest are kept.
pub const MAX_CAPSULE_WALL_CONTACTS: usize = 4;

/// Which part of a capsule a wall contact belongs to.
pub const END_P: u8 = 0;
pub const END_Q: u8 = 1;
pub const INTERIOR: u8 = 2;

/// Capsule–sphere neighbour pairs, sorted by sphere slot (then capsule), with a CSR index
/// `start[s]..start[s+1]` per sphere slot so the sphere gather reads them in order.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct CapsuleSphereList {
    pub capsule: Vec<u32>,
    pub sphere: Vec<u32>,
    pub model: Vec<u16>,
    pub history: Vec<WallSlot>,
    /// `force2`: force on the sphere; `torque1`: on the capsule; `torque2`: on the sphere.
    #[serde(skip)]
    pub out: Vec<PairOut>,
    pub start: Vec<u32>,
}

/// Capsule–capsule neighbour pairs (a < b), sorted.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct CapsulePairList {
    pub a: Vec<u32>,
    pub b: Vec<u32>,
    pub model: Vec<u16>,
    pub history: Vec<WallSlot>,
    /// `force2`: force on b; `torque1`: on a; `torque2`: on b.
    #[serde(skip)]
    pub out: Vec<PairOut>,
}

/// History of one capsule's contacts with one wall: per slot the capsule part (end P, end
/// Q, interior) and the wall feature it touches.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CapsuleWallHistory {
    pub count: u8,
    pub parts: [u8; MAX_CAPSULE_WALL_CONTACTS],
    pub keys: [FeatureKey; MAX_CAPSULE_WALL_CONTACTS],
    pub slots: [WallSlot; MAX_CAPSULE_WALL_CONTACTS],
}

/// Capsule–wall entries, sorted by (capsule, wall); meshes list the triangles near the
/// capsule (`tri_start[e]..tri_start[e+1]` in `tris`).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct CapsuleWallList {
    pub capsule: Vec<u32>,
    pub wall: Vec<u16>,
    pub model: Vec<u16>,
    pub history: Vec<CapsuleWallHistory>,
    /// `force2`: force on the wall; `torque1`: torque on the capsule; `torque2`: moment on
    /// the wall about its centre of rotation.
    #[serde(skip)]
    pub out: Vec<PairOut>,
    pub tri_start: Vec<u32>,
    pub tris: Vec<u32>,
}

/// All capsule contact lists.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct CapsuleContacts {
    pub spheres: CapsuleSphereList,
    pub pairs: CapsulePairList,
    pub walls: CapsuleWallList,
    /// Steps in which a capsule axis was found through a mesh triangle (deep penetration:
    /// the timestep or the wall stiffness is too low for the tool speed).
    pub piercings: u64,
}

impl CapsuleContacts {
    /// Active capsule contacts: with spheres, with capsules, with walls (features counted).
    pub fn active(&self) -> (usize, usize, usize) {
        (
            self.spheres.history.iter().filter(|h| h.history.active).count(),
            self.pairs.history.iter().filter(|h| h.history.active).count(),
            self.walls.history.iter().map(|h| h.count as usize).sum(),
        )
    }
}

/// Rebuilds the capsule lists after the sphere lists (`perm`: new sphere slot → old slot,
/// when spheres were reordered or thinned; `margin`: skin + reference gap).
pub(crate) fn rebuild(w: &mut World, perm: Option<&[u32]>, margin: f64) {
    let nc = w.capsules.len();
    if nc == 0 {
        w.capsule_contacts =
            CapsuleContacts { piercings: w.capsule_contacts.piercings, ..Default::default() };
        return;
    }
    let old = std::mem::take(&mut w.capsule_contacts);
    let (caps, s, materials) = (&w.capsules, &w.spheres, &w.materials);
    let cs = sphere_list(caps, s, &w.levels, materials, &old.spheres, perm, margin);
    let cp = pair_list(caps, materials, &old.pairs, margin);
    let cw = wall_list(caps, &w.walls, materials, &old.walls, &mut w.mesh_scratch, margin);
    w.capsule_contacts = CapsuleContacts { spheres: cs, pairs: cp, walls: cw, piercings: old.piercings };
    let caps = &mut w.capsules;
    for c in 0..nc {
        caps.position_at_build[c] = caps.position[c];
        caps.axis_at_build[c] = caps.axis(c);
    }
}

/// Capsule–sphere list: balls along each segment over every size level's grid, sorted
/// by sphere (with a CSR index) so spheres gather in a fixed order; history carried by
/// identity from `old` (`perm`: new sphere slot → old slot).
fn sphere_list(
    caps: &Capsules,
    s: &Spheres,
    levels: &SizeLevels,
    materials: &MaterialTable,
    old: &CapsuleSphereList,
    perm: Option<&[u32]>,
    margin: f64,
) -> CapsuleSphereList {
    let found: Vec<Vec<u32>> = (0..caps.len())
        .into_par_iter()
        .map(|c| {
            let (p, q) = caps.ends(c);
            let (r, hl) = (caps.radius[c], caps.half_length[c]);
            let mut near = Vec::new();
            for l in &levels.levels {
                if l.members.is_empty() {
                    continue;
                }
                let reach = r + l.r_max + margin;
                let pieces = ((2.0 * hl) / reach).ceil().max(1.0) as usize;
                let piece = 2.0 * hl / pieces as f64;
                for k in 0..pieces {
                    let centre = p + (q - p) * ((k as f64 + 0.5) / pieces as f64);
                    l.grid.visit(centre, reach + 0.5 * piece, |j| {
                        let x = s.position[j as usize];
                        let (_, on) = closest_on_segment(x, p, q);
                        let cut = r + s.radius[j as usize] + margin;
                        if (x - on).length_squared() < cut * cut {
                            near.push(j);
                        }
                    });
                }
            }
            near.sort_unstable();
            near.dedup();
            near
        })
        .collect();
    let mut pairs: Vec<(u32, u32)> =
        found.iter().enumerate().flat_map(|(c, js)| js.iter().map(move |&j| (j, c as u32))).collect();
    pairs.sort_unstable();
    let n = s.len();
    let mut cs = CapsuleSphereList { start: vec![0; n + 1], ..Default::default() };
    for &(j, c) in &pairs {
        let os = perm.map_or(j as usize, |p| p[j as usize] as usize);
        let hist = if os + 1 < old.start.len() {
            (old.start[os] as usize..old.start[os + 1] as usize)
                .find(|&e| old.capsule[e] == c)
                .map(|e| old.history[e])
                .filter(|h| h.history.active)
                .unwrap_or_default()
        } else {
            WallSlot::default()
        };
        cs.capsule.push(c);
        cs.sphere.push(j);
        cs.model.push(
            materials
                .model_index(caps.material[c as usize], s.material[j as usize])
                .expect("contact models validated in prepare"),
        );
        cs.history.push(hist);
        cs.out.push(PairOut::default());
        cs.start[j as usize + 1] += 1;
    }
    for k in 0..n {
        cs.start[k + 1] += cs.start[k];
    }
    cs
}

/// Capsule–capsule list: all pairs within reach (residue counts are small), history
/// carried by identity from `old`.
fn pair_list(
    caps: &Capsules,
    materials: &MaterialTable,
    old: &CapsulePairList,
    margin: f64,
) -> CapsulePairList {
    let nc = caps.len();
    let mut cp = CapsulePairList::default();
    for a in 0..nc {
        let (pa, qa) = caps.ends(a);
        for b in a + 1..nc {
            let (pb, qb) = caps.ends(b);
            let (_, _, x, y) = closest_segments(pa, qa, pb, qb);
            let cut = caps.radius[a] + caps.radius[b] + margin;
            if (y - x).length_squared() >= cut * cut {
                continue;
            }
            let hist = old
                .a
                .iter()
                .zip(&old.b)
                .position(|(&oa, &ob)| oa as usize == a && ob as usize == b)
                .map(|e| old.history[e])
                .filter(|h| h.history.active)
                .unwrap_or_default();
            cp.a.push(a as u32);
            cp.b.push(b as u32);
            cp.model.push(
                materials
                    .model_index(caps.material[a], caps.material[b])
                    .expect("contact models validated in prepare"),
            );
            cp.history.push(hist);
            cp.out.push(PairOut::default());
        }
    }
    cp
}

/// Capsule–wall list: walls (and mesh triangles) within reach of each capsule, history
/// carried by identity from `old`.
fn wall_list(
    caps: &Capsules,
    walls: &[Wall],
    materials: &MaterialTable,
    old: &CapsuleWallList,
    seen: &mut Vec<u32>,
    margin: f64,
) -> CapsuleWallList {
    let nc = caps.len();
    let mut cw = CapsuleWallList { tri_start: vec![0], ..Default::default() };
    for c in 0..nc {
        let (p, q) = caps.ends(c);
        let (r, hl) = (caps.radius[c], caps.half_length[c]);
        for (k, wall) in walls.iter().enumerate() {
            let near = match &wall.shape {
                WallShape::Mesh(m) => {
                    let (pl, ql) = (m.to_local(p), m.to_local(q));
                    let before = cw.tris.len();
                    m.data.near(m.to_local(caps.position[c]), hl + r + margin, seen, |t| {
                        let [a, b, cc] = m.data.triangle(t);
                        if closest_segment_triangle(pl, ql, a, b, cc).distance - r < margin {
                            cw.tris.push(t);
                        }
                    });
                    cw.tris.len() > before
                }
                shape => {
                    let ends = shape.normal_and_distance(p).1.min(shape.normal_and_distance(q).1);
                    // a rectangle's edges may come within reach of the segment's interior
                    let edges = match *shape {
                        WallShape::Rect { center, u, v, half_u, half_v } => {
                            let (a, b) = (u * half_u, v * half_v);
                            let c = [center - a - b, center + a - b, center + a + b, center - a + b];
                            (0..4)
                                .map(|k| {
                                    let (_, _, x, y) = closest_segments(p, q, c[k], c[(k + 1) % 4]);
                                    (y - x).length()
                                })
                                .fold(f64::INFINITY, f64::min)
                        }
                        _ => f64::INFINITY,
                    };
                    ends.min(edges) - r < margin
                }
            };
            if !near {
                continue;
            }
            let hist = old
                .capsule
                .iter()
                .zip(&old.wall)
                .position(|(&oc, &ow)| oc as usize == c && ow as usize == k)
                .map(|e| old.history[e])
                .unwrap_or_default();
            cw.capsule.push(c as u32);
            cw.wall.push(k as u16);
            cw.model.push(
                materials
                    .model_index(caps.material[c], wall.material)
                    .expect("contact models validated in prepare"),
            );
            cw.history.push(hist);
            cw.out.push(PairOut::default());
            cw.tri_start.push(cw.tris.len() as u32);
        }
    }
    cw
}
