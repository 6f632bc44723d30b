//! The one gather: every body sums the outputs of its contacts in a fixed order (its pair
//! loads, which the pair kernel leaves in `PairList::sums` in an order fixed by the list,
//! then walls, then capsules), so nothing is summed across threads and
//! results are bit-identical for any thread count.

use crate::body::{Capsules, Wall};
use crate::contact::capsule::CapsuleContacts;
use crate::contact::capsule::CapsuleSphereList;
use crate::contact::{PairList, WallContacts};
use glam::DVec3;

/// The contact outputs a sphere gathers from.
#[derive(Clone, Copy)]
pub struct SphereLoads<'a> {
    pub pairs: &'a PairList,
    pub walls: &'a WallContacts,
    pub capsules: &'a CapsuleSphereList,
}

impl SphereLoads<'_> {
    /// Adds sphere `k`'s pair sums, then its wall and capsule contact forces and torques
    /// to `(f, t)` (`t` starts at zero); returns Σ|F_c| when `track` (equilibrium ratios),
    /// else 0.
    #[inline]
    pub fn gather(&self, k: usize, track: bool, f: &mut DVec3, t: &mut DVec3) -> f64 {
        let sums = &self.pairs.sums[k];
        *f += sums.force;
        *t += sums.torque;
        let mut fsum = 0.0;
        if track {
            fsum += sums.magnitude;
        }
        let wc = self.walls;
        for c in wc.start[k] as usize..wc.start[k + 1] as usize {
            let o = &wc.out[c];
            *f -= o.force2;
            *t += o.torque1;
            if track {
                fsum += o.force2.length();
            }
        }
        let cs = self.capsules;
        if !cs.start.is_empty() {
            for c in cs.start[k] as usize..cs.start[k + 1] as usize {
                let o = &cs.out[c];
                *f += o.force2;
                *t += o.torque2;
                if track {
                    fsum += o.force2.length();
                }
            }
        }
        fsum
    }
}

/// Force (gravity included) and torque of every capsule, in list order.
pub fn capsules(caps: &mut Capsules, gravity: DVec3, cc: &CapsuleContacts) {
    for c in 0..caps.len() {
        caps.force[c] = caps.mass[c] * gravity;
        caps.torque[c] = DVec3::ZERO;
    }
    let l = &cc.spheres;
    for k in 0..l.capsule.len() {
        let c = l.capsule[k] as usize;
        caps.force[c] -= l.out[k].force2;
        caps.torque[c] += l.out[k].torque1;
    }
    let l = &cc.pairs;
    for k in 0..l.a.len() {
        let (a, b) = (l.a[k] as usize, l.b[k] as usize);
        caps.force[a] -= l.out[k].force2;
        caps.torque[a] += l.out[k].torque1;
        caps.force[b] += l.out[k].force2;
        caps.torque[b] += l.out[k].torque2;
    }
    let l = &cc.walls;
    for k in 0..l.capsule.len() {
        if l.history[k].count == 0 {
            continue;
        }
        let c = l.capsule[k] as usize;
        caps.force[c] -= l.out[k].force2;
        caps.torque[c] += l.out[k].torque1;
    }
}

/// Each wall's total force and moment: sphere contacts, then capsule contacts, in list
/// order.
pub fn walls(walls: &mut [Wall], wc: &WallContacts, cc: &CapsuleContacts) {
    for wl in walls.iter_mut() {
        wl.force = DVec3::ZERO;
        wl.moment = DVec3::ZERO;
    }
    for k in 0..wc.len() {
        if wc.history[k].count > 0 {
            let wl = &mut walls[wc.wall[k] as usize];
            wl.force += wc.out[k].force2;
            wl.moment += wc.out[k].torque2;
        }
    }
    let l = &cc.walls;
    for k in 0..l.capsule.len() {
        if l.history[k].count > 0 {
            let wl = &mut walls[l.wall[k] as usize];
            wl.force += l.out[k].force2;
            wl.moment += l.out[k].torque2;
        }
    }
}
