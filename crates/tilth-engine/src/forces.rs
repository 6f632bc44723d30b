//! Per-step contact evaluation: geometry and relative motion at each contact (PHYSICS.md
//! §0.3), handed to the laws in `law/`. Each contact writes only its own output slot, so
//! the loops run in parallel without races; bodies gather in `integrate.rs`.

use crate::bonds::BondStatus;
use crate::contact::{PairHistory, PairOut, NO_BOND};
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
fn split_increment(vrel: DVec3, n: DVec3, dt: f64) -> (f64, DVec3) {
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
            if !just_activated {
                hist.linear.shear =
                    carry_with_plane(hist.linear.shear, hist.normal_prev, g.normal, spin_angle);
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
                    load.shear = carry_with_plane(load.shear, hist.normal_prev, g.normal, spin_angle);
                    load.bend = carry_with_plane(load.bend, hist.normal_prev, g.normal, spin_angle);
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
            hist.normal_prev = g.normal;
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

/// Sphere–wall contacts; then each wall's total force and moment, summed in list order.
pub(crate) fn wall_contacts(w: &mut World) {
    let s = &w.spheres;
    let materials = &w.materials;
    let walls = &w.walls;
    let dt = w.dt;
    let c = &mut w.wall_contacts;
    let (sphere, wall, model) = (&c.sphere, &c.wall, &c.model);
    (&mut c.history, &mut c.out).into_par_iter().enumerate().for_each(|(k, (hist, out))| {
        let i = sphere[k] as usize;
        let wl = &walls[wall[k] as usize];
        let (x, r) = (s.position[i], s.radius[i]);
        let lp = &materials.model(model[k]).linear;
        let (n, dist) = wl.shape.normal_and_distance(x);
        let gap = dist - r;
        if gap - lp.rgap > 0.0 {
            separate(hist, out);
            return;
        }
        let point = x + n * (r + 0.5 * gap);
        let wi = s.spin[i];
        let just_activated = !hist.active;
        if !just_activated {
            let spin_angle = 0.5 * (wi + wl.spin).dot(n) * dt;
            hist.linear.shear = carry_with_plane(hist.linear.shear, hist.normal_prev, n, spin_angle);
        }
        let u1 = s.velocity[i] + wi.cross(point - x);
        let u2 = wl.velocity_at(point);
        let (dn, ds) = split_increment(u2 - u1, n, dt);
        let (kn, ks) = lp.stiffness_for(r, f64::INFINITY);
        let inc = Increments { overlap: lp.rgap - gap, dn, ds, dt };
        let f = linear::update(lp, kn, ks, s.mass[i], &inc, just_activated, false, &mut hist.linear);
        hist.normal_prev = n;
        hist.active = true;
        let f2 = n * f.normal + f.shear;
        *out = PairOut { force2: f2, torque1: (point - x).cross(-f2), torque2: point };
    });
    for wl in &mut w.walls {
        wl.force = DVec3::ZERO;
        wl.moment = DVec3::ZERO;
    }
    for k in 0..c.len() {
        if c.history[k].active {
            let wl = &mut w.walls[c.wall[k] as usize];
            let o = &c.out[k];
            wl.force += o.force2;
            wl.moment += (o.torque2 - wl.center_of_rotation).cross(o.force2);
        }
    }
}
