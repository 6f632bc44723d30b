//! `type = "harrow"`: a tandem disc harrow (studies.md §4.6) — one or two gangs of discs on
//! one carriage. The harrow becomes one engine wall (tool) per disc, all with the carriage
//! velocity and each with its own free-rolling spin about its own axle, so every disc's
//! forces come out of the ordinary per-tool machinery (forces.csv) and the implement's
//! totals are their sums.
//!
//! Layout (lateral y, left of +x travel; `front_concave = "left"`, "right" mirrors y):
//! * discs of a gang share one axle, the concave-face normal; a gang's leading end is its
//!   concave end, so each disc is S·tan β behind and S to the convex side of the one before;
//! * front gang: concave face n = (sin β cos α, cos β cos α, sin α) (studies.md §1.5), D1 at
//!   `start` (its rim-circle centre), D2 … Dn following;
//! * rear gang (`gangs = 2`): opposite throw, n = (sin β cos α, −cos β cos α, sin α); its
//!   leading disc D(n+1) sits `rear_offset` beyond the front gang's last disc laterally,
//!   the others step back toward D1's side, so with offset S/2 each rear disc runs between
//!   two front discs; gang centres `gang_distance` apart along travel;
//! * the discs are numbered by engagement: D1 leads the front gang, D(n+1) the rear one;
//! * discs: the 508 mm disc of §2.6 scaled by `diameter`/508 mm in every length (the
//!   notched one with its 10 notches scaled likewise); every disc at working depth `depth`
//!   below `soil_surface` (lowest rim point).

use super::kinds::HarrowKeys;
use super::{Placed, DEFAULT_RINGS, DEFAULT_SEGMENTS};
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;
use glam::{DQuat, DVec3};
use tilth_geometry::pose::{disc_centre_z, disc_orientation};
use tilth_geometry::{ConcaveDisc, NotchedDisc, TriMesh};

/// Defaults of the Chapter 5 half harrow (studies.md §4.6).
pub const HARROW_DIAMETER: f64 = 0.460;
pub const HARROW_SPACING: f64 = 0.190;
pub const HARROW_GANG_ANGLE_DEG: f64 = 20.0;
pub const HARROW_GANG_DISTANCE: f64 = 0.700;
pub const HARROW_REAR_OFFSET: f64 = 0.095;

/// One disc of a harrow layout: rim-circle centre, orientation, gang and engagement number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HarrowDisc {
    pub centre: DVec3,
    pub rotation: DQuat,
    /// 0: front, 1: rear.
    pub gang: usize,
    /// 1-based order of engagement.
    pub number: usize,
}

/// The layout parameters (SI, radians).
#[derive(Clone, Copy, Debug)]
pub struct HarrowLayout {
    pub gangs: usize,
    pub per_gang: usize,
    pub spacing: f64,
    pub gang_angle: f64,
    pub tilt: f64,
    /// +1: front concave faces +y (left), −1: −y.
    pub side: f64,
    pub gang_distance: f64,
    pub rear_offset: f64,
    /// Rim-circle centre of D1.
    pub start: [f64; 2],
    /// z of every disc's rim-circle centre.
    pub z_centre: f64,
}

