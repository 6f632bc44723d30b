//! tilth-geometry: tool geometry for tilth.
//!
//! * [`TriMesh`]: an indexed triangle mesh in metres, with normals, areas, bounding box,
//!   transforms, merging, welding, edge topology, surface area and volume.
//! * [`load`], [`load_scaled`], [`load_with`]: STL (ASCII and binary) and OBJ files, welded
//!   and checked by [`validate_and_clean`] (errors for non-finite coordinates, empty or
//!   truncated files; warnings for degenerate triangles, which are dropped, non-manifold edges,
//!   inconsistent orientation and open boundaries). [`write_stl_binary`], [`write_stl_ascii`].
//! * Generators: [`ConcaveDisc`] and [`NotchedDisc`] (studies.md §2.6, §3.3, §4.6) in the
//!   disc's own frame (axis +z, concave face toward +z, rim circle of the concave face centred
//!   on the axis in the plane z = 0; see [`disc`]); [`open_box`], [`box_walls`],
//!   [`rectangle`], [`plate`].
//! * [`pose`]: placing a disc in the world by tilt and disc angle (studies.md §1.5).
//! * [`points`]: sphere packings from other codes (`x y z [r]` text, LAMMPS data files).
//! * [`measure`]: rim radius, depth, thickness and notches measured on a mesh.
//!
//! Contact detection against meshes is not here; it belongs to the engine.

pub mod disc;
pub mod error;
pub mod io;
pub mod measure;
pub mod mesh;
pub mod points;
pub mod pose;
pub mod shapes;
pub mod validate;

pub use disc::{ConcaveDisc, DiscProfile, NotchDepthFrom, NotchGeometry, NotchProfile, NotchedDisc};
pub use error::GeometryError;
pub use glam::{DQuat, DVec3};
pub use io::{load, load_scaled, load_with, parse_stl, write_stl_ascii, write_stl_binary, LoadOptions};
pub use mesh::{Edge, EdgeUse, TriMesh};
pub use points::{load_points, parse_points, PointSphere};
pub use shapes::{box_walls, cylinder_cup, open_box, plate, rectangle, BoxWall};
pub use validate::{validate, validate_and_clean, MeshFormat, MeshReport, IN_MEMORY};
