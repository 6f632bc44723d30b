//! The canvas around the plot: margins, overlays, axis ticks in mm, title and legend.

use ab_glyph::FontRef;

use super::{Picture, PlotArea, Rendered, ZBuffer};
use crate::plot::text::{draw_text_rgb, text_size};
use crate::plot::TickFormat;

const TITLE_PX: f64 = 17.0;
const LABEL_PX: f64 = 13.0;
const PAD: usize = 10;
const TICK: usize = 5;
const BAR_W: usize = 16;
const SWATCH: usize = 12;
const ROW_H: usize = 18;
const INK: [u8; 3] = [30, 30, 30];
const FRAME: [u8; 3] = [90, 90, 90];
const PAPER: [u8; 3] = [255, 255, 255];

/// A raster with clipped drawing.
struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let k = 3 * (y as usize * self.width + x as usize);
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }

    fn fill(&mut self, x0: usize, y0: usize, w: usize, h: usize, c: [u8; 3]) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.set(x as i64, y as i64, c);
            }
        }
    }

    fn text(&mut self, font: Option<&FontRef<'static>>, size: f64, s: &str, x: i64, y: i64) {
        if let Some(f) = font {
            draw_text_rgb(f, size, s, &mut self.rgb, self.width, x as i32, y as i32, INK);
        }
    }
}

fn text_w(font: Option<&FontRef<'static>>, size: f64, s: &str) -> usize {
    font.map_or(0, |f| text_size(f, size, s).0.max(0) as usize)
}

fn text_h(font: Option<&FontRef<'static>>, size: f64) -> usize {
    font.map_or(0, |f| text_size(f, size, "Ag").1.max(0) as usize)
}

/// Round values at 1, 2 or 5 × 10^k, about `n` over `[a, b]`, and the decimals they need.
fn nice_ticks(a: f64, b: f64, n: f64) -> (Vec<f64>, usize) {
    let raw = (b - a) / n;
    if !(raw > 0.0 && raw.is_finite()) {
        return (Vec::new(), 0);
    }
    let mag = 10f64.powf(raw.log10().floor());
    // the candidate nearest the raw step on a log scale
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .min_by(|x, y| (x / raw).ln().abs().total_cmp(&(y / raw).ln().abs()))
        .unwrap_or(mag);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let (first, last) = ((a / step - 1e-9).ceil() as i64, (b / step + 1e-9).floor() as i64);
    ((first..=last).map(|k| k as f64 * step).collect(), decimals)
}

pub(super) fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    // zero is "0", never "-0" or "0.00"
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        "0".to_string()
    } else {
        s
    }
}

/// Ticks at 1, 2 or 5 × 10^k mm, about six over `[lo, hi]` m: (position m, label in mm).
fn mm_ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    let (ticks, d) = nice_ticks(lo * 1e3, hi * 1e3, 6.0);
    ticks.into_iter().map(|mm| (mm * 1e-3, fixed(mm, d))).collect()
}

/// The colour bar's labels as (fraction of the bar, text): both ends of the range, with
/// three significant digits ([`super::format_value`]), and round values between them not
/// crowding the ends (in the plots' scientific notation beyond 1e-3 … 1e6).
fn bar_labels(lo: f64, hi: f64) -> Vec<(f64, String)> {
    let mag = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e6).contains(&mag);
    let (ticks, d) = nice_ticks(lo, hi, 4.0);
    let sci = TickFormat::new(lo, hi);
    let mut out = vec![(0.0, super::format_value(lo))];
    for t in ticks {
        let f = (t - lo) / (hi - lo);
        if f > 0.12 && f < 0.88 {
            out.push((f, if scientific { sci.label(t) } else { fixed(t, d) }));
        }
    }
    out.push((1.0, super::format_value(hi)));
    out
}

