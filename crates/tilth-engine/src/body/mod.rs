//! Bodies: spheres (structure of arrays) and walls.

pub mod spheres;
pub mod wall;

pub use spheres::{Fixity, SphereInit, Spheres};
pub use wall::{box_planes, Wall, WallShape};
