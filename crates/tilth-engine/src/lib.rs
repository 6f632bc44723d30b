//! tilth-engine: the DEM core of tilth. Spheres, capsules, walls, PFC's linear and linear
//! parallel bond contact models, Hertz–Mindlin (no slip), local damping, leapfrog
//! integration, automatic timestep, equilibrium ratios. No I/O: scenarios, outputs and tillage live in other crates.
//!
//! Coordinates: x travel, y lateral (left), z up; SI units throughout.

pub mod anchors;
pub mod body;
pub mod bonds;
pub mod checkpoint;
pub mod contact;
pub mod equilibrium;
pub mod error;
pub mod guard;
pub mod hash;
/// The timestep and local damping under their historical path (`motion::` is the home).
pub mod integrate {
    pub use crate::motion::leapfrog::locally_damped;
    pub use crate::motion::timestep::CriticalStep;

    /// The critical timestep of the current contacts, before the safety factor.
    pub fn critical_timestep(w: &crate::World) -> CriticalStep {
        w.critical_timestep()
    }
}
pub mod law;
pub mod material;
pub mod motion;
mod par;
pub mod select;
pub mod step;
pub mod world;

pub use anchors::{AnchorInit, Anchors};
pub use body::{box_planes, CapsuleInit, Capsules, Fixity, MassModel, SphereInit, Spheres, Wall, WallShape};
pub use bonds::{BondBreak, BondStatus, Bonds};
pub use equilibrium::Ratios;
pub use error::EngineError;
pub use glam::DVec3;
pub use law::parallel_bond::Failure;
pub use material::SurfaceProperties;
pub use material::{
    BondParams, BondStiffness, ContactLaw, ContactModel, HertzMindlinParams, LinMode, LinearParams,
    LinearStiffness, Material, MaterialId, MaterialTable, PairModel,
};
pub use world::{Settings, Timestep, World};
