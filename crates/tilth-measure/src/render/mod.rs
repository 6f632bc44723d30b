//! The one renderer of particle-field pictures (PNG): orthographic views of spheres,
//! capsules and tool triangles along the axes, each body in a colour the caller decides
//! (a field through a [`ColourMap`], categories, highlights), with world-coordinate overlays
//! (profile lines, markers, outlines), a title, axis ticks in mm and a legend.
//!
//! Views (right-handed cameras, `u` to the right, `v` up, depth towards the viewer):
//! - [`View::Top`]: looking down −z; u = x, v = y, depth z (the highest body shows).
//! - [`View::Side`]: from the −y side looking along +y; u = x, v = z, depth −y.
//! - [`View::Front`]: from ahead (+x) looking back along −x; u = y, v = z, depth x.
//!
//! Pixels follow the top view's grid ([`crate::topview`]): the plot covers
//! `[u0, u1] × [v0, v1]` with square pixels of side `p`, `columns = ⌈(u1 − u0)/p⌉`,
//! `rows = ⌈(v1 − v0)/p⌉`, column `i` centred at `u0 + (i + ½)p`, row `r` at
//! `v0 + (rows − 1 − r + ½)p` (row 0 at the top). A pixel shows the body whose surface is
//! nearest the viewer on the ray through the pixel centre (z-buffer; ties go to the body
//! listed first: spheres, then capsules, then triangles). A sphere covers the pixels whose
//! centres lie within its radius of its projected centre, boundary included, so a sphere of
//! radius r covers ≈ π r²/p² pixels. Bodies can be restricted to a [`Slab`] (a section:
//! only bodies whose centre lies within a half-thickness of a plane); triangles are always
//! drawn. Overlays are drawn over the bodies, clipped to the plot.
//!
//! Text goes through the one font search ([`crate::plot::font`]); without a font the picture
//! is drawn without text and [`Rendered::warnings`] says so — it never fails for that.
//!
//! ```no_run
//! use tilth_measure::render::{ColourMap, Picture, Scale, View, HIGHLIGHT_RED};
//! # fn main() -> Result<(), tilth_measure::MeasureError> {
//! let speeds = [0.5, 2.5];
//! let scale = Scale::fit(ColourMap::Viridis, speeds, "speed", "m/s");
//! let mut pic = Picture::new(View::Side).title("stalk speed, t = 0.12 s");
//! pic.sphere([0.0, 0.0, 0.01], 0.001, scale.colour(speeds[0]));
//! pic.sphere([0.004, 0.0, 0.01], 0.001, HIGHLIGHT_RED);
//! pic.polyline(vec![[-0.01, 0.0, 0.0], [0.01, 0.0, 0.0]], [0, 0, 0]);
//! pic.colour_bar = Some(scale);
//! pic.category("speed > 2 m/s", HIGHLIGHT_RED);
//! for w in pic.write_png("images/stalk_speed_side.png")? {
//!     eprintln!("warning: {w}");
//! }
//! # Ok(())
//! # }
//! ```

mod colour;
mod draw;

pub use colour::{category, mix, ColourMap, Scale, CATEGORICAL, HIGHLIGHT_RED, NO_VALUE, TOOL_GREY};

use std::path::Path;

use crate::topview::CapsulePlan;
use crate::MeasureError;

/// More plot pixels than this (8192 × 8192) is surely a unit mistake: a 1.7 m bin at
/// 0.25 mm is 6800 columns.
pub const MAX_PIXELS: usize = 1 << 26;

const NO_BODY: u32 = u32::MAX;

/// A value with three significant digits, as legends write it: `0`, `0.0123`, `12.5`,
/// `812`, `1.23e-5`, `4.57e6` (scientific below 1e-3 and from 1e6 on).
pub fn format_value(v: f64) -> String {
    let mag = v.abs();
    if !v.is_finite() {
        format!("{v}")
    } else if mag == 0.0 {
        "0".to_string()
    } else if (1e-3..1e6).contains(&mag) {
        draw::fixed(v, (2 - mag.log10().floor() as i64).max(0) as usize)
    } else {
        format!("{v:.2e}")
    }
}

