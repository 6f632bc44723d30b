//! Narrow phase: one file per shape pair, each turning two bodies' current poses into
//! contact geometry (`Touch`, or a list of hits for walls). No forces, no history: the
//! shared step in `contact/resolve.rs` takes it from here.

pub mod capsule_capsule;
pub mod capsule_sphere;
pub mod capsule_wall;
pub mod sphere_sphere;
pub mod sphere_wall;

use glam::DVec3;

/// Two-body contact geometry: unit normal from end 1 to end 2, gap (negative when
/// overlapping) and contact point (mid-overlap).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touch {
    pub normal: DVec3,
    pub gap: f64,
    pub point: DVec3,
}
