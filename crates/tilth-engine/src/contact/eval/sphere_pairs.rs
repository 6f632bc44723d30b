//! Sphere–sphere pairs: the pair's law and, for bonded pairs, the parallel bond (same
//! geometry, same contact plane, same output slot).
//!
//! The loop runs over end-1 groups (`PairList::start1`): end 1's state is loaded once per
//! group and its share of the loads is summed in registers (`PairList::end1_sum`); only
//! end 2's share is written per pair, to its place in end-2 order (`PairList::pos2`).

use crate::body::Spheres;
use crate::bonds::{BondStatus, Bonds};
use crate::contact::narrow::sphere_sphere;
use crate::contact::resolve::{resolve, Pieces};
use crate::contact::{EndSum, PairHistory, PairList, PairLoad, NO_BOND};
use crate::law::carry_with_plane;
use crate::law::parallel_bond::{self, BondLoad, Failure};
use crate::material::MaterialTable;
use crate::par::DisjointSlice;
use glam::DVec3;
use rayon::prelude::*;

/// End 1 of a group: its state, loaded once for all its pairs.
struct End {
    x: DVec3,
    v: DVec3,
    w: DVec3,
    r: f64,
    m: f64,
}

/// Everything a pair reads or writes besides its own history and load slot.
struct Ctx<'a> {
    s: &'a Spheres,
    materials: &'a MaterialTable,
    dt: f64,
    end2: &'a [u32],
    model: &'a [u16],
    bond: &'a [u32],
    /// The model each bond was installed with (its strength may differ from the pair's).
    bond_model: &'a [u16],
    status: DisjointSlice<'a, BondStatus>,
    loads: DisjointSlice<'a, BondLoad>,
    fresh: DisjointSlice<'a, Option<Failure>>,
}

/// Evaluates every listed sphere pair. Returns how many bonds broke this step. With
/// `track`, `EndSum::magnitude` gets Σ|F| of each sphere's end-1 pairs.
pub fn evaluate(
    s: &Spheres,
    materials: &MaterialTable,
    dt: f64,
    p: &mut PairList,
    b: &mut Bonds,
    track: bool,
) -> usize {
    // SAFETY (below): each pair belongs to one group, `pos2` is a bijection and each bond
    // belongs to exactly one listed pair, so groups touch disjoint slots.
    let cx = Ctx {
        s,
        materials,
        dt,
        end2: &p.end2,
        model: &p.model,
        bond: &p.bond,
        bond_model: &b.model,
        status: DisjointSlice::new(&mut b.status),
        loads: DisjointSlice::new(&mut b.load),
        fresh: DisjointSlice::new(&mut b.fresh),
    };
    let history = DisjointSlice::new(&mut p.history);
    let load2 = DisjointSlice::new(&mut p.load2);
    let (start1, pos2) = (&p.start1, &p.pos2);
    p.end1_sum
        .par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .map(|(a, sum)| {
            let (k0, k1) = (start1[a] as usize, start1[a + 1] as usize);
            let mut acc = EndSum::default();
            let mut broke = 0;
            if k0 < k1 {
                let one =
                    End { x: s.position[a], v: s.velocity[a], w: s.spin[a], r: s.radius[a], m: s.mass[a] };
                for k in k0..k1 {
                    // SAFETY: see above
                    let (hist, out) = unsafe { (history.get_mut(k), load2.get_mut(pos2[k] as usize)) };
                    let (f2, t1) = pair(&cx, &one, k, hist, out, &mut broke);
                    acc.force -= f2;
                    acc.torque += t1;
                    if track {
                        acc.magnitude += f2.length();
                    }
                }
            }
            *sum = acc;
            broke
        })
        .sum()
}

/// One pair `k` of end 1 `one`: writes end 2's load to `out`, returns the force on end 2
/// and the torque on end 1 (zero for a pair apart).
#[inline(always)]
fn pair(
    cx: &Ctx<'_>,
    one: &End,
    k: usize,
    hist: &mut PairHistory,
    out: &mut PairLoad,
    broke: &mut usize,
) -> (DVec3, DVec3) {
    let s = cx.s;
    let j = cx.end2[k] as usize;
    let (xb, rb) = (s.position[j], s.radius[j]);
    let m = cx.materials.model(cx.model[k]);
    let rgap = m.law.rgap();
    let bk = cx.bond[k] as usize;
    let bonded = cx.bond[k] != NO_BOND && unsafe { *cx.status.get(bk) } == BondStatus::Bonded;
    // cheap rejection before the square root: most listed pairs are apart
    let d = xb - one.x;
    let reach = one.r + rb + rgap.max(0.0);
    if !bonded && d.length_squared() > reach * reach {
        separate(hist, out);
        return (DVec3::ZERO, DVec3::ZERO);
    }
    let g = sphere_sphere::touch(one.x, one.r, xb, rb);
    if !(g.gap - rgap <= 0.0 || bonded) {
        separate(hist, out);
        return (DVec3::ZERO, DVec3::ZERO);
    }
    let (vb, wb) = (s.velocity[j], s.spin[j]);
    let dt = cx.dt;
    // the previous normal, from the positions before this step's move: a pair needs no
    // stored normal (x(n−1) = x(n) − v(n−½)Δt to round-off)
    let normal_prev = || {
        let dp = d - (vb - one.v) * dt;
        dp * (1.0 / dp.length())
    };
    let ua = one.v + one.w.cross(g.point - one.x);
    let ub = vb + wb.cross(g.point - xb);
    let mb = s.mass[j];
    let pieces = Pieces { r1: one.r, r2: rb, inertial_mass: one.m * mb / (one.m + mb) };
    let r = resolve(&m.law, pieces, &g, normal_prev, ub - ua, one.w + wb, dt, bonded, hist);
    let mut f2 = r.force2;
    let mut moment2 = DVec3::ZERO;
    if bonded {
        // SAFETY: see `evaluate`
        let load = unsafe { cx.loads.get_mut(bk) };
        if !r.just_activated {
            load.shear = carry_with_plane(load.shear, r.normal_prev, g.normal, r.spin_angle);
            load.bend = carry_with_plane(load.bend, r.normal_prev, g.normal, r.spin_angle);
        }
        let bp = cx.materials.model(cx.bond_model[bk]).bond.as_ref().expect("bonds only on bonded models");
        let (kbn, kbs) = bp.stiffness_for(one.r, rb);
        let sec = bp.section(one.r, rb);
        match parallel_bond::update(bp, kbn, kbs, &sec, g.normal, r.dn, r.ds, (wb - one.w) * dt, load) {
            None => {
                f2 += g.normal * load.normal + load.shear;
                moment2 = g.normal * load.twist + load.bend;
            }
            Some(failure) => unsafe {
                *cx.status.get_mut(bk) = match failure {
                    Failure::Tension => BondStatus::BrokenTension,
                    Failure::Shear => BondStatus::BrokenShear,
                };
                *cx.fresh.get_mut(bk) = Some(failure);
                *broke += 1;
            },
        }
    }
    *out = PairLoad { force: f2, torque: (g.point - xb).cross(f2) + moment2 };
    (f2, (g.point - one.x).cross(-f2) - moment2)
}

/// An inactive pair carries no history and no load (PFC `resetForcesAndMoments`). The
/// load is zeroed once, when the pair opens, to spare memory traffic.
#[inline]
fn separate(hist: &mut PairHistory, out: &mut PairLoad) {
    if hist.active {
        *hist = PairHistory::default();
        *out = PairLoad::default();
    }
}
