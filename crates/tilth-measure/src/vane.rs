//! The virtual vane shear test (studies.md §5.4): the torque the soil exerts on a vane
//! about its axis against the rotation angle, and its maximum T_S.
//!
//! Each row of `vane.csv` is the average over the interval since the previous row (the
//! wall's angular-impulse integral, as in `forces.csv`), so every step's contacts count.
//! The torque is the *resisting* torque, `T = −M·ŝ` with ŝ the unit spin direction (the
//! tool's axis signed by its rotation), positive when the soil holds the vane back.

use crate::{CsvWriter, MeasureError};
pub use glam::DQuat;
use glam::DVec3;
use std::path::Path;

/// Torque about the axis through `centre` along unit `axis` of forces `f` acting at
/// points `p`: Σ ((p − c) × f)·â.
pub fn axial_torque(contacts: &[(DVec3, DVec3)], centre: DVec3, axis: DVec3) -> f64 {
    contacts.iter().map(|&(p, f)| (p - centre).cross(f).dot(axis)).sum()
}

/// The rotation angle [rad] about unit `axis` that takes orientation `start` to `now`
/// (the axial part of `now · start⁻¹`), in (−π, π].
pub fn angle_about(start: DQuat, now: DQuat, axis: DVec3) -> f64 {
    let q = now * start.inverse();
    let s = DVec3::new(q.x, q.y, q.z).dot(axis);
    let a = 2.0 * s.atan2(q.w);
    if a > std::f64::consts::PI {
        a - std::f64::consts::TAU
    } else if a <= -std::f64::consts::PI {
        a + std::f64::consts::TAU
    } else {
        a
    }
}

/// Continues `previous` (an unwrapped angle) with a new wrapped reading: the multiple of
/// 2π that keeps the step below π.
pub fn unwrap_angle(previous: f64, wrapped: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let k = ((previous - wrapped) / tau).round();
    wrapped + k * tau
}

pub const VANE_HEADER: [&str; 3] = ["time_s", "angle_deg", "torque_Nm"];

/// The maximum torque T_S of `rows` (time, angle in degrees, torque) and the angle it is
/// reached at; only rows once the vane has turned (angle > 0) count. `None` before that.
pub fn peak_torque(rows: &[[f64; 3]]) -> Option<(f64, f64)> {
    rows.iter().filter(|r| r[1] > 0.0 && r[2].is_finite()).map(|r| (r[2], r[1])).fold(
        None,
        |best: Option<(f64, f64)>, x| match best {
            Some(b) if b.0 >= x.0 => Some(b),
            _ => Some(x),
        },
    )
}

/// `vane.csv` and the torque–angle plot.
pub struct VaneLog {
    csv: CsvWriter,
    pub rows: Vec<[f64; 3]>,
}

impl VaneLog {
    pub fn create(path: &Path) -> Result<Self, MeasureError> {
        Ok(Self { csv: CsvWriter::create(path, &VANE_HEADER)?, rows: Vec::new() })
    }

    /// Continues `path` after a resume at `time`: rows after it are dropped.
    pub fn resume(path: &Path, time: f64) -> Result<Self, MeasureError> {
        crate::tool_forces::truncate_after(path, time)?;
        let (csv, rows) = CsvWriter::append(path, &VANE_HEADER)?;
        Ok(Self { csv, rows: rows.into_iter().map(|r| [r[0], r[1], r[2]]).collect() })
    }

    pub fn row(&mut self, time: f64, angle_deg: f64, torque: f64) -> Result<(), MeasureError> {
        self.csv.row(&[time, angle_deg, torque])?;
        self.rows.push([time, angle_deg, torque]);
        Ok(())
    }

    pub fn flush(&mut self) -> Result<(), MeasureError> {
        self.csv.flush()
    }

