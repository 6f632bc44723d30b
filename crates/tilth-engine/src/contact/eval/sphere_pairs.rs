//! Sphere–sphere pairs: the pair's law and, for bonded pairs, the parallel bond (same
//! geometry, same contact plane, same output slot).
//!
//! A task takes a run of end-1 spheres and walks their pairs (`PairList::start1`) in list
//! order. A first look without branches on the outcome drops the pairs that are apart;
//! the others fill a batch whose geometry, relative velocity and shear carry are computed
//! in lanes of four (`Batch::lanes`), then each batched pair runs its law, its bond and
//! adds its loads to both spheres' force and torque. Tasks run colour by colour
//! (`PairList::colours`): the tasks of one colour touch disjoint spheres and may run side
//! by side, so each sphere takes its loads in an order fixed by the list (colour, task,
//! pair), whatever the thread count, and nothing is gathered afterwards.

use crate::body::Spheres;
use crate::bonds::{BondStatus, Bonds};
use crate::contact::narrow::Touch;
use crate::contact::resolve::{resolve_split, Pieces};
use crate::contact::{PairHistory, PairList, PairSums, NO_BOND, SPHERES_PER_TASK};
use crate::law::linear::LinearState;
use crate::law::parallel_bond::{self, BondLoad, Failure};
use crate::law::PlaneCarry;
use crate::material::{
    BondParams, BondStiffness, ContactLaw, LinMode, LinearParams, LinearStiffness, MaterialTable,
};
use crate::par::DisjointSlice;
use glam::DVec3;
use rayon::prelude::*;
use wide::{f64x4, CmpGe, CmpGt, CmpLe, CmpLt, CmpNe};

/// The sphere state pairs read (the sums they write are in `Ctx`).
struct State<'a> {
    position: &'a [DVec3],
    velocity: &'a [DVec3],
    spin: &'a [DVec3],
    radius: &'a [f64],
    mass: &'a [f64],
}

impl State<'_> {
    fn len(&self) -> usize {
        self.position.len()
    }
}

/// Everything a pair reads or writes besides its own history and load slot.
struct Ctx<'a> {
    s: State<'a>,
    materials: &'a MaterialTable,
    dt: f64,
    end2: &'a [u32],
    model: &'a [u16],
    bond: &'a [u32],
    /// The model each bond was installed with (its strength may differ from the pair's).
    bond_model: &'a [u16],
    /// Per model: the reference gap g_r where positive, else 0 (how far apart listed
    /// spheres may be and still touch).
    reach_gap: &'a [f64],
    status: DisjointSlice<'a, BondStatus>,
    loads: DisjointSlice<'a, BondLoad>,
    fresh: DisjointSlice<'a, Option<Failure>>,
    /// Each sphere's sums of its pair loads (and of their magnitudes while `track`).
    sums: DisjointSlice<'a, PairSums>,
    track: bool,
    /// Write each pair's force on end 2 (`PairList::force2`, read only by outputs).
    record: bool,
}

/// Pairs evaluated together, stage by stage: the geometry, the relative velocity and the
/// carry of the stored shear of `BATCH` independent pairs are computed lane by lane (two
/// lanes per instruction, and no pair waits on the square roots and divisions of the one
/// before); the law, the bond and the outputs then run pair by pair. Pairs that are apart
/// never enter a batch.
const BATCH: usize = 16;
const _: () = assert!(BATCH.is_multiple_of(4) && BATCH <= 32);

type Lanes = [f64; BATCH];

/// The pairs of one batch in structure-of-arrays form, in list order.
struct Batch {
    len: usize,
    /// Pair index, end-1 slot, end-2 slot.
    k: [u32; BATCH],
    a: [u32; BATCH],
    j: [u32; BATCH],
    // inputs: centre distance vector x₂ − x₁ and its squared length, relative velocity
    // of the centres v₂ − v₁, spins, radii, the stored shear force
    d: [Lanes; 3],
    d2: Lanes,
    dv: [Lanes; 3],
    w1: [Lanes; 3],
    w2: [Lanes; 3],
    r1: Lanes,
    r2: Lanes,
    m1: Lanes,
    m2: Lanes,
    shear: [Lanes; 3],
    // outputs: unit normal now, centre distance, gap; relative velocity at the contact
    // point; the carry's parts (`PlaneCarry`) and the carried shear
    n: [Lanes; 3],
    dist: Lanes,
    gap: Lanes,
    u: [Lanes; 3],
    /// The relative velocity's normal part (opening +) and in-plane part, and the inertial
    /// mass m₁m₂/(m₁+m₂).
    vn: Lanes,
    vs: [Lanes; 3],
    m_eff: Lanes,
    n_prev: [Lanes; 3],
    c: [Lanes; 3],
    cd: Lanes,
    ck: Lanes,
    cos: Lanes,
    sin: Lanes,
    spin_angle: Lanes,
    carried: [Lanes; 3],
    /// Bit `i`: lane `i`'s spin angle is too large for the series, its carry is built
    /// pair by pair.
    wide: u32,
    // the linear law in lanes (`Batch::linear`): inputs per lane (the pair's model, its
    // stored normal force, whether it was active: 1.0 or 0.0, whether a bond holds it),
    // then what the law gives: the history, the force on end 2, the torques
    model: [u16; BATCH],
    normal: Lanes,
    active: Lanes,
    bonded: u32,
    /// Bit `i`: lane `i`'s law, history and loads were computed in lanes.
    done: u32,
    fnorm: Lanes,
    new_shear: [Lanes; 3],
    slip: u32,
    f2: [Lanes; 3],
    t1: [Lanes; 3],
    t2: [Lanes; 3],
    /// The parallel bond in lanes (`Batch::linear` with a bond).
    pb: BondBatch,
}

/// The bonded lanes of a batch: per lane the bond's slot, 1.0 where a bond holds the pair
/// (0.0 elsewhere), its model's tensile and shear strengths (a layered bed's bonds differ
/// only in these), its stored load (normal, shear, twist, bend), which the bond replaces
/// with the updated one, and which lanes failed in tension or in shear.
#[derive(Default)]
struct BondBatch {
    slot: [u32; BATCH],
    is_bonded: Lanes,
    ten: Lanes,
    coh: Lanes,
    normal: Lanes,
    shear: [Lanes; 3],
    twist: Lanes,
    bend: [Lanes; 3],
    failed_tension: u32,
    failed_shear: u32,
}

/// The parallel bond of a batch's bonded lanes, when their bond models differ at most in
/// the strengths (those are per lane, in `BondBatch`; `p`'s are not read).
struct BondLanes {
    p: BondParams,
    /// tan φ̄, once per batch instead of once per bond (`parallel_bond::stresses`).
    tan_fa: f64,
}

/// A carry of the contact plane in lanes (the parts of `PlaneCarry`).
struct CarryLanes {
    c: [V; 3],
    cd: V,
    ck: V,
    cos: V,
    sin: V,
    angle: V,
    n: [V; 3],
}

impl CarryLanes {
    /// `PlaneCarry::apply` lane by lane, with its operations in its order.
    #[inline(always)]
    fn apply(&self, v: [V; 3]) -> [V; 3] {
        let (c, n) = (self.c, self.n);
        let flipped = self.cd.cmp_le(V::from(-0.999_999));
        let cv = cross(c, v);
        let q = dot(c, v) * self.ck;
        let r = [0, 1, 2].map(|k| flipped.blend(neg(v[k]), v[k] * self.cd + cv[k] + c[k] * q));
        let nr = cross(n, r);
        let spins = self.angle.cmp_ne(V::from(0.0));
        let r = [0, 1, 2].map(|k| spins.blend(r[k] * self.cos + nr[k] * self.sin, r[k]));
        let rn = dot(r, n);
        [0, 1, 2].map(|k| r[k] - n[k] * rn)
    }
}

