//! Bodies: spheres (structure of arrays) and walls.

pub mod mesh;
pub mod spheres;
pub mod wall;

pub use mesh::{MeshData, MeshShape};
pub use spheres::{Fixity, SphereInit, Spheres};
pub use wall::{box_planes, Wall, WallShape};
