//! Per-step contact evaluation: geometry and relative motion at each contact (PHYSICS.md
//! §0.3), handed to the laws in `law/`. Each contact writes only its own output slot, so
//! the loops run in parallel without races; bodies gather in `integrate.rs`.

use crate::body::mesh::{closest_point_triangle, suppress_duplicates, FeatureKey, MeshHit, MAX_HITS};
use crate::body::{Wall, WallShape};
use crate::bonds::BondStatus;
use crate::contact::{PairHistory, PairOut, WallHistory, WallSlot, MAX_WALL_CONTACTS, NO_BOND};
use crate::law::linear::{self, Increments};
use crate::law::{carry_with_plane, parallel_bond};
use crate::par::DisjointSlice;
use crate::world::World;
use glam::DVec3;
use rayon::prelude::*;

/// Two-body contact geometry at the current positions.
#[derive(Clone, Copy)]
struct Geometry {
    normal: DVec3,
    gap: f64,
    point: DVec3,
}

#[inline]
fn sphere_geometry(xa: DVec3, ra: f64, xb: DVec3, rb: f64) -> Geometry {
    let d = xb - xa;
    let dist = d.length();
    let normal = if dist > 0.0 { d / dist } else { DVec3::Z };
    let gap = dist - ra - rb;
    Geometry { normal, gap, point: xa + normal * (ra + 0.5 * gap) }
}

/// Relative translational increment of end 2 w.r.t. end 1 at the contact point, split
/// into normal (opening +) and shear parts.
#[inline]
pub(crate) fn split_increment(vrel: DVec3, n: DVec3, dt: f64) -> (f64, DVec3) {
    let vn = vrel.dot(n);
    (vn * dt, (vrel - n * vn) * dt)
}

/// An inactive contact carries no history and no force (PFC `resetForcesAndMoments`).
/// Outputs are zeroed once, when the contact opens, to spare memory traffic; new pairs
/// start zeroed.
#[inline]
fn separate(hist: &mut PairHistory, out: &mut PairOut) {
    if hist.active {
        *hist = PairHistory::default();
        *out = PairOut::default();
    }
}

/// Linear parts of all listed sphere pairs and, for bonded pairs, the bond (same geometry,
/// same contact plane). Returns how many bonds broke this step.
pub(crate) fn sphere_pairs(w: &mut World) -> usize {
    let s = &w.spheres;
    let materials = &w.materials;
    let dt = w.dt;
    let b = &mut w.bonds;
    // SAFETY (below): each bond belongs to exactly one listed pair, so the pair kernels
    // touch disjoint bond slots.
    let status = DisjointSlice::new(&mut b.status);
    let loads = DisjointSlice::new(&mut b.load);
    let fresh = DisjointSlice::new(&mut b.fresh);
    let p = &mut w.pairs;
    let (e1, e2, model, bond) = (&p.end1, &p.end2, &p.model, &p.bond);
    (&mut p.history, &mut p.out)
        .into_par_iter()
        .enumerate()
        .map(|(k, (hist, out))| {
            let (i, j) = (e1[k] as usize, e2[k] as usize);
            let (xa, xb, ra, rb) = (s.position[i], s.position[j], s.radius[i], s.radius[j]);
            let m = materials.model(model[k]);
            let lp = &m.linear;
            let bk = bond[k] as usize;
            let bonded = bond[k] != NO_BOND && unsafe { *status.get(bk) } == BondStatus::Bonded;
            // cheap rejection before the square root: most listed pairs are apart
            let d = xb - xa;
            let reach = ra + rb + lp.rgap.max(0.0);
            if !bonded && d.length_squared() > reach * reach {
                separate(hist, out);
                return 0;
            }
            let g = sphere_geometry(xa, ra, xb, rb);
            if !(g.gap - lp.rgap <= 0.0 || bonded) {
                separate(hist, out);
                return 0;
            }
            let (wa, wb) = (s.spin[i], s.spin[j]);
            let just_activated = !hist.active;
            let spin_angle = 0.5 * (wa + wb).dot(g.normal) * dt;
            // the previous normal, from the positions before this step's move
            let normal_prev = if just_activated {
                g.normal
            } else {
                let dp = d - (s.velocity[j] - s.velocity[i]) * dt;
                dp / dp.length()
            };
            if !just_activated {
                hist.linear.shear = carry_with_plane(hist.linear.shear, normal_prev, g.normal, spin_angle);
            }
            let ua = s.velocity[i] + wa.cross(g.point - xa);
            let ub = s.velocity[j] + wb.cross(g.point - xb);
            let (dn, ds) = split_increment(ub - ua, g.normal, dt);
            let (kn, ks) = lp.stiffness_for(ra, rb);
            let (ma, mb) = (s.mass[i], s.mass[j]);
            let inc = Increments { overlap: lp.rgap - g.gap, dn, ds, dt };
            let f = linear::update(
                lp,
                kn,
                ks,
                ma * mb / (ma + mb),
                &inc,
                just_activated,
                bonded,
                &mut hist.linear,
            );
            let mut f2 = g.normal * f.normal + f.shear;
            let mut moment2 = DVec3::ZERO;
            let mut broke = 0;
            if bonded {
                // SAFETY: see above
                let load = unsafe { loads.get_mut(bk) };
                if !just_activated {
                    load.shear = carry_with_plane(load.shear, normal_prev, g.normal, spin_angle);
                    load.bend = carry_with_plane(load.bend, normal_prev, g.normal, spin_angle);
                }
                let bp = m.bond.as_ref().expect("bonds only on bonded models");
                let (kbn, kbs) = bp.stiffness_for(ra, rb);
                let sec = bp.section(ra, rb);
                match parallel_bond::update(bp, kbn, kbs, &sec, g.normal, dn, ds, (wb - wa) * dt, load) {
                    None => {
                        f2 += g.normal * load.normal + load.shear;
                        moment2 = g.normal * load.twist + load.bend;
                    }
                    Some(failure) => unsafe {
                        *status.get_mut(bk) = match failure {
                            parallel_bond::Failure::Tension => BondStatus::BrokenTension,
                            parallel_bond::Failure::Shear => BondStatus::BrokenShear,
                        };
                        *fresh.get_mut(bk) = Some(failure);
                        broke = 1;
                    },
                }
            }
            hist.active = true;
            *out = PairOut {
                force2: f2,
                torque1: (g.point - xa).cross(-f2) - moment2,
                torque2: (g.point - xb).cross(f2) + moment2,
            };
            broke
        })
        .sum()
}

