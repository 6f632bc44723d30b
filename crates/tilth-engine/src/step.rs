//! The step pipeline, in order (PHYSICS.md §4.1, positions x(n), velocities v(n−½)):
//! 1. neighbour lists: rebuild if the skin is used up (reorder now and then); the capsule
//!    lists alone when only capsules used it up;
//! 2. contacts at x(n) with the increments v(n−½)Δt: bonds, sphere pairs, walls,
//!    capsules (residue) with spheres, capsules and walls, then the anchors of capsules
//!    to spheres;
//! 3. per body: gather, local damping, v(n+½), x(n+1); capsules also rotate (§6.5);
//! 4. walls add the step's load to their impulse integrals, then move; blow-up guard (typed reports for spheres and capsules).

use crate::bonds::{BondBreak, BondStatus};
use crate::contact::{eval, neighbours};
use crate::error::EngineError;
use crate::material::MaterialId;
use crate::motion::gather::{self, SphereLoads};
use crate::motion::leapfrog::{self, SphereStep};
use crate::world::{Timestep, World};
use glam::DVec3;

/// Wall-clock seconds spent in each phase of the step, summed over all steps (for
/// `tilth bench` and profiling; never used by the physics).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimings {
    pub neighbours: f64,
    /// Sphere pairs: linear parts and bonds.
    pub pairs: f64,
    pub walls: f64,
    pub motion: f64,
}

struct PhaseClock(std::time::Instant);

impl PhaseClock {
    fn start() -> Self {
        Self(std::time::Instant::now())
    }
    fn lap(&mut self, into: &mut f64) {
        let now = std::time::Instant::now();
        *into += (now - self.0).as_secs_f64();
        self.0 = now;
    }
}

/// Steps between renewals of the automatic timestep (it is also renewed at each rebuild).
/// Renewing at the top of a step is §4.1 step 7 of the cycle before (same positions and
/// contacts); a contact cannot form between renewals without having been listed at one,
/// and listed contacts bound Δt (motion/timestep.rs), so a stiff tool never meets a step
/// sized for softer contacts.
const TIMESTEP_EVERY: u64 = 50;

impl World {
    /// Advances one step, keeping its loads for the output views.
    pub fn step(&mut self) -> Result<(), EngineError> {
        self.step_keeping_loads_if(|_, _| true)
    }

    /// Advances one step; `keep(t_end, dt)`, asked once the step's Δt is known (`t_end`
    /// is the time the step ends at), says whether it keeps its loads for the outputs:
    /// each sphere pair's force (`contact_force_magnitudes`, `for_each_pair_force`) and
    /// each sphere's unbalanced force and moment (`Spheres::force`, `torque`; also kept on
    /// `track_equilibrium` steps, whose ratios read them). Storing them costs memory
    /// traffic on every listed pair and sphere, so a run that reads them only at its
    /// outputs keeps them only on the steps before those; after a step that does not,
    /// they hold an older step's values (or zeros) and must not be read (`loads_kept`).
    pub fn step_keeping_loads_if(&mut self, keep: impl FnOnce(f64, f64) -> bool) -> Result<(), EngineError> {
        if !self.prepared {
            self.prepare()?;
        }
        let mut clock = PhaseClock::start();
        match neighbours::renewal_due(self) {
            neighbours::Renewal::All => {
                let due = self.settings.reorder_every > 0
                    && self.rebuilds.is_multiple_of(self.settings.reorder_every as u64)
                    && self.spheres.len() > 1;
                if due {
                    let perm = neighbours::slab_order(
                        &self.spheres.position,
                        &self.spheres.radius,
                        &self.spheres.id,
                    );
                    self.apply_permutation(&perm);
                } else {
                    neighbours::rebuild(self, None, 0.0);
                }
                self.update_timestep();
            }
            neighbours::Renewal::Capsules => {
                neighbours::rebuild_capsules(self);
                self.update_timestep();
            }
            neighbours::Renewal::None => {
                if matches!(self.settings.timestep, Timestep::Auto { .. })
                    && self.steps.is_multiple_of(TIMESTEP_EVERY)
                {
                    // contacts also form between rebuilds (pairs within the skin)
                    self.update_timestep();
                }
            }
        }
        clock.lap(&mut self.timings.neighbours);
        let keep = keep(self.time + self.dt, self.dt);
        let broke = eval::sphere_pairs::evaluate(
            &mut self.spheres,
            &self.materials,
            self.dt,
            &mut self.pairs,
            &mut self.bonds,
            self.track_equilibrium,
            keep,
        );
        if broke > 0 {
            self.log_bond_breaks();
        }
        clock.lap(&mut self.timings.pairs);
        self.evaluate_walls_and_capsules();
        clock.lap(&mut self.timings.walls);
        let loads = SphereLoads {
            pairs: &self.pairs,
            walls: &self.wall_contacts,
            capsules: &self.capsule_contacts.spheres,
        };
        let step = SphereStep {
            dt: self.dt,
            gravity: self.settings.gravity,
            damping: &self.damping_of_material,
            track: self.track_equilibrium,
            keep: keep || self.track_equilibrium,
        };
        let stats = leapfrog::spheres(&mut self.spheres, loads, step, &mut self.applied_sum);
        let capsules = leapfrog::capsules(&mut self.capsules, &self.damping_of_material, self.dt);
        clock.lap(&mut self.timings.motion);
        let mut travel: f64 = 0.0;
        for w in &mut self.walls {
            w.accumulate_load(self.dt);
            travel = travel.max(w.advance(self.dt));
        }
        self.wall_travel += travel;
        self.max_displacement = stats.max_displacement_sq.sqrt();
        self.capsule_lists.wall_travel += travel;
        self.capsule_lists.displacement = capsules.max_displacement;
        self.time += self.dt;
        self.steps += 1;
        if let Some(c) = capsules.non_finite {
            return Err(EngineError::CapsuleBlowUp(Box::new(crate::guard::diagnose_capsule(self, c, true))));
        }
        if capsules.max_speed_sq > self.speed_limit * self.speed_limit {
            let c = capsules.fastest;
            return Err(EngineError::CapsuleBlowUp(Box::new(crate::guard::diagnose_capsule(self, c, false))));
        }
        if let Some(slot) = stats.non_finite {
            return Err(EngineError::BlowUp(Box::new(crate::guard::diagnose(self, slot, true))));
        }
        if stats.max_speed_sq > self.speed_limit * self.speed_limit {
            return Err(EngineError::BlowUp(Box::new(crate::guard::diagnose(self, stats.fastest, false))));
        }
        if let Some(e) = crate::guard::spin_check(self) {
            return Err(e);
        }
        Ok(())
    }

