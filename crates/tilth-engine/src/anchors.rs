//! Anchors: linear springs that tie a point of a capsule to a soil sphere, for standing
//! stubble held by the soil beneath it (studies.md §4.4 leaves the stubble–soil connection
//! open [A]). Each anchor is a spring with a dashpot on the displacement of the capsule's
//! attachment point relative to the sphere since installation,
//!
//!   F = −k [(P − S) − (P₀ − S₀)] − c (v_P − v_S)      (on the capsule, at P; −F on the sphere)
//!
//! isotropic (it resists pull-out and sideways motion alike), without a moment of its own
//! (the capsule still turns about P against its contacts), and it breaks for good once the
//! spring's force k|u| exceeds the anchor's strength. The rest offset is kept in the world
//! frame: it does not turn with the bodies, which is right for a base that moves with the
//! soil by much less than its own size.

use crate::body::{Capsules, Spheres};
use crate::contact::PairSums;
use glam::DVec3;

/// One anchor to install: capsule index, sphere slot, the attachment point in the
/// capsule's body frame (from its centre of mass), stiffness k [N/m], dashpot c [N s/m]
/// and strength [N] (`f64::INFINITY`: never breaks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnchorInit {
    pub capsule: usize,
    pub sphere: usize,
    pub local: DVec3,
    pub stiffness: f64,
    pub damping: f64,
    pub strength: f64,
}

/// Every anchor (structure of arrays, in installation order: the order of their sums).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Anchors {
    pub capsule: Vec<u32>,
    /// Sphere slot; follows the spheres when they are reordered (an anchor whose sphere
    /// is removed goes with it).
    pub sphere: Vec<u32>,
    pub local: Vec<DVec3>,
    /// P₀ − S₀: the attachment point relative to the sphere centre when installed.
    pub rest: Vec<DVec3>,
    pub stiffness: Vec<f64>,
    pub damping: Vec<f64>,
    pub strength: Vec<f64>,
    pub intact: Vec<bool>,
    /// Force on the capsule in the last step (zero once broken).
    pub force: Vec<DVec3>,
    /// Simulated time each anchor broke at (`None` while intact).
    pub broke_at: Vec<Option<f64>>,
}

impl Anchors {
    pub fn len(&self) -> usize {
        self.capsule.len()
    }

    pub fn is_empty(&self) -> bool {
        self.capsule.is_empty()
    }

    pub fn intact_count(&self) -> usize {
        self.intact.iter().filter(|&&i| i).count()
    }

    /// Attachment point of anchor `a` in the world.
    pub fn point(&self, a: usize, caps: &Capsules) -> DVec3 {
        let c = self.capsule[a] as usize;
        caps.position[c] + caps.orientation[c] * self.local[a]
    }

    pub(crate) fn push(&mut self, a: &AnchorInit, caps: &Capsules, s: &Spheres) {
        self.capsule.push(a.capsule as u32);
        self.sphere.push(a.sphere as u32);
        self.local.push(a.local);
        let p = caps.position[a.capsule] + caps.orientation[a.capsule] * a.local;
        self.rest.push(p - s.position[a.sphere]);
        self.stiffness.push(a.stiffness);
        self.damping.push(a.damping);
        self.strength.push(a.strength);
        self.intact.push(true);
        self.force.push(DVec3::ZERO);
        self.broke_at.push(None);
    }

    /// Follows a reordering of the sphere slots (`new_slot[old]`, `u32::MAX`: removed).
    pub(crate) fn remap(&mut self, new_slot: &[u32]) {
        let keep: Vec<usize> =
            (0..self.len()).filter(|&a| new_slot[self.sphere[a] as usize] != u32::MAX).collect();
        if keep.len() < self.len() {
            use crate::bonds::pick;
            pick(&mut self.capsule, &keep);
            pick(&mut self.sphere, &keep);
            pick(&mut self.local, &keep);
            pick(&mut self.rest, &keep);
            pick(&mut self.stiffness, &keep);
            pick(&mut self.damping, &keep);
            pick(&mut self.strength, &keep);
            pick(&mut self.intact, &keep);
            pick(&mut self.force, &keep);
            pick(&mut self.broke_at, &keep);
        }
        for s in self.sphere.iter_mut() {
            *s = new_slot[*s as usize];
        }
    }