/// One geometric contact of a sphere with a wall, in world coordinates.
#[derive(Clone, Copy, Default)]
pub(crate) struct WallHit {
    pub key: FeatureKey,
    /// Contact normal, sphere → wall.
    pub normal: DVec3,
    /// Centre-to-surface distance.
    pub distance: f64,
}

/// The contacts of sphere `(x, r)` with wall `wl` whose gap is at most `rgap`: one for a
/// plane or rectangle; for a mesh, the feature-suppressed set over the listed triangles.
/// Returns the count written to `out`.
#[inline]
pub(crate) fn wall_hits(
    wl: &Wall,
    x: DVec3,
    r: f64,
    rgap: f64,
    tris: &[u32],
    out: &mut [WallHit; MAX_WALL_CONTACTS],
) -> usize {
    match &wl.shape {
        WallShape::Mesh(m) => {
            let p = m.to_local(x);
            let mut hits =
                [MeshHit { key: FeatureKey(0), triangle: 0, point: DVec3::ZERO, distance: 0.0 }; MAX_HITS];
            let mut n = 0;
            for &t in tris {
                let [a, b, c] = m.data.triangle(t);
                let (q, f) = closest_point_triangle(p, a, b, c);
                let d = (q - p).length();
                if d - r > rgap {
                    continue;
                }
                let hit = MeshHit {
                    key: FeatureKey::of(f, t, m.data.triangles[t as usize]),
                    triangle: t,
                    point: q,
                    distance: d,
                };
                if n < MAX_HITS {
                    hits[n] = hit;
                    n += 1;
                } else if let Some(far) =
                    (0..n).max_by(|&i, &j| hits[i].distance.total_cmp(&hits[j].distance))
                {
                    if d < hits[far].distance {
                        hits[far] = hit;
                    }
                }
            }
            let n = suppress_duplicates(&mut hits[..n], &m.data.triangles).min(MAX_WALL_CONTACTS);
            for k in 0..n {
                let h = hits[k];
                let q = m.to_world(h.point);
                let normal = if h.distance > 1e-12 * r {
                    (q - x) / h.distance
                } else {
                    // centre on the surface: push out along the face normal
                    let [a, b, c] = m.data.triangle(h.triangle);
                    -(m.rotation * (b - a).cross(c - a)).normalize()
                };
                out[k] = WallHit { key: h.key, normal, distance: h.distance };
            }
            n
        }
        shape => {
            let (normal, distance) = shape.normal_and_distance(x);
            if distance - r > rgap {
                return 0;
            }
            out[0] = WallHit { key: FeatureKey(0), normal, distance };
            1
        }
    }
}

