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
use glam::DVec3;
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
/// Rebuilds the capsule lists (the sphere grid `w.levels` must hold the spheres' current
/// positions).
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
    let cp = pair_list(caps, materials, &old.pairs, margin, &mut w.capsule_grid);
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

/// Scratch of the capsule–capsule search, kept in the world so rebuilds reuse it: per
/// capsule its cell key, the capsules sorted by cell, the cell ranges and the candidates.
#[derive(Clone, Debug, Default)]
pub(crate) struct CapsuleGridScratch {
    keys: Vec<(u64, u32)>,
    cells: Vec<(u64, u32, u32)>,
    near: Vec<u32>,
}

/// Packs integer cell coordinates (each offset by 2²⁰, so ±10⁶ cells) into one key.
fn cell_key(c: [i64; 3]) -> u64 {
    let o = 1i64 << 20;
    let f = |v: i64| ((v + o).clamp(0, (1 << 21) - 1)) as u64;
    (f(c[0]) << 42) | (f(c[1]) << 21) | f(c[2])
}

/// Index of the pair (a, b) in a list sorted by (a, b).
fn find_pair(list: &CapsulePairList, a: u32, b: u32) -> Option<usize> {
    let (mut lo, mut hi) = (0usize, list.a.len());
    while lo < hi {
        let mid = (lo + hi) / 2;
        match (list.a[mid], list.b[mid]).cmp(&(a, b)) {
            std::cmp::Ordering::Less => lo = mid + 1,
            std::cmp::Ordering::Greater => hi = mid,
            std::cmp::Ordering::Equal => return Some(mid),
        }
    }
    None
}

