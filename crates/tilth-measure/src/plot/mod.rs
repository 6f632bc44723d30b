//! PNG line plots: tool-force histories against travel distance, time series.
//!
//! Text is drawn with a TrueType font read at run time (no fontconfig, no font shipped in
//! this crate): `$TILTH_FONT` if set, else DejaVu Sans or Liberation Sans from the usual
//! system folders (Debian: `apt-get install fonts-dejavu-core`). Without a font,
//! [`line_plot`] returns [`MeasureError::NoFont`].

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::fsutil::{commit, temp_path};
use crate::MeasureError;

pub(crate) mod text;

/// One named curve; points where `x` or `y` is not finite break the line there.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

impl Series {
    pub fn new(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series { name: name.into(), x, y }
    }
}

/// Size and axis ranges of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotOptions {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Fixed x range; `None` fits the finite data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the finite data with 5 % margins.
    pub y_range: Option<(f64, f64)>,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions { width: 1200, height: 700, x_range: None, y_range: None }
    }
}

/// Draws `series` as lines into a 1200×700 PNG at `path`, with a title, axis labels (put
/// the unit in them: `"travel distance (m)"`) and a legend. Axes fit the finite data.
pub fn line_plot(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), MeasureError> {
    line_plot_with(path, title, x_label, y_label, series, &PlotOptions::default())
}

/// [`line_plot`] with a chosen size and, optionally, fixed axis ranges.
pub fn line_plot_with(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    options: &PlotOptions,
) -> Result<(), MeasureError> {
    let path = path.as_ref();
    for s in series {
        if s.x.len() != s.y.len() {
            return Err(MeasureError::SeriesLength { name: s.name.clone(), x: s.x.len(), y: s.y.len() });
        }
    }
    if options.width < 200 || options.height < 150 {
        return Err(MeasureError::Invalid(format!(
            "plot {}: {}×{} px is too small (at least 200×150)",
            path.display(),
            options.width,
            options.height
        )));
    }
    let font = font()?;

    let (x0, x1) = match options.x_range {
        Some(r) => checked_range(r, path, "x")?,
        None => pad(span(series.iter().flat_map(|s| finite(s).map(|p| p.0))), 0.0),
    };
    let (y0, y1) = match options.y_range {
        Some(r) => checked_range(r, path, "y")?,
        None => pad(
            span(series.iter().flat_map(|s| finite(s).filter(|p| p.0 >= x0 && p.0 <= x1).map(|p| p.1))),
            0.05,
        ),
    };

    // The PNG encoder picks the format from the extension: keep `.png` on the temporary.
    let tmp = temp_path(path, Some("png"));
    let drawn = draw(&tmp, font, title, x_label, y_label, series, options, (x0, x1), (y0, y1));
    match drawn {
        Ok(()) => commit(&tmp, path),
        Err(message) => {
            let _ = std::fs::remove_file(&tmp);
            Err(MeasureError::Plot { path: path.to_path_buf(), message })
        }
    }
}

/// Distinct line colours: the renderer's categorical colours (Okabe & Ito's
/// colour-blind-friendly set).
const PALETTE: [[u8; 3]; 8] = crate::render::CATEGORICAL;

/// The family name the plot font is registered under with plotters (see [`font`]).
pub const FONT: &str = "sans-serif";

