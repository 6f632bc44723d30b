//! PNG plots of a study: a response-surface contour map with the sampled points (and
//! roots/optima), fitted against simulated, the Pareto front, and trend lines.
//!
//! Text needs a TrueType font read at run time, found by [`tilth_measure::plot::font`]:
//! `$TILTH_FONT`, else DejaVu Sans or Liberation Sans from the usual system folders
//! (Debian: `fonts-dejavu-core`). Without one the plots are skipped with a note.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

use tilth_measure::plot::FONT;

/// Registers the plot font once per process (tilth-measure's search); the error lists what
/// was tried.
pub fn font() -> Result<(), String> {
    tilth_measure::plot::font().map(|_| ()).map_err(|e| e.to_string())
}

type R = Result<(), String>;

fn e<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

/// The chart of every plot: f64 axes on a bitmap drawing area.
type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A white canvas of `size` pixels that writes to `path`, once the font is registered: how
/// every plot starts.
fn canvas(path: &Path, size: (u32, u32)) -> Result<DrawingArea<BitMapBackend<'_>, Shift>, String> {
    font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    Ok(root)
}

/// The titled chart over `xr` × `yr` on `area` with its axes labelled, the set-up all plots
/// share; `y_area` is the width of the y labels, `grid` false leaves the mesh lines out.
fn axes<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    title: &str,
    (x_label, y_label): (&str, &str),
    (xr, yr): ((f64, f64), (f64, f64)),
    y_area: u32,
    grid: bool,
) -> Result<Chart<'a, 'b>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 24))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(y_area)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(e)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_label).y_desc(y_label).label_style((FONT, 15));
    if !grid {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(e)?;
    Ok(chart)
}

/// The marks (roots, chosen optima) as filled triangles of `size`, each with its legend entry.
fn draw_marks(chart: &mut Chart, marks: &[Mark], size: i32) -> R {
    for m in marks {
        let c = m.colour;
        chart
            .draw_series(std::iter::once(TriangleMarker::new((m.x, m.y), size, c.filled())))
            .map_err(e)?
            .label(m.label.as_str())
            .legend(move |(x, y)| TriangleMarker::new((x, y), 7, c.filled()));
    }
    Ok(())
}

/// The legend box every plot draws, at `position`.
fn legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, position: SeriesLabelPosition) -> R {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)
}

/// Viridis-like colour map, t in [0, 1].
fn colour(t: f64) -> RGBColor {
    const STOPS: [(f64, (u8, u8, u8)); 5] = [
        (0.0, (68, 1, 84)),
        (0.25, (59, 82, 139)),
        (0.5, (33, 145, 140)),
        (0.75, (94, 201, 98)),
        (1.0, (253, 231, 37)),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let k = STOPS.iter().position(|s| s.0 >= t).unwrap_or(4).max(1);
    let (t0, c0) = STOPS[k - 1];
    let (t1, c1) = STOPS[k];
    let u = (t - t0) / (t1 - t0);
    let mix = |a: u8, b: u8| (a as f64 + u * (b as f64 - a as f64)).round() as u8;
    RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2))
}

fn pad((lo, hi): (f64, f64), m: f64) -> (f64, f64) {
    if hi > lo {
        let d = m * (hi - lo);
        (lo - d, hi + d)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        (lo - d, hi + d)
    }
}

fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
}

/// Marching squares: line segments of the level `c` on an (nx × ny) grid of values.
pub fn contour_segments(z: &[Vec<f64>], xs: &[f64], ys: &[f64], c: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    for i in 0..xs.len().saturating_sub(1) {
        for j in 0..ys.len().saturating_sub(1) {
            // corners counter-clockwise from (i, j)
            let p = [(xs[i], ys[j]), (xs[i + 1], ys[j]), (xs[i + 1], ys[j + 1]), (xs[i], ys[j + 1])];
            let v = [z[i][j], z[i + 1][j], z[i + 1][j + 1], z[i][j + 1]];
            if v.iter().any(|x| !x.is_finite()) {
                continue;
            }
            let mut cross = Vec::new();
            for k in 0..4 {
                let (a, b) = (v[k], v[(k + 1) % 4]);
                if (a < c) != (b < c) {
                    let t = (c - a) / (b - a);
                    let (pa, pb) = (p[k], p[(k + 1) % 4]);
                    cross.push((pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1)));
                }
            }
            if cross.len() == 2 {
                out.push([cross[0], cross[1]]);
            } else if cross.len() == 4 {
                out.push([cross[0], cross[1]]);
                out.push([cross[2], cross[3]]);
            }
        }
    }
    out
}

