//! The automatic timestep (PHYSICS.md §4.3): per body √(m/Σk) and √(I/Σk_rot) over the
//! contacts touching now, with one rule for a body that touches nothing
//! (`free_body_model`), shared by spheres, capsules and the expected-runtime estimate.
//!
//! Hertz–Mindlin contacts add their tangent stiffnesses S_n, S_t at the current overlap;
//! since those vanish as a contact forms, every body of a material in a Hertz pair also
//! caps its step at `RAYLEIGH_FRACTION` of the Rayleigh time (0.2 T_R with the default
//! safety factor 0.8, EDEM's usual choice), so a contact forming between two renewals
//! cannot outrun the step.
//!
//! A contact that is listed (within the skin) but not touching yet may touch before the
//! next renewal, so it bounds the step of its bodies as if it were their only contact
//! (`ListedLimit` for spheres, `capsule_single_step` for residue pieces): a sphere or a
//! piece nearing a stiff tool (1e8 N/m) gets the tool's step at the list build that finds
//! the tool, before the first contact, not up to 50 steps later.
//! Lists are rebuilt before anything can move the skin's half, so no contact forms
//! without having been listed at a renewal (PHYSICS.md §4.1 step 7, §4.3).

use crate::body::{Capsules, Spheres, Wall};
use crate::bonds::{BondStatus, Bonds};
use crate::contact::capsule::{CapsuleContacts, MAX_CAPSULE_WALL_CONTACTS};
use crate::contact::eval::{capsules as capsule_eval, sphere_walls};
use crate::contact::narrow::{capsule_capsule, capsule_sphere};
use crate::contact::{PairList, WallContacts, MAX_WALL_CONTACTS, NO_BOND};
use crate::law::hertz_mindlin;
use crate::law::linear::damped_stiffness;
use crate::material::{ContactLaw, MaterialId, MaterialTable};

/// Fraction of the Rayleigh time a body of a Hertz pair may step (before the safety factor).
pub const RAYLEIGH_FRACTION: f64 = 0.25;

/// The stiffness-based critical timestep before the safety factor, and the body that
/// limits it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticalStep {
    pub dt: f64,
    /// Slot of the limiting sphere (`usize::MAX` when there are none, or a capsule limits).
    pub slot: usize,
}

/// The bodies the estimate looks at.
#[derive(Clone, Copy)]
pub struct Bodies<'a> {
    pub spheres: &'a Spheres,
    pub capsules: &'a Capsules,
    pub walls: &'a [Wall],
    pub materials: &'a MaterialTable,
}

/// The contact lists the estimate looks at.
#[derive(Clone, Copy)]
pub struct Contacts<'a> {
    pub pairs: &'a PairList,
    pub bonds: &'a Bonds,
    pub walls: &'a WallContacts,
    pub capsules: &'a CapsuleContacts,
    pub anchors: &'a crate::anchors::Anchors,
}

/// Caller-owned stiffness sums (no allocation in the step loop): per sphere translation
/// and rotation; per capsule translation, tumbling, axial spin.
pub type Scratch = (Vec<f64>, Vec<f64>, Vec<[f64; 3]>);

/// (translational k_n + k_s, shear k_s) of one contact of `law` at gap `gap`, dashpot
/// penalty `k/(√(1+ζ²) − ζ)²` included.
#[inline]
pub fn contact_stiffness(law: &ContactLaw, r1: f64, r2: f64, gap: f64) -> (f64, f64) {
    match law {
        ContactLaw::Linear(lp) => {
            let (kn, ks) = lp.stiffness_for(r1, r2);
            let ks = damped_stiffness(ks, lp.dp_sratio);
            (damped_stiffness(kn, lp.dp_nratio) + ks, ks)
        }
        ContactLaw::HertzMindlin(hp) => hertz_mindlin::timestep_stiffness(hp, r1, r2, -gap),
    }
}

