//! The one step every contact takes, whatever its shapes: carry the stored shear with the
//! contact plane, split the relative motion into increments (PHYSICS.md §0.3), call the
//! pair's law, mark the contact active and (for slots with a stored normal) keep the
//! normal for the next step. Also the history hand-over between mesh features.

use crate::body::mesh::FeatureKey;
use crate::contact::narrow::Touch;
use crate::contact::{PairHistory, PairOut, WallSlot};
use crate::law::linear::{self, Increments};
use crate::law::{hertz_mindlin, PlaneCarry};
use crate::material::ContactLaw;
use glam::DVec3;

/// The two bodies of a contact as a law sees them: radii (`f64::INFINITY` for a wall)
/// and the inertial mass m₁m₂/(m₁+m₂) (the body's mass against a wall).
#[derive(Clone, Copy, Debug)]
pub struct Pieces {
    pub r1: f64,
    pub r2: f64,
    pub inertial_mass: f64,
}

/// What the shared step computed, for a bond evaluated in the same contact.
#[derive(Clone, Copy, Debug)]
pub struct Resolved {
    /// Force of the law on end 2.
    pub force2: DVec3,
    /// This step's carry of the contact plane (`None` on activation: nothing was stored),
    /// which a bond in the same contact applies to its own stored vectors.
    pub carry: Option<PlaneCarry>,
    pub dn: f64,
    pub ds: DVec3,
}

/// One step of one contact. `normal_prev` gives the previous normal (only asked for when
/// the contact was active); `u_rel`: velocity of end 2 minus end 1 at the contact point;
/// `spin_sum`: ω₁ + ω₂; `bonded`: an intact bond shares the contact.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn resolve(
    law: &ContactLaw,
    pieces: Pieces,
    t: &Touch,
    normal_prev: impl FnOnce() -> DVec3,
    u_rel: DVec3,
    spin_sum: DVec3,
    dt: f64,
    bonded: bool,
    hist: &mut PairHistory,
) -> Resolved {
    let mut carry = None;
    if hist.active {
        let c = PlaneCarry::new(normal_prev(), t.normal, 0.5 * spin_sum.dot(t.normal) * dt);
        hist.linear.shear = c.apply(hist.linear.shear);
        carry = Some(c);
    }
    resolve_carried(law, pieces, t, carry, u_rel, dt, bonded, hist)
}

/// The rest of `resolve` once the stored shear is carried into the new plane: `carry` is
/// this step's carry (`None`: the contact was inactive), already applied to
/// `hist.linear.shear`. For kernels that build the carries of several contacts at once.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn resolve_carried(
    law: &ContactLaw,
    pieces: Pieces,
    t: &Touch,
    carry: Option<PlaneCarry>,
    u_rel: DVec3,
    dt: f64,
    bonded: bool,
    hist: &mut PairHistory,
) -> Resolved {
    // relative velocity at the contact point: normal (opening +) and in-plane parts
    let vn = u_rel.dot(t.normal);
    resolve_split(law, pieces, t, carry, vn, u_rel - t.normal * vn, dt, bonded, hist)
}

/// `resolve_carried` with the relative velocity at the contact point already split into
/// its normal part `vn` (opening +) and its in-plane part `vs`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn resolve_split(
    law: &ContactLaw,
    pieces: Pieces,
    t: &Touch,
    carry: Option<PlaneCarry>,
    vn: f64,
    vs: DVec3,
    dt: f64,
    bonded: bool,
    hist: &mut PairHistory,
) -> Resolved {
    let just_activated = !hist.active;
    debug_assert_eq!(just_activated, carry.is_none());
    let inc = Increments::at(law.rgap() - t.gap, vn, vs, dt);
    let f = match law {
        ContactLaw::Linear(lp) => {
            let (kn, ks) = lp.stiffness_for(pieces.r1, pieces.r2);
            linear::update(lp, kn, ks, pieces.inertial_mass, &inc, just_activated, bonded, &mut hist.linear)
        }
        ContactLaw::HertzMindlin(hp) => {
            hertz_mindlin::update(hp, pieces.r1, pieces.r2, pieces.inertial_mass, &inc, &mut hist.linear)
        }
    };
    hist.slip = f.slip;
    hist.active = true;
    Resolved { force2: t.normal * f.normal + f.shear, carry, dn: inc.dn, ds: inc.ds }
}

/// `resolve` for a contact slot that stores its normal (walls, capsules: their previous
/// pose is not kept). Returns the force on end 2.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn resolve_slot(
    law: &ContactLaw,
    pieces: Pieces,
    t: &Touch,
    u_rel: DVec3,
    spin_sum: DVec3,
    dt: f64,
    slot: &mut WallSlot,
) -> DVec3 {
    let prev = slot.normal_prev;
    let r = resolve(law, pieces, t, || prev, u_rel, spin_sum, dt, false, &mut slot.history);
    slot.normal_prev = t.normal;
    r.force2
}

/// An inactive contact carries no history and no force (PFC `resetForcesAndMoments`).
/// Outputs are zeroed once, when the contact opens, to spare memory traffic.
#[inline]
pub fn separate(hist: &mut PairHistory, out: &mut PairOut) {
    if hist.active {
        *hist = PairHistory::default();
        *out = PairOut::default();
    }
}

/// `separate` for a slot with a stored normal.
#[inline]
pub fn separate_slot(slot: &mut WallSlot, out: &mut PairOut) {
    if slot.history.active {
        *slot = WallSlot::default();
        *out = PairOut::default();
    }
}