    /// One step of every intact anchor, in list order (so the sums do not depend on the
    /// thread count): breaks those whose spring force exceeds their strength, adds the
    /// others' loads to the capsules' force and torque (gathered already) and to the
    /// spheres' pair sums (gathered next), with |F| into Σ|F| when `track`. Positions
    /// x(n), velocities v(n−½), like the contacts.
    pub(crate) fn apply(
        &mut self,
        s: &Spheres,
        caps: &mut Capsules,
        sums: &mut [PairSums],
        time: f64,
        track: bool,
    ) {
        for a in 0..self.len() {
            if !self.intact[a] {
                continue;
            }
            let (c, j) = (self.capsule[a] as usize, self.sphere[a] as usize);
            let p = caps.position[c] + caps.orientation[c] * self.local[a];
            let u = (p - s.position[j]) - self.rest[a];
            let spring = -u * self.stiffness[a];
            if spring.length() > self.strength[a] {
                self.intact[a] = false;
                self.force[a] = DVec3::ZERO;
                self.broke_at[a] = Some(time);
                continue;
            }
            let v_rel = caps.velocity_at(c, p) - s.velocity[j];
            let f = spring - v_rel * self.damping[a];
            self.force[a] = f;
            caps.force[c] += f;
            caps.torque[c] += (p - caps.position[c]).cross(f);
            let sj = &mut sums[j];
            sj.force -= f;
            if track {
                sj.magnitude += f.length();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::anchors::AnchorInit;
    use crate::body::{CapsuleInit, Fixity, SphereInit};
    use crate::material::{ContactModel, LinearParams, Material, MaterialTable};
    use crate::world::{Settings, Timestep, World};
    use glam::DVec3;

    /// A capsule tied at its centre of mass to a sphere pinned in place, with no gravity and
    /// no contact: a mass on a spring. Released at v₀ it swings to A = v₀/ω, ω = √(k/m);
    /// with a strength below kA it breaks at u = F/k and flies on at √(v₀² − k u²/m).
    fn tied(strength: f64, dt: f64) -> World {
        let mut mats = MaterialTable::new();
        let soil =
            mats.add_material(Material { name: "soil".into(), density: 2000.0, local_damping: 0.0 }).unwrap();
        let straw =
            mats.add_material(Material { name: "straw".into(), density: 500.0, local_damping: 0.0 }).unwrap();
        let model = || ContactModel { linear: LinearParams::stiff(1e3, 1e3), bond: None };
        mats.set_model(soil, soil, model());
        mats.set_model(soil, straw, model());
        mats.set_model(straw, straw, model());
        let settings = Settings { gravity: DVec3::ZERO, timestep: Timestep::Fixed(dt), ..Default::default() };
        let mut w = World::new(mats, settings);
        w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, -0.05), 0.005, soil)).unwrap();
        w.spheres.set_fixity(0, Fixity { translation: true, rotation: true });
        let mut c = CapsuleInit::at(DVec3::ZERO, DVec3::Z, 0.002, 0.05, straw);
        c.velocity = DVec3::new(0.1, 0.0, 0.0);
        let k = w.add_capsule(c).unwrap();
        w.add_anchor(AnchorInit {
            capsule: k,
            sphere: 0,
            local: DVec3::ZERO,
            stiffness: 50.0,
            damping: 0.0,
            strength,
        })
        .unwrap();
        w
    }