    /// The torque against angle, rotation rows only.
    pub fn plot(&self, path: &Path, title: &str) -> Result<(), MeasureError> {
        let turned: Vec<&[f64; 3]> = self.rows.iter().filter(|r| r[1] > 0.0).collect();
        let x = turned.iter().map(|r| r[1]).collect();
        let y = turned.iter().map(|r| r[2]).collect();
        crate::line_plot(
            path,
            title,
            "rotation angle (deg)",
            "torque about the vane axis (N·m)",
            &[crate::Series::new("T (interval average)", x, y)],
        )
    }
}

/// A broken bond for the break pictures: where it broke (the contact point) and the group
/// (index into the legend, e.g. the stage it broke in) that colours it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BreakPoint {
    pub at: [f64; 3],
    pub group: usize,
}

/// The broken bonds in a section through the vane axis: the plane y = `axis_at[1]` seen from
/// the side (x–z), `thickness` thick. The spheres whose centre lies in it are drawn grey, the
/// vane's triangles that lie wholly in it (the blade in the plane) dark, and each break in
/// it a marker coloured by its group (`groups` names the legend entries, `category(k)`).
pub fn breaks_section_picture(
    spheres: &[([f64; 3], f64)],
    breaks: &[BreakPoint],
    groups: &[String],
    vane: &[[[f64; 3]; 3]],
    axis_at: [f64; 2],
    thickness: f64,
    title: &str,
) -> crate::render::Picture {
    use crate::render::{category, Axis, Picture, Slab, View};
    let slab = Slab::new(Axis::Y, axis_at[1], thickness);
    let mut pic = Picture::new(View::Side).title(title);
    pic.slab = Some(slab);
    for &(c, r) in spheres {
        pic.sphere(c, r, [190, 190, 190]);
    }
    for t in vane.iter().filter(|t| t.iter().all(|&c| slab.contains(c))) {
        pic.triangle(*t, [60, 60, 70]);
    }
    for b in breaks.iter().filter(|b| slab.contains(b.at)) {
        pic.marker(b.at, category(b.group));
    }
    for (k, g) in groups.iter().enumerate() {
        pic.category(g.clone(), category(k));
    }
    pic
}

/// The frame of [`breaks_radial_picture`] [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadialFrame {
    /// The vane axis (vertical) in plan.
    pub axis_at: [f64; 2],
    /// The blades' radial extent and their bottom and top heights.
    pub vane_width: f64,
    pub vane_z: (f64, f64),
    /// The container's wall radius and the heights shown.
    pub r_max: f64,
    pub z_range: (f64, f64),
}