/// A marked point on a contour map: position, label, colour.
pub struct Mark {
    pub x: f64,
    pub y: f64,
    pub label: String,
    pub colour: RGBColor,
}

/// Filled contour map of `f` over the box with contour lines, sampled points (white dots)
/// and marks (roots, optima) with a legend.
#[allow(clippy::too_many_arguments)]
pub fn contour(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    f: &dyn Fn(f64, f64) -> f64,
    xr: (f64, f64),
    yr: (f64, f64),
    points: &[(f64, f64)],
    marks: &[Mark],
) -> R {
    let n = 120;
    let xs: Vec<f64> = (0..=n).map(|i| xr.0 + (xr.1 - xr.0) * i as f64 / n as f64).collect();
    let ys: Vec<f64> = (0..=n).map(|j| yr.0 + (yr.1 - yr.0) * j as f64 / n as f64).collect();
    let z: Vec<Vec<f64>> = xs.iter().map(|&x| ys.iter().map(|&y| f(x, y)).collect()).collect();
    let (zmin, zmax) = span(z.iter().flatten().copied());
    let zs = if zmax > zmin { zmax - zmin } else { 1.0 };
    let root = canvas(path, (1000, 800))?;
    let (main, bar) = root.split_horizontally(880);
    let mut chart = axes(&main, title, (x_label, y_label), (xr, yr), 70, false)?;
    chart
        .draw_series((0..n).flat_map(|i| {
            let z = &z;
            let (xs, ys) = (&xs, &ys);
            (0..n).map(move |j| {
                let m = 0.25 * (z[i][j] + z[i + 1][j] + z[i][j + 1] + z[i + 1][j + 1]);
                Rectangle::new([(xs[i], ys[j]), (xs[i + 1], ys[j + 1])], colour((m - zmin) / zs).filled())
            })
        }))
        .map_err(e)?;
    let levels = 10;
    for k in 1..levels {
        let c = zmin + zs * k as f64 / levels as f64;
        chart
            .draw_series(
                contour_segments(&z, &xs, &ys, c)
                    .into_iter()
                    .map(|s| PathElement::new(s.to_vec(), BLACK.mix(0.6).stroke_width(1))),
            )
            .map_err(e)?;
    }
    chart
        .draw_series(points.iter().map(|&(x, y)| Circle::new((x, y), 5, WHITE.filled())))
        .map_err(e)?
        .label("simulated cases")
        .legend(|(x, y)| Circle::new((x, y), 5, BLACK.stroke_width(1)));
    chart
        .draw_series(points.iter().map(|&(x, y)| Circle::new((x, y), 5, BLACK.stroke_width(1))))
        .map_err(e)?;
    draw_marks(&mut chart, marks, 9)?;
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    colour_bar(&bar, zmin, zmax)?;
    root.present().map_err(e)
}

fn colour_bar(area: &DrawingArea<BitMapBackend, Shift>, zmin: f64, zmax: f64) -> R {
    let (lo, hi) = if zmax > zmin { (zmin, zmax) } else { pad((zmin, zmax), 0.0) };
    let mut c = ChartBuilder::on(area)
        .margin_top(55)
        .margin_bottom(65)
        .margin_right(10)
        .y_label_area_size(75)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    c.configure_mesh().disable_x_axis().disable_mesh().label_style((FONT, 13)).draw().map_err(e)?;
    let m = 100;
    c.draw_series((0..m).map(|k| {
        let a = lo + (hi - lo) * k as f64 / m as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / m as f64;
        Rectangle::new([(0.0, a), (1.0, b)], colour((k as f64 + 0.5) / m as f64).filled())
    }))
    .map_err(e)?;
    Ok(())
}