/// Which way a picture looks (see the module notes for the axes of each).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    Top,
    Side,
    Front,
}

impl View {
    /// World point → (u, v, depth towards the viewer).
    pub fn project(self, p: [f64; 3]) -> [f64; 3] {
        match self {
            View::Top => [p[0], p[1], p[2]],
            View::Side => [p[0], p[2], -p[1]],
            View::Front => [p[1], p[2], p[0]],
        }
    }

    /// Names of the world axes along u and v.
    pub fn axes(self) -> (&'static str, &'static str) {
        match self {
            View::Top => ("x", "y"),
            View::Side => ("x", "z"),
            View::Front => ("y", "z"),
        }
    }

    /// `"top"`, `"side"`, `"front"`: for file names.
    pub fn name(self) -> &'static str {
        match self {
            View::Top => "top",
            View::Side => "side",
            View::Front => "front",
        }
    }
}

/// A world axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// A section: only the bodies whose centre lies within `half_thickness` of the plane
/// `axis = at` (boundary included). A lateral section is `Slab::new(Axis::X, x0, t)` seen
/// from the front; a longitudinal one `Slab::new(Axis::Y, y0, t)` seen from the side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slab {
    pub axis: Axis,
    pub at: f64,
    pub half_thickness: f64,
}

impl Slab {
    /// A slab of full `thickness` centred on `at`.
    pub fn new(axis: Axis, at: f64, thickness: f64) -> Self {
        Slab { axis, at, half_thickness: 0.5 * thickness }
    }

    pub fn contains(&self, centre: [f64; 3]) -> bool {
        (centre[self.axis.index()] - self.at).abs() <= self.half_thickness
    }
}

/// How big a plot pixel is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Resolution {
    /// Pixel side, m.
    Pixel(f64),
    /// The plot's width in pixels; the pixel side follows from the extent.
    Width(u32),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub centre: [f64; 3],
    pub radius: f64,
    pub colour: [u8; 3],
}

/// The points within `radius` of the segment `p`–`q`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    pub p: [f64; 3],
    pub q: [f64; 3],
    pub radius: f64,
    pub colour: [u8; 3],
}

/// A tool triangle, drawn flat in its colour (shaded by how squarely it faces the viewer).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub corners: [[f64; 3]; 3],
    pub colour: [u8; 3],
}

/// A line through world points (their depth is ignored), `width` px wide; a point with a
/// non-finite coordinate breaks the line there. `closed` joins the last point to the first
/// (rectangles, trapezia).
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    pub points: Vec<[f64; 3]>,
    pub colour: [u8; 3],
    pub width: f64,
    pub closed: bool,
}

/// A filled disc of `radius` px at a world point (tracers, trajectory points).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    pub at: [f64; 3],
    pub colour: [u8; 3],
    pub radius: f64,
}

/// Which body a plot pixel shows: an index into [`Picture::spheres`], `capsules` or
/// `triangles`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Hit {
    Sphere(usize),
    Capsule(usize),
    Triangle(usize),
}

/// Everything one picture shows. Fill it with the push methods (or the fields), then
/// [`Picture::render`] or [`Picture::write_png`].
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    pub view: View,
    pub resolution: Resolution,
    /// `[u0, u1, v0, v1]` in the view's axes, m; `None` fits the drawn bodies, triangles and
    /// overlays with 3 % margins.
    pub extent: Option<[f64; 4]>,
    pub slab: Option<Slab>,
    pub title: String,
    /// Axis ticks in mm along the bottom and left edges of the plot.
    pub axes: bool,
    /// How much a body darkens towards its silhouette (0: flat colours; 1: black at the rim).
    /// The colour at a surface facing the viewer is the body's own.
    pub shading: f64,
    pub background: [u8; 3],
    pub spheres: Vec<Sphere>,
    pub capsules: Vec<Capsule>,
    pub triangles: Vec<Triangle>,
    pub polylines: Vec<Polyline>,
    pub markers: Vec<Marker>,
    /// The field the colours come from, shown as a colour bar with its range, name and unit.
    pub colour_bar: Option<Scale>,
    /// Legend entries (categories, highlight sets, overlay lines), below the colour bar.
    pub categories: Vec<(String, [u8; 3])>,
}

