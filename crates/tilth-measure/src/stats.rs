//! Steady-state statistics of a sampled signal (a tool force while the tool is in steady
//! travel, a settled stress, …).

/// The share of a run that [`middle_window`] keeps by default: the middle half.
pub const DEFAULT_MIDDLE_FRACTION: f64 = 0.5;

/// Mean, sample standard deviation and count of the samples `y[i]` whose time `t[i]` lies in
/// `from ..= to`; samples whose `t` or `y` is not finite are skipped.
///
/// Every sample weighs the same, so the mean is a time average only for uniform sampling.
/// The standard deviation uses `n − 1` (the sample standard deviation). Returns `None` when
/// fewer than two samples fall in the window, or when `t` and `y` differ in length.
pub fn window_mean_std(t: &[f64], y: &[f64], from: f64, to: f64) -> Option<(f64, f64, usize)> {
    if t.len() != y.len() {
        return None;
    }
    let inside = || {
        t.iter()
            .zip(y)
            .filter(move |(&ti, &yi)| ti.is_finite() && yi.is_finite() && ti >= from && ti <= to)
            .map(|(_, &yi)| yi)
    };
    // Two passes: the mean, then squared deviations from it (no cancellation when the mean
    // is large against the fluctuation, as with a draft force).
    let (n, sum) = inside().fold((0usize, 0.0f64), |(n, s), yi| (n + 1, s + yi));
    if n < 2 {
        return None;
    }
    let mean = sum / n as f64;
    // Correct the mean by the average residual (removes the rounding of the first pass).
    let resid: f64 = inside().map(|yi| yi - mean).sum();
    let mean = mean + resid / n as f64;
    let ss: f64 = inside().map(|yi| (yi - mean) * (yi - mean)).sum();
    Some((mean, (ss / (n - 1) as f64).sqrt(), n))
}

/// The window of length `fraction × (t_end − t_start)` centred in `t_start ..= t_end`,
/// as `(from, to)`. `fraction` is clamped to `0 ..= 1`; with
/// [`DEFAULT_MIDDLE_FRACTION`] it is the middle half, leaving out the first and last quarter
/// (tool entry and exit).
pub fn middle_window(t_start: f64, t_end: f64, fraction: f64) -> (f64, f64) {
    let f = if fraction.is_nan() { DEFAULT_MIDDLE_FRACTION } else { fraction.clamp(0.0, 1.0) };
    let mid = 0.5 * (t_start + t_end);
    let half = 0.5 * f * (t_end - t_start);
    (mid - half, mid + half)
}

/// [`window_mean_std`] over the middle `fraction` of the span of `t` (its first to last
/// finite value).
pub fn middle_mean_std(t: &[f64], y: &[f64], fraction: f64) -> Option<(f64, f64, usize)> {
    let first = t.iter().copied().find(|v| v.is_finite())?;
    let last = t.iter().rev().copied().find(|v| v.is_finite())?;
    let (from, to) = middle_window(first, last, fraction);
    window_mean_std(t, y, from, to)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn middle_window_default_is_middle_half() {
        assert_eq!(middle_window(0.0, 4.0, DEFAULT_MIDDLE_FRACTION), (1.0, 3.0));
        assert_eq!(middle_window(2.0, 4.0, 1.0), (2.0, 4.0));
        assert_eq!(middle_window(2.0, 4.0, 7.0), (2.0, 4.0));
        assert_eq!(middle_window(2.0, 4.0, 0.0), (3.0, 3.0));
    }

    #[test]
    fn known_series() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squares 32, sample variance 32/7.
        let y = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        let t: Vec<f64> = (0..8).map(f64::from).collect();
        let (m, s, n) = window_mean_std(&t, &y, 0.0, 7.0).unwrap();
        assert_eq!(n, 8);
        assert!((m - 5.0).abs() < 1e-15);
        assert!((s - (32.0f64 / 7.0).sqrt()).abs() < 1e-14);
    }
}
