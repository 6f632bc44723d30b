//! Orthographic top views of the bin surface, and the residue incorporation rate measured
//! from them (studies.md §2.9).
//!
//! The thesis photographed the bin from above before and after the pass, binarised the
//! photos (residue white) and counted pixels. Here the "photo" is exact: each pixel shows
//! the highest body met by the vertical ray through the pixel centre, so the counts depend
//! only on the geometry, the extent and the pixel size.
//!
//! Grid: the view covers `[x0, x1] × [y0, y1]` with square pixels of side `pixel`;
//! `columns = ⌈(x1 − x0)/pixel⌉` and `rows = ⌈(y1 − y0)/pixel⌉` (an extent that is a whole
//! number of pixels, to 1e-9 of a pixel, gains no extra column). Column `i` has its centre at
//! `x = x0 + (i + ½)·pixel`; row `r` at `y = y0 + (rows − 1 − r + ½)·pixel`, so row 0 is the
//! +y edge and an image drawn row by row shows x to the right and y up (the view from above
//! with travel to the right and the left side of travel at the top).
//!
//! A ray hits a body when the pixel centre lies within the body's radius of its centre (a
//! sphere) or of its segment (a capsule) in plan, boundary included. Where two bodies are
//! equally high the one listed first (spheres before capsules) is kept.

use std::collections::HashMap;
use std::path::Path;

use crate::image::{write_gray_png, write_rgb_png};
use crate::MeasureError;

/// What a pixel shows: the class of the highest body on its ray.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Class {
    /// No body on the ray (or a body labelled background, such as a tool part).
    Background = 0,
    Soil = 1,
    Residue = 2,
}

impl Class {
    fn from_u8(v: u8) -> Class {
        match v {
            1 => Class::Soil,
            2 => Class::Residue,
            _ => Class::Background,
        }
    }
}

/// A sphere seen from above.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TopSphere {
    pub centre: [f64; 3],
    pub radius: f64,
    pub class: Class,
}

/// A capsule (the points within `radius` of the segment `p`–`q`) seen from above: a
/// residue segment, or a soil body of that shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TopCapsule {
    pub p: [f64; 3],
    pub q: [f64; 3],
    pub radius: f64,
    pub class: Class,
}

impl TopCapsule {
    /// From the way bodies store a residue segment: centre, unit axis, overall length (cap
    /// to cap, at least 2 r) and radius. The segment is the length less the two caps.
    pub fn from_centre_axis(
        centre: [f64; 3],
        axis: [f64; 3],
        length: f64,
        radius: f64,
        class: Class,
    ) -> Self {
        let h = 0.5 * (length - 2.0 * radius).max(0.0);
        TopCapsule {
            p: [centre[0] - h * axis[0], centre[1] - h * axis[1], centre[2] - h * axis[2]],
            q: [centre[0] + h * axis[0], centre[1] + h * axis[1], centre[2] + h * axis[2]],
            radius,
            class,
        }
    }
}

/// The plan rectangle a view covers, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewArea {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl ViewArea {
    pub fn new(x0: f64, x1: f64, y0: f64, y1: f64) -> Self {
        ViewArea { x0, x1, y0, y1 }
    }
}

/// Which body a pixel shows: an index into the `spheres` or `capsules` given to
/// [`TopView::render`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyRef {
    Sphere(usize),
    Capsule(usize),
}

/// Pixels of each class in a view.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelCounts {
    pub background: u64,
    pub soil: u64,
    pub residue: u64,
}

impl PixelCounts {
    /// All pixels of the view: N_total of the incorporation rate.
    pub fn total(&self) -> u64 {
        self.background + self.soil + self.residue
    }
}

/// Colours of [`TopView::write_colour_png`].
#[derive(Clone, Debug, PartialEq)]
pub struct ColourStyle {
    /// Soil heights mapped from dark to light brown. `None` uses the soil pixels' own
    /// range; give the same range to a before and an after view so their shades compare.
    pub soil_heights: Option<(f64, f64)>,
    /// Bodies drawn in their own colour (tracers); others keep their class colour.
    pub highlight: Vec<(BodyRef, [u8; 3])>,
    pub background: [u8; 3],
    pub residue: [u8; 3],
    /// Soil colour at the lowest and at the highest soil height.
    pub soil_low: [u8; 3],
    pub soil_high: [u8; 3],
}

impl Default for ColourStyle {
    fn default() -> Self {
        ColourStyle {
            soil_heights: None,
            highlight: Vec::new(),
            background: [48, 48, 48],
            residue: [236, 206, 112],
            soil_low: [62, 40, 22],
            soil_high: [182, 136, 90],
        }
    }
}