impl Picture {
    /// An empty picture: 1000 plot pixels wide, axes on, mild shading, light grey plot.
    pub fn new(view: View) -> Self {
        Picture {
            view,
            resolution: Resolution::Width(1000),
            extent: None,
            slab: None,
            title: String::new(),
            axes: true,
            shading: 0.35,
            background: [235, 235, 235],
            spheres: Vec::new(),
            capsules: Vec::new(),
            triangles: Vec::new(),
            polylines: Vec::new(),
            markers: Vec::new(),
            colour_bar: None,
            categories: Vec::new(),
        }
    }

    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = title.into();
        self
    }

    pub fn sphere(&mut self, centre: [f64; 3], radius: f64, colour: [u8; 3]) -> &mut Self {
        self.spheres.push(Sphere { centre, radius, colour });
        self
    }

    pub fn capsule(&mut self, p: [f64; 3], q: [f64; 3], radius: f64, colour: [u8; 3]) -> &mut Self {
        self.capsules.push(Capsule { p, q, radius, colour });
        self
    }

    pub fn triangle(&mut self, corners: [[f64; 3]; 3], colour: [u8; 3]) -> &mut Self {
        self.triangles.push(Triangle { corners, colour });
        self
    }

    /// An open line, 2 px wide.
    pub fn polyline(&mut self, points: Vec<[f64; 3]>, colour: [u8; 3]) -> &mut Self {
        self.polylines.push(Polyline { points, colour, width: 2.0, closed: false });
        self
    }

    /// A closed outline (rectangle, trapezium), 2 px wide.
    pub fn outline(&mut self, points: Vec<[f64; 3]>, colour: [u8; 3]) -> &mut Self {
        self.polylines.push(Polyline { points, colour, width: 2.0, closed: true });
        self
    }

    /// A marker of radius 3 px.
    pub fn marker(&mut self, at: [f64; 3], colour: [u8; 3]) -> &mut Self {
        self.markers.push(Marker { at, colour, radius: 3.0 });
        self
    }

    /// A legend entry.
    pub fn category(&mut self, label: impl Into<String>, colour: [u8; 3]) -> &mut Self {
        self.categories.push((label.into(), colour));
        self
    }

    /// Draws the picture. Errors: a body or triangle with a non-finite coordinate, a radius
    /// that is not positive and finite, a marker not finite, a bad colour scale, an extent
    /// that is empty or not finite (or nothing to fit one to), a bad pixel size, or more than
    /// [`MAX_PIXELS`] plot pixels.
    pub fn render(&self) -> Result<Rendered, MeasureError> {
        self.check()?;
        let keep = |c: [f64; 3]| self.slab.is_none_or(|s| s.contains(c));
        let spheres: Vec<usize> = (0..self.spheres.len()).filter(|&k| keep(self.spheres[k].centre)).collect();
        let capsules: Vec<usize> = (0..self.capsules.len())
            .filter(|&k| {
                let c = &self.capsules[k];
                keep([0.5 * (c.p[0] + c.q[0]), 0.5 * (c.p[1] + c.q[1]), 0.5 * (c.p[2] + c.q[2])])
            })
            .collect();
        let [u0, u1, v0, v1] = match self.extent {
            Some(e) => e,
            None => self.fit_extent(&spheres, &capsules)?,
        };
        if ![u0, u1, v0, v1].iter().all(|v| v.is_finite()) || !(u1 > u0) || !(v1 > v0) {
            return Err(MeasureError::Invalid(format!(
                "picture extent [{u0}, {u1}] × [{v0}, {v1}] m is empty or not finite"
            )));
        }
        let pixel = match self.resolution {
            Resolution::Pixel(p) => p,
            Resolution::Width(n) => (u1 - u0) / f64::from(n),
        };
        if !(pixel.is_finite() && pixel > 0.0) {
            return Err(MeasureError::Invalid(format!(
                "picture pixel size {pixel} m must be positive (resolution {:?})",
                self.resolution
            )));
        }
        let count = |len: f64| ((len / pixel) - 1e-9).ceil().max(1.0);
        let (cf, rf) = (count(u1 - u0), count(v1 - v0));
        if cf * rf > MAX_PIXELS as f64 {
            return Err(MeasureError::Invalid(format!(
                "picture of {cf} × {rf} pixels is too large (at most {MAX_PIXELS}; pixel size {pixel} m: \
                 metres expected)"
            )));
        }
        let mut z = ZBuffer::new(u0, v0, pixel, cf as usize, rf as usize);
        let ns = self.spheres.len();
        let nc = self.capsules.len();
        for &k in &spheres {
            let s = &self.spheres[k];
            z.sphere(self.view.project(s.centre), s.radius, k as u32);
        }
        for &k in &capsules {
            let c = &self.capsules[k];
            z.capsule(self.view.project(c.p), self.view.project(c.q), c.radius, (ns + k) as u32);
        }
        for (k, t) in self.triangles.iter().enumerate() {
            let [a, b, c] = t.corners.map(|p| self.view.project(p));
            z.triangle(a, b, c, (ns + nc + k) as u32);
        }
        let plot = self.colour_plot(&z);
        Ok(draw::compose(self, z, plot, spheres.len(), capsules.len()))
    }

    /// Renders and writes the PNG; returns the warnings (no font: no text).
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<Vec<String>, MeasureError> {
        let r = self.render()?;
        r.write_png(path)?;
        Ok(r.warnings)
    }

    fn check(&self) -> Result<(), MeasureError> {
        let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
        let radius = |r: f64| r.is_finite() && r > 0.0;
        if self.spheres.len() + self.capsules.len() + self.triangles.len() >= NO_BODY as usize {
            return Err(MeasureError::Invalid("too many bodies for one picture".into()));
        }
        for (k, s) in self.spheres.iter().enumerate() {
            if !(finite(&s.centre) && radius(s.radius)) {
                return Err(MeasureError::Invalid(format!(
                    "picture: sphere {k} has centre {:?} and radius {} (finite, radius > 0 needed)",
                    s.centre, s.radius
                )));
            }
        }
        for (k, c) in self.capsules.iter().enumerate() {
            if !(finite(&c.p) && finite(&c.q) && radius(c.radius)) {
                return Err(MeasureError::Invalid(format!(
                    "picture: capsule {k} has ends {:?}, {:?} and radius {} (finite, radius > 0 needed)",
                    c.p, c.q, c.radius
                )));
            }
        }
        for (k, t) in self.triangles.iter().enumerate() {
            if !t.corners.iter().all(finite) {
                return Err(MeasureError::Invalid(format!(
                    "picture: triangle {k} has corners {:?}",
                    t.corners
                )));
            }
        }
        for (k, m) in self.markers.iter().enumerate() {
            if !(finite(&m.at) && m.radius.is_finite() && m.radius >= 0.0) {
                return Err(MeasureError::Invalid(format!(
                    "picture: marker {k} at {:?} with radius {} px",
                    m.at, m.radius
                )));
            }
        }
        for (k, l) in self.polylines.iter().enumerate() {
            if !(l.width.is_finite() && l.width > 0.0) {
                return Err(MeasureError::Invalid(format!("picture: line {k} is {} px wide", l.width)));
            }
        }
        if !(self.shading.is_finite() && (0.0..=1.0).contains(&self.shading)) {
            return Err(MeasureError::Invalid(format!("picture: shading {} is not in [0, 1]", self.shading)));
        }
        if let Some(s) = &self.colour_bar {
            s.check()?;
        }
        if let Some(s) = &self.slab {
            if !(s.at.is_finite() && s.half_thickness.is_finite() && s.half_thickness >= 0.0) {
                return Err(MeasureError::Invalid(format!(
                    "picture: slab at {} m with half-thickness {} m",
                    s.at, s.half_thickness
                )));
            }
        }
        Ok(())
    }

    /// The bounding box in view axes of what is drawn, 3 % wider each side.
    fn fit_extent(&self, spheres: &[usize], capsules: &[usize]) -> Result<[f64; 4], MeasureError> {
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        let mut add = |p: [f64; 3], r: f64| {
            let [u, v, _] = self.view.project(p);
            b = [b[0].min(u - r), b[1].max(u + r), b[2].min(v - r), b[3].max(v + r)];
        };
        for &k in spheres {
            add(self.spheres[k].centre, self.spheres[k].radius);
        }
        for &k in capsules {
            let c = &self.capsules[k];
            add(c.p, c.radius);
            add(c.q, c.radius);
        }
        for t in &self.triangles {
            t.corners.iter().for_each(|&p| add(p, 0.0));
        }
        for l in &self.polylines {
            l.points.iter().filter(|p| p.iter().all(|v| v.is_finite())).for_each(|&p| add(p, 0.0));
        }
        for m in &self.markers {
            add(m.at, 0.0);
        }
        if !(b[1] >= b[0] && b[3] >= b[2]) {
            return Err(MeasureError::Invalid(
                "picture: nothing to draw (no body in the slab, no overlay) and no extent given".into(),
            ));
        }
        // a single point or a flat line still gets an area
        let (du, dv) = (b[1] - b[0], b[3] - b[2]);
        let pad_u = if du > 0.0 { 0.03 * du } else { 0.01f64.max(0.05 * dv) };
        let pad_v = if dv > 0.0 { 0.03 * dv } else { 0.01f64.max(0.05 * du) };
        Ok([b[0] - pad_u, b[1] + pad_u, b[2] - pad_v, b[3] + pad_v])
    }

    fn body_colour(&self, id: u32) -> [u8; 3] {
        let (ns, nc) = (self.spheres.len(), self.capsules.len());
        let k = id as usize;
        if k < ns {
            self.spheres[k].colour
        } else if k < ns + nc {
            self.capsules[k - ns].colour
        } else {
            self.triangles[k - ns - nc].colour
        }
    }

    /// The plot's RGB pixels: each body's colour, darkened by its shade, over the background.
    fn colour_plot(&self, z: &ZBuffer) -> Vec<u8> {
        let mut out = Vec::with_capacity(3 * z.body.len());
        for (&b, &n) in z.body.iter().zip(&z.facing) {
            let rgb = if b == NO_BODY {
                self.background
            } else {
                let c = self.body_colour(b);
                let f = 1.0 - self.shading * (1.0 - f64::from(n));
                c.map(|v| (f64::from(v) * f).round() as u8)
            };
            out.extend_from_slice(&rgb);
        }
        out
    }
}