/// Capsule–capsule list: the pairs within reach, found on a uniform cell grid of the
/// capsule centres whose cell is the longest capsule plus the margin (two capsules within
/// reach then have centres in neighbouring cells), so the work grows with the capsules
/// times their neighbours, not with all pairs. The list is in (a, b) order, a < b, the
/// same list all pairs would give; history is carried by identity from `old` (sorted, so
/// found by binary search).
fn pair_list(
    caps: &Capsules,
    materials: &MaterialTable,
    old: &CapsulePairList,
    margin: f64,
    scratch: &mut CapsuleGridScratch,
) -> CapsulePairList {
    let nc = caps.len();
    let mut cp = CapsulePairList::default();
    if nc < 2 {
        return cp;
    }
    let reach = |c: usize| caps.half_length[c] + caps.radius[c];
    let cell = (0..nc).map(|c| 2.0 * reach(c)).fold(0.0, f64::max) + margin;
    let coords =
        |x: DVec3| [(x.x / cell).floor() as i64, (x.y / cell).floor() as i64, (x.z / cell).floor() as i64];
    let CapsuleGridScratch { keys, cells, near } = scratch;
    keys.clear();
    keys.extend((0..nc).map(|c| (cell_key(coords(caps.position[c])), c as u32)));
    keys.sort_unstable();
    cells.clear();
    let mut k = 0;
    while k < keys.len() {
        let mut e = k;
        while e < keys.len() && keys[e].0 == keys[k].0 {
            e += 1;
        }
        cells.push((keys[k].0, k as u32, e as u32));
        k = e;
    }
    for a in 0..nc {
        let (pa, qa) = caps.ends(a);
        let ca = coords(caps.position[a]);
        // centres farther apart than both half lengths, radii and the margin: the segments
        // are too (with slack for rounding), so the exact test below would drop the pair
        let (xa, ra) = (caps.position[a], reach(a));
        let within = |b: usize| {
            let r = (ra + reach(b) + margin) * (1.0 + 1e-9);
            (caps.position[b] - xa).length_squared() < r * r
        };
        near.clear();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let key = cell_key([ca[0] + dx, ca[1] + dy, ca[2] + dz]);
                    let Ok(at) = cells.binary_search_by_key(&key, |c| c.0) else { continue };
                    let (_, from, to) = cells[at];
                    near.extend(
                        keys[from as usize..to as usize]
                            .iter()
                            .map(|k| k.1)
                            .filter(|&b| b as usize > a && within(b as usize)),
                    );
                }
            }
        }
        near.sort_unstable();
        for &b in near.iter() {
            let b = b as usize;
            let (pb, qb) = caps.ends(b);
            let (_, _, x, y) = closest_segments(pa, qa, pb, qb);
            let cut = caps.radius[a] + caps.radius[b] + margin;
            if (y - x).length_squared() >= cut * cut {
                continue;
            }
            let hist = find_pair(old, a as u32, b as u32)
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
        let r = caps.radius[c];
        for (k, wall) in walls.iter().enumerate() {
            let near = match &wall.shape {
                WallShape::Mesh(m) => {
                    let (pl, ql) = (m.to_local(p), m.to_local(q));
                    let before = cw.tris.len();
                    let reach = DVec3::splat(r + margin);
                    m.data.near_box(pl.min(ql) - reach, pl.max(ql) + reach, seen, |t| {
                        if !m.data.segment_may_reach(t, pl, ql, r + margin) {
                            return;
                        }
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
            // the old list is sorted by (capsule, wall)
            let at = old.capsule.partition_point(|&oc| (oc as usize) < c);
            let hist = (at..old.capsule.len())
                .take_while(|&e| old.capsule[e] as usize == c)
                .find(|&e| old.wall[e] as usize == k)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::CapsuleInit;
    use crate::material::{ContactModel, LinearParams, Material};

    /// A small deterministic generator (xorshift64*) for the test's layout.
    struct Gen(u64);
    impl Gen {
        fn gen_range(&mut self, r: std::ops::Range<f64>) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let u = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
            r.start + (r.end - r.start) * u
        }
    }

    /// 400 capsules of mixed lengths (standing, lying, tilted) packed into a small box: the
    /// grid finds exactly the pairs the all-pairs test finds, in the same (a, b) order, and
    /// again after they move (buffers reused).
    #[test]
    fn grid_pairs_equal_all_pairs() {
        let mut t = MaterialTable::new();
        let m =
            t.add_material(Material { name: "straw".into(), density: 150.0, local_damping: 0.0 }).unwrap();
        t.set_model(m, m, ContactModel { linear: LinearParams::stiff(1e3, 1e3), bond: None });
        let mut caps = Capsules::default();
        let mut rng = Gen(0x9e37_79b9_7f4a_7c15);
        for k in 0..400u32 {
            let c = DVec3::new(rng.gen_range(0.0..0.6), rng.gen_range(0.0..0.5), rng.gen_range(0.0..0.15));
            let axis = match k % 3 {
                0 => DVec3::Z,
                1 => DVec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), 0.0),
                _ => DVec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)),
            };
            let len = if k % 5 == 0 { 0.21 } else { rng.gen_range(0.01..0.12) };
            let init =
                CapsuleInit::at(c, axis.normalize_or(DVec3::X), 0.002 + 0.003 * (k % 2) as f64, len, m);
            caps.push(k, &init, 150.0);
        }
        let margin = 0.004;
        let mut scratch = CapsuleGridScratch::default();
        for round in 0..2 {
            let grid = pair_list(&caps, &t, &CapsulePairList::default(), margin, &mut scratch);
            let mut all = Vec::new();
            for a in 0..caps.len() {
                for b in a + 1..caps.len() {
                    let ((pa, qa), (pb, qb)) = (caps.ends(a), caps.ends(b));
                    let (_, _, x, y) = closest_segments(pa, qa, pb, qb);
                    let cut = caps.radius[a] + caps.radius[b] + margin;
                    if (y - x).length_squared() < cut * cut {
                        all.push((a as u32, b as u32));
                    }
                }
            }
            let found: Vec<(u32, u32)> = grid.a.iter().copied().zip(grid.b.iter().copied()).collect();
            assert!(all.len() > 200, "round {round}: a dense set ({} pairs)", all.len());
            assert_eq!(found, all, "round {round}");
            for p in caps.position.iter_mut() {
                *p += DVec3::new(0.013, -0.007, 0.002);
            }
        }
    }
}
