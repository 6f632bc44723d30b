//! `[simulation]`: seed, timestep rule, gravity and the engine's tuning knobs.

use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;

impl Ctx<'_> {
    pub(super) fn simulation(&self, raw: Option<RawSimulation>) -> R<Simulation> {
        let stem = std::path::Path::new(self.file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".to_string());
        let Some(raw) = raw else {
            return Ok(Simulation {
                name: stem,
                seed: 1,
                timestep: TimestepDef::Auto { safety: 0.8 },
                gravity: 9.81,
                skin: None,
                max_speed: None,
                reorder_every: 25,
                property_inheritance: false,
            });
        };
        let timestep = match raw.timestep.as_ref().map(|t| *t.get_ref()) {
            None | Some(RawTimestep::Auto) => TimestepDef::Auto {
                safety: raw.timestep_safety.as_ref().map(|s| s.get_ref().value).unwrap_or(0.8),
            },
            Some(RawTimestep::Fixed(dt)) => {
                if let Some(s) = &raw.timestep_safety {
                    return Err(self.at(
                        s.span(),
                        "simulation.timestep_safety",
                        "timestep_safety only applies to timestep = \"auto\"; remove it or set timestep = \"auto\"",
                    ));
                }
                TimestepDef::Fixed { dt }
            }
        };
        let name = match raw.name {
            None => stem,
            Some(n) if is_folder_name(n.get_ref()) => n.into_inner(),
            Some(n) => {
                return Err(self.at(
                    n.span(),
                    "simulation.name",
                    "the name is the run folder runs/<name>, so it must be one folder name: not \
                     empty, not \".\" or \"..\", without '/', '\\' or control characters",
                ))
            }
        };
        Ok(Simulation {
            name,
            seed: raw.seed.unwrap_or(1),
            timestep,
            gravity: raw.gravity.map(|g| g.si).unwrap_or(9.81),
            skin: raw.skin.map(|q| q.si),
            max_speed: raw.max_speed.map(|q| q.si),
            reorder_every: raw.reorder_every.unwrap_or(25),
            property_inheritance: raw.property_inheritance.map_or(false, |p| *p.get_ref()),
        })
    }
}

/// A name that is one path component, so `runs/<name>` stays inside `runs/`.
fn is_folder_name(n: &str) -> bool {
    !n.is_empty() && n != "." && n != ".." && !n.chars().any(|c| c == '/' || c == '\\' || c.is_control())
}