/// The stiffest model (by `k`, first on ties) between `material` and any material.
pub fn stiffest_model(mats: &MaterialTable, material: MaterialId, k: impl Fn(u16) -> f64) -> Option<u16> {
    let mut best: Option<(u16, f64)> = None;
    for o in 0..mats.len() as MaterialId {
        if let Some(i) = mats.model_index(material, o) {
            let ki = k(i);
            if best.map_or(ki > 0.0, |(_, kb)| ki > kb) {
                best = Some((i, ki));
            }
        }
    }
    best.map(|(i, _)| i)
}

/// The one free-body rule: a body touching nothing is taken to touch one body of its own
/// kind, through its material's model with itself when there is one, else through the
/// stiffest model of its material, so a loose cloud still gets a safe step.
pub fn free_body_model(mats: &MaterialTable, material: MaterialId, k: impl Fn(u16) -> f64) -> Option<u16> {
    mats.model_index(material, material).or_else(|| stiffest_model(mats, material, k))
}

/// `RAYLEIGH_FRACTION` × the shortest Rayleigh time of a body of radius `r` over the
/// Hertz–Mindlin models of its material (∞ when it has none).
pub fn rayleigh_cap(mats: &MaterialTable, material: MaterialId, r: f64) -> f64 {
    let rho = mats.get(material).density;
    let mut t = f64::INFINITY;
    for o in 0..mats.len() as MaterialId {
        if let Some(i) = mats.model_index(material, o) {
            if let ContactLaw::HertzMindlin(hp) = &mats.model(i).law {
                t = t.min(RAYLEIGH_FRACTION * hp.rayleigh_time(r, rho));
            }
        }
    }
    t
}

/// Whether any pair uses Hertz–Mindlin (the Rayleigh caps are skipped otherwise).
fn any_hertz(mats: &MaterialTable) -> bool {
    mats.models().iter().any(|m| matches!(m.law, ContactLaw::HertzMindlin(_)))
}

/// Critical step of a sphere of mass `m`, inertia `inertia`, radius `r` with one contact
/// of stiffness `(k_lin, k_shear)` (∞ without stiffness).
#[inline]
fn single_contact_step(m: f64, inertia: f64, r: f64, (k_lin, k_shear): (f64, f64)) -> f64 {
    let t = if k_lin > 0.0 { (m / k_lin).sqrt() } else { f64::INFINITY };
    let rot = k_shear * r * r;
    t.min(if rot > 0.0 { (inertia / rot).sqrt() } else { f64::INFINITY })
}

/// The step a single contact of stiffness `(k_lin, k_shear)` allows capsule `c`: its
/// translation, its tumbling with the contact at an end (lever half length + radius, the
/// longest) and its spin about its axis — the free-body rule of the capsule estimate.
fn capsule_single_step(caps: &Capsules, c: usize, (k_lin, k_shear): (f64, f64)) -> f64 {
    let rc = caps.radius[c];
    let lever = caps.half_length[c] + rc;
    let bound = |i: f64, k: f64| if k > 0.0 { (i / k).sqrt() } else { f64::INFINITY };
    bound(caps.mass[c], k_lin)
        .min(bound(caps.inertia_transverse[c], k_lin * lever * lever))
        .min(bound(caps.inertia_axial[c], k_shear * rc * rc))
}

/// The smallest step a listed, not yet touching contact allows one of its spheres, as
/// if it were that sphere's only contact (see the module docs), and that sphere's slot.
#[derive(Clone, Copy)]
struct ListedLimit {
    dt: f64,
    slot: usize,
}

impl ListedLimit {
    #[inline]
    fn add(&mut self, s: &Spheres, i: usize, k: (f64, f64)) {
        let dt = single_contact_step(s.mass[i], s.inertia[i], s.radius[i], k);
        if dt < self.dt {
            *self = ListedLimit { dt, slot: i };
        }
    }
}