/// The thesis dyed its tracers blue: a highlight colour for them.
pub const TRACER_BLUE: [u8; 3] = [30, 90, 235];

/// Pixel side of the default view, m (1 mm).
pub const DEFAULT_PIXEL: f64 = 1e-3;

/// More pixels than this is surely a unit mistake (a 1.7 m × 1.1 m bin at 1 mm is 1.87 M).
const MAX_PIXELS: usize = 1 << 30;

const NO_BODY: u32 = u32::MAX;

/// A rendered top view: per pixel the height of the highest body on its ray, that body's
/// class and which body it is.
#[derive(Clone, Debug)]
pub struct TopView {
    x0: f64,
    y0: f64,
    pixel: f64,
    columns: usize,
    rows: usize,
    /// Row 0 first (the +y edge); one struct per pixel, so the z-buffer test and update
    /// touch one cache line.
    pixels: Vec<Pixel>,
    n_spheres: usize,
}

#[derive(Clone, Copy, Debug)]
struct Pixel {
    /// −∞ where no body is hit.
    height: f64,
    /// Sphere `k` is `k`, capsule `k` is `n_spheres + k`; [`NO_BODY`] where none is hit.
    body: u32,
    class: u8,
}

impl TopView {
    /// Renders `spheres` and `capsules` over `area` with square pixels of side `pixel` (m;
    /// [`DEFAULT_PIXEL`] is the thesis-like 1 mm).
    ///
    /// Each body visits only the pixels of its plan bounding box, so the cost is the sum of
    /// the bodies' plan areas in pixels (≈ 100 per 10 mm sphere at 1 mm), not bodies × pixels.
    /// Errors: an empty or non-finite area, a pixel size that is not positive, more than
    /// 2³⁰ pixels, or a body with a non-finite coordinate or a radius that is not positive.
    pub fn render(
        area: ViewArea,
        pixel: f64,
        spheres: &[TopSphere],
        capsules: &[TopCapsule],
    ) -> Result<TopView, MeasureError> {
        let ViewArea { x0, x1, y0, y1 } = area;
        if ![x0, x1, y0, y1].iter().all(|v| v.is_finite()) || !(x1 > x0) || !(y1 > y0) {
            return Err(MeasureError::Invalid(format!(
                "top view area [{x0}, {x1}] × [{y0}, {y1}] m is empty or not finite"
            )));
        }
        if !(pixel.is_finite() && pixel > 0.0) {
            return Err(MeasureError::Invalid(format!("top view pixel size {pixel} m must be positive")));
        }
        let count = |len: f64| ((len / pixel) - 1e-9).ceil().max(1.0);
        let (cf, rf) = (count(x1 - x0), count(y1 - y0));
        if cf * rf > MAX_PIXELS as f64 {
            return Err(MeasureError::Invalid(format!(
                "top view of {cf} × {rf} pixels is too large (pixel size {pixel} m: metres expected)"
            )));
        }
        let (columns, rows) = (cf as usize, rf as usize);
        if spheres.len() + capsules.len() >= NO_BODY as usize {
            return Err(MeasureError::Invalid("too many bodies for one top view".into()));
        }
        for (k, s) in spheres.iter().enumerate() {
            if !(s.centre.iter().all(|v| v.is_finite()) && s.radius.is_finite() && s.radius > 0.0) {
                return Err(MeasureError::Invalid(format!(
                    "top view: sphere {k} has centre {:?} and radius {}",
                    s.centre, s.radius
                )));
            }
        }
        for (k, c) in capsules.iter().enumerate() {
            if !(c.p.iter().chain(&c.q).all(|v| v.is_finite()) && c.radius.is_finite() && c.radius > 0.0) {
                return Err(MeasureError::Invalid(format!(
                    "top view: capsule {k} has ends {:?}, {:?} and radius {}",
                    c.p, c.q, c.radius
                )));
            }
        }
        let n = columns * rows;
        let mut v = TopView {
            x0,
            y0,
            pixel,
            columns,
            rows,
            pixels: vec![
                Pixel { height: f64::NEG_INFINITY, body: NO_BODY, class: Class::Background as u8 };
                n
            ],
            n_spheres: spheres.len(),
        };
        // Spheres in bands of 16 pixel rows, by x within a band: neighbours in the list then
        // touch the same rows of the z-buffer (list order can be random in space). Ties are
        // broken by body index, so the order does not change the result.
        let band = 16.0 * pixel;
        let mut order: Vec<(u64, u32)> = spheres
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let b = ((s.centre[1] - y0) / band).clamp(0.0, 1e9) as u64;
                let c = ((s.centre[0] - x0) / pixel).clamp(0.0, 4e9) as u64;
                ((b << 32) | c, k as u32)
            })
            .collect();
        order.sort_unstable();
        for &(_, k) in &order {
            let s = &spheres[k as usize];
            let [cx, cy, cz] = s.centre;
            let r2 = s.radius * s.radius;
            let class = s.class as u8;
            let xs = [cx - s.radius, cx + s.radius];
            let ys = [cy - s.radius, cy + s.radius];
            v.each_pixel(xs, ys, cz + s.radius, class, k, |px, py| {
                let d2 = (px - cx) * (px - cx) + (py - cy) * (py - cy);
                (d2 <= r2).then(|| cz + (r2 - d2).sqrt())
            });
        }
        for (k, c) in capsules.iter().enumerate() {
            let pre = CapsulePlan::new(c.p, c.q, c.radius);
            let r = c.radius;
            let id = (spheres.len() + k) as u32;
            let class = c.class as u8;
            let xs = [c.p[0].min(c.q[0]) - r, c.p[0].max(c.q[0]) + r];
            let ys = [c.p[1].min(c.q[1]) - r, c.p[1].max(c.q[1]) + r];
            v.each_pixel(xs, ys, c.p[2].max(c.q[2]) + r, class, id, |px, py| pre.top(px, py));
        }
        Ok(v)
    }

    /// Calls `hit` at the centre of every pixel whose centre may lie in the plan box
    /// `xs × ys` (one pixel of slack each side: `hit` decides) and that body `id` may top
    /// (`zmax` its highest point), keeping the height it returns where it is above what the
    /// pixel holds (or level with it, for a lower body index).
    fn each_pixel(
        &mut self,
        xs: [f64; 2],
        ys: [f64; 2],
        zmax: f64,
        class: u8,
        id: u32,
        mut hit: impl FnMut(f64, f64) -> Option<f64>,
    ) {
        let p = self.pixel;
        let range = |lo: f64, hi: f64, origin: f64, n: usize| -> Option<(usize, usize)> {
            let a = ((lo - origin) / p - 0.5).floor();
            let b = ((hi - origin) / p - 0.5).ceil();
            if b < 0.0 || a > (n - 1) as f64 {
                return None;
            }
            Some((a.max(0.0) as usize, b.min((n - 1) as f64) as usize))
        };
        let Some((i0, i1)) = range(xs[0], xs[1], self.x0, self.columns) else { return };
        // j counts rows from the −y edge
        let Some((j0, j1)) = range(ys[0], ys[1], self.y0, self.rows) else { return };
        for j in j0..=j1 {
            let py = self.y0 + (j as f64 + 0.5) * p;
            let row = self.rows - 1 - j;
            let base = row * self.columns;
            for i in i0..=i1 {
                let cur = &mut self.pixels[base + i];
                if zmax < cur.height {
                    continue;
                }
                let px = self.x0 + (i as f64 + 0.5) * p;
                if let Some(z) = hit(px, py) {
                    if z > cur.height || (z == cur.height && id < cur.body) {
                        *cur = Pixel { height: z, body: id, class };
                    }
                }
            }
        }
    }

    /// Pixels along x.
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Pixels along y.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Pixel side, m.
    pub fn pixel(&self) -> f64 {
        self.pixel
    }

    /// The (x0, y0) corner the grid is laid from.
    pub fn origin(&self) -> [f64; 2] {
        [self.x0, self.y0]
    }

    /// Plan position of the centre of the pixel in `column`, `row` (row 0 is the +y edge).
    pub fn pixel_centre(&self, column: usize, row: usize) -> [f64; 2] {
        [
            self.x0 + (column as f64 + 0.5) * self.pixel,
            self.y0 + ((self.rows - 1 - row) as f64 + 0.5) * self.pixel,
        ]
    }

    fn at(&self, column: usize, row: usize) -> Option<usize> {
        (column < self.columns && row < self.rows).then(|| row * self.columns + column)
    }

    /// Class of a pixel; background outside the grid.
    pub fn class_at(&self, column: usize, row: usize) -> Class {
        self.at(column, row).map_or(Class::Background, |k| Class::from_u8(self.pixels[k].class))
    }

    /// Height of the highest body on the pixel's ray, m; `None` where no body is hit.
    pub fn height_at(&self, column: usize, row: usize) -> Option<f64> {
        self.at(column, row).map(|k| self.pixels[k].height).filter(|z| z.is_finite())
    }

    /// The body a pixel shows.
    pub fn body_at(&self, column: usize, row: usize) -> Option<BodyRef> {
        let b = self.pixels[self.at(column, row)?].body;
        self.body_ref(b)
    }

    fn body_ref(&self, b: u32) -> Option<BodyRef> {
        let b = b as usize;
        match b {
            _ if b == NO_BODY as usize => None,
            _ if b < self.n_spheres => Some(BodyRef::Sphere(b)),
            _ => Some(BodyRef::Capsule(b - self.n_spheres)),
        }
    }

    /// Pixels of each class.
    pub fn counts(&self) -> PixelCounts {
        let mut n = [0u64; 3];
        for p in &self.pixels {
            n[p.class as usize] += 1;
        }
        PixelCounts { background: n[0], soil: n[1], residue: n[2] }
    }

    /// Pixels showing `body`.
    pub fn body_pixels(&self, body: BodyRef) -> u64 {
        let id = match body {
            BodyRef::Sphere(k) => k,
            BodyRef::Capsule(k) => self.n_spheres + k,
        };
        self.pixels.iter().filter(|p| p.body as usize == id).count() as u64
    }

    /// Residue cover: residue pixels over all pixels (0 to 1).
    pub fn cover(&self) -> f64 {
        let c = self.counts();
        c.residue as f64 / c.total() as f64
    }

    /// Whether two views have the same pixels (origin, pixel size and counts, exactly).
    pub fn same_grid(&self, other: &TopView) -> bool {
        self.x0 == other.x0
            && self.y0 == other.y0
            && self.pixel == other.pixel
            && self.columns == other.columns
            && self.rows == other.rows
    }

    /// Residue incorporation rate R_I = (N_residue,before − N_residue,after) / N_total × 100 %
    /// (studies.md §2.9: the denominator is all pixels of the image, not the residue pixels
    /// before). Negative if the pass exposed more residue than it buried. The views must
    /// share their grid, else the pixel counts do not compare and this is an error.
    pub fn incorporation_rate_percent(before: &TopView, after: &TopView) -> Result<f64, MeasureError> {
        if !before.same_grid(after) {
            return Err(MeasureError::Invalid(format!(
                "residue incorporation: the views differ (before {} × {} pixels of {} m from ({}, {}), \
                 after {} × {} pixels of {} m from ({}, {}))",
                before.columns,
                before.rows,
                before.pixel,
                before.x0,
                before.y0,
                after.columns,
                after.rows,
                after.pixel,
                after.x0,
                after.y0
            )));
        }
        let (b, a) = (before.counts(), after.counts());
        Ok((b.residue as f64 - a.residue as f64) / b.total() as f64 * 100.0)
    }

    /// Lowest and highest soil pixel height, m; `None` without soil pixels.
    pub fn soil_height_range(&self) -> Option<(f64, f64)> {
        let mut r: Option<(f64, f64)> = None;
        for &Pixel { class, height: z, .. } in &self.pixels {
            if class == Class::Soil as u8 {
                r = Some(r.map_or((z, z), |(lo, hi)| (lo.min(z), hi.max(z))));
            }
        }
        r
    }

    /// The binarised image the thesis counted: residue white (255), everything else black,
    /// one byte per pixel, row 0 the +y edge.
    pub fn binary_mask(&self) -> Vec<u8> {
        self.pixels.iter().map(|p| if p.class == Class::Residue as u8 { 255 } else { 0 }).collect()
    }

    /// Writes [`TopView::binary_mask`] as a greyscale PNG (`columns × rows`, top row +y).
    pub fn write_binary_png(&self, path: impl AsRef<Path>) -> Result<(), MeasureError> {
        write_gray_png(path, self.columns as u32, self.rows as u32, &self.binary_mask())
    }

    /// RGB pixels (row 0 the +y edge): soil shaded by height in browns, residue in straw,
    /// highlighted bodies in their colour, background dark grey.
    pub fn colour_pixels(&self, style: &ColourStyle) -> Vec<u8> {
        let (lo, hi) = style.soil_heights.or_else(|| self.soil_height_range()).unwrap_or((0.0, 1.0));
        let span = if hi > lo { hi - lo } else { 1.0 };
        let highlight: HashMap<u32, [u8; 3]> = style
            .highlight
            .iter()
            .filter_map(|&(b, c)| {
                let id = match b {
                    BodyRef::Sphere(k) => k,
                    BodyRef::Capsule(k) => self.n_spheres + k,
                };
                (id < NO_BODY as usize).then_some((id as u32, c))
            })
            .collect();
        let mut out = Vec::with_capacity(3 * self.pixels.len());
        for &Pixel { class: c, height: z, body: b } in &self.pixels {
            let rgb = if let Some(&h) = (!highlight.is_empty()).then(|| highlight.get(&b)).flatten() {
                h
            } else {
                match Class::from_u8(c) {
                    Class::Background => style.background,
                    Class::Residue => style.residue,
                    Class::Soil => crate::render::mix(style.soil_low, style.soil_high, (z - lo) / span),
                }
            };
            out.extend_from_slice(&rgb);
        }
        out
    }

    /// Writes [`TopView::colour_pixels`] as an RGB PNG (`columns × rows`, top row +y).
    pub fn write_colour_png(&self, path: impl AsRef<Path>, style: &ColourStyle) -> Result<(), MeasureError> {
        write_rgb_png(path, self.columns as u32, self.rows as u32, &self.colour_pixels(style))
    }
}