    /// Sphere–wall and capsule contacts, then the capsules' and walls' gathers.
    fn evaluate_walls_and_capsules(&mut self) {
        let (s, mats, walls, dt) = (&self.spheres, &self.materials, &self.walls, self.dt);
        self.wall_contacts.crossings +=
            eval::sphere_walls::evaluate(s, mats, walls, dt, &mut self.wall_contacts);
        if !self.capsules.is_empty() {
            let (caps, cc) = (&self.capsules, &mut self.capsule_contacts);
            eval::capsules::spheres(caps, s, mats, dt, &mut cc.spheres);
            eval::capsules::pairs(caps, mats, dt, &mut cc.pairs);
            cc.piercings += eval::capsules::walls(caps, walls, mats, dt, &mut cc.walls);
            gather::capsules(&mut self.capsules, self.settings.gravity, &self.capsule_contacts);
            if !self.anchors.is_empty() {
                let track = self.track_equilibrium;
                self.anchors.apply(&self.spheres, &mut self.capsules, &mut self.pairs.sums, self.time, track);
            }
        }
        gather::walls(&mut self.walls, &self.wall_contacts, &self.capsule_contacts);
    }

    /// Advances `n` steps.
    pub fn run_steps(&mut self, n: u64) -> Result<(), EngineError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    fn log_bond_breaks(&mut self) {
        let s = &self.spheres;
        let b = &mut self.bonds;
        for k in 0..b.len() {
            if let Some(mode) = b.fresh[k].take() {
                let (i, j) = (b.end1[k] as usize, b.end2[k] as usize);
                let (ri, rj) = (s.radius[i], s.radius[j]);
                let d = s.position[j] - s.position[i];
                let dist = d.length();
                let n = if dist > 0.0 { d / dist } else { DVec3::Z };
                let position = s.position[i] + n * (ri + 0.5 * (dist - ri - rj));
                self.bond_breaks.push(BondBreak { time: self.time, position, mode, ids: (s.id[i], s.id[j]) });
            }
        }
    }

    /// Installs parallel bonds on sphere pairs whose model has bond parameters and whose
    /// contact gap lies in `[gap_min, gap_max]` (PFC `contact method bond gap`). Already
    /// bonded pairs are skipped; broken ones are bonded afresh. With `reset_linear` the
    /// linear force of each newly bonded pair is zeroed (PFC scripts' `lin_force 0`).
    /// Returns the number of bonds made.
    pub fn install_bonds(
        &mut self,
        gap_min: f64,
        gap_max: f64,
        reset_linear: bool,
    ) -> Result<usize, EngineError> {
        self.install_bonds_where(gap_min, gap_max, reset_linear, |_, _| true)
    }