/// PFC-style estimate: per body √(m/k_t) and √(I/k_r) with the stiffnesses of the
/// contacts touching now (gap ≤ rgap, or bonded) summed: `k_t = Σ(k_n + k_s)`,
/// `k_r = Σ k_s R² (+ bond k̄_s J̄ + k̄_n Ī)`, since only shear springs and bond moments
/// resist a sphere's spin; sphere and capsule contacts listed but not touching bound it as
/// a single contact each (`ListedLimit`, `capsule_single_step`). Right before the first
/// force evaluation too.
pub fn critical(b: Bodies<'_>, c: Contacts<'_>, scratch: &mut Scratch) -> CriticalStep {
    let (kt, kr, capsule_k) = scratch;
    let s = b.spheres;
    let mats = b.materials;
    let n = s.len();
    kt.clear();
    kt.resize(n, 0.0);
    kr.clear();
    kr.resize(n, 0.0);
    let mut listed = ListedLimit { dt: f64::INFINITY, slot: usize::MAX };
    let p = c.pairs;
    for k in 0..p.len() {
        let (i, j) = (p.end1[k] as usize, p.end2[k] as usize);
        let gap = (s.position[j] - s.position[i]).length() - s.radius[i] - s.radius[j];
        let bonded = p.bond[k] != NO_BOND && c.bonds.status[p.bond[k] as usize] == BondStatus::Bonded;
        let law = &mats.model(p.model[k]).law;
        if gap > law.rgap() && !bonded {
            let stiffness = contact_stiffness(law, s.radius[i], s.radius[j], 0.0);
            listed.add(s, i, stiffness);
            listed.add(s, j, stiffness);
            continue;
        }
        let (k_lin, k_shear) = contact_stiffness(law, s.radius[i], s.radius[j], gap);
        for (b, r) in [(i, s.radius[i]), (j, s.radius[j])] {
            kt[b] += k_lin;
            kr[b] += k_shear * r * r;
        }
    }
    bond_stiffness(s, mats, c.bonds, kt, kr);
    let wc = c.walls;
    let mut gaps = [0.0; MAX_WALL_CONTACTS];
    for e in 0..wc.len() {
        let i = wc.sphere[e] as usize;
        let touching = sphere_walls::gaps_now(s, b.walls, mats, wc, e, &mut gaps);
        let law = &mats.model(wc.model[e]).law;
        if touching > 0 {
            let r = s.radius[i];
            let (k_lin, k_shear) = wall_stiffness(law, r, &gaps[..touching]);
            kt[i] += k_lin;
            kr[i] += k_shear * r * r;
        } else {
            listed.add(s, i, wall_stiffness(law, s.radius[i], &[0.0]));
        }
    }
    let mut capsule_dt = capsules(b, c.capsules, kt, kr, capsule_k);
    // an anchor bounds both its bodies as a single spring each (anchors are soft beside
    // the contacts: a bound, not a sum)
    let an = c.anchors;
    for a in (0..an.len()).filter(|&a| an.intact[a]) {
        let k = an.stiffness[a];
        capsule_dt = capsule_dt.min(capsule_single_step(b.capsules, an.capsule[a] as usize, (k, 0.0)));
        listed.add(s, an.sphere[a] as usize, (k, 0.0));
    }
    let hertz = any_hertz(mats);
    let mut best = CriticalStep { dt: capsule_dt, slot: usize::MAX };
    if listed.dt < best.dt {
        best = CriticalStep { dt: listed.dt, slot: listed.slot };
    }
    for i in 0..n {
        let (mut t, mut r) = (kt[i], kr[i]);
        let ri = s.radius[i];
        if t == 0.0 {
            let k = |m: u16| contact_stiffness(&mats.model(m).law, ri, ri, 0.0);
            if let Some(m) = free_body_model(mats, s.material[i], |m| k(m).0) {
                let (k_lin, k_shear) = k(m);
                t = k_lin;
                r = k_shear * ri * ri;
            }
        }
        let mut dt_i = f64::INFINITY;
        if t > 0.0 {
            dt_i =
                (s.mass[i] / t).sqrt().min(if r > 0.0 { (s.inertia[i] / r).sqrt() } else { f64::INFINITY });
        }
        if hertz {
            dt_i = dt_i.min(rayleigh_cap(mats, s.material[i], ri));
        }
        if dt_i < best.dt {
            best = CriticalStep { dt: dt_i, slot: i };
        }
    }
    best
}

