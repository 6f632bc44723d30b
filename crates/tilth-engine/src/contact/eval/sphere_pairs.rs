//! Sphere–sphere pairs: the pair's law and, for bonded pairs, the parallel bond (same
//! geometry, same contact plane, same output slot).

use crate::body::Spheres;
use crate::bonds::{BondStatus, Bonds};
use crate::contact::narrow::sphere_sphere;
use crate::contact::resolve::{resolve, separate, Pieces};
use crate::contact::{PairList, PairOut, NO_BOND};
use crate::law::{carry_with_plane, parallel_bond};
use crate::material::MaterialTable;
use crate::par::DisjointSlice;
use glam::DVec3;
use rayon::prelude::*;

/// Evaluates every listed sphere pair. Returns how many bonds broke this step.
pub fn evaluate(s: &Spheres, materials: &MaterialTable, dt: f64, p: &mut PairList, b: &mut Bonds) -> usize {
    // SAFETY (below): each bond belongs to exactly one listed pair, so the pair kernels
    // touch disjoint bond slots.
    let status = DisjointSlice::new(&mut b.status);
    let loads = DisjointSlice::new(&mut b.load);
    let fresh = DisjointSlice::new(&mut b.fresh);
    let (e1, e2, model, bond) = (&p.end1, &p.end2, &p.model, &p.bond);
    (&mut p.history, &mut p.out)
        .into_par_iter()
        .enumerate()
        .map(|(k, (hist, out))| {
            let (i, j) = (e1[k] as usize, e2[k] as usize);
            let (xa, xb, ra, rb) = (s.position[i], s.position[j], s.radius[i], s.radius[j]);
            let m = materials.model(model[k]);
            let rgap = m.law.rgap();
            let bk = bond[k] as usize;
            let bonded = bond[k] != NO_BOND && unsafe { *status.get(bk) } == BondStatus::Bonded;
            // cheap rejection before the square root: most listed pairs are apart
            let d = xb - xa;
            let reach = ra + rb + rgap.max(0.0);
            if !bonded && d.length_squared() > reach * reach {
                separate(hist, out);
                return 0;
            }
            let g = sphere_sphere::touch(xa, ra, xb, rb);
            if !(g.gap - rgap <= 0.0 || bonded) {
                separate(hist, out);
                return 0;
            }
            let (wa, wb) = (s.spin[i], s.spin[j]);
            // the previous normal, from the positions before this step's move: a pair
            // needs no stored normal (x(n−1) = x(n) − v(n−½)Δt to round-off)
            let normal_prev = || {
                let dp = d - (s.velocity[j] - s.velocity[i]) * dt;
                dp / dp.length()
            };
            let ua = s.velocity[i] + wa.cross(g.point - xa);
            let ub = s.velocity[j] + wb.cross(g.point - xb);
            let (ma, mb) = (s.mass[i], s.mass[j]);
            let pieces = Pieces { r1: ra, r2: rb, inertial_mass: ma * mb / (ma + mb) };
            let r = resolve(&m.law, pieces, &g, normal_prev, ub - ua, wa + wb, dt, bonded, hist);
            let mut f2 = r.force2;
            let mut moment2 = DVec3::ZERO;
            let mut broke = 0;
            if bonded {
                // SAFETY: see above
                let load = unsafe { loads.get_mut(bk) };
                if !r.just_activated {
                    load.shear = carry_with_plane(load.shear, r.normal_prev, g.normal, r.spin_angle);
                    load.bend = carry_with_plane(load.bend, r.normal_prev, g.normal, r.spin_angle);
                }
                let bp = m.bond.as_ref().expect("bonds only on bonded models");
                let (kbn, kbs) = bp.stiffness_for(ra, rb);
                let sec = bp.section(ra, rb);
                match parallel_bond::update(bp, kbn, kbs, &sec, g.normal, r.dn, r.ds, (wb - wa) * dt, load) {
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
            *out = PairOut {
                force2: f2,
                torque1: (g.point - xa).cross(-f2) - moment2,
                torque2: (g.point - xb).cross(f2) + moment2,
            };
            broke
        })
        .sum()
}