/// Height of the top of a sphere on the vertical line through (x, y); `None` if the line
/// misses it (boundary included).
pub fn sphere_top(centre: [f64; 3], radius: f64, x: f64, y: f64) -> Option<f64> {
    let d2 = (x - centre[0]).powi(2) + (y - centre[1]).powi(2);
    (d2 <= radius * radius).then(|| centre[2] + (radius * radius - d2).sqrt())
}

/// Height of the top of a capsule (points within `radius` of segment `p`–`q`) on the
/// vertical line through (x, y); `None` if the line misses it (boundary included).
///
/// Exact, in closed form. The highest point of the capsule over the axis point S(t) is
/// f(t) = z(t) + √(r² − |h(t)|²), h(t) the plan offset from S(t) to the line; the top is
/// max f over t ∈ [0, 1]. Writing the plan offset in the axis's plan direction e (length
/// `L` = plan length of the segment, slope m = Δz / L) as along-axis `a`, across `b`, and
/// c² = r² − b², f(s) = z_p + m s + √(c² − (a − s)²) for the plan distance s = t L. f is
/// concave, its stationary point is s* = a + c Δz / √(L² + Δz²), and the maximum over the
/// segment is f at s* clamped to [max(0, a − c), min(L, a + c)] (the part of the segment
/// within r of the line in plan). For a tilted capsule this is not the axis point nearest in
/// plan: the top of a rising axis lies further up the slope. A vertical segment (L = 0) is
/// a disc in plan topped at max(z_p, z_q) + c.
pub fn capsule_top(p: [f64; 3], q: [f64; 3], radius: f64, x: f64, y: f64) -> Option<f64> {
    CapsulePlan::new(p, q, radius).top(x, y)
}