/// Four lanes of f64: exact IEEE operations, so each lane gives what the scalar code gives.
type V = f64x4;

/// Each lane's linear stiffness (k_n, k_s), with the operations of
/// `LinearParams::stiffness_for` in its order (fixed, or either deformability form).
#[inline(always)]
fn lane_stiffness(st: &LinearStiffness, r1: V, r2: V) -> (V, V) {
    let shear = |kn: V, kratio: f64| if kratio > 0.0 { kn / V::from(kratio) } else { V::from(0.0) };
    match *st {
        LinearStiffness::Fixed { kn, ks } => (V::from(kn), V::from(ks)),
        LinearStiffness::Deformability { emod, kratio } => {
            // `deformability_lengths`: r = the smaller radius, L = r₁ + r₂
            let r = r1.cmp_lt(r2).blend(r1, r2);
            let kn = V::from(std::f64::consts::PI) * r * r * V::from(emod) / (r1 + r2);
            (kn, shear(kn, kratio))
        }
        LinearStiffness::DeformabilityEq63 { emod, kratio } => {
            let kn = V::from(2.0) * (r1 + r2) * V::from(emod);
            (kn, shear(kn, kratio))
        }
    }
}

#[inline(always)]
fn load(a: &Lanes, i: usize) -> V {
    V::new([a[i], a[i + 1], a[i + 2], a[i + 3]])
}

#[inline(always)]
fn load3(a: &[Lanes; 3], i: usize) -> [V; 3] {
    [load(&a[0], i), load(&a[1], i), load(&a[2], i)]
}

#[inline(always)]
fn store(a: &mut Lanes, i: usize, v: V) {
    a[i..i + 4].copy_from_slice(&v.to_array());
}

#[inline(always)]
fn store3(a: &mut [Lanes; 3], i: usize, v: [V; 3]) {
    for c in 0..3 {
        store(&mut a[c], i, v[c]);
    }
}

#[inline(always)]
fn cross(a: [V; 3], b: [V; 3]) -> [V; 3] {
    // glam's order of operations, so that lanes match `DVec3::cross` bit for bit
    [a[1] * b[2] - b[1] * a[2], a[2] * b[0] - b[2] * a[0], a[0] * b[1] - b[0] * a[1]]
}

/// IEEE negation (a flip of the sign bit, as the scalar `-x`): `wide`'s `-x` is `0 − x`,
/// which gives +0 for +0.
#[inline(always)]
fn neg(x: V) -> V {
    x ^ V::from(-0.0)
}

#[inline(always)]
fn dot(a: [V; 3], b: [V; 3]) -> V {
    (a[0] * b[0]) + (a[1] * b[1]) + (a[2] * b[2])
}

impl Batch {
    fn new() -> Self {
        let z = [0.0; BATCH];
        Batch {
            len: 0,
            k: [0; BATCH],
            a: [0; BATCH],
            j: [0; BATCH],
            d: [[1.0; BATCH]; 3],
            d2: [1.0; BATCH],
            dv: [z; 3],
            w1: [z; 3],
            w2: [z; 3],
            r1: z,
            r2: z,
            m1: [1.0; BATCH],
            m2: [1.0; BATCH],
            shear: [z; 3],
            n: [z; 3],
            dist: [1.0; BATCH],
            gap: z,
            u: [z; 3],
            vn: z,
            vs: [z; 3],
            m_eff: z,
            n_prev: [z; 3],
            c: [z; 3],
            cd: z,
            ck: z,
            cos: z,
            sin: z,
            spin_angle: z,
            carried: [z; 3],
            wide: 0,
            model: [0; BATCH],
            normal: z,
            active: z,
            bonded: 0,
            done: 0,
            fnorm: z,
            new_shear: [z; 3],
            slip: 0,
            f2: [z; 3],
            t1: [z; 3],
            t2: [z; 3],
            pb: BondBatch::default(),
        }
    }

    /// Every lane's geometry, relative velocity and carry (lanes past `len` hold stale
    /// but harmless values). The operations are those of `sphere_sphere::touch`, of the
    /// previous normal and relative velocity in `pair`, and of `PlaneCarry::new` and
    /// `apply` (series branch), in the same order, so the results are those of one pair
    /// at a time, bit for bit; a lane whose spin angle needs the library's sin/cos is
    /// marked `wide` and carried pair by pair.
    #[inline(always)]
    fn lanes(&mut self, dt: f64) {
        let (zero, one, half) = (V::from(0.0), V::from(1.0), V::from(0.5));
        let dt = V::from(dt);
        let mut wide = 0u32;
        for i in (0..BATCH).step_by(4) {
            let dist = load(&self.d2, i).sqrt();
            let inv = one / dist;
            let live = dist.cmp_gt(zero);
            let d = load3(&self.d, i);
            let n = [live.blend(d[0] * inv, zero), live.blend(d[1] * inv, zero), live.blend(d[2] * inv, one)];
            let (r1, r2) = (load(&self.r1, i), load(&self.r2, i));
            let gap = dist - r1 - r2;
            store(&mut self.dist, i, dist);
            store(&mut self.gap, i, gap);
            // relative velocity at the contact point (see `pair`)
            let half_gap = half * gap;
            let (l1, l2) = (r1 + half_gap, r2 + half_gap);
            let (w1, w2) = (load3(&self.w1, i), load3(&self.w2, i));
            let wl = [0, 1, 2].map(|c| w1[c] * l1 + w2[c] * l2);
            let spin = cross(wl, n);
            let dv = load3(&self.dv, i);
            let u = [0, 1, 2].map(|c| dv[c] - spin[c]);
            store3(&mut self.u, i, u);
            // its parts along and across the normal (`resolve_carried`), the inertial mass
            let vn = dot(u, n);
            store(&mut self.vn, i, vn);
            store3(&mut self.vs, i, [0, 1, 2].map(|c| u[c] - n[c] * vn));
            let (m1, m2) = (load(&self.m1, i), load(&self.m2, i));
            store(&mut self.m_eff, i, m1 * m2 / (m1 + m2));
            // previous normal: from the positions before this step's move
            let p = [0, 1, 2].map(|c| d[c] - dv[c] * dt);
            let inv_p = one / dot(p, p).sqrt();
            let np = p.map(|x| x * inv_p);
            // the carry n_prev → n with the spin about n (`PlaneCarry::new`)
            let s = V::from(2.0) - half * (dot(np, np) + dot(n, n));
            let c = cross(np, n).map(|x| x * s);
            let cd = dot(np, n) * s;
            let h = half * (one - cd);
            let series = half * (one + h * (one + h * (one + h)));
            let ck = h.cmp_lt(V::from(0.5e-4)).blend(series, one / (one + cd));
            let ws = [0, 1, 2].map(|c| w1[c] + w2[c]);
            let angle = half * dot(ws, n) * dt;
            let x2 = angle * angle;
            let sin = angle * (one - x2 * V::from(1.0 / 6.0) * (one - x2 * V::from(1.0 / 20.0)));
            let cos = one - x2 * half * (one - x2 * V::from(1.0 / 12.0));
            // `PlaneCarry::apply` to the stored shear
            let carry = CarryLanes { c, cd, ck, cos, sin, angle, n };
            store3(&mut self.carried, i, carry.apply(load3(&self.shear, i)));
            store3(&mut self.n, i, n);
            store3(&mut self.n_prev, i, np);
            store3(&mut self.c, i, c);
            store(&mut self.cd, i, cd);
            store(&mut self.ck, i, ck);
            store(&mut self.sin, i, sin);
            store(&mut self.cos, i, cos);
            store(&mut self.spin_angle, i, angle);
            let series_angle = angle.abs().cmp_lt(V::from(1e-3)).move_mask() as u32;
            wide |= (!series_angle & 0xf) << i;
        }
        self.wide = wide;
    }