    /// `install_bonds` with each bond's model picked by where it is: `pick(contact point)`
    /// names a material whose own pair model (material with itself) the bond takes — a
    /// layered bed's bond takes the layer of its contact point, not of either sphere
    /// (studies.md §5.6). `None`, or a material whose self-model has no bond: the pair's
    /// own model. The contact point is the midpoint of the overlap (or gap) on the line
    /// of centres.
    pub fn install_bonds_at(
        &mut self,
        gap_min: f64,
        gap_max: f64,
        reset_linear: bool,
        pick: impl Fn(DVec3) -> Option<MaterialId>,
    ) -> Result<usize, EngineError> {
        self.install_bonds_with(gap_min, gap_max, reset_linear, |_, _| true, pick)
    }

    /// `install_bonds` restricted to the pairs whose two stable ids pass `chosen` (the one
    /// loop behind `install_bonds` and `install_bonds_among`).
    pub(crate) fn install_bonds_where(
        &mut self,
        gap_min: f64,
        gap_max: f64,
        reset_linear: bool,
        chosen: impl Fn(u32, u32) -> bool,
    ) -> Result<usize, EngineError> {
        self.install_bonds_with(gap_min, gap_max, reset_linear, chosen, |_| None)
    }

    /// The one bond-installation loop: pairs passing `chosen`, within the gap range, of a
    /// bonded model; each bond's model from `pick` at its contact point, else the pair's.
    fn install_bonds_with(
        &mut self,
        gap_min: f64,
        gap_max: f64,
        reset_linear: bool,
        chosen: impl Fn(u32, u32) -> bool,
        pick: impl Fn(DVec3) -> Option<MaterialId>,
    ) -> Result<usize, EngineError> {
        if !self.prepared {
            self.prepare()?;
        }
        let extra = (gap_max - self.skin).max(0.0);
        neighbours::rebuild(self, None, extra);
        let s = &self.spheres;
        let mut made = 0;
        for k in 0..self.pairs.len() {
            let model = self.pairs.model[k];
            if self.materials.model(model).bond.is_none() {
                continue;
            }
            let (i, j) = (self.pairs.end1[k] as usize, self.pairs.end2[k] as usize);
            if !chosen(s.id[i], s.id[j]) {
                continue;
            }
            let d = s.position[j] - s.position[i];
            let dist = d.length();
            let gap = dist - s.radius[i] - s.radius[j];
            if !(gap >= gap_min && gap <= gap_max) {
                continue;
            }
            // contact point: midway across the overlap (or gap) along the line of centres
            let point = s.position[i] + d * ((s.radius[i] + 0.5 * gap) / dist);
            let bond_model = pick(point)
                .and_then(|m| self.materials.model_index(m, m))
                .filter(|&x| self.materials.model(x).bond.is_some())
                .unwrap_or(model);
            let existing = self.pairs.bond[k];
            if existing != crate::contact::NO_BOND {
                let e = existing as usize;
                if self.bonds.status[e] == BondStatus::Bonded {
                    continue;
                }
                self.bonds.status[e] = BondStatus::Bonded;
                self.bonds.load[e] = Default::default();
                self.bonds.model[e] = bond_model;
            } else {
                self.pairs.bond[k] = self.bonds.len() as u32;
                self.bonds.push(i as u32, j as u32, bond_model);
            }
            if reset_linear {
                self.pairs.history[k].linear = Default::default();
            }
            made += 1;
        }
        self.bonds.adjacency.build(self.spheres.len(), &self.bonds.end1, &self.bonds.end2);
        Ok(made)
    }

    /// Sets every contact's stored linear force to zero (PFC `contact property lin_force 0`).
    pub fn reset_linear_forces(&mut self) {
        for h in self.pairs.history.iter_mut() {
            h.linear = Default::default();
        }
        for h in self.wall_contacts.history.iter_mut() {
            for slot in h.slots.iter_mut() {
                slot.history.linear = Default::default();
            }
        }
        let cc = &mut self.capsule_contacts;
        for slot in cc.spheres.history.iter_mut().chain(cc.pairs.history.iter_mut()) {
            slot.history.linear = Default::default();
        }
        for h in cc.walls.history.iter_mut() {
            for slot in h.slots.iter_mut() {
                slot.history.linear = Default::default();
            }
        }
    }
}