/// Depth, body and facing (the view component of the surface normal, 0 to 1) per plot pixel.
pub(crate) struct ZBuffer {
    u0: f64,
    v0: f64,
    pixel: f64,
    columns: usize,
    rows: usize,
    depth: Vec<f64>,
    body: Vec<u32>,
    facing: Vec<f32>,
}

impl ZBuffer {
    fn new(u0: f64, v0: f64, pixel: f64, columns: usize, rows: usize) -> Self {
        let n = columns * rows;
        ZBuffer {
            u0,
            v0,
            pixel,
            columns,
            rows,
            depth: vec![f64::NEG_INFINITY; n],
            body: vec![NO_BODY; n],
            facing: vec![1.0; n],
        }
    }

    /// Calls `hit(u, v)` at every pixel centre of the box `us × vs` (one pixel of slack) and
    /// keeps (depth, facing) where the depth is nearer than the pixel's (or level, for a
    /// lower body id).
    fn each_pixel(
        &mut self,
        us: [f64; 2],
        vs: [f64; 2],
        id: u32,
        mut hit: impl FnMut(f64, f64) -> Option<(f64, f32)>,
    ) {
        let p = self.pixel;
        let range = |lo: f64, hi: f64, origin: f64, n: usize| -> Option<(usize, usize)> {
            let a = ((lo - origin) / p - 0.5).floor();
            let b = ((hi - origin) / p - 0.5).ceil();
            if !(b >= 0.0 && a <= (n - 1) as f64) {
                return None;
            }
            Some((a.max(0.0) as usize, b.min((n - 1) as f64) as usize))
        };
        let Some((i0, i1)) = range(us[0], us[1], self.u0, self.columns) else { return };
        let Some((j0, j1)) = range(vs[0], vs[1], self.v0, self.rows) else { return };
        for j in j0..=j1 {
            let pv = self.v0 + (j as f64 + 0.5) * p;
            let base = (self.rows - 1 - j) * self.columns;
            for i in i0..=i1 {
                let pu = self.u0 + (i as f64 + 0.5) * p;
                if let Some((d, n)) = hit(pu, pv) {
                    let k = base + i;
                    if d > self.depth[k] || (d == self.depth[k] && id < self.body[k]) {
                        self.depth[k] = d;
                        self.body[k] = id;
                        self.facing[k] = n;
                    }
                }
            }
        }
    }