    #[test]
    fn a_tied_capsule_swings_to_v0_over_omega() {
        let dt = 1e-5;
        let mut w = tied(f64::INFINITY, dt);
        let m = w.capsules.mass[0];
        let omega = (50.0 / m).sqrt();
        let steps = (std::f64::consts::PI / omega / dt) as u64; // half a period
        let mut reach: f64 = 0.0;
        for _ in 0..steps {
            w.step().unwrap();
            reach = reach.max(w.capsules.position[0].x);
        }
        let a = 0.1 / omega;
        assert!((reach - a).abs() < 1e-3 * a, "amplitude {reach} against v0/ω = {a}");
        // back through the rest point after half a period, moving the other way
        assert!(w.capsules.position[0].x.abs() < 2e-3 * a && w.capsules.velocity[0].x < -0.099);
        // no axial or lateral drift, and the pinned sphere stays
        assert!(w.capsules.position[0].y.abs() < 1e-12 && w.capsules.position[0].z.abs() < 1e-12);
        assert_eq!(w.anchors.intact_count(), 1);
    }

    #[test]
    fn an_anchor_breaks_at_its_strength_and_the_capsule_flies_on() {
        let dt = 1e-6;
        // strength 5 mN: breaks at u = 0.1 mm, below A = v₀/ω ≈ 0.25 mm
        let mut w = tied(0.005, dt);
        let m = w.capsules.mass[0];
        let a = 0.1 / (50.0 / m).sqrt();
        assert!(a > 2e-4, "the swing must pass the breaking point: A = {a}");
        while w.anchors.intact_count() == 1 {
            w.step().unwrap();
            assert!(w.time < 1.0, "never broke");
        }
        w.step().unwrap();
        let v = w.capsules.velocity[0].x;
        let expected = (0.01 - 50.0 * 1e-4 * 1e-4 / m).sqrt();
        assert!((v - expected).abs() < 2e-3 * expected, "v after the break {v} against {expected}");
        let u_break = w.anchors.broke_at[0].map(|_| w.capsules.position[0].x).unwrap();
        assert!((1e-4..1.01e-4).contains(&u_break), "{u_break}");
        assert_eq!(w.anchors.force[0], DVec3::ZERO);
    }

    /// Off the centre of mass the spring also turns the capsule: torque (P − x) × F.
    #[test]
    fn an_anchor_at_the_base_turns_the_capsule() {
        let mut w = tied(f64::INFINITY, 1e-5);
        w.anchors.local[0] = DVec3::new(0.0, 0.0, -0.023);
        // the base displaced by 1 mm along x: F = −50 × 1e-3 x̂ at P = (1 mm, 0, −23 mm)
        w.capsules.position[0] = DVec3::new(1e-3, 0.0, 0.0);
        w.capsules.velocity[0] = DVec3::ZERO;
        w.anchors.rest[0] = DVec3::new(0.0, 0.0, 0.027);
        w.step().unwrap();
        let f = w.anchors.force[0];
        assert!((f - DVec3::new(-0.05, 0.0, 0.0)).length() < 1e-12, "{f}");
        // (P − x) × F = (0, 0, −0.023) × (−0.05, 0, 0) = (0, 0.00115, 0)
        let t = DVec3::new(0.0, 0.0, -0.023).cross(f);
        assert!((t.y - 0.00115).abs() < 1e-12);
        assert!(w.capsules.spin[0].y > 0.0, "turns about +y: {}", w.capsules.spin[0]);
    }

    /// A checkpoint carries the anchors: a restart mid-swing, and after the break,
    /// continues bit for bit.
    #[test]
    fn a_restart_continues_bit_for_bit() {
        let dt = 1e-6;
        let mut a = tied(0.005, dt);
        a.run_steps(300).unwrap();
        let mut b = tied(0.005, dt);
        b.restore_state(&a.save_state()).unwrap();
        assert_eq!(b.anchors, a.anchors);
        a.run_steps(3000).unwrap();
        b.run_steps(3000).unwrap();
        assert_eq!(a.anchors.intact_count(), 0, "broke in the run");
        assert_eq!(
            a.capsules.position[0].to_array().map(f64::to_bits),
            b.capsules.position[0].to_array().map(f64::to_bits)
        );
        assert_eq!(a.anchors, b.anchors);
    }
}