/// How many contacts wall-contact entry `c` has at the current positions.
pub(crate) fn wall_contacts_now(w: &World, c: usize) -> usize {
    let wc = &w.wall_contacts;
    let i = wc.sphere[c] as usize;
    let rgap = w.materials.model(wc.model[c]).linear.rgap;
    let tris = &wc.tris[wc.tri_start[c] as usize..wc.tri_start[c + 1] as usize];
    let mut hits = [WallHit::default(); MAX_WALL_CONTACTS];
    wall_hits(
        &w.walls[wc.wall[c] as usize],
        w.spheres.position[i],
        w.spheres.radius[i],
        rgap,
        tris,
        &mut hits,
    )
}

/// Sphere–wall contacts; then each wall's total force and moment, summed in list order.
/// A contact keeps its history while it stays on the same feature; when a sphere's single
/// contact moves to a neighbouring feature (face → edge → face) the history goes with it.
pub(crate) fn wall_contacts(w: &mut World) {
    let s = &w.spheres;
    let materials = &w.materials;
    let walls = &w.walls;
    let dt = w.dt;
    let c = &mut w.wall_contacts;
    let (sphere, wall, model, tri_start, tris) = (&c.sphere, &c.wall, &c.model, &c.tri_start, &c.tris);
    (&mut c.history, &mut c.out).into_par_iter().enumerate().for_each(|(k, (hist, out))| {
        let i = sphere[k] as usize;
        let wl = &walls[wall[k] as usize];
        let (x, r) = (s.position[i], s.radius[i]);
        let lp = &materials.model(model[k]).linear;
        let mut hits = [WallHit::default(); MAX_WALL_CONTACTS];
        let n =
            wall_hits(wl, x, r, lp.rgap, &tris[tri_start[k] as usize..tri_start[k + 1] as usize], &mut hits);
        if n == 0 {
            if hist.count > 0 {
                *hist = WallHistory::default();
                *out = PairOut::default();
            }
            return;
        }
        let old = *hist;
        let mut new = WallHistory { count: n as u8, ..Default::default() };
        let (mut force, mut torque, mut moment) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        let wi = s.spin[i];
        for (h, hit) in hits[..n].iter().enumerate() {
            let same = old.keys[..old.count as usize].iter().position(|key| *key == hit.key);
            let handed_over = old.count == 1 && n == 1;
            let mut slot = match same {
                Some(o) => old.slots[o],
                None if handed_over => old.slots[0],
                None => WallSlot::default(),
            };
            let gap = hit.distance - r;
            let nrm = hit.normal;
            let point = x + nrm * (r + 0.5 * gap);
            let just_activated = !slot.history.active;
            if !just_activated {
                let spin_angle = 0.5 * (wi + wl.spin).dot(nrm) * dt;
                slot.history.linear.shear =
                    carry_with_plane(slot.history.linear.shear, slot.normal_prev, nrm, spin_angle);
            }
            let u1 = s.velocity[i] + wi.cross(point - x);
            let u2 = wl.velocity_at(point);
            let (dn, ds) = split_increment(u2 - u1, nrm, dt);
            let (kn, ks) = lp.stiffness_for(r, f64::INFINITY);
            let inc = Increments { overlap: lp.rgap - gap, dn, ds, dt };
            let f =
                linear::update(lp, kn, ks, s.mass[i], &inc, just_activated, false, &mut slot.history.linear);
            slot.normal_prev = nrm;
            slot.history.active = true;
            let f2 = nrm * f.normal + f.shear;
            force += f2;
            torque += (point - x).cross(-f2);
            moment += (point - wl.center_of_rotation).cross(f2);
            new.keys[h] = hit.key;
            new.slots[h] = slot;
        }
        *hist = new;
        *out = PairOut { force2: force, torque1: torque, torque2: moment };
    });
    for wl in &mut w.walls {
        wl.force = DVec3::ZERO;
        wl.moment = DVec3::ZERO;
    }
    for k in 0..c.len() {
        if c.history[k].count > 0 {
            let wl = &mut w.walls[c.wall[k] as usize];
            wl.force += c.out[k].force2;
            wl.moment += c.out[k].torque2;
        }
    }
}
