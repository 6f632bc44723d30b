//! PNG plots: the file is a PNG of the requested size, and bad input is an error.

use std::path::{Path, PathBuf};

use tilth_measure::{line_plot, line_plot_with, MeasureError, PlotOptions, Series};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tilth-measure-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&b[12..16], b"IHDR", "first chunk is IHDR");
    let w = u32::from_be_bytes(b[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(b[20..24].try_into().unwrap());
    assert_eq!(&b[b.len() - 8..b.len() - 4], b"IEND", "last chunk is IEND");
    (w, h)
}

/// A tool-force history: entry, steady cutting with fluctuation, exit; a gap of NaN samples.
fn forces() -> Vec<Series> {
    let x: Vec<f64> = (0..=400).map(|i| f64::from(i) * 0.0025).collect();
    let ramp = |d: f64| (d / 0.2).min(1.0).min((1.0 - d) / 0.2).max(0.0);
    let draft: Vec<f64> = x
        .iter()
        .map(|&d| 180.0 * ramp(d) + 12.0 * (d * 90.0).sin())
        .enumerate()
        .map(|(i, v)| if (150..155).contains(&i) { f64::NAN } else { v })
        .collect();
    let lateral: Vec<f64> = x.iter().map(|&d| 8.0 * (d * 37.0).sin() * ramp(d)).collect();
    let vertical: Vec<f64> = x.iter().map(|&d| -60.0 * ramp(d) + 5.0 * (d * 70.0).cos()).collect();
    vec![
        Series::new("draft Fx", x.clone(), draft),
        Series::new("lateral Fy", x.clone(), lateral),
        Series::new("vertical Fz", x, vertical),
    ]
}

#[test]
fn force_history_png_has_default_size() {
    let dir = scratch("plot");
    let path = dir.join("tool_forces.png");
    line_plot(&path, "Tool forces", "travel distance (m)", "force (N)", &forces()).unwrap();
    let (w, h) = png_size(&path);
    assert_eq!((w, h), (1200, 700));
    assert!(w >= 1000 && h >= 600);
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["tool_forces.png"], "no temporary left behind");
    // A drawn plot, not a blank page: a few kB of compressed image at least.
    assert!(std::fs::metadata(&path).unwrap().len() > 10_000);
}

#[test]
fn requested_size_and_fixed_ranges() {
    let dir = scratch("plot-size");
    let path = dir.join("ke.png");
    let t: Vec<f64> = (0..1000).map(|i| f64::from(i) * 1e-5).collect();
    let ke: Vec<f64> = t.iter().map(|&t| 1e-3 * (-t / 2e-3).exp()).collect();
    let options = PlotOptions { width: 1000, height: 600, x_range: Some((0.0, 0.01)), y_range: None };
    line_plot_with(
        &path,
        "Kinetic energy",
        "time (s)",
        "kinetic energy (J)",
        &[Series::new("KE", t, ke)],
        &options,
    )
    .unwrap();
    assert_eq!(png_size(&path), (1000, 600));

    let big = dir.join("big.png");
    let options = PlotOptions { width: 1600, height: 900, ..PlotOptions::default() };
    line_plot_with(
        &big,
        "t",
        "x (m)",
        "y (N)",
        &[Series::new("a", vec![0.0, 1.0], vec![5.0, 5.0])],
        &options,
    )
    .unwrap();
    assert_eq!(png_size(&big), (1600, 900));
}

#[test]
fn degenerate_data_still_plots() {
    let dir = scratch("plot-degenerate");
    // No finite point at all, one series empty, no series: axes and legend only.
    let path = dir.join("nan.png");
    let s = [
        Series::new("nothing", vec![f64::NAN, 1.0], vec![1.0, f64::NAN]),
        Series::new("empty", vec![], vec![]),
    ];
    line_plot(&path, "no data", "x (m)", "y (N)", &s).unwrap();
    assert_eq!(png_size(&path), (1200, 700));
    line_plot(dir.join("none.png"), "none", "x (m)", "y (N)", &[]).unwrap();
    assert_eq!(png_size(&dir.join("none.png")), (1200, 700));
}

#[test]
fn bad_input_is_an_error() {
    let dir = scratch("plot-bad");
    let path = dir.join("bad.png");
    let err = line_plot(&path, "t", "x", "y", &[Series::new("draft", vec![0.0, 1.0, 2.0], vec![1.0, 2.0])])
        .unwrap_err();
    assert!(matches!(err, MeasureError::SeriesLength { x: 3, y: 2, .. }), "{err:?}");
    assert_eq!(err.to_string(), "series `draft` has 3 x values but 2 y values");
    let options = PlotOptions { y_range: Some((1.0, 1.0)), ..PlotOptions::default() };
    let err = line_plot_with(&path, "t", "x", "y", &[], &options).unwrap_err();
    assert!(err.to_string().contains("y range"), "{err}");
    assert!(!path.exists());
}
