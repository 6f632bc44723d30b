//! Text drawing for the bitmap plots.
//!
//! A thin wrapper around a plotters backend that lays out and rasterises text itself with
//! ab_glyph (kerning, side bearings, anchors, the 90° rotations plotters asks for) and hands
//! everything else to the wrapped backend unchanged.

use ab_glyph::{point, Font, FontRef, Glyph, PxScale, ScaleFont};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

pub(super) struct WithText<B> {
    pub inner: B,
    pub font: FontRef<'static>,
}

/// Glyphs placed on a line whose top is y = 0 (baseline at the ascent), and the line's size.
fn layout(font: &FontRef<'static>, size: f64, text: &str) -> (Vec<Glyph>, i32, i32) {
    let scale = PxScale::from(size.max(1.0) as f32);
    let sf = font.as_scaled(scale);
    let ascent = sf.ascent();
    let mut caret = 0.0f32;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            caret += sf.kern(p, id);
        }
        glyphs.push(id.with_scale_and_position(scale, point(caret, ascent)));
        caret += sf.h_advance(id);
        prev = Some(id);
    }
    (glyphs, caret.ceil() as i32, (ascent - sf.descent()).ceil() as i32)
}

impl<B: DrawingBackend> DrawingBackend for WithText<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let (_, w, h) = layout(&self.font, style.size(), text);
        Ok((w.max(0) as u32, h.max(0) as u32))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let (glyphs, width, height) = layout(&self.font, style.size(), text);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let trans = style.transform();
        let mut failed = None;
        for g in glyphs {
            let Some(outline) = self.font.outline_glyph(g) else { continue };
            let bounds = outline.px_bounds();
            let (x0, y0) = (bounds.min.x as i32, bounds.min.y as i32);
            outline.draw(|x, y, coverage| {
                if failed.is_some() || coverage <= 0.0 {
                    return;
                }
                let (tx, ty) = trans.transform(x0 + x as i32 + dx, y0 + y as i32 + dy);
                let c = BackendColor { alpha: color.alpha * f64::from(coverage.min(1.0)), rgb: color.rgb };
                if let Err(e) = self.inner.draw_pixel((pos.0 + tx, pos.1 + ty), c) {
                    failed = Some(e);
                }
            });
            if let Some(e) = failed {
                return Err(e);
            }
        }
        Ok(())
    }
}

/// Width and height of one line of `text` at `size` px, as [`draw_text_rgb`] draws it.
pub(crate) fn text_size(font: &FontRef<'static>, size: f64, text: &str) -> (i32, i32) {
    let (_, w, h) = layout(font, size, text);
    (w, h)
}

/// Draws one line of `text` with the top-left corner of its line box at (`x`, `y`) into an
/// RGB raster of `width` columns (row 0 at the top), blending `colour` by glyph coverage;
/// what falls outside the raster is dropped. The renderer's text, laid out like the plots'.
#[allow(clippy::too_many_arguments)]
pub(crate) fn draw_text_rgb(
    font: &FontRef<'static>,
    size: f64,
    text: &str,
    rgb: &mut [u8],
    width: usize,
    x: i32,
    y: i32,
    colour: [u8; 3],
) {
    let height = rgb.len() / (3 * width.max(1));
    let (glyphs, _, _) = layout(font, size, text);
    for g in glyphs {
        let Some(outline) = font.outline_glyph(g) else { continue };
        let bounds = outline.px_bounds();
        let (gx, gy) = (bounds.min.x as i32, bounds.min.y as i32);
        outline.draw(|px, py, coverage| {
            let (cx, cy) = (x + gx + px as i32, y + gy + py as i32);
            if coverage <= 0.0 || cx < 0 || cy < 0 || cx as usize >= width || cy as usize >= height {
                return;
            }
            let k = 3 * (cy as usize * width + cx as usize);
            let f = f64::from(coverage.min(1.0));
            let old = [rgb[k], rgb[k + 1], rgb[k + 2]];
            rgb[k..k + 3].copy_from_slice(&crate::render::mix(old, colour, f));
        });
    }
}