/// A capsule's plan quantities, computed once per capsule for all its pixels (the renderer
/// uses them in any view's frame: "plan" is then the picture plane, "height" the depth).
pub(crate) struct CapsulePlan {
    p: [f64; 3],
    /// Unit plan direction P→Q (zero for a vertical segment).
    e: [f64; 2],
    /// Plan length of the segment.
    len: f64,
    dz: f64,
    /// Δz / √(L² + Δz²): how far up the slope the top sits, per unit c.
    rise: f64,
    r2: f64,
}

impl CapsulePlan {
    pub(crate) fn new(p: [f64; 3], q: [f64; 3], radius: f64) -> Self {
        let (ux, uy) = (q[0] - p[0], q[1] - p[1]);
        let len = ux.hypot(uy);
        let dz = q[2] - p[2];
        let e = if len > 0.0 { [ux / len, uy / len] } else { [0.0, 0.0] };
        let l3 = len.hypot(dz);
        let rise = if l3 > 0.0 { dz / l3 } else { 0.0 };
        CapsulePlan { p, e, len, dz, rise, r2: radius * radius }
    }

    pub(crate) fn top(&self, x: f64, y: f64) -> Option<f64> {
        let (hx, hy) = (x - self.p[0], y - self.p[1]);
        if self.len == 0.0 {
            let c2 = self.r2 - (hx * hx + hy * hy);
            return (c2 >= 0.0).then(|| self.p[2] + self.dz.max(0.0) + c2.sqrt());
        }
        let a = hx * self.e[0] + hy * self.e[1];
        let b = hx * self.e[1] - hy * self.e[0];
        let c2 = self.r2 - b * b;
        if c2 < 0.0 {
            return None;
        }
        let c = c2.sqrt();
        let (lo, hi) = ((a - c).max(0.0), (a + c).min(self.len));
        if lo > hi {
            return None;
        }
        let s = (a + c * self.rise).clamp(lo, hi);
        let t = s / self.len;
        Some(self.p[2] + t * self.dz + (c2 - (a - s) * (a - s)).max(0.0).sqrt())
    }
}