impl HarrowLayout {
    /// The discs in order of engagement (see the module notes).
    pub fn discs(&self) -> Vec<HarrowDisc> {
        let (s, b, n) = (self.side, self.gang_angle, self.per_gang);
        let step_x = self.spacing * b.tan();
        let [x0, y0] = self.start;
        // concave toward s·y: the §1.5 pose, or its mirror (a half turn about z after −β)
        let toward = |sign: f64| {
            if sign > 0.0 {
                disc_orientation(self.tilt, b)
            } else {
                DQuat::from_rotation_z(std::f64::consts::PI) * disc_orientation(self.tilt, -b)
            }
        };
        let mut out = Vec::with_capacity(self.gangs * n);
        let front_q = toward(s);
        for k in 0..n {
            let c = DVec3::new(x0 - k as f64 * step_x, y0 - s * k as f64 * self.spacing, self.z_centre);
            out.push(HarrowDisc { centre: c, rotation: front_q, gang: 0, number: k + 1 });
        }
        if self.gangs == 2 {
            let rear_q = toward(-s);
            let half = (n as f64 - 1.0) / 2.0;
            let x_rear_centre = x0 - half * step_x - self.gang_distance;
            let y_lead = y0 - s * ((n as f64 - 1.0) * self.spacing + self.rear_offset);
            for j in 0..n {
                let c = DVec3::new(
                    x_rear_centre + (half - j as f64) * step_x,
                    y_lead + s * j as f64 * self.spacing,
                    self.z_centre,
                );
                out.push(HarrowDisc { centre: c, rotation: rear_q, gang: 1, number: n + j + 1 });
            }
        }
        out
    }
}

/// The horizontal footprint of a disc as an oriented rectangle: centre, unit half-axes
/// scaled to their half-lengths. Its projection onto the ground lies inside it: along the
/// horizontal rim trace ±R, along the horizontal normal the mesh's extent along its axis
/// (cos α) widened by R sin α for a tilt.
fn footprint(d: &HarrowDisc, mesh: &TriMesh, r: f64, tilt: f64) -> (DVec3, DVec3, DVec3) {
    let (lo, hi) =
        mesh.vertices.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| (a.0.min(v.z), a.1.max(v.z)));
    let n = d.rotation * DVec3::Z;
    let h = DVec3::new(n.x, n.y, 0.0).normalize();
    let u = DVec3::Z.cross(h);
    let (c_a, s_a) = (tilt.cos(), tilt.sin().abs());
    let (a, b) = (lo * c_a - r * s_a, hi * c_a + r * s_a);
    let centre = d.centre + h * (0.5 * (a + b));
    (centre, u * r, h * (0.5 * (b - a)))
}

/// Whether two oriented rectangles (centre, half-axis, half-axis) in the xy-plane overlap
/// (separating axis test).
fn rectangles_overlap(p: (DVec3, DVec3, DVec3), q: (DVec3, DVec3, DVec3)) -> bool {
    let d = q.0 - p.0;
    for axis in [p.1, p.2, q.1, q.2] {
        let a = axis.normalize();
        let reach = |r: (DVec3, DVec3, DVec3)| r.1.dot(a).abs() + r.2.dot(a).abs();
        if d.dot(a).abs() > reach(p) + reach(q) {
            return false;
        }
    }
    true
}