/// Fitted against simulated with the 1:1 line.
pub fn parity(path: &Path, title: &str, unit_label: &str, observed: &[f64], fitted: &[f64]) -> R {
    let r = pad(span(observed.iter().chain(fitted).copied()), 0.08);
    let root = canvas(path, (800, 800))?;
    let labels = (format!("simulated {unit_label}"), format!("fitted {unit_label}"));
    let mut chart = axes(&root, title, (&labels.0, &labels.1), (r, r), 80, true)?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(r.0, r.0), (r.1, r.1)],
            RGBColor(120, 120, 120).stroke_width(1),
        )))
        .map_err(e)?
        .label("1:1")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(120, 120, 120)));
    chart
        .draw_series(
            observed
                .iter()
                .zip(fitted)
                .map(|(&o, &f)| Circle::new((o, f), 5, RGBColor(0, 114, 178).filled())),
        )
        .map_err(e)?
        .label("cases")
        .legend(|(x, y)| Circle::new((x, y), 5, RGBColor(0, 114, 178).filled()));
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(e)
}

/// The Pareto front (objective 1 against objective 2) with the chosen points marked.
pub fn pareto(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    front: &[(f64, f64)],
    chosen: &[Mark],
) -> R {
    let xr = pad(span(front.iter().map(|p| p.0)), 0.05);
    let yr = pad(span(front.iter().map(|p| p.1)), 0.05);
    let root = canvas(path, (1000, 750))?;
    let mut chart = axes(&root, title, (x_label, y_label), (xr, yr), 80, true)?;
    let mut pts = front.to_vec();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart
        .draw_series(pts.iter().map(|&(x, y)| Circle::new((x, y), 2, RGBColor(0, 114, 178).filled())))
        .map_err(e)?
        .label("Pareto front (non-dominated grid points)")
        .legend(|(x, y)| Circle::new((x, y), 4, RGBColor(0, 114, 178).filled()));
    draw_marks(&mut chart, chosen, 10)?;
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(e)
}

const PALETTE: [RGBColor; 4] =
    [RGBColor(213, 94, 0), RGBColor(0, 158, 115), RGBColor(204, 121, 167), RGBColor(230, 159, 0)];

/// Data points and fitted curves of a one-factor sweep.
pub fn trend(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    points: &[(f64, f64)],
    curves: &[(String, Vec<(f64, f64)>)],
) -> R {
    let xr = pad(span(points.iter().map(|p| p.0)), 0.05);
    let yr = pad(
        span(points.iter().map(|p| p.1).chain(curves.iter().flat_map(|c| c.1.iter().map(|p| p.1)))),
        0.08,
    );
    let root = canvas(path, (1000, 700))?;
    let mut chart = axes(&root, title, (x_label, y_label), (xr, yr), 80, true)?;
    for (k, (name, pts)) in curves.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(pts.iter().copied().filter(|p| p.1.is_finite()), c.stroke_width(2)))
            .map_err(e)?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .draw_series(points.iter().map(|&(x, y)| Circle::new((x, y), 6, BLACK.filled())))
        .map_err(e)?
        .label("simulated")
        .legend(|(x, y)| Circle::new((x, y), 5, BLACK.filled()));
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marching_squares_finds_a_circle() {
        // z = x² + y² on [−1, 1]²: the level 0.25 is the circle of radius 0.5
        let xs: Vec<f64> = (0..=40).map(|i| -1.0 + i as f64 / 20.0).collect();
        let z: Vec<Vec<f64>> = xs.iter().map(|&x| xs.iter().map(|&y| x * x + y * y).collect()).collect();
        let segs = contour_segments(&z, &xs, &xs, 0.25);
        assert!(segs.len() > 20);
        for s in &segs {
            for p in s {
                let r = (p.0 * p.0 + p.1 * p.1).sqrt();
                assert!((r - 0.5).abs() < 0.01, "{p:?}");
            }
        }
    }
}