/// Lays out the canvas, draws the plot, overlays, axes, title and legend.
pub(super) fn compose(pic: &Picture, z: ZBuffer, plot: Vec<u8>, spheres: usize, capsules: usize) -> Rendered {
    let mut warnings = Vec::new();
    let has_text =
        !pic.title.is_empty() || pic.axes || pic.colour_bar.is_some() || !pic.categories.is_empty();
    let font = if has_text {
        match crate::plot::font() {
            Ok(f) => Some(f),
            Err(e) => {
                warnings.push(format!("picture drawn without text: {e}"));
                None
            }
        }
    } else {
        None
    };
    let (cols, rows) = (z.columns, z.rows);
    let (un, vn) = pic.view.axes();
    let u_ticks = if pic.axes { mm_ticks(z.u0, z.u0 + cols as f64 * z.pixel) } else { Vec::new() };
    let v_ticks = if pic.axes { mm_ticks(z.v0, z.v0 + rows as f64 * z.pixel) } else { Vec::new() };
    let lh = text_h(font, LABEL_PX);
    let th = text_h(font, TITLE_PX);

    // margins
    let top = PAD + if font.is_some() && (!pic.title.is_empty() || pic.axes) { th.max(lh) + 8 } else { 0 };
    let v_label_w = v_ticks.iter().map(|(_, s)| text_w(font, LABEL_PX, s)).max().unwrap_or(0);
    let left = PAD + if pic.axes { TICK + 3 + v_label_w + 2 } else { 0 };
    let bottom = PAD + if pic.axes { TICK + if font.is_some() { 2 * lh + 8 } else { 0 } } else { 0 };
    // legend: the colour bar (heading, bar, five values), then the categories
    let bar_labels: Vec<(f64, String)> =
        pic.colour_bar.as_ref().map(|s| bar_labels(s.lo, s.hi)).unwrap_or_default();
    let bar_w = pic.colour_bar.as_ref().map_or(0, |s| {
        let labels = bar_labels.iter().map(|(_, l)| text_w(font, LABEL_PX, l)).max().unwrap_or(0);
        text_w(font, LABEL_PX, &s.heading()).max(BAR_W + TICK + 3 + labels)
    });
    let cat_w = pic.categories.iter().map(|(l, _)| SWATCH + 6 + text_w(font, LABEL_PX, l)).max().unwrap_or(0);
    let legend_w = bar_w.max(cat_w);
    let right = PAD + if legend_w > 0 { PAD + legend_w } else { 0 };
    let bar_h = if pic.colour_bar.is_some() { rows.clamp(100, 300) } else { 0 };
    let bar_top = top + if pic.colour_bar.is_some() && font.is_some() { lh + 6 } else { 0 };
    let cats_top = if pic.colour_bar.is_some() { bar_top + bar_h + lh / 2 + 14 } else { top };
    let legend_bottom = cats_top + pic.categories.len() * ROW_H;
    let width = left + cols + right;
    let height = (top + rows + bottom).max(legend_bottom + PAD);

    let mut cv = Canvas { width, height, rgb: PAPER.repeat(width * height) };
    for r in 0..rows {
        let dst = 3 * ((top + r) * width + left);
        cv.rgb[dst..dst + 3 * cols].copy_from_slice(&plot[3 * r * cols..3 * (r + 1) * cols]);
    }
    let area = PlotArea { left, top, columns: cols, rows, u0: z.u0, v0: z.v0, pixel: z.pixel };

    // overlays, clipped to the plot
    let clip = |x: i64, y: i64| {
        x >= left as i64 && y >= top as i64 && x < (left + cols) as i64 && y < (top + rows) as i64
    };
    for l in &pic.polylines {
        let pts: Vec<Option<(f64, f64)>> = l
            .points
            .iter()
            .map(|p| {
                p.iter().all(|v| v.is_finite()).then(|| {
                    let [u, v, _] = pic.view.project(*p);
                    area.canvas_of(u, v)
                })
            })
            .collect();
        let mut segs: Vec<((f64, f64), (f64, f64))> =
            pts.windows(2).filter_map(|w| Some((w[0]?, w[1]?))).collect();
        if l.closed && pts.len() > 2 {
            if let (Some(a), Some(b)) = (pts[pts.len() - 1], pts[0]) {
                segs.push((a, b));
            }
        }
        if pts.len() == 1 {
            if let Some(a) = pts[0] {
                segs.push((a, a));
            }
        }
        let h = 0.5 * l.width;
        for (a, b) in segs {
            let x0 = (a.0.min(b.0) - h).floor() as i64;
            let x1 = (a.0.max(b.0) + h).ceil() as i64;
            let y0 = (a.1.min(b.1) - h).floor() as i64;
            let y1 = (a.1.max(b.1) + h).ceil() as i64;
            for y in y0..=y1 {
                for x in x0..=x1 {
                    if clip(x, y) && segment_distance((x as f64 + 0.5, y as f64 + 0.5), a, b) <= h {
                        cv.set(x, y, l.colour);
                    }
                }
            }
        }
    }
    for m in &pic.markers {
        let [u, v, _] = pic.view.project(m.at);
        let (cx, cy) = area.canvas_of(u, v);
        let r = m.radius;
        for y in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
            for x in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if clip(x, y) && dx * dx + dy * dy <= r * r {
                    cv.set(x, y, m.colour);
                }
            }
        }
    }

    // frame, axes
    for x in left - 1..=left + cols {
        cv.set(x as i64, top as i64 - 1, FRAME);
        cv.set(x as i64, (top + rows) as i64, FRAME);
    }
    for y in top - 1..=top + rows {
        cv.set(left as i64 - 1, y as i64, FRAME);
        cv.set((left + cols) as i64, y as i64, FRAME);
    }
    for (u, label) in &u_ticks {
        let (x, _) = area.canvas_of(*u, z.v0);
        let x = x.floor() as i64;
        for d in 0..TICK {
            cv.set(x, (top + rows + 1 + d) as i64, INK);
        }
        let w = text_w(font, LABEL_PX, label) as i64;
        cv.text(font, LABEL_PX, label, x - w / 2, (top + rows + 1 + TICK + 2) as i64);
    }
    for (v, label) in &v_ticks {
        let (_, y) = area.canvas_of(z.u0, *v);
        let y = y.floor() as i64;
        for d in 0..TICK {
            cv.set(left as i64 - 2 - d as i64, y, INK);
        }
        let w = text_w(font, LABEL_PX, label) as i64;
        cv.text(font, LABEL_PX, label, left as i64 - 2 - TICK as i64 - 3 - w, y - lh as i64 / 2);
    }
    if pic.axes {
        let name = format!("{un} (mm)");
        let w = text_w(font, LABEL_PX, &name) as i64;
        let y = (top + rows + 1 + TICK + 2 + lh + 4) as i64;
        cv.text(font, LABEL_PX, &name, (left + cols / 2) as i64 - w / 2, y);
        cv.text(font, LABEL_PX, &format!("{vn} (mm)"), PAD as i64, (top - 8 - lh) as i64);
    }
    if !pic.title.is_empty() {
        let w = text_w(font, TITLE_PX, &pic.title) as i64;
        cv.text(font, TITLE_PX, &pic.title, (left + cols / 2) as i64 - w / 2, (top - 8 - th) as i64);
    }

    // legend
    let lx = left + cols + 1 + PAD;
    if let Some(s) = &pic.colour_bar {
        cv.text(font, LABEL_PX, &s.heading(), lx as i64, top as i64);
        for j in 0..bar_h {
            let f = 1.0 - (j as f64 + 0.5) / bar_h as f64;
            cv.fill(lx, bar_top + j, BAR_W, 1, s.map.at(f));
        }
        for (f, label) in &bar_labels {
            let y = bar_top + ((1.0 - f) * (bar_h - 1) as f64).round() as usize;
            for d in 0..TICK {
                cv.set((lx + BAR_W + d) as i64, y as i64, INK);
            }
            cv.text(font, LABEL_PX, label, (lx + BAR_W + TICK + 3) as i64, y as i64 - lh as i64 / 2);
        }
    }
    for (k, (label, c)) in pic.categories.iter().enumerate() {
        let y = cats_top + k * ROW_H;
        cv.fill(lx, y, SWATCH, SWATCH, FRAME);
        cv.fill(lx + 1, y + 1, SWATCH - 2, SWATCH - 2, *c);
        cv.text(
            font,
            LABEL_PX,
            label,
            (lx + SWATCH + 6) as i64,
            y as i64 + SWATCH as i64 / 2 - lh as i64 / 2,
        );
    }

    Rendered {
        width,
        height,
        rgb: cv.rgb,
        plot: area,
        spheres_drawn: spheres,
        capsules_drawn: capsules,
        warnings,
        body: z.body,
        n_spheres: pic.spheres.len(),
        n_capsules: pic.capsules.len(),
    }
}

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 { (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
    ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_fall_on_round_millimetres() {
        let t = mm_ticks(-0.0123, 0.0511);
        let labels: Vec<&str> = t.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["-10", "0", "10", "20", "30", "40", "50"]);
        let t = mm_ticks(0.0, 0.0025);
        assert_eq!(t[1].1, "0.5");
        assert!((t[1].0 - 0.0005).abs() < 1e-15);
        let b = bar_labels(0.0, 3.07);
        let labels: Vec<&str> = b.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["0", "1", "2", "3.07"]);
        let b = bar_labels(12.5, 812.0);
        let labels: Vec<&str> = b.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["12.5", "200", "400", "600", "812"]);
        assert!((b[1].1 == "200") && (b[1].0 - 187.5 / 799.5).abs() < 1e-12);
        let b = bar_labels(0.0, 1e-5);
        let labels: Vec<&str> = b.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["0", "2.0e-6", "4.0e-6", "6.0e-6", "8.0e-6", "1.00e-5"]);
    }

    #[test]
    fn segment_distance_is_euclidean() {
        assert_eq!(segment_distance((0.0, 1.0), (-1.0, 0.0), (1.0, 0.0)), 1.0);
        assert_eq!(segment_distance((4.0, 4.0), (0.0, 0.0), (1.0, 0.0)), 5.0);
    }
}