#[allow(clippy::too_many_arguments)]
fn draw(
    tmp: &Path,
    font: &ab_glyph::FontRef<'static>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    options: &PlotOptions,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let backend = BitMapBackend::new(tmp, (options.width, options.height));
    let root = text::WithText { inner: backend, font: font.clone() }.into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let scale = (options.height as f64 / 700.0).clamp(0.6, 3.0);
    let px = |v: f64| (v * scale).round() as u32;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, px(30.0)))
        .margin(px(20.0))
        .x_label_area_size(px(60.0))
        .y_label_area_size(px(95.0))
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(&x))?;
    let x_ticks = TickFormat::new(x0, x1);
    let y_ticks = TickFormat::new(y0, y1);
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(10)
        .y_labels(10)
        .x_label_formatter(&|v| x_ticks.label(*v))
        .y_label_formatter(&|v| y_ticks.label(*v))
        .label_style((FONT, px(17.0)))
        .axis_desc_style((FONT, px(20.0)))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(|x| e(&x))?;

    // A zero line when zero is inside the y range (forces change sign).
    if y0 < 0.0 && y1 > 0.0 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x0, 0.0), (x1, 0.0)],
                RGBColor(120, 120, 120).stroke_width(1),
            )))
            .map_err(|x| e(&x))?;
    }

    for (i, s) in series.iter().enumerate() {
        let [r, g, b] = PALETTE[i % PALETTE.len()];
        let style = RGBColor(r, g, b).stroke_width(px(2.0).max(1));
        let mut labelled = false;
        for segment in segments(s) {
            let a = chart.draw_series(LineSeries::new(segment, style)).map_err(|x| e(&x))?;
            if !labelled {
                a.label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
                labelled = true;
            }
        }
        if !labelled {
            // No finite point: still listed in the legend.
            chart
                .draw_series(LineSeries::new(std::iter::empty::<(f64, f64)>(), style))
                .map_err(|x| e(&x))?
                .label(s.name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        }
    }

    if !series.is_empty() {
        chart
            .configure_series_labels()
            .position(legend_corner(series, (x0, x1), (y0, y1)))
            .label_font((FONT, px(18.0)))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .margin(px(10.0))
            .draw()
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// The points of a series where both coordinates are finite.
fn finite(s: &Series) -> impl Iterator<Item = (f64, f64)> + '_ {
    s.x.iter().zip(&s.y).filter(|(x, y)| x.is_finite() && y.is_finite()).map(|(&x, &y)| (x, y))
}

/// Runs of consecutive finite points.
fn segments(s: &Series) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for (&x, &y) in s.x.iter().zip(&s.y) {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// The plot corner with the fewest data points near it, for the legend.
fn legend_corner(series: &[Series], (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    let corners = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ];
    let mut count = [0usize; 4];
    for s in series {
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let u = (x - x0) / (x1 - x0);
            let v = (y - y0) / (y1 - y0);
            let right = u > 0.6;
            let left = u < 0.4;
            let top = v > 0.7;
            let bottom = v < 0.3;
            count[0] += (right && top) as usize;
            count[1] += (left && top) as usize;
            count[2] += (right && bottom) as usize;
            count[3] += (left && bottom) as usize;
        }
    }
    let best = (0..4).min_by_key(|&i| count[i]).unwrap_or(0);
    corners[best].clone()
}

/// Min and max of the values, or `None` if there are none.
fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// A drawable range: `margin` × span added on each side; an empty or single-valued span
/// is widened so the axis still has length.
fn pad(span: Option<(f64, f64)>, margin: f64) -> (f64, f64) {
    match span {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi > lo => {
            let m = margin * (hi - lo);
            (lo - m, hi + m)
        }
        Some((v, _)) => {
            let d = if v == 0.0 { 1.0 } else { 0.05 * v.abs() };
            (v - d, v + d)
        }
    }
}

fn checked_range((lo, hi): (f64, f64), path: &Path, axis: &str) -> Result<(f64, f64), MeasureError> {
    if lo.is_finite() && hi.is_finite() && hi > lo {
        Ok((lo, hi))
    } else {
        Err(MeasureError::Invalid(format!(
            "plot {}: {axis} range {lo}..{hi} must be finite and increasing",
            path.display()
        )))
    }
}

/// How the tick labels of one axis are written, chosen once for the whole axis so that all
/// its labels look alike: fixed decimals (as many as the tick spacing needs) for magnitudes
/// from 1e-3 to 1e6, otherwise scientific with a common number of mantissa digits.
pub(crate) struct TickFormat {
    scientific: bool,
    decimals: usize,
    step: f64,
}

impl TickFormat {
    pub(crate) fn new(lo: f64, hi: f64) -> Self {
        // plotters puts about 10 ticks on a span at 1, 2 or 5 × 10^k spacing.
        let step = ((hi - lo) / 10.0).abs();
        let mag = lo.abs().max(hi.abs());
        // The spacing plotters will pick: the next 1, 2 or 5 × 10^k at or above `step`; only
        // its power of ten matters here (5…10 × 10^k rounds up to 10^(k+1)).
        let step_exp = if step > 0.0 {
            let e = step.log10().floor();
            if step / 10f64.powf(e) > 5.0 {
                e + 1.0
            } else {
                e
            }
        } else {
            0.0
        };
        let scientific = !(1e-3..1e6).contains(&mag);
        let decimals = if scientific {
            let mag_exp = if mag > 0.0 { mag.log10().floor() } else { 0.0 };
            (mag_exp - step_exp).clamp(0.0, 6.0) as usize
        } else {
            (-step_exp).clamp(0.0, 12.0) as usize
        };
        TickFormat { scientific, decimals, step }
    }

    pub(crate) fn label(&self, v: f64) -> String {
        let d = self.decimals;
        if v == 0.0 || v.abs() < self.step * 1e-6 {
            "0".to_string()
        } else if self.scientific {
            format!("{v:.d$e}")
        } else {
            format!("{v:.d$}")
        }
    }
}

/// Where plot text comes from: the first readable TrueType font among these (after
/// `$TILTH_FONT`).
const FONT_CANDIDATES: [&str; 7] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/Library/Fonts/Arial.ttf",
];

