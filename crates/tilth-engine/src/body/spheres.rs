//! Spheres as a structure of arrays: one `Vec` per field, indexed by the current slot.
//!
//! Slots are reordered along a space-filling curve from time to time; `id` is the stable
//! identity that outputs and probes use.

use crate::material::MaterialId;
use glam::DVec3;

/// Which degrees of freedom are held at their current velocity (PFC `ball fix`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Fixity {
    pub translation: bool,
    pub rotation: bool,
}

impl Fixity {
    pub(crate) fn bits(self) -> u8 {
        self.translation as u8 | (self.rotation as u8) << 1
    }
    pub(crate) fn from_bits(b: u8) -> Self {
        Self { translation: b & 1 != 0, rotation: b & 2 != 0 }
    }
}

/// What a new sphere is made from.
#[derive(Clone, Copy, Debug)]
pub struct SphereInit {
    pub position: DVec3,
    pub radius: f64,
    pub material: MaterialId,
    pub velocity: DVec3,
    pub spin: DVec3,
}

impl SphereInit {
    pub fn at(position: DVec3, radius: f64, material: MaterialId) -> Self {
        Self { position, radius, material, velocity: DVec3::ZERO, spin: DVec3::ZERO }
    }
}

/// All spheres. Velocities are the leapfrog mid-step values v(n−½) (PHYSICS.md §4.1).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Spheres {
    pub id: Vec<u32>,
    pub position: Vec<DVec3>,
    pub velocity: Vec<DVec3>,
    pub spin: Vec<DVec3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// Moment of inertia (2/5) m R².
    pub inertia: Vec<f64>,
    pub material: Vec<MaterialId>,
    pub(crate) fixity: Vec<u8>,
    /// Unbalanced force of the last step: contacts + gravity + applied, before damping
    /// (stored only by a step that keeps its loads: `World::loads_kept`).
    pub force: Vec<DVec3>,
    /// Unbalanced moment of the last step, before damping (as `force`).
    pub torque: Vec<DVec3>,
    /// Externally applied force, held until changed [N].
    pub applied_force: Vec<DVec3>,
    /// Position at the last neighbour-list build (for the skin criterion).
    pub(crate) position_at_build: Vec<DVec3>,
    /// Position at creation (for displacement outputs).
    pub initial_position: Vec<DVec3>,
}

impl Spheres {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    pub(crate) fn push(&mut self, id: u32, init: &SphereInit, density: f64) {
        let m = density * 4.0 / 3.0 * std::f64::consts::PI * init.radius.powi(3);
        self.id.push(id);
        self.position.push(init.position);
        self.velocity.push(init.velocity);
        self.spin.push(init.spin);
        self.radius.push(init.radius);
        self.mass.push(m);
        self.inertia.push(0.4 * m * init.radius * init.radius);
        self.material.push(init.material);
        self.fixity.push(0);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        self.applied_force.push(DVec3::ZERO);
        self.position_at_build.push(init.position);
        self.initial_position.push(init.position);
    }

    pub fn fixity(&self, slot: usize) -> Fixity {
        Fixity::from_bits(self.fixity[slot])
    }

    pub fn set_fixity(&mut self, slot: usize, fixity: Fixity) {
        self.fixity[slot] = fixity.bits();
    }

    /// Re-derives mass and inertia of every sphere of `material` from a new density.
    pub fn set_density(&mut self, material: MaterialId, density: f64) {
        for s in 0..self.len() {
            if self.material[s] == material {
                let r = self.radius[s];
                let m = density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
                self.mass[s] = m;
                self.inertia[s] = 0.4 * m * r * r;
            }
        }
    }

    /// Applies `perm` (new slot k holds old slot `perm[k]`) to every array.
    pub(crate) fn permute(&mut self, perm: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, perm: &[u32]) {
            let old = std::mem::take(v);
            *v = perm.iter().map(|&p| old[p as usize]).collect();
        }
        apply(&mut self.id, perm);
        apply(&mut self.position, perm);
        apply(&mut self.velocity, perm);
        apply(&mut self.spin, perm);
        apply(&mut self.radius, perm);
        apply(&mut self.mass, perm);
        apply(&mut self.inertia, perm);
        apply(&mut self.material, perm);
        apply(&mut self.fixity, perm);
        apply(&mut self.force, perm);
        apply(&mut self.torque, perm);
        apply(&mut self.applied_force, perm);
        apply(&mut self.position_at_build, perm);
        apply(&mut self.initial_position, perm);
    }
}
