//! Outputs a researcher opens directly.
//!
//! - [`vtk`]: VTK XML files for ParaView — particles as an UnstructuredGrid (`.vtu`), meshes
//!   as PolyData (`.vtp`), residue capsules as glyph points (axis, length, radius, velocity…)
//!   or as tessellated closed surfaces, and a `.pvd` collection that strings frames into a
//!   time series. Binary data is appended raw (UInt64 headers, little endian).
//! - [`topview`]: exact orthographic top views of spheres and capsules (highest body per
//!   pixel), pixel counts per class, residue cover and the residue incorporation rate R_I,
//!   binary and coloured PNGs.
//! - [`tracers`]: residue tracer trajectories (`tracers.csv`, long format, resumable), final
//!   displacements and displacement plots.
//! - [`render`]: the one renderer of particle-field pictures (PNG): top, side and front
//!   orthographic views with a z-buffer, sections (slabs), colour maps with a colour bar,
//!   categorical legends, highlights, overlays (profiles, markers), axis ticks in mm.
//! - [`image`]: raw RGB / greyscale rasters to PNG.
//! - [`plot`]: PNG line plots (tool forces against travel distance, time series).
//! - [`stats`]: steady-state statistics of a sampled signal.
//! - [`csv`]: a small buffered CSV writer for columns of `f64`.
//! - [`tool_forces`]: the tool-force probe (draft, lateral, vertical, torque, power).
//! - [`frames`]: VTK frames of a running world.
//!
//! The writers know nothing about the engine (plain slices in, files out; the top view and
//! the tracer log too); the probes (`tool_forces`, `frames`) read a `World` and never change
//! it. Every file that is written whole (VTK, PVD, PNG) is written to a temporary file
//! beside its target and then renamed over it, so a crash never leaves a half-written file
//! under the final name.
//!
//! ```no_run
//! use tilth_measure::{line_plot, window_mean_std, middle_window, write_particles_vtu};
//! use tilth_measure::{DataArray, Pvd, Series};
//!
//! # fn main() -> Result<(), tilth_measure::MeasureError> {
//! // One frame of particles, listed in a collection ParaView opens as a time series.
//! let points = [[0.0, 0.0, 0.01], [0.02, 0.0, 0.01]];
//! let radius = [0.01, 0.01];
//! let ids = DataArray::ints("id", vec![0, 1]);
//! write_particles_vtu("out/particles_0000.vtu", &points, &radius, &[ids])?;
//! let mut pvd = Pvd::new("out/particles.pvd");
//! pvd.add(0.0, "particles_0000.vtu", 0);
//! pvd.write()?;
//!
//! // A force history and its steady-state mean over the middle half of the pass.
//! let x: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
//! let fx: Vec<f64> = x.iter().map(|d| 150.0 + 10.0 * (d * 40.0).sin()).collect();
//! line_plot("out/draft.png", "Draft", "travel distance (m)", "force (N)",
//!           &[Series::new("draft", x.clone(), fx.clone())])?;
//! let (from, to) = middle_window(x[0], x[99], 0.5);
//! let (mean, std, n) = window_mean_std(&x, &fx, from, to).expect("samples in the window");
//! println!("draft {mean:.1} ± {std:.1} N over {n} samples");
//! # Ok(())
//! # }
//! ```

pub mod csv;
mod error;
pub mod frames;
pub mod fsutil;
pub mod harrow;
pub mod image;
pub mod plot;
pub mod render;
pub mod section;
pub mod stalks;
pub mod stats;
pub mod tool_forces;
pub mod topview;
pub mod tracers;
pub mod vane;
pub mod vtk;

pub use csv::CsvWriter;
pub use error::MeasureError;
pub use plot::{line_plot, line_plot_with, PlotOptions, Series};
pub use stats::{middle_mean_std, middle_window, window_mean_std, DEFAULT_MIDDLE_FRACTION};
pub use vtk::{
    capsule_mesh, dvec3_to_arrays, read_f64_arrays, read_i32_arrays, write_capsule_surfaces_vtp,
    write_capsules_vtu, write_mesh_vtp, write_particles_vtu, DataArray, DataValues, Pvd, PvdEntry,
};

pub use image::{write_gray_png, write_rgb_png};
pub use topview::{
    capsule_top, sphere_top, BodyRef, Class, ColourStyle, PixelCounts, TopCapsule, TopSphere, TopView,
    ViewArea, DEFAULT_PIXEL, TRACER_BLUE,
};
pub use tracers::{Tracer, TracerDisplacement, TracerLog, TracerSample, TRACER_HEADER};

pub use frames::FrameWriter;

/// The first multiple of `interval` after `t` (with a little tolerance for rounding).
/// Probes sample on this fixed grid of simulated time, not at "last sample + interval",
/// so a run's samples fall at the same times however it got there (fresh, from a saved
/// bin, or resumed from a checkpoint).
pub fn next_on_grid(t: f64, interval: f64) -> f64 {
    ((t / interval * (1.0 + 1e-12) + 1e-9).floor() + 1.0) * interval
}
pub use tool_forces::{ToolForceRecorder, ToolSpec, ToolSummary};
