//! Colours of the renderer: a perceptual colour map (viridis), a diverging one (cool–warm),
//! value scales with their legend text, categorical colours, and the linear mix they share
//! with the top view's soil shading.

/// A colour map from 0 to 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColourMap {
    /// Perceptually uniform, dark violet (0) to yellow (1): magnitudes (speed, force).
    Viridis,
    /// Blue (0) through light grey (½) to red (1): signed values around a centre.
    CoolWarm,
}

/// Viridis at nine evenly spaced stops (matplotlib's table at 0, ⅛, …, 1), interpolated
/// linearly in between.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 45, 123],
    [59, 82, 139],
    [44, 114, 142],
    [33, 145, 140],
    [40, 174, 128],
    [94, 201, 98],
    [173, 220, 48],
    [253, 231, 37],
];

/// Moreland's cool-warm map: its two ends and its grey middle, interpolated linearly.
const COOL_WARM: [[u8; 3]; 3] = [[59, 76, 192], [221, 221, 221], [180, 4, 38]];

impl ColourMap {
    /// The colour at `t` (clamped to [0, 1]; NaN gives the 0 end).
    pub fn at(self, t: f64) -> [u8; 3] {
        let stops: &[[u8; 3]] = match self {
            ColourMap::Viridis => &VIRIDIS,
            ColourMap::CoolWarm => &COOL_WARM,
        };
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let x = t * (stops.len() - 1) as f64;
        let k = (x.floor() as usize).min(stops.len() - 2);
        mix(stops[k], stops[k + 1], x - k as f64)
    }
}

/// `a` + f (`b` − `a`) per channel, rounded (f clamped to [0, 1]).
pub fn mix(a: [u8; 3], b: [u8; 3], f: f64) -> [u8; 3] {
    let f = f.clamp(0.0, 1.0);
    let m = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    [m(a[0], b[0]), m(a[1], b[1]), m(a[2], b[2])]
}

/// A scalar field mapped onto colours between `lo` and `hi` (values outside take the end
/// colours), with the name and unit its colour bar shows: `"speed"`, `"m/s"`.
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    pub map: ColourMap,
    pub lo: f64,
    pub hi: f64,
    pub name: String,
    pub unit: String,
}

impl Scale {
    pub fn new(map: ColourMap, lo: f64, hi: f64, name: impl Into<String>, unit: impl Into<String>) -> Self {
        Scale { map, lo, hi, name: name.into(), unit: unit.into() }
    }

    /// The range of the finite `values` (a single value or none gives a range of width 1 around
    /// it, or [0, 1]), so every body of a picture gets a distinct place on the bar.
    pub fn fit(
        map: ColourMap,
        values: impl IntoIterator<Item = f64>,
        name: impl Into<String>,
        unit: impl Into<String>,
    ) -> Self {
        let (lo, hi) = values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let (lo, hi) = if !(lo <= hi) {
            (0.0, 1.0)
        } else if hi == lo {
            (lo - 0.5, hi + 0.5)
        } else {
            (lo, hi)
        };
        Scale::new(map, lo, hi, name, unit)
    }

    /// A diverging scale symmetric about `centre`, reaching ±`half_range` (which must be > 0).
    pub fn diverging(centre: f64, half_range: f64, name: impl Into<String>, unit: impl Into<String>) -> Self {
        Scale::new(ColourMap::CoolWarm, centre - half_range, centre + half_range, name, unit)
    }

    /// Where `v` falls between `lo` (0) and `hi` (1), clamped.
    pub fn fraction(&self, v: f64) -> f64 {
        let span = self.hi - self.lo;
        if span > 0.0 {
            ((v - self.lo) / span).clamp(0.0, 1.0)
        } else {
            0.5
        }
    }

    /// The colour of value `v`; NaN gets [`NO_VALUE`].
    pub fn colour(&self, v: f64) -> [u8; 3] {
        if v.is_nan() {
            NO_VALUE
        } else {
            self.map.at(self.fraction(v))
        }
    }

    /// The colour bar's heading, `"speed (m/s)"` (no brackets without a unit).
    pub fn heading(&self) -> String {
        if self.unit.is_empty() {
            self.name.clone()
        } else {
            format!("{} ({})", self.name, self.unit)
        }
    }

    pub(crate) fn check(&self) -> Result<(), crate::MeasureError> {
        if self.lo.is_finite() && self.hi.is_finite() && self.hi > self.lo {
            Ok(())
        } else {
            Err(crate::MeasureError::Invalid(format!(
                "colour scale `{}`: range {} to {} must be finite and increasing",
                self.name, self.lo, self.hi
            )))
        }
    }
}

/// Bodies without a value (NaN) are drawn in mid grey.
pub const NO_VALUE: [u8; 3] = [150, 150, 150];

/// Highlighted bodies (high-force particles, cut stalks): a red that stands out on viridis.
pub const HIGHLIGHT_RED: [u8; 3] = [220, 30, 40];

/// Tool triangles: flat grey.
pub const TOOL_GREY: [u8; 3] = [120, 124, 130];

/// Distinct colours for categories (layers, stalk ids, cut/uncut): Okabe & Ito's
/// colour-blind-friendly set, the plot lines' palette too.
pub const CATEGORICAL: [[u8; 3]; 8] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
    [86, 180, 233],
    [0, 0, 0],
    [240, 228, 66],
];

/// The colour of category `k` (cycling through [`CATEGORICAL`]).
pub fn category(k: usize) -> [u8; 3] {
    CATEGORICAL[k % CATEGORICAL.len()]
}
