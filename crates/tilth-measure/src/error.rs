use std::path::PathBuf;

/// Everything that can go wrong while writing an output.
#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    /// A file could not be created, written or renamed.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A data array does not have one entry per point (or per cell).
    #[error("array `{name}` has {got} values but {expected} are needed (one per {per})")]
    LengthMismatch { name: String, got: usize, expected: usize, per: &'static str },
    /// A plot series whose `x` and `y` differ in length.
    #[error("series `{name}` has {x} x values but {y} y values")]
    SeriesLength { name: String, x: usize, y: usize },
    /// A CSV row whose length is not the header's.
    #[error("{}: row {row} has {got} values but the header has {expected} columns", path.display())]
    RowLength { path: PathBuf, row: u64, got: usize, expected: usize },
    /// Two arrays of the same dataset have the same name.
    #[error("array name `{0}` is used twice in the same dataset")]
    DuplicateName(String),
    /// An array name that VTK readers cannot take (empty, or with control characters).
    #[error("array name {0:?} is not usable (empty, or contains control characters)")]
    BadName(String),
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {vertex}, but the mesh has {vertices} vertices")]
    BadIndex { triangle: usize, vertex: u32, vertices: usize },
    /// A value that cannot be written (a time that is not finite, a path that is not UTF-8, …).
    #[error("{0}")]
    Invalid(String),
    /// No TrueType font could be found for the text of a plot.
    #[error(
        "no font for plot text: set TILTH_FONT to a .ttf file, or install one \
         (Debian: apt-get install fonts-dejavu-core); looked at: {tried}"
    )]
    NoFont { tried: String },
    /// The plotting library failed.
    #[error("plot {}: {message}", path.display())]
    Plot { path: PathBuf, message: String },
}

impl MeasureError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        MeasureError::Io { path: path.into(), source }
    }
}