    fn sphere(&mut self, [cu, cv, cd]: [f64; 3], r: f64, id: u32) {
        let r2 = r * r;
        self.each_pixel([cu - r, cu + r], [cv - r, cv + r], id, |u, v| {
            let d2 = (u - cu) * (u - cu) + (v - cv) * (v - cv);
            (d2 <= r2).then(|| {
                let h = (r2 - d2).sqrt();
                (cd + h, (h / r) as f32)
            })
        });
    }

    fn capsule(&mut self, p: [f64; 3], q: [f64; 3], r: f64, id: u32) {
        let plan = CapsulePlan::new(p, q, r);
        let axis = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        let len2 = axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2];
        let us = [p[0].min(q[0]) - r, p[0].max(q[0]) + r];
        let vs = [p[1].min(q[1]) - r, p[1].max(q[1]) + r];
        self.each_pixel(us, vs, id, |u, v| {
            let d = plan.top(u, v)?;
            // facing: the depth component of the unit normal at the surface point
            let x = [u - p[0], v - p[1], d - p[2]];
            let t = if len2 > 0.0 {
                ((x[0] * axis[0] + x[1] * axis[1] + x[2] * axis[2]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let nz = ((d - (p[2] + t * axis[2])) / r).clamp(0.0, 1.0);
            Some((d, nz as f32))
        });
    }

    fn triangle(&mut self, a: [f64; 3], b: [f64; 3], c: [f64; 3], id: u32) {
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area == 0.0 {
            return; // seen edge-on
        }
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
        let facing = (n[2].abs() / (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()) as f32;
        let us = [a[0].min(b[0]).min(c[0]), a[0].max(b[0]).max(c[0])];
        let vs = [a[1].min(b[1]).min(c[1]), a[1].max(b[1]).max(c[1])];
        self.each_pixel(us, vs, id, |u, v| {
            // barycentric weights of the pixel centre; inside (edges included) when all ≥ 0
            let wb = ((u - a[0]) * (c[1] - a[1]) - (v - a[1]) * (c[0] - a[0])) / area;
            let wc = ((b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0])) / area;
            let wa = 1.0 - wb - wc;
            (wa >= 0.0 && wb >= 0.0 && wc >= 0.0).then(|| (wa * a[2] + wb * b[2] + wc * c[2], facing))
        });
    }
}

/// Where the plot lies on the canvas and which world rectangle it shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlotArea {
    /// Canvas column and row of the plot's top-left pixel.
    pub left: usize,
    pub top: usize,
    pub columns: usize,
    pub rows: usize,
    /// The view coordinates of the plot's lower-left corner, m.
    pub u0: f64,
    pub v0: f64,
    /// Pixel side, m.
    pub pixel: f64,
}

impl PlotArea {
    /// Canvas position (in pixels, fractional; pixel (i, j) spans [i, i+1) × [j, j+1)) of the
    /// view point (u, v).
    pub fn canvas_of(&self, u: f64, v: f64) -> (f64, f64) {
        (
            self.left as f64 + (u - self.u0) / self.pixel,
            self.top as f64 + (self.v0 + self.rows as f64 * self.pixel - v) / self.pixel,
        )
    }