    #[inline(always)]
    fn vec(v: &[Lanes; 3], i: usize) -> DVec3 {
        DVec3::new(v[0][i], v[1][i], v[2][i])
    }

    /// The carry of lane group `i` (from `lanes`).
    #[inline(always)]
    fn carry(&self, i: usize) -> CarryLanes {
        CarryLanes {
            c: load3(&self.c, i),
            cd: load(&self.cd, i),
            ck: load(&self.ck, i),
            cos: load(&self.cos, i),
            sin: load(&self.sin, i),
            angle: load(&self.spin_angle, i),
            n: load3(&self.n, i),
        }
    }

    /// The linear law (`law::linear::update` through `resolve_split`) and the pair's loads
    /// in lanes, when every batched pair has the same linear model (fixed or deformability stiffness);
    /// with `bond`, the parallel bond of the bonded lanes too (`parallel_bond::update`,
    /// after the stored bond load is carried as in `pair`). Marks in `done` the lanes that
    /// touch or (with `bond`) are bonded and were carried in lanes; the others run pair by
    /// pair. The same IEEE operations in the same order as the scalar code, so the results
    /// are those of one pair at a time, bit for bit.
    #[inline(always)]
    fn linear(&mut self, lp: &LinearParams, bond: Option<&BondLanes>, dt: f64) {
        let (zero, one, half) = (V::from(0.0), V::from(1.0), V::from(0.5));
        let (dt, rgap, fric) = (V::from(dt), V::from(lp.rgap), V::from(lp.fric));
        let mut touching = 0u32;
        let mut slips = 0u32;
        let (mut tension, mut sheared) = (0u32, 0u32);
        for i in (0..BATCH).step_by(4) {
            let (r1, r2) = (load(&self.r1, i), load(&self.r2, i));
            let (kn, ks) = lane_stiffness(&lp.stiffness, r1, r2);
            let gap = load(&self.gap, i);
            touching |= ((gap - rgap).cmp_le(zero).move_mask() as u32 & 0xf) << i;
            let overlap = rgap - gap;
            let vn = load(&self.vn, i);
            let vs = load3(&self.vs, i);
            let dn = vn * dt;
            let ds = vs.map(|x| x * dt);
            // the activation correction (only on the step a contact forms)
            let active = load(&self.active, i).cmp_ne(zero);
            let c0 = neg(overlap) / dn;
            let c1 = c0.cmp_lt(zero).blend(one, c0);
            let corr = active.blend(one, dn.cmp_ne(zero).blend(c1, one));
            let fnorm = match lp.lin_mode {
                LinMode::Absolute => kn * overlap,
                LinMode::Incremental => load(&self.normal, i) - corr * kn * dn,
            };
            // `f64::max(fnorm, 0.0)`: 0 for a negative or NaN force
            let fnorm = fnorm.cmp_gt(zero).blend(fnorm, zero);
            // the stored shear, carried into this step's plane if the contact was active
            let (carried, stored) = (load3(&self.carried, i), load3(&self.shear, i));
            let sh = [0, 1, 2].map(|c| active.blend(carried[c], stored[c]));
            let trial = [0, 1, 2].map(|c| sh[c] - ds[c] * (corr * ks));
            let limit = fric * fnorm;
            // `law::coulomb_cap`
            let t2 = dot(trial, trial);
            let slip = t2.cmp_gt(limit * limit);
            let t = t2.sqrt();
            let scale = limit / t;
            let scaled = slip & t.cmp_gt(zero);
            let shear = trial.map(|x| scaled.blend(x * scale, x));
            slips |= (slip.move_mask() as u32 & 0xf) << i;
            let m = load(&self.m_eff, i);
            let is_bonded = load(&self.pb.is_bonded, i).cmp_ne(zero);
            let mut dash_n = zero;
            if lp.dp_nratio > 0.0 {
                let cn = V::from(2.0 * lp.dp_nratio) * (m * kn).sqrt();
                dash_n = neg(cn) * vn;
                if lp.dp_mode == 1 || lp.dp_mode == 3 {
                    // no tension cut-off where a bond holds the pair
                    let cut = (fnorm + dash_n).cmp_lt(zero) & !is_bonded;
                    dash_n = cut.blend(neg(fnorm), dash_n);
                }
            }
            let mut dash_s = [zero; 3];
            if lp.dp_sratio > 0.0 {
                let cs = V::from(2.0 * lp.dp_sratio) * (m * ks).sqrt();
                let keep = if lp.dp_mode == 2 || lp.dp_mode == 3 { !slip } else { !zero.cmp_ne(zero) };
                dash_s = vs.map(|x| keep.blend(neg(x) * cs, zero));
            }
            let total = fnorm + dash_n;
            let n = load3(&self.n, i);
            let mut f2 = [0, 1, 2].map(|c| n[c] * total + (shear[c] + dash_s[c]));
            let mut moment2 = [zero; 3];
            if let Some(bond) = bond {
                let (bf, bm, failed) = self.bond(i, bond, active, dn, ds, dt, r1, r2);
                let intact = is_bonded & !(failed[0] | failed[1]);
                tension |= ((failed[0] & is_bonded).move_mask() as u32 & 0xf) << i;
                sheared |= ((failed[1] & is_bonded).move_mask() as u32 & 0xf) << i;
                f2 = [0, 1, 2].map(|c| intact.blend(f2[c] + bf[c], f2[c]));
                moment2 = bm.map(|x| intact.blend(x, zero));
            }
            // torques of f2 at the contact point and the bond's moment (see `pair`)
            let half_gap = half * gap;
            let (l1, l2) = (r1 + half_gap, r2 + half_gap);
            let nf = cross(n, f2);
            store(&mut self.fnorm, i, fnorm);
            store3(&mut self.new_shear, i, shear);
            store3(&mut self.f2, i, f2);
            store3(&mut self.t1, i, [0, 1, 2].map(|c| neg(nf[c] * l1) - moment2[c]));
            store3(&mut self.t2, i, [0, 1, 2].map(|c| moment2[c] - nf[c] * l2));
        }
        let lanes = if self.len == BATCH { u32::MAX >> (32 - BATCH) } else { (1u32 << self.len) - 1 };
        let held = if bond.is_some() { self.bonded } else { 0 };
        self.done = (touching & !self.bonded | held) & !self.wide & lanes;
        self.slip = slips;
        self.pb.failed_tension = tension;
        self.pb.failed_shear = sheared;
    }

