//! Geometry errors. Every message names the source (a file, or `<in-memory mesh>` for a mesh
//! built in code), says what is wrong and how to fix it.

use thiserror::Error;

/// Everything that can go wrong when loading, validating, writing or generating a mesh.
#[derive(Debug, Error)]
pub enum GeometryError {
    #[error("{source_name}: cannot read the file: {error}. Check that the path exists and is readable.")]
    Read { source_name: String, error: std::io::Error },

    #[error("{path}: cannot write the file: {error}. Check that the folder exists and is writable.")]
    Write { path: String, error: std::io::Error },

    #[error(
        "{source_name}: unsupported mesh format '{extension}'. Supported: .stl (ASCII or binary) and .obj; \
         export the tool from CAD as STL or OBJ."
    )]
    UnsupportedFormat { source_name: String, extension: String },

    #[error(
        "{source_name}: the file is empty (0 bytes). Export the mesh again; the CAD export may have failed."
    )]
    EmptyFile { source_name: String },

    #[error(
        "{source_name}: the mesh has no triangles. Check that the export contains the tool's surface (not \
         only points or lines) and that the right body was selected."
    )]
    NoTriangles { source_name: String },

    #[error(
        "{source_name}: truncated binary STL: the header declares {declared} triangles ({expected} bytes) but \
         the file has {actual} bytes. The file was cut short (interrupted copy or download?); export or copy \
         it again."
    )]
    TruncatedStl { source_name: String, declared: u64, expected: u64, actual: u64 },

    #[error(
        "{source_name}: {actual} bytes is too short for a binary STL (at least 84 bytes: 80-byte header and a \
         triangle count) and it does not start with 'solid' as an ASCII STL would. The file is damaged or \
         not an STL; export it again."
    )]
    NotStl { source_name: String, actual: u64 },

    #[error(
        "{source_name}: ASCII STL parse error at facet {facet} (0-based): {message}. Fix that facet or \
         re-export the file (binary STL avoids text-format problems)."
    )]
    StlParse { source_name: String, facet: usize, message: String },

    #[error("{source_name}: OBJ parse error: {message}. Fix the file or re-export it from CAD.")]
    ObjParse { source_name: String, message: String },

    #[error(
        "{source_name}: vertex {vertex} ({location}) has a non-finite coordinate ({x}, {y}, {z}). The \
         export is corrupt; re-export the mesh, or remove the facets that use this vertex."
    )]
    NonFiniteVertex { source_name: String, vertex: usize, location: String, x: f64, y: f64, z: f64 },

    #[error(
        "{source_name}: triangle {triangle} refers to vertex {index} but the mesh has only {vertex_count} \
         vertices. The index list is corrupt; rebuild the mesh."
    )]
    IndexOutOfRange { source_name: String, triangle: usize, index: u32, vertex_count: usize },

    #[error(
        "{source_name}: all {count} triangles are degenerate (area below {threshold:e} m², i.e. 1e-12 × the \
         squared bounding-box diagonal). Check the unit scale (a mesh in mm loaded as m is fine, but one \
         scaled by 1e-9 is not) and re-export the mesh."
    )]
    AllDegenerate { source_name: String, count: usize, threshold: f64 },

    #[error("{source_name}, line {line}: {message}.")]
    Points { source_name: String, line: usize, message: String },

    #[error("invalid {what}: {message}")]
    InvalidParameter { what: &'static str, message: String },
}

impl GeometryError {
    pub(crate) fn param(what: &'static str, message: impl Into<String>) -> Self {
        GeometryError::InvalidParameter { what, message: message.into() }
    }
}
