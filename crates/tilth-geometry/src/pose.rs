//! Placing a disc in the world (studies.md §1.5). World axes: x travel, y lateral, z up.

use glam::{DQuat, DVec3};

/// The rotation that takes a disc from its own frame (axis +z, concave face toward +z; see
/// [`crate::disc`]) to the world for tilt angle α and disc (gang) angle β, built as in
/// studies.md §1.5:
///
/// 1. axis along +y (concave face toward +y), rim plane x–z: α = β = 0;
/// 2. rotate about z so that the concave-face normal becomes n = (sin β, cos β, 0);
/// 3. tilt about the rim plane's horizontal diameter t = (cos β, −sin β, 0) so that
///    n = (sin β cos α, cos β cos α, sin α).
///
/// Angles in radians; pass −α or −β to reverse a sense.
pub fn disc_orientation(tilt: f64, disc_angle: f64) -> DQuat {
    let to_y = DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2); // +z → +y
    let yaw = DQuat::from_rotation_z(-disc_angle); // +y → (sin β, cos β, 0)
    let t = DVec3::new(disc_angle.cos(), -disc_angle.sin(), 0.0);
    let tilt_q = DQuat::from_axis_angle(t, tilt); // n → n cos α + (t × n) sin α, t × n = +z
    tilt_q * yaw * to_y
}

/// World z of the rim circle's centre (the disc frame's origin) for working depth `depth`
/// below the soil surface `soil_surface_z`: z_s − D + R cos α (studies.md §1.5).
pub fn disc_centre_z(soil_surface_z: f64, depth: f64, rim_radius: f64, tilt: f64) -> f64 {
    soil_surface_z - depth + rim_radius * tilt.cos()
}

/// Free-rolling angular velocity (rad/s, world frame) of a disc with world axis `axis`
/// (the concave-face normal) travelling at `speed` along +x: |ω| = V/R about the axis, with the
/// sense that moves the lowest rim point backward (−x) relative to the centre (studies.md
/// §1.5). For a horizontal axis along x (β = 90°) the sense is undefined and +axis is used.
pub fn rolling_angular_velocity(axis: DVec3, speed: f64, rim_radius: f64) -> DVec3 {
    let n = axis.normalize_or_zero();
    let w = n * (speed / rim_radius);
    // Lowest rim point relative to the centre: −(z projected on the rim plane), scaled to R.
    let down = -(DVec3::Z - n * n.z).normalize_or_zero() * rim_radius;
    if w.cross(down).x > 0.0 {
        -w
    } else {
        w
    }
}