    /// `parallel_bond::update` of lane group `i` (meaningful in its bonded lanes): carries
    /// the stored load as `pair` does (when the contact was `active`), adds this step's
    /// increments (`dn`, `ds` of the law), stores the new load and returns the bond's force
    /// and moment on end 2 and the masks of tensile and shear failure.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn bond(
        &mut self,
        i: usize,
        bond: &BondLanes,
        active: V,
        dn: V,
        ds: [V; 3],
        dt: V,
        r1: V,
        r2: V,
    ) -> ([V; 3], [V; 3], [V; 2]) {
        use std::f64::consts::{FRAC_1_PI, PI};
        let (zero, one) = (V::from(0.0), V::from(1.0));
        let p = &bond.p;
        let carry = self.carry(i);
        let n = carry.n;
        let (shear0, bend0) = (load3(&self.pb.shear, i), load3(&self.pb.bend, i));
        let (cs, cb) = (carry.apply(shear0), carry.apply(bend0));
        let shear = [0, 1, 2].map(|c| active.blend(cs[c], shear0[c]));
        let bend = [0, 1, 2].map(|c| active.blend(cb[c], bend0[c]));
        // the relative rotation and its twist and bending parts
        let (w1, w2) = (load3(&self.w1, i), load3(&self.w2, i));
        let dtheta = [0, 1, 2].map(|c| (w2[c] - w1[c]) * dt);
        let dtt = dot(dtheta, n);
        let dtb = [0, 1, 2].map(|c| dtheta[c] - n[c] * dtt);
        // `BondParams::section` and `stiffness_for`
        let r = V::from(p.pb_rmul) * r1.cmp_lt(r2).blend(r1, r2);
        let area = V::from(PI) * r * r;
        let inertia = V::from(0.25) * area * r * r;
        let polar = V::from(2.0) * inertia;
        let inv_r = one / r;
        let inv_area = inv_r * inv_r * V::from(FRAC_1_PI);
        let r_over_inertia = V::from(4.0) * inv_area * inv_r;
        let r_over_polar = V::from(0.5) * r_over_inertia;
        let (kbn, kbs) = match p.stiffness {
            BondStiffness::Fixed { pb_kn, pb_ks } => (V::from(pb_kn), V::from(pb_ks)),
            BondStiffness::Deformability { pb_emod, pb_kratio } => {
                let kn = V::from(pb_emod) / (r1 + r2);
                (kn, if pb_kratio > 0.0 { kn / V::from(pb_kratio) } else { zero })
            }
        };
        // the increments
        let normal = load(&self.pb.normal, i) - kbn * area * dn;
        let shear = [0, 1, 2].map(|c| shear[c] - ds[c] * (kbs * area));
        let twist = load(&self.pb.twist, i) - kbs * polar * dtt;
        let bend = [0, 1, 2].map(|c| bend[c] - dtb[c] * (kbn * inertia));
        // `parallel_bond::stresses` and the failure tests, tension first
        let mcf = V::from(p.pb_mcf);
        let ten = load(&self.pb.ten, i);
        let sn = neg(normal) * inv_area;
        let sigma = sn + mcf * dot(bend, bend).sqrt() * r_over_inertia;
        let tau = dot(shear, shear).sqrt() * inv_area + mcf * twist.abs() * r_over_polar;
        let strength = if p.pb_fa == 0.0 {
            load(&self.pb.coh, i)
        } else {
            load(&self.pb.coh, i) - sn.cmp_lt(ten).blend(sn, ten) * V::from(bond.tan_fa)
        };
        let tension = sigma.cmp_ge(ten);
        let sheared = !tension & tau.cmp_ge(strength);
        store(&mut self.pb.normal, i, normal);
        store3(&mut self.pb.shear, i, shear);
        store(&mut self.pb.twist, i, twist);
        store3(&mut self.pb.bend, i, bend);
        let force = [0, 1, 2].map(|c| n[c] * normal + shear[c]);
        let moment = [0, 1, 2].map(|c| n[c] * twist + bend[c]);
        (force, moment, [tension, sheared])
    }
}

/// Evaluates every listed sphere pair: each sphere's `PairList::sums` become the sums of
/// its pairs' loads (the motion update adds the rest), with their Σ|F| when `track`, and
/// each pair's force on end 2 is kept in `PairList::force2` when `record`.
/// Returns how many bonds broke this step.
pub fn evaluate(
    spheres: &mut Spheres,
    materials: &MaterialTable,
    dt: f64,
    p: &mut PairList,
    b: &mut Bonds,
    track: bool,
    record: bool,
) -> usize {
    let Spheres { position, velocity, spin, radius, mass, .. } = spheres;
    p.sums.clear();
    p.sums.resize(position.len(), PairSums::default());
    p.force2_kept = record;
    // SAFETY (below): each pair belongs to one task and each bond to exactly one listed
    // pair, so tasks touch disjoint pair and bond slots; tasks of one colour touch
    // disjoint spheres (`TaskColours`), and colours run one after the other.
    let s = State { position, velocity, spin, radius, mass };
    let cx = Ctx {
        s,
        materials,
        dt,
        end2: &p.end2,
        model: &p.model,
        bond: &p.bond,
        bond_model: &b.model,
        reach_gap: materials.reach_gaps(),
        status: DisjointSlice::new(&mut b.status),
        loads: DisjointSlice::new(&mut b.load),
        fresh: DisjointSlice::new(&mut b.fresh),
        sums: DisjointSlice::new(&mut p.sums),
        track,
        record,
    };
    let history = DisjointSlice::new(&mut p.history);
    let force2 = DisjointSlice::new(&mut p.force2);
    let start1 = &p.start1;
    // spheres past the grouped list (none once the list is built) have no end-1 pairs
    let groups = start1.len().saturating_sub(1);
    let task = |batch: &mut Batch, t: u32| {
        let a0 = t as usize * SPHERES_PER_TASK;
        let a1 = (a0 + SPHERES_PER_TASK).min(groups);
        let mut broke = 0;
        for a in a0..a1 {
            for k in start1[a] as usize..start1[a + 1] as usize {
                if screen(&cx, a, k, &history, &force2, batch) {
                    finish(&cx, batch, &history, &force2, &mut broke);
                }
            }
        }
        finish(&cx, batch, &history, &force2, &mut broke);
        broke
    };
    if rayon::current_num_threads() == 1 {
        // one thread: the sweep order, the same sums as colour by colour (`TaskColours`)
        let mut batch = Batch::new();
        return p.colours.sweep.iter().map(|&t| task(&mut batch, t)).sum();
    }
    let mut broke = 0;
    for colour in p.colours.iter() {
        // one batch per worker's run of tasks (a batch is empty between tasks)
        broke += colour.par_iter().map_init(Batch::new, |batch, &t| task(batch, t)).sum::<usize>();
    }
    broke
}

