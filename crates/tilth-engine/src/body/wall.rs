//! Rigid walls with prescribed motion: infinite planes and finite rectangles.
//!
//! A wall answers one geometric question, the closest point of its surface to a sphere
//! centre; tool meshes (next issue) will answer the same question through `WallShape`.

use super::mesh::MeshShape;
use crate::material::MaterialId;
use glam::DVec3;

/// Geometry of a wall, in world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub enum WallShape {
    /// One-sided infinite plane through `point`; spheres live on the side `normal` points to.
    Plane { point: DVec3, normal: DVec3 },
    /// Two-sided finite rectangle: centre, unit in-plane axes `u`, `v`, half extents.
    Rect { center: DVec3, u: DVec3, v: DVec3, half_u: f64, half_v: f64 },
    /// A triangle mesh (a tool); contacts by feature (PHYSICS.md §6.4).
    Mesh(MeshShape),
}

impl WallShape {
    /// The point of the wall surface closest to `x`.
    #[inline]
    pub fn closest_point(&self, x: DVec3) -> DVec3 {
        match *self {
            WallShape::Plane { point, normal } => x - normal * (x - point).dot(normal),
            WallShape::Rect { center, u, v, half_u, half_v } => {
                let d = x - center;
                let a = d.dot(u).clamp(-half_u, half_u);
                let b = d.dot(v).clamp(-half_v, half_v);
                center + u * a + v * b
            }
            WallShape::Mesh(ref m) => m.closest_point(x).0,
        }
    }

    /// Contact direction from a sphere centre `x` towards the wall (the contact normal n̂,
    /// sphere = end 1) and the centre distance to the surface (negative behind a plane).
    #[inline]
    pub fn normal_and_distance(&self, x: DVec3) -> (DVec3, f64) {
        match *self {
            WallShape::Plane { point, normal } => (-normal, (x - point).dot(normal)),
            WallShape::Rect { u, v, .. } => {
                let q = self.closest_point(x);
                let d = q - x;
                let len = d.length();
                if len > 1e-300 {
                    (d / len, len)
                } else {
                    // centre exactly on the rectangle: push along its normal
                    (-(u.cross(v)), 0.0)
                }
            }
            WallShape::Mesh(ref m) => {
                let (q, d) = m.closest_point(x);
                ((q - x) / d.max(1e-300), d)
            }
        }
    }

    fn rotate_about(&mut self, pivot: DVec3, rot: glam::DQuat) {
        match self {
            WallShape::Plane { point, normal } => {
                *point = pivot + rot * (*point - pivot);
                *normal = (rot * *normal).normalize();
            }
            WallShape::Rect { center, u, v, .. } => {
                *center = pivot + rot * (*center - pivot);
                *u = (rot * *u).normalize();
                *v = (rot * *v).normalize();
            }
            WallShape::Mesh(m) => {
                m.translation = pivot + rot * (m.translation - pivot);
                m.rotation = (rot * m.rotation).normalize();
            }
        }
    }

    fn translate(&mut self, dx: DVec3) {
        match self {
            WallShape::Plane { point, .. } => *point += dx,
            WallShape::Rect { center, .. } => *center += dx,
            WallShape::Mesh(m) => m.translation += dx,
        }
    }

    /// Largest distance of the surface from `pivot` (∞ for a plane), bounds wall travel
    /// under spin.
    fn extent_from(&self, pivot: DVec3) -> f64 {
        match *self {
            WallShape::Plane { .. } => f64::INFINITY,
            WallShape::Rect { center, half_u, half_v, .. } => {
                (center - pivot).length() + (half_u * half_u + half_v * half_v).sqrt()
            }
            WallShape::Mesh(ref m) => m.extent_from(pivot),
        }
    }
}

/// A rigid wall: geometry, material, prescribed velocity and the load it receives.
#[derive(Clone, Debug)]
pub struct Wall {
    pub name: String,
    pub shape: WallShape,
    pub material: MaterialId,
    /// Translation velocity `v_w` [m/s].
    pub velocity: DVec3,
    /// Spin `ω_w` [rad/s] about `center_of_rotation`.
    pub spin: DVec3,
    pub center_of_rotation: DVec3,
    /// Total contact force on the wall in the last step [N].
    pub force: DVec3,
    /// Total moment about `center_of_rotation` in the last step [N·m].
    pub moment: DVec3,
    /// `∫F dt` since the world began [N·s], summed every step: a force history averaged
    /// over an interval is `ΔI/Δt` (studies.md §1.6), whatever steps the samples fall on.
    pub impulse: DVec3,
    /// `∫M dt` about the centre of rotation since the world began [N·m·s].
    pub angular_impulse: DVec3,
    /// `∫(F·v_w + M·ω_w) dt` [J]: the work the contacts do on the wall (the tool's power
    /// drawn over an interval is `−ΔW/Δt`, exact also while `v_w`, `ω_w` change).
    pub work: f64,
    /// Largest distance of the surface from the centre of rotation (rigid, so constant).
    reach: f64,
}

