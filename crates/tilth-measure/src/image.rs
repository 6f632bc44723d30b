//! Raw raster images to PNG (top views, masks), without going through the plotting stack:
//! the pixels are already computed, so they are encoded as they are.
//!
//! Row 0 of the buffer is the top row of the image. Files are written to a temporary file
//! and renamed over the target, like every other whole file of this crate.

use std::io::Write;
use std::path::Path;

use crate::fsutil::write_atomic_with;
use crate::MeasureError;

/// Writes an 8-bit RGB PNG: `rgb` holds `width × height` pixels, three bytes each, row by
/// row from the top.
pub fn write_rgb_png(
    path: impl AsRef<Path>,
    width: u32,
    height: u32,
    rgb: &[u8],
) -> Result<(), MeasureError> {
    write_png(path.as_ref(), width, height, rgb, png::ColorType::Rgb, 3)
}

/// Writes an 8-bit greyscale PNG (`width × height` bytes, rows from the top): binary masks
/// are a quarter of the size of the same image in RGB.
pub fn write_gray_png(
    path: impl AsRef<Path>,
    width: u32,
    height: u32,
    gray: &[u8],
) -> Result<(), MeasureError> {
    write_png(path.as_ref(), width, height, gray, png::ColorType::Grayscale, 1)
}

fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    data: &[u8],
    color: png::ColorType,
    channels: usize,
) -> Result<(), MeasureError> {
    if width == 0 || height == 0 {
        return Err(MeasureError::Invalid(format!(
            "{}: a PNG needs at least one pixel, got {width} × {height}",
            path.display()
        )));
    }
    let expected = width as usize * height as usize * channels;
    if data.len() != expected {
        return Err(MeasureError::LengthMismatch {
            name: "pixels".into(),
            got: data.len(),
            expected,
            per: if channels == 1 { "pixel" } else { "pixel channel" },
        });
    }
    write_atomic_with(path, false, |w| {
        let mut enc = png::Encoder::new(&mut *w, width, height);
        enc.set_color(color);
        enc.set_depth(png::BitDepth::Eight);
        // large flat regions (background, masks) compress well with the fast setting too
        enc.set_compression(png::Compression::Fast);
        let mut writer = enc.write_header().map_err(png_io)?;
        writer.write_image_data(data).map_err(png_io)?;
        writer.finish().map_err(png_io)?;
        w.flush()
    })
}

fn png_io(e: png::EncodingError) -> std::io::Error {
    match e {
        png::EncodingError::IoError(e) => e,
        other => std::io::Error::other(other.to_string()),
    }
}