/// The cheap first look at pair `k` of end 1 `a`, without a branch on the outcome (it is
/// unpredictable: about a third of the listed pairs are apart): the pair is written into
/// the batch's next lane, which only a touching or bonded pair keeps; a pair apart that
/// was active is separated. Returns whether the batch is full.
#[inline(always)]
fn screen(
    cx: &Ctx<'_>,
    a: usize,
    k: usize,
    history: &DisjointSlice<'_, PairHistory>,
    force2: &DisjointSlice<'_, DVec3>,
    batch: &mut Batch,
) -> bool {
    let s = &cx.s;
    // SAFETY: `k` < the list length (the caller's group bounds come from `start1`), every
    // end-2 slot is below the sphere count and every model index below the table's length:
    // the list build makes them so and a checkpoint restore checks them (`checkpoint.rs`).
    let (j, model, bond) = unsafe {
        (*cx.end2.get_unchecked(k) as usize, *cx.model.get_unchecked(k), *cx.bond.get_unchecked(k))
    };
    debug_assert!(j < s.len() && a < s.len() && (model as usize) < cx.materials.models().len());
    let at = |v: &[DVec3], i: usize| unsafe { *v.get_unchecked(i) };
    let (xa, ra) = (at(s.position, a), unsafe { *s.radius.get_unchecked(a) });
    let (xb, rb) = (at(s.position, j), unsafe { *s.radius.get_unchecked(j) });
    let bonded = bond != NO_BOND && unsafe { *cx.status.get(bond as usize) } == BondStatus::Bonded;
    let d = xb - xa;
    let reach = ra + rb + unsafe { *cx.reach_gap.get_unchecked(model as usize) };
    let d2 = d.length_squared();
    let keep = bonded | (d2 <= reach * reach);
    // SAFETY: as in `evaluate`
    let hist = unsafe { history.get_mut(k) };
    // one comparison (active and not kept), so that the compiler branches on the rare
    // outcome only
    if hist.active as u8 > keep as u8 {
        separate(hist, unsafe { force2.get_mut(k) });
    }
    let i = batch.len;
    batch.k[i] = k as u32;
    batch.a[i] = a as u32;
    batch.j[i] = j as u32;
    for (c, dc) in d.to_array().into_iter().enumerate() {
        batch.d[c][i] = dc;
    }
    batch.d2[i] = d2;
    batch.len += keep as usize;
    batch.len == BATCH
}

/// Evaluates the batched pairs in list order, adds their loads to their spheres and
/// empties the batch.
#[inline(always)]
fn finish(
    cx: &Ctx<'_>,
    batch: &mut Batch,
    history: &DisjointSlice<'_, PairHistory>,
    force2: &DisjointSlice<'_, DVec3>,
    broke: &mut usize,
) {
    if batch.len == 0 {
        return;
    }
    let s = &cx.s;
    let at = |v: &[DVec3], i: usize| unsafe { *v.get_unchecked(i) };
    // the bond model of the bonded lanes, if they all have the same one (`u16::MAX`: none
    // yet, `u16::MAX - 1`: several)
    let mut bond_model = u16::MAX;
    for i in 0..batch.len {
        let (k, a, j) = (batch.k[i] as usize, batch.a[i] as usize, batch.j[i] as usize);
        // SAFETY: `a` and `j` are slots and `k` a pair of this list (see `screen`); the
        // history is this task's (see `evaluate`)
        let (dv, w1, w2) = (at(s.velocity, j) - at(s.velocity, a), at(s.spin, a), at(s.spin, j));
        let h = unsafe { history.get(k) };
        let shear = h.linear.shear;
        batch.normal[i] = h.linear.normal;
        batch.active[i] = if h.active { 1.0 } else { 0.0 };
        // SAFETY: as in `screen`
        let (model, bond) = unsafe { (*cx.model.get_unchecked(k), *cx.bond.get_unchecked(k)) };
        batch.model[i] = model;
        let bonded = bond != NO_BOND && unsafe { *cx.status.get(bond as usize) } == BondStatus::Bonded;
        batch.bonded = (batch.bonded & !(1 << i)) | (bonded as u32) << i;
        batch.pb.is_bonded[i] = if bonded { 1.0 } else { 0.0 };
        if bonded {
            let bk = bond as usize;
            // SAFETY: as in `evaluate` (the bond is this pair's)
            let (bm, load) = unsafe { (*cx.bond_model.get_unchecked(bk), *cx.loads.get(bk)) };
            bond_model = match bond_model {
                u16::MAX => bm,
                b if b == bm || b == u16::MAX - 1 => b,
                b if same_but_strengths(cx.materials, b, bm) => b,
                _ => u16::MAX - 1,
            };
            if let Some(bp) = &cx.materials.model(bm).bond {
                (batch.pb.ten[i], batch.pb.coh[i]) = (bp.pb_ten, bp.pb_coh);
            }
            batch.pb.slot[i] = bond;
            batch.pb.normal[i] = load.normal;
            batch.pb.twist[i] = load.twist;
            for c in 0..3 {
                batch.pb.shear[c][i] = load.shear[c];
                batch.pb.bend[c][i] = load.bend[c];
            }
        }
        for c in 0..3 {
            batch.dv[c][i] = dv[c];
            batch.w1[c][i] = w1[c];
            batch.w2[c][i] = w2[c];
            batch.shear[c][i] = shear[c];
        }
        unsafe {
            batch.r1[i] = *s.radius.get_unchecked(a);
            batch.r2[i] = *s.radius.get_unchecked(j);
            batch.m1[i] = *s.mass.get_unchecked(a);
            batch.m2[i] = *s.mass.get_unchecked(j);
        }
    }
    batch.lanes(cx.dt);
    batch.done = 0;
    let model = batch.model[0];
    let law = &cx.materials.model(model).law;
    // one law for all lanes: the same model, or models with the same law (a layered bed's
    // pairs across a layer boundary have their own model but the same linear part)
    if batch.model[..batch.len].iter().all(|&m| m == model || cx.materials.model(m).law == *law) {
        if let ContactLaw::Linear(lp) = law {
            // the bonded lanes' bond in lanes too when their bond models differ at most in
            // their strengths (per lane, `BondBatch::ten`, `coh`)
            let bond = (bond_model < u16::MAX - 1)
                .then(|| cx.materials.model(bond_model).bond)
                .flatten()
                .map(|p| BondLanes { p, tan_fa: p.pb_fa.tan() });
            batch.linear(lp, bond.as_ref(), cx.dt);
        }
    }
    // End 1's sums stay in `acc` while the batch walks one end-1 group (its pairs are
    // consecutive): no other pair of the group has that sphere as end 2, so the sums are
    // those of adding to memory pair by pair, bit for bit, without a store and a reload
    // per pair. They go back to memory before the next group's pairs, whose end 2 may be
    // this end 1.
    let mut held = usize::MAX;
    let mut acc = PairSums::default();
    for i in 0..batch.len {
        let (k, a, j) = (batch.k[i] as usize, batch.a[i] as usize, batch.j[i] as usize);
        // SAFETY: as in `evaluate`
        let (hist, out) = unsafe { (history.get_mut(k), force2.get_mut(k)) };
        let (f2, t1, t2) = if batch.done >> i & 1 == 1 {
            let shear = Batch::vec(&batch.new_shear, i);
            let slip = batch.slip >> i & 1 == 1;
            *hist = PairHistory { linear: LinearState { normal: batch.fnorm[i], shear }, slip, active: true };
            if batch.bonded >> i & 1 == 1 {
                bond_done(cx, batch, i, broke);
            }
            let f2 = Batch::vec(&batch.f2, i);
            if cx.record {
                *out = f2;
            }
            (f2, Batch::vec(&batch.t1, i), Batch::vec(&batch.t2, i))
        } else {
            pair(cx, batch, i, hist, out, broke)
        };
        // SAFETY: no other task of this colour touches spheres `a` and `j` (`evaluate`)
        unsafe {
            if a != held {
                if held != usize::MAX {
                    *cx.sums.get_mut(held) = acc;
                }
                (held, acc) = (a, *cx.sums.get(a));
            }
            let m = if cx.track { f2.length() } else { 0.0 };
            acc.force -= f2;
            acc.torque += t1;
            acc.magnitude += m;
            debug_assert_ne!(j, held);
            let sj = cx.sums.get_mut(j);
            sj.force += f2;
            sj.torque += t2;
            sj.magnitude += m;
        }
    }
    if held != usize::MAX {
        // SAFETY: as above
        unsafe { *cx.sums.get_mut(held) = acc };
    }
    batch.len = 0;
}