/// Every broken bond at its distance from the vane axis and its height: a radial section
/// (r–z, drawn as x–z from the side) of the whole bed folded onto one half-plane, with the
/// blade's outline and the container's wall.
pub fn breaks_radial_picture(
    breaks: &[BreakPoint],
    groups: &[String],
    frame: RadialFrame,
    title: &str,
) -> crate::render::Picture {
    use crate::render::{category, Picture, View};
    let RadialFrame { axis_at, vane_width, vane_z, r_max, z_range } = frame;
    let mut pic = Picture::new(View::Side).title(title);
    let pad = 0.03 * r_max;
    pic.extent = Some([-pad, r_max + pad, z_range.0 - pad, z_range.1 + pad]);
    for b in breaks {
        let r = (b.at[0] - axis_at[0]).hypot(b.at[1] - axis_at[1]);
        pic.marker([r, 0.0, b.at[2]], category(b.group));
    }
    let (lo, hi) = vane_z;
    pic.outline(
        vec![[0.0, 0.0, lo], [vane_width, 0.0, lo], [vane_width, 0.0, hi], [0.0, 0.0, hi]],
        [40, 40, 50],
    );
    pic.polyline(vec![[r_max, 0.0, z_range.0], [r_max, 0.0, z_range.1]], [40, 90, 200]);
    for (k, g) in groups.iter().enumerate() {
        pic.category(g.clone(), category(k));
    }
    pic.category("vane blade (radius, height)", [40, 40, 50]);
    pic.category("container wall", [40, 90, 200]);
    pic
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four blades with a tangential force at the tip of each: 4 × 0.01 m × 2 N = 0.08 N·m
    /// about +z; radial and axial forces add nothing; a shifted centre on the axis changes
    /// nothing, and the opposite axis flips the sign.
    #[test]
    fn torque_about_the_axis_of_a_constructed_contact_set() {
        let c = DVec3::new(0.1, 0.2, 0.05);
        let mut set = Vec::new();
        for k in 0..4 {
            let a = std::f64::consts::FRAC_PI_2 * k as f64;
            let r = DVec3::new(a.cos(), a.sin(), 0.0);
            let t = DVec3::Z.cross(r);
            set.push((c + r * 0.01 - DVec3::Z * 0.02, t * 2.0 + r * 5.0 + DVec3::Z * 3.0));
        }
        assert!((axial_torque(&set, c, DVec3::Z) - 0.08).abs() < 1e-15);
        assert!((axial_torque(&set, c + DVec3::Z * 0.3, DVec3::Z) - 0.08).abs() < 1e-15);
        assert!((axial_torque(&set, c, -DVec3::Z) + 0.08).abs() < 1e-15);
    }

    #[test]
    fn angles_about_the_axis_and_their_unwrapping() {
        let start = DQuat::from_rotation_x(0.3);
        let now = DQuat::from_rotation_z(0.2) * start;
        assert!((angle_about(start, now, DVec3::Z) - 0.2).abs() < 1e-12);
        let far = DQuat::from_rotation_z(3.5) * start;
        let w = angle_about(start, far, DVec3::Z);
        assert!((w - (3.5 - std::f64::consts::TAU)).abs() < 1e-12, "{w}");
        assert!((unwrap_angle(3.4, w) - 3.5).abs() < 1e-12);
        // peak: only turned rows; the largest torque and its angle
        let rows = [[0.0, 0.0, 9.0], [1.0, 2.0, 0.5], [2.0, 4.0, 0.9], [3.0, 6.0, 0.7]];
        assert_eq!(peak_torque(&rows), Some((0.9, 4.0)));
        assert_eq!(peak_torque(&rows[..1]), None);
    }
    /// The section keeps the spheres, breaks and blade triangles in its slab only; the
    /// radial picture puts each break at its distance from the axis.
    #[test]
    fn break_pictures_keep_the_slab_and_fold_onto_the_radius() {
        let spheres = [([0.002, 0.0005, 0.01], 0.00125), ([0.002, 0.004, 0.01], 0.00125)];
        let breaks = [
            BreakPoint { at: [0.003, 0.001, 0.02], group: 0 },
            BreakPoint { at: [0.0, 0.006, 0.02], group: 1 },
        ];
        let groups = vec!["insert".to_string(), "shear".to_string()];
        let vane = [
            [[0.0, -0.0007, 0.0], [0.005, -0.0007, 0.0], [0.005, 0.0007, 0.01]],
            [[0.0, 0.0, 0.0], [0.0, 0.005, 0.0], [0.0, 0.005, 0.01]],
        ];
        let pic = breaks_section_picture(&spheres, &breaks, &groups, &vane, [0.0, 0.0], 0.0025, "t");
        assert_eq!(pic.markers.len(), 1);
        assert_eq!(pic.markers[0].at, [0.003, 0.001, 0.02]);
        assert_eq!(pic.triangles.len(), 1);
        assert_eq!(pic.categories.len(), 2);
        let r = pic.render().expect("renders");
        assert_eq!(r.spheres_drawn, 1);
        let frame = RadialFrame {
            axis_at: [0.0, 0.0],
            vane_width: 0.005,
            vane_z: (0.02, 0.035),
            r_max: 0.0125,
            z_range: (0.0, 0.04),
        };
        let rad = breaks_radial_picture(&breaks, &groups, frame, "r");
        assert_eq!(rad.markers.len(), 2);
        let rs: Vec<f64> = rad.markers.iter().map(|m| m.at[0]).collect();
        assert!((rs[0] - 0.003f64.hypot(0.001)).abs() < 1e-15 && (rs[1] - 0.006).abs() < 1e-15, "{rs:?}");
        assert_eq!(rad.markers[1].colour, crate::render::category(1));
        rad.render().expect("renders");
    }
}