impl Wall {
    pub fn new(name: impl Into<String>, shape: WallShape, material: MaterialId) -> Self {
        let c = match shape {
            WallShape::Plane { point, .. } => point,
            WallShape::Rect { center, .. } => center,
            WallShape::Mesh(ref m) => m.translation,
        };
        let reach = shape.extent_from(c);
        Self {
            name: name.into(),
            shape,
            material,
            velocity: DVec3::ZERO,
            spin: DVec3::ZERO,
            center_of_rotation: c,
            force: DVec3::ZERO,
            moment: DVec3::ZERO,
            impulse: DVec3::ZERO,
            angular_impulse: DVec3::ZERO,
            work: 0.0,
            reach,
        }
    }

    /// Sets the centre of rotation (the axle of a disc).
    pub fn set_center_of_rotation(&mut self, c: DVec3) {
        self.center_of_rotation = c;
        self.reach = self.shape.extent_from(c);
    }

    /// Velocity of the wall's material point at `x`: `v_w + ω_w × (x − x_cr)` (PHYSICS.md §7.1).
    #[inline]
    pub fn velocity_at(&self, x: DVec3) -> DVec3 {
        self.velocity + self.spin.cross(x - self.center_of_rotation)
    }

    /// Adds this step's load, held over `dt`, to the running integrals (before `advance`,
    /// so `v_w`, `ω_w` are the ones the step's contacts saw).
    #[inline]
    pub(crate) fn accumulate_load(&mut self, dt: f64) {
        self.impulse += self.force * dt;
        self.angular_impulse += self.moment * dt;
        self.work += (self.force.dot(self.velocity) + self.moment.dot(self.spin)) * dt;
    }

    /// Rigid update over one step, exact for constant `v_w`, `ω_w`. Returns an upper bound
    /// of how far any surface point moved.
    pub fn advance(&mut self, dt: f64) -> f64 {
        let mut travel = self.velocity.length() * dt;
        let w = self.spin.length();
        if w > 0.0 {
            let rot = glam::DQuat::from_axis_angle(self.spin / w, w * dt);
            travel += w * dt * self.reach;
            self.shape.rotate_about(self.center_of_rotation, rot);
        }
        let dx = self.velocity * dt;
        self.shape.translate(dx);
        self.center_of_rotation += dx;
        travel
    }
}

/// The six inward-facing planes of an axis-aligned box `[min, max]` (`open_top` drops the
/// top plane, as for a soil bin).
pub fn box_planes(min: DVec3, max: DVec3, open_top: bool) -> Vec<(&'static str, WallShape)> {
    let mut planes = vec![
        ("xmin", WallShape::Plane { point: min, normal: DVec3::X }),
        ("xmax", WallShape::Plane { point: max, normal: -DVec3::X }),
        ("ymin", WallShape::Plane { point: min, normal: DVec3::Y }),
        ("ymax", WallShape::Plane { point: max, normal: -DVec3::Y }),
        ("zmin", WallShape::Plane { point: min, normal: DVec3::Z }),
    ];
    if !open_top {
        planes.push(("zmax", WallShape::Plane { point: max, normal: -DVec3::Z }));
    }
    planes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rect_closest_point_clamps_to_edges() {
        let s = WallShape::Rect { center: DVec3::ZERO, u: DVec3::X, v: DVec3::Y, half_u: 1.0, half_v: 0.5 };
        assert_eq!(s.closest_point(DVec3::new(0.2, 0.1, 3.0)), DVec3::new(0.2, 0.1, 0.0));
        assert_eq!(s.closest_point(DVec3::new(2.0, -1.0, 1.0)), DVec3::new(1.0, -0.5, 0.0));
        let (n, d) = s.normal_and_distance(DVec3::new(0.0, 0.0, 2.0));
        assert_eq!(n, -DVec3::Z);
        assert_eq!(d, 2.0);
    }

    /// PHYSICS.md §7.4 test 4: a vertex 0.3 m from the axle keeps its distance to 1e-10
    /// over 1 s of spin at 7.4074 rad/s with Δt = 1e-5, and the axle travels 2.2222 m.
    #[test]
    fn rigid_motion_is_exact() {
        let v = 2.2222;
        let w = 7.4074;
        let mut wall = Wall::new(
            "disc",
            WallShape::Rect {
                center: DVec3::new(0.3, 0.0, 0.0),
                u: DVec3::X,
                v: DVec3::Z,
                half_u: 1e-3,
                half_v: 1e-3,
            },
            0,
        );
        wall.set_center_of_rotation(DVec3::ZERO);
        wall.velocity = DVec3::new(v, 0.0, 0.0);
        wall.spin = DVec3::new(0.0, w, 0.0);
        for _ in 0..100_000 {
            wall.advance(1e-5);
        }
        let WallShape::Rect { center, .. } = wall.shape else { unreachable!() };
        let r = center - wall.center_of_rotation;
        assert!((r.length() - 0.3).abs() < 1e-10, "{}", r.length());
        assert!((wall.center_of_rotation.x - v).abs() < 1e-9);
        // angle turned about +y: x = 0.3 cos θ, z = −0.3 sin θ
        let theta = (-r.z).atan2(r.x).rem_euclid(2.0 * std::f64::consts::PI);
        let expected = w.rem_euclid(2.0 * std::f64::consts::PI);
        assert!((theta - expected).abs() < 1e-8, "{theta} vs {expected}");
    }
}