/// Whether bond models `a` and `b` have the same parallel bond but for the tensile and
/// shear strengths (which the lanes take per lane).
#[inline]
fn same_but_strengths(materials: &MaterialTable, a: u16, b: u16) -> bool {
    match (&materials.model(a).bond, &materials.model(b).bond) {
        (Some(p), Some(q)) => {
            BondParams { pb_ten: 0.0, pb_coh: 0.0, ..*p } == BondParams { pb_ten: 0.0, pb_coh: 0.0, ..*q }
        }
        _ => false,
    }
}

/// Stores the load of bonded lane `i` whose bond ran in lanes, or breaks the bond.
#[inline(always)]
fn bond_done(cx: &Ctx<'_>, batch: &Batch, i: usize, broke: &mut usize) {
    let bk = batch.pb.slot[i] as usize;
    // SAFETY: as in `evaluate`
    let load = unsafe { cx.loads.get_mut(bk) };
    let failure = if batch.pb.failed_tension >> i & 1 == 1 {
        Failure::Tension
    } else if batch.pb.failed_shear >> i & 1 == 1 {
        Failure::Shear
    } else {
        *load = BondLoad {
            normal: batch.pb.normal[i],
            shear: Batch::vec(&batch.pb.shear, i),
            twist: batch.pb.twist[i],
            bend: Batch::vec(&batch.pb.bend, i),
        };
        return;
    };
    *load = BondLoad::default();
    // SAFETY: as in `evaluate`
    unsafe {
        *cx.status.get_mut(bk) = match failure {
            Failure::Tension => BondStatus::BrokenTension,
            Failure::Shear => BondStatus::BrokenShear,
        };
        *cx.fresh.get_mut(bk) = Some(failure);
    }
    *broke += 1;
}