/// Stiffness of `gaps.len()` contacts of one body with one wall.
#[inline]
fn wall_stiffness(law: &ContactLaw, r: f64, gaps: &[f64]) -> (f64, f64) {
    match law {
        ContactLaw::Linear(_) => {
            let n = gaps.len() as f64;
            let (k_lin, k_shear) = contact_stiffness(law, r, f64::INFINITY, 0.0);
            (n * k_lin, n * k_shear)
        }
        ContactLaw::HertzMindlin(_) => gaps.iter().fold((0.0, 0.0), |(a, b), &g| {
            let (k_lin, k_shear) = contact_stiffness(law, r, f64::INFINITY, g);
            (a + k_lin, b + k_shear)
        }),
    }
}

/// Adds every intact bond's stiffness to its spheres.
fn bond_stiffness(s: &Spheres, mats: &MaterialTable, bonds: &Bonds, kt: &mut [f64], kr: &mut [f64]) {
    for k in 0..bonds.len() {
        if bonds.status[k] != BondStatus::Bonded {
            continue;
        }
        let (i, j) = (bonds.end1[k] as usize, bonds.end2[k] as usize);
        let p = mats.model(bonds.model[k]).bond.expect("bonded model");
        let (kbn, kbs) = p.stiffness_for(s.radius[i], s.radius[j]);
        let sec = p.section(s.radius[i], s.radius[j]);
        let k_t = (kbn + kbs) * sec.area;
        let k_rot = kbs * sec.polar + kbn * sec.inertia;
        for (b, r) in [(i, s.radius[i]), (j, s.radius[j])] {
            kt[b] += k_t;
            kr[b] += kbs * sec.area * r * r + k_rot;
        }
    }
}

/// Critical timestep of the capsules (before the safety factor): translation √(m/Σk),
/// tumbling √(I_t/Σk·ℓ²) with ℓ the lever of each contact, axial spin √(I_a/Σk_s r²).
/// Also adds the capsule contacts to the spheres' stiffness sums `kt`, `kr`.
fn capsules(
    b: Bodies<'_>,
    cc: &CapsuleContacts,
    kt: &mut [f64],
    kr: &mut [f64],
    sums: &mut Vec<[f64; 3]>,
) -> f64 {
    let caps = b.capsules;
    if caps.is_empty() {
        return f64::INFINITY;
    }
    let (mats, s) = (b.materials, b.spheres);
    let nc = caps.len();
    sums.clear();
    sums.resize(nc, [0.0; 3]);
    // listed, not yet touching contacts bound the step as a single contact each, like
    // the spheres' (`ListedLimit`): a stiff tool sets Δt before the residue reaches it
    let mut listed = f64::INFINITY;
    let l = &cc.spheres;
    for k in 0..l.capsule.len() {
        let (c, j) = (l.capsule[k] as usize, l.sphere[k] as usize);
        let (p, q) = caps.ends(c);
        let t = capsule_sphere::touch(p, q, caps.radius[c], s.position[j], s.radius[j]);
        let law = &mats.model(l.model[k]).law;
        if t.gap > law.rgap() {
            let k = contact_stiffness(law, caps.radius[c], s.radius[j], 0.0);
            let sphere = single_contact_step(s.mass[j], s.inertia[j], s.radius[j], k);
            listed = listed.min(sphere).min(capsule_single_step(caps, c, k));
            continue;
        }
        let (k_lin, k_sh) = contact_stiffness(law, caps.radius[c], s.radius[j], t.gap);
        kt[j] += k_lin;
        kr[j] += k_sh * s.radius[j] * s.radius[j];
        sums[c][0] += k_lin;
        sums[c][1] += k_lin * (t.point - caps.position[c]).length_squared();
        sums[c][2] += k_sh * caps.radius[c] * caps.radius[c];
    }
    let l = &cc.pairs;
    for k in 0..l.a.len() {
        let (a, b) = (l.a[k] as usize, l.b[k] as usize);
        let t = capsule_capsule::touch(&capsule_eval::shape(caps, a), &capsule_eval::shape(caps, b));
        let law = &mats.model(l.model[k]).law;
        if t.gap > law.rgap() {
            let k = contact_stiffness(law, caps.radius[a], caps.radius[b], 0.0);
            listed = listed.min(capsule_single_step(caps, a, k)).min(capsule_single_step(caps, b, k));
            continue;
        }
        let (k_lin, k_sh) = contact_stiffness(law, caps.radius[a], caps.radius[b], t.gap);
        for c in [a, b] {
            sums[c][0] += k_lin;
            sums[c][1] += k_lin * (t.point - caps.position[c]).length_squared();
            sums[c][2] += k_sh * caps.radius[c] * caps.radius[c];
        }
    }
    let l = &cc.walls;
    let mut gaps = [0.0; MAX_CAPSULE_WALL_CONTACTS];
    for k in 0..l.capsule.len() {
        let c = l.capsule[k] as usize;
        let n = capsule_eval::wall_gaps_now(caps, b.walls, mats, l, k, &mut gaps);
        if n > 0 {
            let (k_lin, k_sh) = wall_stiffness(&mats.model(l.model[k]).law, caps.radius[c], &gaps[..n]);
            let lever = caps.half_length[c] + caps.radius[c];
            sums[c][0] += k_lin;
            sums[c][1] += k_lin * lever * lever;
            sums[c][2] += k_sh * caps.radius[c] * caps.radius[c];
        } else {
            let k = wall_stiffness(&mats.model(l.model[k]).law, caps.radius[c], &[0.0]);
            listed = listed.min(capsule_single_step(caps, c, k));
        }
    }
    let hertz = any_hertz(mats);
    let mut dt = listed;
    for c in 0..nc {
        let [mut t, mut r, mut a] = sums[c];
        let rc = caps.radius[c];
        if t == 0.0 {
            let k = |m: u16| contact_stiffness(&mats.model(m).law, rc, rc, 0.0);
            let (k_lin, k_sh) = free_body_model(mats, caps.material[c], |m| k(m).0).map_or((0.0, 0.0), k);
            let lever = caps.half_length[c] + rc;
            t = k_lin;
            r = k_lin * lever * lever;
            a = k_sh * rc * rc;
        }
        if t > 0.0 {
            dt = dt.min((caps.mass[c] / t).sqrt());
        }
        if r > 0.0 {
            dt = dt.min((caps.inertia_transverse[c] / r).sqrt());
        }
        if a > 0.0 {
            dt = dt.min((caps.inertia_axial[c] / a).sqrt());
        }
        if hertz {
            dt = dt.min(rayleigh_cap(mats, caps.material[c], rc));
        }
    }
    dt
}