/// Most contacts of one body with one wall the hand-over handles (a capsule's 4).
pub const MAX_HAND_OVER: usize = 4;

/// One side of a hand-over: per contact its mesh feature, its body part (a capsule end or
/// its interior; always 0 for a sphere) and its normal.
#[derive(Clone, Copy)]
pub struct Features<'a> {
    pub keys: &'a [FeatureKey],
    pub parts: &'a [u8],
    pub normals: &'a [DVec3],
}

/// Which old contact each new wall hit continues (PHYSICS.md §6.4): first the one on the
/// same feature with the same body part; the others then take the remaining old contacts
/// of their part by nearest normal (largest n̂_old·n̂_new first, ties to the lower index),
/// so a contact sliding onto a neighbouring feature (face → edge → face) keeps its
/// history, also while the body has several contacts. Each old contact goes to at most one
/// new one; `None`: a fresh contact.
pub fn hand_over(old: Features<'_>, new: Features<'_>) -> [Option<usize>; MAX_HAND_OVER] {
    let (no, nn) = (old.keys.len().min(MAX_HAND_OVER), new.keys.len().min(MAX_HAND_OVER));
    let mut from = [None; MAX_HAND_OVER];
    let mut taken = [false; MAX_HAND_OVER];
    for h in 0..nn {
        if let Some(o) =
            (0..no).find(|&o| !taken[o] && old.keys[o] == new.keys[h] && old.parts[o] == new.parts[h])
        {
            from[h] = Some(o);
            taken[o] = true;
        }
    }
    loop {
        let mut best: Option<(f64, usize, usize)> = None;
        for h in (0..nn).filter(|&h| from[h].is_none()) {
            for o in (0..no).filter(|&o| !taken[o] && old.parts[o] == new.parts[h]) {
                let d = old.normals[o].dot(new.normals[h]);
                if best.map_or(true, |(bd, _, _)| d > bd) {
                    best = Some((d, h, o));
                }
            }
        }
        let Some((_, h, o)) = best else { break };
        from[h] = Some(o);
        taken[o] = true;
    }
    from
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::LinearParams;

    fn f<'a>(keys: &'a [FeatureKey], parts: &'a [u8], normals: &'a [DVec3]) -> Features<'a> {
        Features { keys, parts, normals }
    }

    #[test]
    fn a_single_contact_moving_to_a_new_feature_keeps_its_slot() {
        let (a, b, c) = (FeatureKey(1), FeatureKey(2), FeatureKey(3));
        let z = [DVec3::Z; 2];
        assert_eq!(hand_over(f(&[a], &[0], &z[..1]), f(&[b], &[0], &z[..1]))[0], Some(0));
        // the same feature and part first, whatever the normals
        let n = [DVec3::Z, DVec3::X];
        assert_eq!(
            hand_over(f(&[a, b], &[0, 1], &n), f(&[a, b], &[0, 1], &[DVec3::X, DVec3::Z]))[..2],
            [Some(0), Some(1)]
        );
        // a part never takes another part's history
        assert_eq!(hand_over(f(&[a], &[0], &z[..1]), f(&[b], &[1], &z[..1]))[0], None);
        let _ = c;
    }

    /// PHYSICS.md §6.4: with several contacts whose features all change, each new contact
    /// takes the old one with the nearest normal, and no old contact is handed out twice.
    #[test]
    fn several_contacts_are_matched_by_nearest_normal() {
        let old_keys = [FeatureKey(1), FeatureKey(2)];
        let new_keys = [FeatureKey(3), FeatureKey(4), FeatureKey(5)];
        let tilt = |x: f64| DVec3::new(x, 0.0, 1.0).normalize();
        let old_n = [tilt(-1.0), tilt(1.0)];
        // the new contacts, in list order: near the second old one, near the first, and a
        // third that gets none (both old ones are taken)
        let new_n = [tilt(0.9), tilt(-0.8), tilt(0.0)];
        let from = hand_over(f(&old_keys, &[0, 0], &old_n), f(&new_keys, &[0, 0, 0], &new_n));
        assert_eq!(from[..3], [Some(1), Some(0), None]);
        // one old contact, two new: it goes to the nearer, the other starts fresh
        let from = hand_over(f(&old_keys[..1], &[0], &old_n[..1]), f(&new_keys[..2], &[0, 0], &new_n[..2]));
        assert_eq!(from[..2], [None, Some(0)]);
        // two old, one new: the nearer old one hands over
        let from = hand_over(f(&old_keys, &[0, 0], &old_n), f(&new_keys[..1], &[0], &new_n[..1]));
        assert_eq!(from[0], Some(1));
    }

    #[test]
    fn the_slot_keeps_the_normal_for_the_next_step() {
        let law = ContactLaw::Linear(LinearParams::stiff(1e5, 1e5));
        let t = Touch { normal: DVec3::X, gap: -1e-5, point: DVec3::ZERO };
        let mut slot = WallSlot::default();
        let p = Pieces { r1: 0.01, r2: f64::INFINITY, inertial_mass: 1.0 };
        let f = resolve_slot(&law, p, &t, DVec3::ZERO, DVec3::ZERO, 1e-6, &mut slot);
        assert_eq!(f, DVec3::X * 1.0);
        assert_eq!(slot.normal_prev, DVec3::X);
        assert!(slot.history.active);
    }
}