/// Batched pair `i`: writes the force on end 2 to `out` and returns it with the torques on
/// end 1 and end 2 (zero for a pair apart).
#[inline(always)]
fn pair(
    cx: &Ctx<'_>,
    batch: &Batch,
    i: usize,
    hist: &mut PairHistory,
    out: &mut DVec3,
    broke: &mut usize,
) -> (DVec3, DVec3, DVec3) {
    let k = batch.k[i] as usize;
    // SAFETY: as in `screen`
    let (model, bond) = unsafe { (*cx.model.get_unchecked(k), *cx.bond.get_unchecked(k)) };
    let m = cx.materials.model(model);
    let rgap = m.law.rgap();
    let bk = bond as usize;
    // read from the bond's status when the batch was filled (`finish`)
    let bonded = batch.bonded >> i & 1 == 1;
    let (r1, r2, gap) = (batch.r1[i], batch.r2[i], batch.gap[i]);
    if !(gap - rgap <= 0.0 || bonded) {
        separate(hist, out);
        return (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    }
    let normal = Batch::vec(&batch.n, i);
    let g = Touch { normal, gap, point: DVec3::ZERO };
    let dt = cx.dt;
    // the stored shear carried with the contact plane: the previous normal comes from the
    // positions before this step's move (a pair needs no stored normal: x(n−1) = x(n) −
    // v(n−½)Δt to round-off)
    // the history is updated in a local copy and written back once: a store of the
    // carried shear read back at once by the law would wait on the store buffer
    let mut h = *hist;
    let mut carry = None;
    if h.active {
        let n_prev = Batch::vec(&batch.n_prev, i);
        let wide = batch.wide >> i & 1 == 1;
        let c = if wide {
            PlaneCarry::new(n_prev, normal, batch.spin_angle[i])
        } else {
            let (c, cd, ck) = (Batch::vec(&batch.c, i), batch.cd[i], batch.ck[i]);
            PlaneCarry::from_parts(c, cd, ck, batch.cos[i], batch.sin[i], batch.spin_angle[i], normal)
        };
        h.linear.shear = if wide { c.apply(h.linear.shear) } else { Batch::vec(&batch.carried, i) };
        carry = Some(c);
    }
    // the contact point lies on the line of centres, `l1` from end 1 and `l2` from end 2,
    // so each lever arm is a multiple of the normal: one cross product gives the relative
    // velocity's spin part (`Batch::lanes`), another both torques
    let half_gap = 0.5 * g.gap;
    let (l1, l2) = (r1 + half_gap, r2 + half_gap);
    let pieces = Pieces { r1, r2, inertial_mass: batch.m_eff[i] };
    let (vn, vs) = (batch.vn[i], Batch::vec(&batch.vs, i));
    let r = resolve_split(&m.law, pieces, &g, carry, vn, vs, dt, bonded, &mut h);
    *hist = h;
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
        let (kbn, kbs) = bp.stiffness_for(r1, r2);
        let sec = bp.section(r1, r2);
        let (w1, w2) = (Batch::vec(&batch.w1, i), Batch::vec(&batch.w2, i));
        match parallel_bond::update(bp, kbn, kbs, &sec, g.normal, r.dn, r.ds, (w2 - w1) * dt, load) {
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
    if cx.record {
        *out = f2;
    }
    (f2, -(nf * l1) - moment2, moment2 - nf * l2)
}

/// An inactive pair carries no history and no load (PFC `resetForcesAndMoments`). The
/// load is zeroed once, when the pair opens, to spare memory traffic; also on a step that
/// keeps no pair forces, so that a later step that keeps them shows zero for every pair
/// apart (a pair only carries a force while active).
#[inline]
fn separate(hist: &mut PairHistory, out: &mut DVec3) {
    if hist.active {
        *hist = PairHistory::default();
        *out = DVec3::ZERO;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Batch::linear` gives, lane for lane and bit for bit, what `resolve_split` (the
    /// scalar law) and `pair`'s torques give, for every lin_mode and dp_mode, with and
    /// without dashpots, on contacts forming, sliding, sticking and opening.
    #[test]
    fn the_linear_law_in_lanes_is_the_scalar_law_bit_for_bit() {
        let mut seed = 11u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let dt = 1e-5;
        let mut checked = [0usize; 2];
        for case in 0..64 {
            let mut lp = LinearParams::stiff(1e5 * (0.5 + rnd()), 1e5 * (0.5 + rnd()));
            // deformability stiffness too (k_n from the radii, lane by lane), both forms,
            // with and without a shear stiffness
            let kratio = if case % 4 == 0 { 0.0 } else { 1.0 + rnd() };
            match case % 3 {
                1 => lp.stiffness = LinearStiffness::Deformability { emod: 1.3e7 * (0.5 + rnd()), kratio },
                2 => lp.stiffness = LinearStiffness::DeformabilityEq63 { emod: 5e6 * (0.5 + rnd()), kratio },
                _ => {}
            }
            lp.fric = if case % 5 == 0 { 0.0 } else { rnd() };
            lp.rgap = if case % 3 == 0 { 1e-4 * rnd() } else { 0.0 };
            lp.lin_mode = if case % 2 == 0 { LinMode::Absolute } else { LinMode::Incremental };
            lp.dp_mode = (case / 2 % 4) as u8;
            lp.dp_nratio = if case / 8 % 2 == 0 { 0.3 * rnd() } else { 0.0 };
            lp.dp_sratio = if case / 16 % 2 == 0 { 0.3 * rnd() } else { 0.0 };
            let mut b = Batch::new();
            b.len = BATCH;
            for i in 0..BATCH {
                let n = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                let (r1, r2) = (5e-3 * (0.5 + rnd()), 5e-3 * (0.5 + rnd()));
                // overlaps up to 2e-4 m, some gaps open
                let gap = 2e-4 * (rnd() - 0.85);
                let u = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0;
                let vn = u.dot(n);
                let vs = u - n * vn;
                let (m1, m2) = (1e-3 * (0.5 + rnd()), 1e-3 * (0.5 + rnd()));
                let active = rnd() < 0.7;
                let stored =
                    if active { (DVec3::new(rnd(), rnd(), rnd()) - 0.5) * 40.0 } else { DVec3::ZERO };
                let carried = if active { stored - n * stored.dot(n) } else { DVec3::new(7.0, 7.0, 7.0) };
                for c in 0..3 {
                    b.n[c][i] = n[c];
                    b.vs[c][i] = vs[c];
                    b.shear[c][i] = stored[c];
                    b.carried[c][i] = carried[c];
                }
                b.vn[i] = vn;
                b.gap[i] = gap;
                b.r1[i] = r1;
                b.r2[i] = r2;
                b.m_eff[i] = m1 * m2 / (m1 + m2);
                b.active[i] = if active { 1.0 } else { 0.0 };
                b.normal[i] = if active { 10.0 * rnd() } else { 0.0 };
            }
            b.wide = 0b0100;
            b.bonded = 0b1000;
            b.pb.is_bonded[3] = 1.0;
            b.linear(&lp, None, dt);
            let law = ContactLaw::Linear(lp);
            for i in 0..BATCH {
                let done = b.done >> i & 1 == 1;
                let touching = b.gap[i] - lp.rgap <= 0.0;
                assert_eq!(done, touching && i != 2 && i != 3, "case {case} lane {i}");
                if !done {
                    continue;
                }
                checked[(b.active[i] == 1.0) as usize] += 1;
                let normal = Batch::vec(&b.n, i);
                let active = b.active[i] == 1.0;
                let linear = LinearState {
                    normal: b.normal[i],
                    shear: if active { Batch::vec(&b.carried, i) } else { Batch::vec(&b.shear, i) },
                };
                let mut h = PairHistory { linear, slip: false, active };
                // any carry: only whether there is one matters to the law
                let carry = active.then(|| PlaneCarry::new(normal, normal, 0.0));
                let t = Touch { normal, gap: b.gap[i], point: DVec3::ZERO };
                let pieces = Pieces { r1: b.r1[i], r2: b.r2[i], inertial_mass: b.m_eff[i] };
                let r =
                    resolve_split(&law, pieces, &t, carry, b.vn[i], Batch::vec(&b.vs, i), dt, false, &mut h);
                let bits = |v: DVec3| v.to_array().map(f64::to_bits);
                assert_eq!(h.linear.normal.to_bits(), b.fnorm[i].to_bits(), "case {case} lane {i}: normal");
                assert_eq!(
                    bits(h.linear.shear),
                    bits(Batch::vec(&b.new_shear, i)),
                    "case {case} lane {i}: shear"
                );
                assert_eq!(h.slip, b.slip >> i & 1 == 1, "case {case} lane {i}: slip");
                assert_eq!(bits(r.force2), bits(Batch::vec(&b.f2, i)), "case {case} lane {i}: force");
                let half_gap = 0.5 * b.gap[i];
                let (l1, l2) = (b.r1[i] + half_gap, b.r2[i] + half_gap);
                let nf = normal.cross(r.force2);
                assert_eq!(
                    bits(-(nf * l1) - DVec3::ZERO),
                    bits(Batch::vec(&b.t1, i)),
                    "case {case} lane {i}: t1"
                );
                assert_eq!(
                    bits(DVec3::ZERO - nf * l2),
                    bits(Batch::vec(&b.t2, i)),
                    "case {case} lane {i}: t2"
                );
            }
        }
        // both kinds of contact were compared, in numbers
        assert!(checked[0] > 50 && checked[1] > 100, "{checked:?}");
    }

    /// Batches built from raw pairs by `Batch::lanes`, then `Batch::linear` with a
    /// parallel bond, give lane for lane and bit for bit what the scalar path of `pair`
    /// gives: `PlaneCarry::new` for the carries, `resolve_split` for the law, the bond's
    /// load carried and `parallel_bond::update`, the torques with the bond's moment; and
    /// the same failures (tension, shear, none) for bonds near their strengths, with
    /// fixed and deformability bond stiffness and φ̄ zero or not.
    #[test]
    fn the_parallel_bond_in_lanes_is_the_scalar_bond_bit_for_bit() {
        fn v3(rnd: &mut impl FnMut() -> f64, s: f64) -> DVec3 {
            DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * s
        }
        let mut seed = 29u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let dt = 1e-5;
        let mut outcomes = [0usize; 4]; // unbonded, intact, tension, shear
        for case in 0..48 {
            let mut lp = LinearParams::stiff(1e5 * (0.5 + rnd()), 1e5 * (0.5 + rnd()));
            // deformability stiffness too (k_n from the radii, lane by lane), both forms,
            // with and without a shear stiffness
            let kratio = if case % 4 == 0 { 0.0 } else { 1.0 + rnd() };
            match case % 3 {
                1 => lp.stiffness = LinearStiffness::Deformability { emod: 1.3e7 * (0.5 + rnd()), kratio },
                2 => lp.stiffness = LinearStiffness::DeformabilityEq63 { emod: 5e6 * (0.5 + rnd()), kratio },
                _ => {}
            }
            lp.fric = rnd();
            lp.rgap = if case % 3 == 0 { 1e-4 * rnd() } else { 0.0 };
            lp.lin_mode = if case % 2 == 0 { LinMode::Absolute } else { LinMode::Incremental };
            lp.dp_mode = (case / 2 % 4) as u8;
            lp.dp_nratio = if case / 8 % 2 == 0 { 0.3 * rnd() } else { 0.0 };
            lp.dp_sratio = if case / 16 % 2 == 0 { 0.3 * rnd() } else { 0.0 };
            let bp = BondParams {
                stiffness: if case % 4 < 2 {
                    BondStiffness::Fixed { pb_kn: 1e9 * (0.5 + rnd()), pb_ks: 1e9 * (0.5 + rnd()) }
                } else {
                    BondStiffness::Deformability { pb_emod: 1e7 * (0.5 + rnd()), pb_kratio: 1.0 + rnd() }
                },
                pb_rmul: 0.5 + 0.5 * rnd(),
                pb_mcf: rnd(),
                pb_ten: 5e4,
                pb_coh: 5e4,
                pb_fa: if case % 5 == 0 { 0.0 } else { 0.6 * rnd() },
            };
            let mut b = Batch::new();
            b.len = BATCH - (case % 3);
            let mut stored = [BondLoad::default(); BATCH];
            for i in 0..BATCH {
                let n = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                let (r1, r2) = (5e-3 * (0.5 + rnd()), 5e-3 * (0.5 + rnd()));
                let d = n * (r1 + r2 + 2e-4 * (rnd() - 0.8));
                let dv = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.2;
                let (mut w1, mut w2) = (v3(&mut rnd, 100.0), v3(&mut rnd, 100.0));
                if i == 5 {
                    // spins about the normal too fast for the series (pair by pair)
                    (w1, w2) = (w1 + n * 300.0, w2 + n * 300.0);
                }
                let active = rnd() < 0.8;
                let shear = if active { (DVec3::new(rnd(), rnd(), rnd()) - 0.5) * 4.0 } else { DVec3::ZERO };
                for c in 0..3 {
                    b.d[c][i] = d[c];
                    b.dv[c][i] = dv[c];
                    b.w1[c][i] = w1[c];
                    b.w2[c][i] = w2[c];
                    b.shear[c][i] = shear[c];
                }
                b.d2[i] = d.length_squared();
                (b.r1[i], b.r2[i]) = (r1, r2);
                (b.m1[i], b.m2[i]) = (1e-3 * (0.5 + rnd()), 1e-3 * (0.5 + rnd()));
                b.active[i] = if active { 1.0 } else { 0.0 };
                b.normal[i] = if active { rnd() } else { 0.0 };
                let bonded = i % 4 != 1;
                b.bonded |= (bonded as u32) << i;
                b.pb.is_bonded[i] = if bonded { 1.0 } else { 0.0 };
                // each lane its own strengths (a layered bed's bonds), ±30 % about 5e4 Pa
                (b.pb.ten[i], b.pb.coh[i]) = (5e4 * (0.7 + 0.6 * rnd()), 5e4 * (0.7 + 0.6 * rnd()));
                // bond stresses up to about twice the strengths
                let area = std::f64::consts::PI * (bp.pb_rmul * r1.min(r2)).powi(2);
                let load = if bonded {
                    let nf = 5e4 * area;
                    BondLoad {
                        normal: nf * 2.0 * (rnd() - 0.7),
                        shear: v3(&mut rnd, nf * 2.0),
                        twist: nf * 1e-3 * (rnd() - 0.5),
                        bend: v3(&mut rnd, nf * 1e-3),
                    }
                } else {
                    BondLoad { normal: 7.0, ..Default::default() }
                };
                stored[i] = load;
                b.pb.normal[i] = load.normal;
                b.pb.twist[i] = load.twist;
                for c in 0..3 {
                    b.pb.shear[c][i] = load.shear[c];
                    b.pb.bend[c][i] = load.bend[c];
                }
            }
            b.lanes(dt);
            assert_eq!(b.wide & (1 << 5), 1 << 5, "case {case}: lane 5 is wide");
            b.linear(&lp, Some(&BondLanes { p: bp, tan_fa: bp.pb_fa.tan() }), dt);
            let law = ContactLaw::Linear(lp);
            for i in 0..b.len {
                let bonded = b.bonded >> i & 1 == 1;
                let touching = b.gap[i] - lp.rgap <= 0.0;
                let done = b.done >> i & 1 == 1;
                assert_eq!(done, (touching || bonded) && i != 5, "case {case} lane {i}");
                if !done {
                    continue;
                }
                // the scalar path of `pair`
                let normal = Batch::vec(&b.n, i);
                let active = b.active[i] == 1.0;
                let linear = LinearState { normal: b.normal[i], shear: Batch::vec(&b.shear, i) };
                let mut h = PairHistory { linear, slip: false, active };
                let mut carry = None;
                if active {
                    let c = PlaneCarry::new(Batch::vec(&b.n_prev, i), normal, b.spin_angle[i]);
                    h.linear.shear = c.apply(h.linear.shear);
                    carry = Some(c);
                }
                let t = Touch { normal, gap: b.gap[i], point: DVec3::ZERO };
                let (r1, r2) = (b.r1[i], b.r2[i]);
                let pieces = Pieces { r1, r2, inertial_mass: b.m_eff[i] };
                let (vn, vs) = (b.vn[i], Batch::vec(&b.vs, i));
                let r = resolve_split(&law, pieces, &t, carry, vn, vs, dt, bonded, &mut h);
                let mut f2 = r.force2;
                let mut moment2 = DVec3::ZERO;
                let mut load = stored[i];
                let mut failure = None;
                if bonded {
                    if let Some(c) = &r.carry {
                        load.shear = c.apply(load.shear);
                        load.bend = c.apply(load.bend);
                    }
                    let (kbn, kbs) = bp.stiffness_for(r1, r2);
                    let sec = bp.section(r1, r2);
                    let (w1, w2) = (Batch::vec(&b.w1, i), Batch::vec(&b.w2, i));
                    let bp = BondParams { pb_ten: b.pb.ten[i], pb_coh: b.pb.coh[i], ..bp };
                    failure = parallel_bond::update(
                        &bp,
                        kbn,
                        kbs,
                        &sec,
                        normal,
                        r.dn,
                        r.ds,
                        (w2 - w1) * dt,
                        &mut load,
                    );
                    if failure.is_none() {
                        f2 += normal * load.normal + load.shear;
                        moment2 = normal * load.twist + load.bend;
                    }
                }
                let half_gap = 0.5 * b.gap[i];
                let (l1, l2) = (r1 + half_gap, r2 + half_gap);
                let nf = normal.cross(f2);
                let bits = |v: DVec3| v.to_array().map(f64::to_bits);
                let at = format!("case {case} lane {i}");
                assert_eq!(h.linear.normal.to_bits(), b.fnorm[i].to_bits(), "{at}: normal");
                assert_eq!(bits(h.linear.shear), bits(Batch::vec(&b.new_shear, i)), "{at}: shear");
                assert_eq!(h.slip, b.slip >> i & 1 == 1, "{at}: slip");
                assert_eq!(bits(f2), bits(Batch::vec(&b.f2, i)), "{at}: force");
                assert_eq!(bits(-(nf * l1) - moment2), bits(Batch::vec(&b.t1, i)), "{at}: t1");
                assert_eq!(bits(moment2 - nf * l2), bits(Batch::vec(&b.t2, i)), "{at}: t2");
                let lanes_failure = match (b.pb.failed_tension >> i & 1, b.pb.failed_shear >> i & 1) {
                    (0, 0) => None,
                    (1, 0) => Some(Failure::Tension),
                    (0, 1) => Some(Failure::Shear),
                    _ => panic!("{at}: failed twice"),
                };
                assert_eq!(failure, lanes_failure, "{at}: failure");
                outcomes[match (bonded, failure) {
                    (false, _) => 0,
                    (true, None) => 1,
                    (true, Some(Failure::Tension)) => 2,
                    (true, Some(Failure::Shear)) => 3,
                }] += 1;
                if bonded && failure.is_none() {
                    assert_eq!(load.normal.to_bits(), b.pb.normal[i].to_bits(), "{at}: bond normal");
                    assert_eq!(bits(load.shear), bits(Batch::vec(&b.pb.shear, i)), "{at}: bond shear");
                    assert_eq!(load.twist.to_bits(), b.pb.twist[i].to_bits(), "{at}: bond twist");
                    assert_eq!(bits(load.bend), bits(Batch::vec(&b.pb.bend, i)), "{at}: bond bend");
                }
            }
        }
        // every outcome was compared, in numbers
        assert!(outcomes.iter().all(|&c| c > 30), "{outcomes:?}");
    }
}