/// The timestep the CLI's expected-runtime estimate assumes for packed soil in auto mode:
/// every sphere touching four bodies through the stiffest model of its material
/// (undamped k_n + k_s; Hertz pairs by their Rayleigh cap), times `safety`. ∞ without
/// spheres or stiffness.
pub fn packed_timestep(spheres: &Spheres, materials: &MaterialTable, safety: f64) -> f64 {
    let hertz = any_hertz(materials);
    let mut dt = f64::INFINITY;
    for k in 0..spheres.len() {
        dt = dt.min(packed_sphere_step(
            materials,
            spheres.material[k],
            spheres.radius[k],
            spheres.mass[k],
            hertz,
        ));
    }
    safety * dt
}

/// [`packed_timestep`] of one sphere of `material`, `radius` and `mass` that is not in the
/// world yet (the spheres of a stalk laid by a later stage), before the safety factor.
pub fn packed_sphere_timestep(
    materials: &MaterialTable,
    material: MaterialId,
    radius: f64,
    mass: f64,
) -> f64 {
    packed_sphere_step(materials, material, radius, mass, any_hertz(materials))
}

fn packed_sphere_step(materials: &MaterialTable, m: MaterialId, r: f64, mass: f64, hertz: bool) -> f64 {
    let undamped = |i: u16| match &materials.model(i).law {
        ContactLaw::Linear(lp) => {
            let (kn, ks) = lp.stiffness_for(r, r);
            kn + ks
        }
        ContactLaw::HertzMindlin(_) => 0.0,
    };
    let mut dt = f64::INFINITY;
    if let Some(i) = stiffest_model(materials, m, undamped) {
        dt = dt.min((mass / (4.0 * undamped(i))).sqrt());
    }
    if hertz {
        dt = dt.min(rayleigh_cap(materials, m, r));
    }
    dt
}
