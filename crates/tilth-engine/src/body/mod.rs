//! Bodies: spheres (structure of arrays), capsules (rigid residue pieces) and walls.

pub mod capsules;
pub mod mesh;
pub mod segment;
pub mod spheres;
pub mod wall;

pub use capsules::{CapsuleInit, Capsules, MassModel};
pub use mesh::{MeshData, MeshShape};
pub use spheres::{Fixity, SphereInit, Spheres};
pub use wall::{box_planes, Wall, WallShape};
