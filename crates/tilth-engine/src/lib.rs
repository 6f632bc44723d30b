//! tilth-engine: the DEM core of tilth. Spheres, walls, PFC's linear and linear parallel
//! bond contact models, local damping, leapfrog integration, automatic timestep,
//! equilibrium ratios. No I/O: scenarios, outputs and tillage live in other crates.
//!
//! Coordinates: x travel, y lateral (left), z up; SI units throughout.

pub mod body;
pub mod bonds;
mod capsule_forces;
pub mod checkpoint;
pub mod contact;
pub mod equilibrium;
pub mod error;
mod forces;
pub mod guard;
pub mod hash;
pub mod integrate;
pub mod law;
pub mod material;
mod par;
pub mod step;
pub mod world;

pub use body::{box_planes, CapsuleInit, Capsules, Fixity, MassModel, SphereInit, Spheres, Wall, WallShape};
pub use bonds::{BondBreak, BondStatus, Bonds};
pub use equilibrium::Ratios;
pub use error::EngineError;
pub use glam::DVec3;
pub use law::parallel_bond::Failure;
pub use material::{
    BondParams, BondStiffness, ContactModel, LinMode, LinearParams, LinearStiffness, Material, MaterialId,
    MaterialTable,
};
pub use world::{Settings, Timestep, World};
