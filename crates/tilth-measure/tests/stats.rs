//! Steady-state statistics on signals with known answers.

use std::f64::consts::PI;

use tilth_measure::stats::{middle_mean_std, middle_window, window_mean_std, DEFAULT_MIDDLE_FRACTION};

#[test]
fn two_plus_sine_over_whole_periods() {
    // y = 2 + sin(t), uniform samples over 3 whole periods, both ends included:
    // Σ sin = 0 and Σ sin² = N/2 over N = 3·400 steps, so mean 2 and sample std
    // √((N/2)/N) = 1/√2 exactly.
    let steps = 1200;
    let t: Vec<f64> = (0..=steps).map(|i| 6.0 * PI * i as f64 / steps as f64).collect();
    let y: Vec<f64> = t.iter().map(|&t| 2.0 + t.sin()).collect();
    let (mean, std, n) = window_mean_std(&t, &y, 0.0, 6.0 * PI).unwrap();
    assert_eq!(n, steps + 1);
    assert!((mean - 2.0).abs() < 1e-9, "mean {mean}");
    assert!((std - 0.5f64.sqrt()).abs() < 1e-9, "std {std}");
}

#[test]
fn known_series_and_window_edges() {
    // Samples outside the window, and NaN inside it, do not count.
    let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0];
    let y = [100.0, 2.0, 4.0, 4.0, f64::NAN, 4.0, 5.0, 5.0, 7.0, 9.0, -100.0];
    let (mean, std, n) = window_mean_std(&t, &y, 1.0, 9.0).unwrap();
    // 2 4 4 4 5 5 7 9: mean 5, Σ(y − 5)² = 32, sample std √(32/7).
    assert_eq!(n, 8);
    assert!((mean - 5.0).abs() < 1e-14);
    assert!((std - (32.0f64 / 7.0).sqrt()).abs() < 1e-14);
    // Too few samples, or mismatched slices: None.
    assert_eq!(window_mean_std(&t, &y, 0.5, 1.5), None);
    assert_eq!(window_mean_std(&t, &y, 20.0, 30.0), None);
    assert_eq!(window_mean_std(&t[..3], &y, 0.0, 10.0), None);
}

#[test]
fn large_mean_small_fluctuation_keeps_precision() {
    // A 1e9 offset with ±1 fluctuation: the naive Σy² − n·mean² formula loses it all.
    let t: Vec<f64> = (0..1000).map(f64::from).collect();
    let y: Vec<f64> = (0..1000).map(|i| 1e9 + if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
    let (mean, std, n) = window_mean_std(&t, &y, 0.0, 999.0).unwrap();
    assert_eq!(n, 1000);
    assert!((mean - 1e9).abs() < 1e-6, "{mean}");
    let exact = (1000.0f64 / 999.0).sqrt();
    assert!((std - exact).abs() < 1e-9, "{std} vs {exact}");
}

#[test]
fn middle_half_of_a_tool_pass() {
    // Entry ramp over the first quarter, steady 150 N ± 10 N (whole periods), exit ramp.
    let (from, to) = middle_window(0.0, 2.0, DEFAULT_MIDDLE_FRACTION);
    assert_eq!((from, to), (0.5, 1.5));
    let steps = 2000;
    let t: Vec<f64> = (0..=steps).map(|i| 2.0 * i as f64 / steps as f64).collect();
    let y: Vec<f64> = t
        .iter()
        .map(|&t| {
            if t < 0.5 {
                300.0 * t
            } else if t > 1.5 {
                300.0 * (2.0 - t)
            } else {
                150.0 + 10.0 * (2.0 * PI * 10.0 * t).sin()
            }
        })
        .collect();
    let (mean, std, n) = middle_mean_std(&t, &y, DEFAULT_MIDDLE_FRACTION).unwrap();
    assert_eq!(n, 1001);
    assert!((mean - 150.0).abs() < 1e-9, "{mean}");
    // 10 whole periods in 1000 steps, both ends in: Σ sin² = 500, std = 10·√(500/1000).
    assert!((std - 10.0 * 0.5f64.sqrt()).abs() < 1e-9, "{std}");
}
