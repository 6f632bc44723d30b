//! Law of motion: the one gather of contact outputs per body (fixed order), the leapfrog
//! of spheres and capsules with PFC local damping (PHYSICS.md §4.1–§4.2, §6.5), and the
//! automatic timestep with its one free-body stiffness rule (§4.3).

pub mod gather;
pub mod leapfrog;
pub mod timestep;
