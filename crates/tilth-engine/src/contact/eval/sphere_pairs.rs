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
    // SAFETY: `k` < the list length (the caller's group bounds come from `start1`), every
    // end-2 slot is below the sphere count and every model index below the table's length:
    // the list build makes them so and a checkpoint restore checks them (`checkpoint.rs`).
    let (j, model, bond) = unsafe {
        (*cx.end2.get_unchecked(k) as usize, *cx.model.get_unchecked(k), *cx.bond.get_unchecked(k))
    };
    debug_assert!(j < s.len() && (model as usize) < cx.materials.models().len());
    let at = |v: &[DVec3]| unsafe { *v.get_unchecked(j) };
    let (xb, rb) = (at(&s.position), unsafe { *s.radius.get_unchecked(j) });
    let m = cx.materials.model(model);
    let rgap = m.law.rgap();
    let bk = bond as usize;
    let bonded = bond != NO_BOND && unsafe { *cx.status.get(bk) } == BondStatus::Bonded;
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
    let (vb, wb) = (at(&s.velocity), at(&s.spin));
    let dt = cx.dt;
    // the previous normal, from the positions before this step's move: a pair needs no
    // stored normal (x(n−1) = x(n) − v(n−½)Δt to round-off)
    let normal_prev = || {
        let dp = d - (vb - one.v) * dt;
        dp * (1.0 / dp.length())
    };
    // the contact point lies on the line of centres, `l1` from end 1 and `l2` from end 2,
    // so each lever arm is a multiple of the normal: one cross product gives the relative
    // velocity's spin part, another both torques
    let half_gap = 0.5 * g.gap;
    let (l1, l2) = (one.r + half_gap, rb + half_gap);
    let u_rel = (vb - one.v) - (one.w * l1 + wb * l2).cross(g.normal);
    let mb = unsafe { *s.mass.get_unchecked(j) };
    let pieces = Pieces { r1: one.r, r2: rb, inertial_mass: one.m * mb / (one.m + mb) };
    let r = resolve(&m.law, pieces, &g, normal_prev, u_rel, one.w + wb, dt, bonded, hist);
    let mut f2 = r.force2;
    let mut moment2 = DVec3::ZERO;
    if bonded {
        // SAFETY: see `evaluate`
        let load = unsafe { cx.loads.get_mut(bk) };
        if let Some(carry) = &r.carry {
            load.shear = carry.apply(load.shear);
            load.bend = carry.apply(load.bend);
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
    // torques of f2 at the contact point: (p − x_b) × f2 = −l2 n̂ × f2 on end 2 and
    // (p − x_a) × (−f2) = −l1 n̂ × f2 on end 1
    let nf = g.normal.cross(f2);
    *out = PairLoad { force: f2, torque: moment2 - nf * l2 };
    (f2, -(nf * l1) - moment2)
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
