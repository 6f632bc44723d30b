//! The one step every contact takes, whatever its shapes: carry the stored shear with the
//! contact plane, split the relative motion into increments (PHYSICS.md §0.3), call the
//! pair's law, mark the contact active and (for slots with a stored normal) keep the
//! normal for the next step. Also the history hand-over between mesh features.

use crate::body::mesh::FeatureKey;
use crate::contact::narrow::Touch;
use crate::contact::{PairHistory, PairOut, WallSlot};
use crate::law::linear::{self, Increments};
use crate::law::{carry_with_plane, hertz_mindlin};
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
    /// The previous contact normal (this step's normal on activation).
    pub normal_prev: DVec3,
    pub dn: f64,
    pub ds: DVec3,
    /// Spin of the contact plane about the normal this step.
    pub spin_angle: f64,
    /// The contact was inactive in the previous step.
    pub just_activated: bool,
}

/// Relative translational increment of end 2 w.r.t. end 1 at the contact point, split
/// into normal (opening +) and shear parts.
#[inline]
pub fn split_increment(vrel: DVec3, n: DVec3, dt: f64) -> (f64, DVec3) {
    let vn = vrel.dot(n);
    (vn * dt, (vrel - n * vn) * dt)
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
    let just_activated = !hist.active;
    let spin_angle = 0.5 * spin_sum.dot(t.normal) * dt;
    let normal_prev = if just_activated { t.normal } else { normal_prev() };
    if !just_activated {
        hist.linear.shear = carry_with_plane(hist.linear.shear, normal_prev, t.normal, spin_angle);
    }
    let (dn, ds) = split_increment(u_rel, t.normal, dt);
    let inc = Increments { overlap: law.rgap() - t.gap, dn, ds, dt };
    let f = match law {
        ContactLaw::Linear(lp) => {
            let (kn, ks) = lp.stiffness_for(pieces.r1, pieces.r2);
            linear::update(lp, kn, ks, pieces.inertial_mass, &inc, just_activated, bonded, &mut hist.linear)
        }
        ContactLaw::HertzMindlin(hp) => {
            hertz_mindlin::update(hp, pieces.r1, pieces.r2, pieces.inertial_mass, &inc, &mut hist.linear)
        }
    };
    hist.active = true;
    Resolved { force2: t.normal * f.normal + f.shear, normal_prev, dn, ds, spin_angle, just_activated }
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

/// Which old slot a new wall hit continues: the one on the same feature with the same
/// body part (a capsule end or its interior; always 0 for a sphere); else, when that part
/// had exactly one contact and still has exactly one, that contact — a contact sliding
/// onto a neighbouring feature (face → edge → face) keeps its history.
#[inline]
pub fn inherited(
    old_keys: &[FeatureKey],
    old_parts: &[u8],
    new_parts: &[u8],
    key: FeatureKey,
    part: u8,
) -> Option<usize> {
    if let Some(o) = (0..old_keys.len()).find(|&o| old_keys[o] == key && old_parts[o] == part) {
        return Some(o);
    }
    let mut of_part = (0..old_parts.len()).filter(|&o| old_parts[o] == part);
    let first = of_part.next()?;
    let single_now = new_parts.iter().filter(|&&p| p == part).count() == 1;
    (of_part.next().is_none() && single_now).then_some(first)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::LinearParams;

    #[test]
    fn a_single_contact_moving_to_a_new_feature_keeps_its_slot() {
        let (a, b) = (FeatureKey(1), FeatureKey(2));
        assert_eq!(inherited(&[a], &[0], &[0], b, 0), Some(0));
        assert_eq!(inherited(&[a, b], &[0, 0], &[0], FeatureKey(3), 0), None);
        assert_eq!(inherited(&[a, b], &[0, 1], &[0, 1], b, 1), Some(1));
        assert_eq!(inherited(&[a], &[0], &[0, 0], b, 0), None);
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