impl Ctx<'_> {
    /// The discs of a `type = "harrow"` tool: names, parts and placed meshes.
    pub(super) fn harrow(
        &self,
        t: &RawTool,
        h: &HarrowKeys,
        i: usize,
        walls: &[WallDef],
    ) -> R<Vec<(String, ImplementPart, Placed)>> {
        let key = |k: &str| format!("tool[{i}].{k}");
        let need = |k: &str, example: &str| {
            self.near(
                t.kind.span(),
                format!("tool[{i}]"),
                format!("a tool of type \"harrow\" needs '{k}', such as {k} = {example}"),
            )
        };
        let count = |v: &Option<toml::Spanned<u32>>,
                     k: &str,
                     range: std::ops::RangeInclusive<u32>,
                     default| match v {
            Some(s) if !range.contains(s.get_ref()) => Err(self.at(
                s.span(),
                key(k),
                format!("{k} must lie in {} ..= {}", range.start(), range.end()),
            )),
            Some(s) => Ok(*s.get_ref()),
            None => Ok(default),
        };
        let gangs = count(&h.gangs, "gangs", 1..=2, 2)? as usize;
        let per_gang = count(&h.discs_per_gang, "discs_per_gang", 1..=32, 4)? as usize;
        let segments = count(&h.segments, "segments", 8..=65536, DEFAULT_SEGMENTS)? as usize;
        let rings = count(&h.rings, "rings", 1..=4096, DEFAULT_RINGS)? as usize;
        let diameter = h.diameter.as_ref().map_or(HARROW_DIAMETER, |d| d.get_ref().si);
        let spacing = h.spacing.as_ref().map_or(HARROW_SPACING, |d| d.get_ref().si);
        let right_angle = std::f64::consts::FRAC_PI_2;
        let angle =
            |v: &Option<toml::Spanned<crate::units::AngleQ>>, k: &str, default: f64, what: &str| match v {
                Some(a) if !(a.get_ref().si.abs() < right_angle) => Err(self.at(
                    a.span(),
                    key(k),
                    format!("{what} must lie strictly between -90 deg and 90 deg"),
                )),
                Some(a) => Ok(a.get_ref().si),
                None => Ok(default),
            };
        let beta = angle(
            &h.gang_angle,
            "gang_angle",
            HARROW_GANG_ANGLE_DEG.to_radians(),
            "the gang angle β (between each disc's rim plane and the direction of travel)",
        )?;
        let tilt = angle(&h.tilt_angle, "tilt_angle", 0.0, "the tilt angle α")?;
        let gang_distance = h.gang_distance.as_ref().map_or(HARROW_GANG_DISTANCE, |d| d.get_ref().si);
        let rear_offset = h.rear_offset.as_ref().map_or(HARROW_REAR_OFFSET, |d| d.get_ref().si);
        let side = match h.front_concave.as_ref().map(|s| *s.get_ref()) {
            Some(RawSide::Right) => -1.0,
            _ => 1.0,
        };
        let depth = h.depth.as_ref().ok_or_else(|| need("depth", "\"100 mm\""))?;
        let surface = h.soil_surface.as_ref().ok_or_else(|| need("soil_surface", "\"200 mm\""))?;
        let start = h
            .start
            .as_ref()
            .ok_or_else(|| need("start", "[\"-0.3 m\", \"1.4 m\"] (x, y of the leading disc D1's centre)"))?;
        let d = depth.get_ref().si;
        let r = 0.5 * diameter;
        if !(d >= 0.0 && d < 2.0 * r * tilt.cos()) {
            return Err(self.at(
                depth.span(),
                key("depth"),
                format!(
                    "the working depth must lie in 0 ..< {:.4} m (from soil_surface down to the lowest rim point; \
                     below the disc's full height the whole disc would be buried)",
                    2.0 * r * tilt.cos()
                ),
            ));
        }
        let prefix = h.disc_prefix.as_ref().map_or("D".to_string(), |p| p.get_ref().trim().to_string());
        if prefix.is_empty() || prefix.contains(|c: char| c.is_whitespace() || c == ',') {
            let sp = h.disc_prefix.as_ref().expect("given").span();
            return Err(self.at(
                sp,
                key("disc_prefix"),
                "the disc name prefix must be a word without spaces or commas",
            ));
        }
        // the discs: the 508 mm disc of §2.6 scaled to the diameter (notches likewise)
        let factor = diameter / 0.508;
        let mut plain = ConcaveDisc::thesis_508().scaled(factor);
        plain.segments_around = segments;
        plain.rings = rings;
        let mut notched = NotchedDisc::thesis_508().scaled(factor);
        notched.base = plain.clone();
        let geometry_error =
            |e: tilth_geometry::GeometryError| self.near(t.kind.span(), format!("tool[{i}]"), e.to_string());
        let profile = plain.profile().map_err(geometry_error)?;
        let geometry = DiscGeometryDef {
            diameter: plain.diameter,
            sphere_radius: profile.sphere_radius,
            thickness: profile.thickness,
            flat_centre_diameter: plain.flat_centre_diameter,
            concavity: None,
            depth_of_dish: profile.depth,
            segments,
            rings,
        };
        let plain_mesh = plain.mesh().map_err(geometry_error)?;
        let notch = notched.notch_geometry().map_err(geometry_error)?;
        let notched_mesh = notched.mesh().map_err(geometry_error)?;
        let notched_shape = ToolShapeDef::NotchedDisc {
            disc: geometry.clone(),
            notches: notched.notches,
            notch_chord: notched.notch_chord,
            notch_depth: notched.notch_depth,
            notch_depth_from: "chord".to_string(),
            notch_profile: "arc".to_string(),
            notch_bottom_width: None,
            notch_phase: notched.phase,
            notch_min_radius: notch.min_radius,
        };
        let edge =
            |v: &Option<toml::Spanned<RawDiscEdge>>, default| v.as_ref().map_or(default, |e| *e.get_ref());
        let edges = [edge(&h.front_edge, RawDiscEdge::Notched), edge(&h.rear_edge, RawDiscEdge::Plain)];
        let layout = HarrowLayout {
            gangs,
            per_gang,
            spacing,
            gang_angle: beta,
            tilt,
            side,
            gang_distance,
            rear_offset,
            start: start.get_ref().si,
            z_centre: disc_centre_z(surface.get_ref().si, d, r, tilt),
        };
        let discs = layout.discs();
        // discs must not overlap: their ground footprints are kept apart
        let prints: Vec<_> = discs
            .iter()
            .map(|disc| {
                let mesh = if edges[disc.gang] == RawDiscEdge::Notched { &notched_mesh } else { &plain_mesh };
                footprint(disc, mesh, r, tilt)
            })
            .collect();
        for a in 0..discs.len() {
            for b in a + 1..discs.len() {
                if rectangles_overlap(prints[a], prints[b]) {
                    let same = discs[a].gang == discs[b].gang;
                    let (k, sp, fix) = if same {
                        (
                            "spacing",
                            h.spacing.as_ref().map(|s| s.span()),
                            "a larger spacing or a smaller gang angle",
                        )
                    } else {
                        (
                            "gang_distance",
                            h.gang_distance.as_ref().map(|s| s.span()),
                            "a larger gang_distance between the gang centrelines",
                        )
                    };
                    let msg = format!(
                        "discs {prefix}{} and {prefix}{} of the harrow overlap (their ground footprints intersect; \
                         spacing {spacing:.4} m, gang angle {:.2} deg, gang distance {gang_distance:.4} m): use {fix}",
                        discs[a].number,
                        discs[b].number,
                        beta.to_degrees()
                    );
                    return Err(match sp {
                        Some(sp) => self.at(sp, key(k), msg),
                        None => self.near(t.kind.span(), key(k), format!("{msg} (default {k})")),
                    });
                }
            }
        }
        // the whole harrow must run inside the bin's sides
        if let BinAreaDef::Box { wall, min, max } = crate::resolve::default_bin_area(walls) {
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for p in &prints {
                let reach = p.1.y.abs() + p.2.y.abs();
                lo = lo.min(p.0.y - reach);
                hi = hi.max(p.0.y + reach);
            }
            let (b_lo, b_hi) = (min[1], max[1]);
            if hi - lo > b_hi - b_lo {
                let sp = h.spacing.as_ref();
                let msg = format!(
                    "the harrow is {:.4} m wide across travel but bin '{wall}' is only {:.4} m wide (y {b_lo} .. {b_hi} m): \
                     use fewer discs_per_gang or a smaller spacing, or widen the bin",
                    hi - lo,
                    b_hi - b_lo
                );
                return Err(match sp {
                    Some(s) => self.at(s.span(), key("spacing"), msg),
                    None => self.near(t.kind.span(), key("spacing"), msg),
                });
            }
            if lo < b_lo || hi > b_hi {
                return Err(self.at(
                    start.span(),
                    key("start"),
                    format!(
                        "the harrow's discs reach y = {lo:.4} .. {hi:.4} m but bin '{wall}' spans y = {b_lo} .. {b_hi} m: \
                         move start (D1's centre) so the harrow runs inside the bin"
                    ),
                ));
            }
        }
        let mut out = Vec::with_capacity(discs.len());
        for disc in &discs {
            let is_notched = edges[disc.gang] == RawDiscEdge::Notched;
            let (mesh, shape) = if is_notched {
                (notched_mesh.clone(), notched_shape.clone())
            } else {
                (plain_mesh.clone(), ToolShapeDef::ConcaveDisc(geometry.clone()))
            };
            let axis = (disc.rotation * DVec3::Z).normalize();
            let concave_left = axis.y > 0.0;
            let placed = Placed {
                shape,
                disc: Some(DiscPoseDef {
                    tilt_angle: tilt,
                    disc_angle: beta,
                    tilt_sign: 1.0,
                    disc_angle_sign: if concave_left { 1.0 } else { -1.0 },
                    depth: d,
                    depth_reference: DepthReference::Rim,
                    soil_surface: surface.get_ref().si,
                    start: [disc.centre.x, disc.centre.y],
                }),
                mesh,
                warnings: Vec::new(),
                rotation: disc.rotation,
                translation: disc.centre,
                center: disc.centre,
                axis: Some(axis),
                radius: Some(profile.rim_radius),
                beta,
            };
            let part = ImplementPart {
                name: t.name.get_ref().trim().to_string(),
                gang: disc.gang,
                number: disc.number,
                per_gang,
                spacing,
            };
            out.push((format!("{prefix}{}", disc.number), part, placed));
        }
        Ok(out)
    }
}

