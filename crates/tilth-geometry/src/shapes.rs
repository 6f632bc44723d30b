//! Simple shapes: soil-bin walls, rectangles, plates (thin boxes).

use glam::DVec3;

use crate::error::GeometryError;
use crate::mesh::TriMesh;

/// One of the five walls of an open-topped bin.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BoxWall {
    Floor,
    XMin,
    XMax,
    YMin,
    YMax,
}

impl BoxWall {
    pub const ALL: [BoxWall; 5] =
        [BoxWall::Floor, BoxWall::XMin, BoxWall::XMax, BoxWall::YMin, BoxWall::YMax];

    /// The wall's normal, pointing into the bin.
    pub fn inward_normal(self) -> DVec3 {
        match self {
            BoxWall::Floor => DVec3::Z,
            BoxWall::XMin => DVec3::X,
            BoxWall::XMax => -DVec3::X,
            BoxWall::YMin => DVec3::Y,
            BoxWall::YMax => -DVec3::Y,
        }
    }
}

fn check_box(min: DVec3, max: DVec3) -> Result<(), GeometryError> {
    if !(min.is_finite() && max.is_finite() && min.cmplt(max).all()) {
        return Err(GeometryError::param(
            "box",
            format!("min {min} and max {max} must be finite with min < max on every axis"),
        ));
    }
    Ok(())
}

/// Appends the quad a-b-c-d (a loop around the face) as two triangles whose normals point
/// along `toward`.
fn push_quad(tris: &mut Vec<[u32; 3]>, v: &[DVec3], q: [u32; 4], toward: DVec3) {
    let [a, b, c, d] = q;
    let n = (v[b as usize] - v[a as usize]).cross(v[c as usize] - v[a as usize]);
    if n.dot(toward) >= 0.0 {
        tris.push([a, b, c]);
        tris.push([a, c, d]);
    } else {
        tris.push([a, c, b]);
        tris.push([a, d, c]);
    }
}

fn corners(min: DVec3, max: DVec3) -> Vec<DVec3> {
    // Index bits: x = 1, y = 2, z = 4.
    (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 != 0 { max.x } else { min.x },
                if i & 2 != 0 { max.y } else { min.y },
                if i & 4 != 0 { max.z } else { min.z },
            )
        })
        .collect()
}

fn wall_quad(w: BoxWall) -> [u32; 4] {
    match w {
        BoxWall::Floor => [0, 1, 3, 2],
        BoxWall::XMin => [0, 2, 6, 4],
        BoxWall::XMax => [1, 3, 7, 5],
        BoxWall::YMin => [0, 1, 5, 4],
        BoxWall::YMax => [2, 3, 7, 6],
    }
}

/// The five walls of a bin (floor at `min.z`, four sides up to `max.z`, no lid) as one welded
/// surface of 10 triangles with normals pointing into the bin. Its only boundary is the open
/// top rim (4 edges).
pub fn open_box(min: DVec3, max: DVec3) -> Result<TriMesh, GeometryError> {
    check_box(min, max)?;
    let vertices = corners(min, max);
    let mut triangles = Vec::with_capacity(10);
    for w in BoxWall::ALL {
        push_quad(&mut triangles, &vertices, wall_quad(w), w.inward_normal());
    }
    Ok(TriMesh { vertices, triangles })
}

/// The five walls of [`open_box`] as separate meshes (two triangles each), so that each can
/// be a wall of its own (with its own force record).
pub fn box_walls(min: DVec3, max: DVec3) -> Result<Vec<(BoxWall, TriMesh)>, GeometryError> {
    check_box(min, max)?;
    let all = corners(min, max);
    Ok(BoxWall::ALL
        .iter()
        .map(|&w| {
            let q = wall_quad(w);
            let vertices: Vec<DVec3> = q.iter().map(|&i| all[i as usize]).collect();
            let mut triangles = Vec::with_capacity(2);
            push_quad(&mut triangles, &vertices, [0, 1, 2, 3], w.inward_normal());
            (w, TriMesh { vertices, triangles })
        })
        .collect())
}

fn frame(u: DVec3, v: DVec3) -> Result<(DVec3, DVec3), GeometryError> {
    let (uu, vv) = (u.normalize_or_zero(), v.normalize_or_zero());
    if uu == DVec3::ZERO || vv == DVec3::ZERO || !uu.is_finite() || !vv.is_finite() || uu.dot(vv).abs() > 1e-9
    {
        return Err(GeometryError::param(
            "rectangle",
            format!("u = {u} and v = {v} must be non-zero, finite and perpendicular"),
        ));
    }
    Ok((uu, vv))
}

fn check_size(name: &str, v: f64) -> Result<(), GeometryError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(GeometryError::param("rectangle", format!("{name} = {v} must be a finite number > 0")));
    }
    Ok(())
}