    /// The view coordinates of the centre of plot pixel (`column`, `row`), row 0 at the top.
    pub fn pixel_centre(&self, column: usize, row: usize) -> (f64, f64) {
        (
            self.u0 + (column as f64 + 0.5) * self.pixel,
            self.v0 + ((self.rows - 1 - row) as f64 + 0.5) * self.pixel,
        )
    }
}

/// A drawn picture: the whole canvas (plot, margins, text, legend) and, per plot pixel, the
/// body it shows.
#[derive(Clone, Debug)]
pub struct Rendered {
    pub width: usize,
    pub height: usize,
    /// Canvas RGB, row 0 at the top.
    pub rgb: Vec<u8>,
    pub plot: PlotArea,
    /// Spheres and capsules left by the slab (all without one).
    pub spheres_drawn: usize,
    pub capsules_drawn: usize,
    /// What was left out (no font: no text).
    pub warnings: Vec<String>,
    body: Vec<u32>,
    n_spheres: usize,
    n_capsules: usize,
}

impl Rendered {
    /// The body plot pixel (`column`, `row`) shows; `None` for background or outside.
    pub fn body_at(&self, column: usize, row: usize) -> Option<Hit> {
        if column >= self.plot.columns || row >= self.plot.rows {
            return None;
        }
        self.hit_of(self.body[row * self.plot.columns + column])
    }