impl Ctx<'_> {
    /// `[output] harrow`: defaults whenever a harrow is present; refused without one.
    pub(crate) fn harrow_output(
        &self,
        raw: Option<&toml::Spanned<RawHarrowOutput>>,
        tools: &[ToolDef],
        spheres: &[SphereGen],
    ) -> R<Option<HarrowOutputDef>> {
        let has_harrow = tools.iter().any(|t| t.implement.is_some());
        if !has_harrow {
            return match raw {
                Some(r) => Err(self.near(
                    r.span(),
                    "output.harrow",
                    "[output] harrow applies only to scenarios with a tool of type \"harrow\"",
                )),
                None => Ok(None),
            };
        }
        let largest = spheres.iter().map(|g| g.radius.max()).fold(0.0, f64::max);
        let get =
            |v: Option<&toml::Spanned<crate::units::PositiveLength>>, d: f64| v.map_or(d, |x| x.get_ref().si);
        let r = raw.map(|r| r.get_ref());
        let out = HarrowOutputDef {
            section_behind: get(r.and_then(|r| r.section_behind.as_ref()), 0.3),
            slice: get(r.and_then(|r| r.slice.as_ref()), if largest > 0.0 { 2.0 * largest } else { 0.02 }),
            bin: get(r.and_then(|r| r.bin.as_ref()), 0.01),
            displacement: get(r.and_then(|r| r.displacement.as_ref()), 0.005),
            speed: r.and_then(|r| r.speed.as_ref()).map_or(0.01, |x| x.get_ref().si),
            window: get(r.and_then(|r| r.window.as_ref()), 0.6),
            pixel: get(r.and_then(|r| r.pixel.as_ref()), 1e-3),
        };
        Ok(Some(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> HarrowLayout {
        HarrowLayout {
            gangs: 2,
            per_gang: 4,
            spacing: 0.19,
            gang_angle: 20f64.to_radians(),
            tilt: 0.0,
            side: 1.0,
            gang_distance: 0.7,
            rear_offset: 0.095,
            start: [1.0, 1.5],
            z_centre: 0.33,
        }
    }

    /// Hand-computed: S tan 20° = 0.19 · 0.3639702 = 0.0691543 m per disc along a gang.
    /// Front D1..D4 at x = 1 − k·0.0691543, y = 1.5 − 0.19k; front gang centre
    /// x = 1 − 1.5·0.0691543 = 0.8962685; rear centre x = 0.1962685; D5 (leading, at the
    /// far −y edge) at y = 1.5 − 0.57 − 0.095 = 0.835, x = 0.1962685 + 0.1037315 = 0.3;
    /// D8 at y = 1.405, x = 0.0925370.
    #[test]
    fn disc_centres_by_hand() {
        let d = layout().discs();
        let want = [
            (1.0, 1.5),
            (0.9308457, 1.31),
            (0.8616914, 1.12),
            (0.7925371, 0.93),
            (0.3, 0.835),
            (0.2308457, 1.025),
            (0.1616914, 1.215),
            (0.0925371, 1.405),
        ];
        for (k, (x, y)) in want.iter().enumerate() {
            assert_eq!(d[k].number, k + 1);
            assert!(
                (d[k].centre.x - x).abs() < 1e-6 && (d[k].centre.y - y).abs() < 1e-9,
                "D{}: {:?}",
                k + 1,
                d[k].centre
            );
            assert_eq!(d[k].centre.z, 0.33);
            assert_eq!(d[k].gang, k / 4);
        }
    }

    /// Front axles along (sin 20°, cos 20°, 0) = (0.3420201, 0.9396926, 0), rear along
    /// (0.3420201, −0.9396926, 0); discs of a gang lie on their common axle.
    #[test]
    fn axles_by_hand() {
        let d = layout().discs();
        for disc in &d {
            let n = disc.rotation * DVec3::Z;
            let sign = if disc.gang == 0 { 1.0 } else { -1.0 };
            assert!((n - DVec3::new(0.3420201, sign * 0.9396926, 0.0)).length() < 1e-7, "{n:?}");
        }
        for g in [0, 4] {
            let n = d[g].rotation * DVec3::Z;
            for k in 1..4 {
                let off = d[g + k].centre - d[g].centre;
                assert!(off.cross(n).length() < 1e-12, "D{} off D{}'s axle", g + k + 1, g + 1);
            }
        }
    }

    /// The lowest rim point of a vertical disc (α = 0) of R = 0.23 m lies R straight below
    /// its centre whatever β: z = 0.33 − 0.23 = 0.10 m, same x, y.
    #[test]
    fn lowest_rim_points_by_hand() {
        for disc in layout().discs() {
            let r = 0.23;
            // the rim circle in the disc frame is the x–y circle of radius R at z = 0
            let lowest = (0..3600)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 3600.0;
                    disc.rotation * DVec3::new(r * a.cos(), r * a.sin(), 0.0) + disc.centre
                })
                .fold(DVec3::splat(f64::INFINITY), |m, p| if p.z < m.z { p } else { m });
            assert!((lowest.z - 0.10).abs() < 1e-6, "{lowest:?}");
            assert!((lowest.x - disc.centre.x).abs() < 1e-3 && (lowest.y - disc.centre.y).abs() < 1e-3);
        }
    }

    #[test]
    fn mirrored_layout_mirrors_y() {
        let a = layout();
        let b = HarrowLayout { side: -1.0, ..a };
        for (p, q) in a.discs().iter().zip(b.discs()) {
            assert!((p.centre.x - q.centre.x).abs() < 1e-12);
            assert!((p.centre.y - 1.5 + (q.centre.y - 1.5)).abs() < 1e-12);
            let (n, m) = (p.rotation * DVec3::Z, q.rotation * DVec3::Z);
            assert!((n.x - m.x).abs() < 1e-12 && (n.y + m.y).abs() < 1e-12);
        }
    }

    #[test]
    fn separating_axis() {
        let r = |c: DVec3| (c, DVec3::X * 0.2, DVec3::Y * 0.02);
        assert!(rectangles_overlap(r(DVec3::ZERO), r(DVec3::new(0.3, 0.0, 0.0))));
        assert!(!rectangles_overlap(r(DVec3::ZERO), r(DVec3::new(0.41, 0.0, 0.0))));
        assert!(!rectangles_overlap(r(DVec3::ZERO), r(DVec3::new(0.0, 0.05, 0.0))));
    }
}
