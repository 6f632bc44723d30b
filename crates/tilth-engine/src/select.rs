//! Bonds among one chosen set of spheres (a bonded stalk, laid into a world that already
//! holds a bonded soil bin), and read-only per-contact force views for outputs.
//!
//! `World::install_bonds` bonds every pair whose model has a bond; a stalk laid on a bin
//! must bond only its own spheres, or the soil's new (unbonded) contacts would be bonded
//! with it. The selection is by stable id, so the caller (the scene layer) keeps the id
//! range of each stalk and the engine knows nothing of stalks.

use crate::error::EngineError;
use crate::world::World;
use glam::DVec3;
use std::ops::Range;

impl World {
    /// Installs parallel bonds on the sphere pairs whose two stable ids both lie in `ids`,
    /// whose model has bond parameters and whose contact gap is at most `gap_max` (PFC
    /// `contact method bond gap`, restricted to a range of ball ids). Already bonded pairs
    /// are skipped; with `reset_linear` the linear force of each new bond's pair is zeroed.
    /// Returns the number of bonds made.
    pub fn install_bonds_among(
        &mut self,
        ids: Range<u32>,
        gap_max: f64,
        reset_linear: bool,
    ) -> Result<usize, EngineError> {
        self.install_bonds_where(f64::NEG_INFINITY, gap_max, reset_linear, |a, b| {
            ids.contains(&a) && ids.contains(&b)
        })
    }

    /// Calls `f(slot 1, slot 2, force on end 2)` for every sphere–sphere pair that carried
    /// a force in the last step (bonded pairs include their bond force; the step must have
    /// kept its pair forces: `loads_kept`).
    pub fn for_each_pair_force(&self, mut f: impl FnMut(usize, usize, DVec3)) {
        for k in 0..self.pairs.len() {
            let force = self.pairs.force2(k);
            if force != DVec3::ZERO {
                f(self.pairs.end1[k] as usize, self.pairs.end2[k] as usize, force);
            }
        }
    }

    /// Calls `f(sphere slot, wall index, force on the wall)` for every sphere–wall entry
    /// that carried a force in the last step (a mesh's features summed).
    pub fn for_each_wall_force(&self, mut f: impl FnMut(usize, usize, DVec3)) {
        let wc = &self.wall_contacts;
        for (k, o) in wc.out.iter().enumerate() {
            if o.force2 != DVec3::ZERO {
                f(wc.sphere[k] as usize, wc.wall[k] as usize, o.force2);
            }
        }
    }
}