    fn hit_of(&self, b: u32) -> Option<Hit> {
        let (k, ns, nc) = (b as usize, self.n_spheres, self.n_capsules);
        match b {
            NO_BODY => None,
            _ if k < ns => Some(Hit::Sphere(k)),
            _ if k < ns + nc => Some(Hit::Capsule(k - ns)),
            _ => Some(Hit::Triangle(k - ns - nc)),
        }
    }

    /// Plot pixels that show `body`.
    pub fn body_pixels(&self, body: Hit) -> u64 {
        let id = match body {
            Hit::Sphere(k) => k,
            Hit::Capsule(k) => self.n_spheres + k,
            Hit::Triangle(k) => self.n_spheres + self.n_capsules + k,
        };
        self.body.iter().filter(|&&b| b as usize == id).count() as u64
    }

    /// The canvas colour at (`x`, `y`), row 0 at the top.
    pub fn canvas_rgb(&self, x: usize, y: usize) -> [u8; 3] {
        let k = 3 * (y * self.width + x);
        [self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]]
    }

    /// The colour of plot pixel (`column`, `row`).
    pub fn plot_rgb(&self, column: usize, row: usize) -> [u8; 3] {
        self.canvas_rgb(self.plot.left + column, self.plot.top + row)
    }

    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<(), MeasureError> {
        crate::image::write_rgb_png(path, self.width as u32, self.height as u32, &self.rgb)
    }
}