/// Loads the plot font once per process: registered with plotters under [`FONT`] (which
/// sizes legend boxes with it, and draws the study's plots with it) and returned for
/// [`text::WithText`], which draws this crate's text. The one font search of tilth.
pub fn font() -> Result<&'static ab_glyph::FontRef<'static>, MeasureError> {
    static LOADED: OnceLock<Result<ab_glyph::FontRef<'static>, String>> = OnceLock::new();
    let r = LOADED.get_or_init(|| {
        let mut tried = Vec::new();
        let env = std::env::var_os("TILTH_FONT").map(PathBuf::from);
        for p in env.into_iter().chain(FONT_CANDIDATES.iter().map(PathBuf::from)) {
            let Ok(bytes) = std::fs::read(&p) else {
                tried.push(format!("{} (not readable)", p.display()));
                continue;
            };
            // Fonts live for the whole process (plotters keeps a `'static` reference); each
            // is read once, so leaking it costs one font file of memory.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            match ab_glyph::FontRef::try_from_slice(bytes) {
                Ok(font) if plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_ok() => {
                    return Ok(font)
                }
                _ => tried.push(format!("{} (not a usable font)", p.display())),
            }
        }
        Err(tried.join(", "))
    });
    match r {
        Ok(font) => Ok(font),
        Err(tried) => Err(MeasureError::NoFont { tried: tried.clone() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_ignore_nan_and_widen_flat_data() {
        let s = span([1.0, 3.0, -2.0].into_iter());
        assert_eq!(s, Some((-2.0, 3.0)));
        assert_eq!(pad(s, 0.0), (-2.0, 3.0));
        assert_eq!(pad(Some((5.0, 5.0)), 0.05), (4.75, 5.25));
        assert_eq!(pad(Some((0.0, 0.0)), 0.05), (-1.0, 1.0));
        assert_eq!(pad(None, 0.05), (0.0, 1.0));
        let series = Series::new("a", vec![0.0, 1.0, f64::NAN, 3.0, 4.0], vec![1.0, 2.0, 3.0, f64::NAN, 5.0]);
        let seg = segments(&series);
        assert_eq!(seg, vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(4.0, 5.0)]]);
    }

    #[test]
    fn tick_labels() {
        let f = TickFormat::new(-1.0, 1.0);
        assert_eq!((f.label(0.0), f.label(0.2), f.label(-1.0)), ("0".into(), "0.2".into(), "-1.0".into()));
        let f = TickFormat::new(0.0, 2000.0);
        assert_eq!((f.label(1500.0), f.label(200.0)), ("1500".into(), "200".into()));
        let f = TickFormat::new(0.0, 1.05e-3);
        assert_eq!((f.label(8e-4), f.label(1e-3)), ("0.0008".into(), "0.0010".into()));
        let f = TickFormat::new(-5e-5, 1e-4);
        assert_eq!((f.label(2.5e-5), f.label(1e-4)), ("2.5e-5".into(), "1.0e-4".into()));
        let f = TickFormat::new(0.0, 0.999999);
        assert_eq!(f.label(0.3), "0.3");
        let f = TickFormat::new(0.0, 3e7);
        assert_eq!(f.label(2e7), "2.0e7");
    }
}