/// A rectangle of `size_u` × `size_v` centred at `center`, spanned by the perpendicular
/// directions `u` and `v` (normalised here), as two triangles with normal u × v.
pub fn rectangle(
    center: DVec3,
    u: DVec3,
    v: DVec3,
    size_u: f64,
    size_v: f64,
) -> Result<TriMesh, GeometryError> {
    let (u, v) = frame(u, v)?;
    check_size("size_u", size_u)?;
    check_size("size_v", size_v)?;
    let (hu, hv) = (u * 0.5 * size_u, v * 0.5 * size_v);
    let vertices = vec![center - hu - hv, center + hu - hv, center + hu + hv, center - hu + hv];
    Ok(TriMesh { vertices, triangles: vec![[0, 1, 2], [0, 2, 3]] })
}

/// A flat plate (a blade) of `size_u` × `size_v` × `thickness`, its mid-plane centred at
/// `center` and spanned by the perpendicular `u` and `v`: a closed box of 12 triangles with
/// outward normals.
pub fn plate(
    center: DVec3,
    u: DVec3,
    v: DVec3,
    size_u: f64,
    size_v: f64,
    thickness: f64,
) -> Result<TriMesh, GeometryError> {
    let (u, v) = frame(u, v)?;
    check_size("size_u", size_u)?;
    check_size("size_v", size_v)?;
    check_size("thickness", thickness)?;
    let n = u.cross(v);
    let h = [u * 0.5 * size_u, v * 0.5 * size_v, n * 0.5 * thickness];
    let vertices: Vec<DVec3> = (0..8)
        .map(|i| {
            let s = |bit: u32| if i & bit != 0 { 1.0 } else { -1.0 };
            center + h[0] * s(1) + h[1] * s(2) + h[2] * s(4)
        })
        .collect();
    let mut triangles = Vec::with_capacity(12);
    let faces: [([u32; 4], DVec3); 6] = [
        ([0, 1, 3, 2], -n),
        ([4, 5, 7, 6], n),
        ([0, 2, 6, 4], -u),
        ([1, 3, 7, 5], u),
        ([0, 1, 5, 4], -v),
        ([2, 3, 7, 6], v),
    ];
    for (q, out) in faces {
        push_quad(&mut triangles, &vertices, q, out);
    }
    Ok(TriMesh { vertices, triangles })
}

/// An open-topped cylindrical cup (the vane test's container): a floor disc centred at
/// `center` (a fan of `segments` triangles) and a vertical side of `segments` flat quads
/// up to `height`, its vertices on the circle of `radius`; normals face the inside.
pub fn cylinder_cup(center: DVec3, radius: f64, height: f64, segments: usize) -> TriMesh {
    let n = segments.max(3);
    let ring = |z: f64| {
        (0..n).map(move |k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            center + DVec3::new(radius * a.cos(), radius * a.sin(), z)
        })
    };
    let mut vertices: Vec<DVec3> = vec![center];
    vertices.extend(ring(0.0));
    vertices.extend(ring(height));
    let mut triangles = Vec::with_capacity(3 * n);
    for k in 0..n as u32 {
        let (a, b) = (1 + k, 1 + (k + 1) % n as u32);
        // floor, normal +z (counter-clockwise seen from above)
        triangles.push([0, a, b]);
        // side quad a b b' a', normal toward the axis
        let (ta, tb) = (a + n as u32, b + n as u32);
        triangles.push([a, tb, b]);
        triangles.push([a, ta, tb]);
    }
    TriMesh { vertices, triangles }
}

#[cfg(test)]
mod cup_tests {
    use super::*;

    /// The floor's area is the inscribed polygon's, ½nR²sin(2π/n); the side's is n·2R
    /// sin(π/n)·h; every floor normal is +z and every side normal points at the axis.
    #[test]
    fn the_cup_has_a_polygonal_floor_and_an_inward_side() {
        let (r, h, n) = (0.045, 0.1, 64usize);
        let m = cylinder_cup(DVec3::new(0.0, 0.0, 0.01), r, h, n);
        let pi = std::f64::consts::PI;
        let floor: f64 = (0..m.triangles.len()).filter(|&i| m.normal(i).z > 0.5).map(|i| m.area(i)).sum();
        assert!((floor - 0.5 * n as f64 * r * r * (2.0 * pi / n as f64).sin()).abs() < 1e-12, "{floor}");
        let side: f64 =
            (0..m.triangles.len()).filter(|&i| m.normal(i).z.abs() < 1e-9).map(|i| m.area(i)).sum();
        assert!((side - n as f64 * 2.0 * r * (pi / n as f64).sin() * h).abs() < 1e-12, "{side}");
        for i in 0..m.triangles.len() {
            let nrm = m.normal(i);
            if nrm.z.abs() < 1e-9 {
                let c = m.centroid(i);
                assert!(nrm.dot(DVec3::new(c.x, c.y, 0.0)) < 0.0, "side normal outward at {i}");
            }
        }
    }
}
