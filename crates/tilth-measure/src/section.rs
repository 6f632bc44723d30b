//! Cross-section disturbance measures of Chapter 6 (studies.md §5.8) as pure functions of
//! the particles in a lateral slice: the elevated surface profile and its heights h at
//! stations d₀ apart, surface flatness F, disturbance width W, elevated area A (Eq. 6.1),
//! disturbed area below the original surface A_D (the 0.01 m/s rule), A_U, A_T = A + A_D,
//! bulkiness q, disturbance coefficient y and swelling ratio w (Eqs. 6.6–6.8).
//!
//! Lengths in m, areas in m². A slice particle is (lateral y, height z, radius r, speed).

/// One particle of a slice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceParticle {
    pub y: f64,
    pub z: f64,
    pub r: f64,
    pub speed: f64,
}

/// The top of the slice's particles at lateral position `y`: the highest point of any
/// particle outline (a circle of its radius) over `y`; −∞ where none is.
pub fn top_at(particles: &[SliceParticle], y: f64) -> f64 {
    particles
        .iter()
        .filter(|p| (p.y - y).abs() <= p.r)
        .map(|p| p.z + (p.r * p.r - (p.y - y).powi(2)).max(0.0).sqrt())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Eq. 6.1, the trapezium rule: A = d₀·[(h₀ + h_n)/2 + Σ₁ⁿ⁻¹ hᵢ].
pub fn elevated_area(h: &[f64], d0: f64) -> f64 {
    match h {
        [] | [_] => 0.0,
        [first, inner @ .., last] => d0 * (0.5 * (first + last) + inner.iter().sum::<f64>()),
    }
}

/// Surface flatness F: the standard deviation of the heights, (population, sample).
pub fn flatness(h: &[f64]) -> (f64, f64) {
    let n = h.len() as f64;
    if h.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = h.iter().sum::<f64>() / n;
    let ss: f64 = h.iter().map(|x| (x - mean).powi(2)).sum();
    ((ss / n).sqrt(), if h.len() > 1 { (ss / (n - 1.0)).sqrt() } else { f64::NAN })
}

/// The elevated profile: where the top stands more than `tol` above the original surface
/// `z_s`, sampled every `step` over [y_min, y_max]. Returns the mound's lateral extent
/// (left, right) — the outermost samples above z_s + tol — or `None` if there is no mound.
pub fn mound_extent(
    particles: &[SliceParticle],
    z_s: f64,
    tol: f64,
    (y_min, y_max): (f64, f64),
    step: f64,
) -> Option<(f64, f64)> {
    let n = ((y_max - y_min) / step).floor() as usize;
    let above: Vec<f64> =
        (0..=n).map(|k| y_min + k as f64 * step).filter(|&y| top_at(particles, y) > z_s + tol).collect();
    Some((*above.first()?, *above.last()?))
}

/// The heights h₀ … h_n of the profile above `z_s` at stations `d0` apart from the mound's
/// left edge `left` across to `right` (the last station at or beyond it); negative
/// heights (hollows) count as 0, a station over no particle as 0.
pub fn station_heights(
    particles: &[SliceParticle],
    z_s: f64,
    (left, right): (f64, f64),
    d0: f64,
) -> Vec<f64> {
    let n = ((right - left) / d0).ceil().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let t = top_at(particles, left + k as f64 * d0);
            if t.is_finite() {
                (t - z_s).max(0.0)
            } else {
                0.0
            }
        })
        .collect()
}

/// Below-surface areas by cells of side `cell` over the section's lateral range and depth
/// (from `floor` to `z_s`): a cell holding the centre of a particle faster than
/// `threshold` is disturbed. Returns (A_D, A_U) with A_U = section area − A_D
/// (studies.md §5.8 [A]).
pub fn disturbed_areas(
    particles: &[SliceParticle],
    z_s: f64,
    floor: f64,
    (y_min, y_max): (f64, f64),
    cell: f64,
    threshold: f64,
) -> (f64, f64) {
    let ny = ((y_max - y_min) / cell).ceil() as usize;
    let nz = ((z_s - floor) / cell).ceil() as usize;
    let mut hit = vec![false; ny * nz];
    for p in particles.iter().filter(|p| p.speed > threshold && p.z < z_s && p.z >= floor) {
        let iy = (((p.y - y_min) / cell).floor().max(0.0) as usize).min(ny.saturating_sub(1));
        let iz = (((z_s - p.z) / cell).floor().max(0.0) as usize).min(nz.saturating_sub(1));
        hit[iz * ny + iy] = true;
    }
    let a_d = hit.iter().filter(|&&h| h).count() as f64 * cell * cell;
    ((a_d).min((y_max - y_min) * (z_s - floor)), (y_max - y_min) * (z_s - floor) - a_d)
}

/// The ratios of Eqs. 6.6–6.8 [%]: (q, y, w) = (A, A_D, A)/(A_D + A_U, A_D + A_U, A_D).
pub fn ratios(a: f64, a_d: f64, a_u: f64) -> (f64, f64, f64) {
    let below = a_d + a_u;
    (100.0 * a / below, 100.0 * a_d / below, 100.0 * a / a_d)
}

/// Least-squares line y = a + b·x: (intercept a, slope b, R²).
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    let slope = sxy / sxx;
    (my - slope * mx, slope, if syy > 0.0 { sxy * sxy / (sxx * syy) } else { 1.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// h = 0, 10, 20, 10, 0 mm at d₀ = 50 mm: A = 50·(0 + 40) = 2000 mm²; mean 8 mm, the
    /// population SD √56 = 7.483 mm and the sample SD √70 = 8.367 mm.
    #[test]
    fn eq_6_1_and_flatness_on_a_constructed_profile() {
        let h = [0.0, 0.010, 0.020, 0.010, 0.0];
        assert!((elevated_area(&h, 0.05) - 2000e-6).abs() < 1e-15);
        // a flat-topped mound: (5 + 5)/2 + 3×5 = 20 → 50 × 20 mm = 1000 mm²
        assert!((elevated_area(&[0.005; 5], 0.05) - 1000e-6).abs() < 1e-15);
        let (pop, sample) = flatness(&h);
        assert!((pop - 56f64.sqrt() * 1e-3).abs() < 1e-15, "{pop}");
        assert!((sample - 70f64.sqrt() * 1e-3).abs() < 1e-15, "{sample}");
    }

    /// A triangular mound of 10 mm particles, one over each station y = 50·k mm (k = 0…8)
    /// with its top 10·min(k, 8 − k) mm above z_s = 0: the station heights are those tops,
    /// and the mound is wider than the outer stations with a top above the 1 mm tolerance.
    #[test]
    fn stations_width_and_area_from_particles() {
        let r = 0.005;
        let mut ps = Vec::new();
        for k in 0..=8 {
            let top = 0.010 * (if k <= 4 { k } else { 8 - k }) as f64;
            // a sphere whose top is exactly `top` above the surface, over y = 50k mm
            ps.push(SliceParticle { y: 0.05 * k as f64, z: top - r, r, speed: 0.0 });
        }
        assert!((top_at(&ps, 0.10) - 0.020).abs() < 1e-15);
        assert!((top_at(&ps, 0.10 + 0.003) - (0.015 + (r * r - 0.003f64.powi(2)).sqrt())).abs() < 1e-15);
        let ext = mound_extent(&ps, 0.0, 1e-3, (-0.05, 0.45), 0.001).unwrap();
        // the samples above 1 mm: from y = 50 mm − √(r² − (r − 1mm)²)… to its mirror
        let half = (r * r - (r - 0.009f64).powi(2)).sqrt();
        assert!(
            (ext.0 - (0.05 - half)).abs() < 1.001e-3 && (ext.1 - (0.35 + half)).abs() < 1.001e-3,
            "{ext:?}"
        );
        let h = station_heights(&ps, 0.0, (0.0, 0.40), 0.05);
        assert_eq!(h.len(), 9);
        for (k, hk) in h.iter().enumerate() {
            let want = 0.010 * (if k <= 4 { k } else { 8 - k }) as f64;
            assert!((hk - want).abs() < 1e-15, "h[{k}] = {hk}");
        }
        // A = 50 mm × (10+20+30+40+30+20+10) mm = 8000 mm²
        assert!((elevated_area(&h, 0.05) - 8000e-6).abs() < 1e-15);
    }

    /// A 600 × 450 mm section with 10 disturbed particles in 10 different 10 mm cells and
    /// 2 more in one of them, one fast particle above the surface and slow ones:
    /// A_D = 10 × 100 mm² = 1000 mm², A_U = 270000 − 1000 mm²; with A = 2000 mm²,
    /// q = 2000/270000 = 0.7407 %, y = 0.3704 %, w = 200 %.
    #[test]
    fn disturbed_areas_and_the_ratios() {
        let mut ps = Vec::new();
        for k in 0..10 {
            ps.push(SliceParticle { y: 0.255 + 0.01 * k as f64, z: 0.445, r: 0.005, speed: 0.02 });
        }
        ps.push(SliceParticle { y: 0.256, z: 0.446, r: 0.005, speed: 0.5 });
        ps.push(SliceParticle { y: 0.257, z: 0.442, r: 0.005, speed: 0.5 });
        ps.push(SliceParticle { y: 0.3, z: 0.455, r: 0.005, speed: 1.0 });
        ps.push(SliceParticle { y: 0.1, z: 0.2, r: 0.005, speed: 0.009 });
        let (a_d, a_u) = disturbed_areas(&ps, 0.45, 0.0, (0.0, 0.6), 0.01, 0.01);
        assert!((a_d - 1000e-6).abs() < 1e-12, "{a_d}");
        assert!((a_u - (0.27 - 1000e-6)).abs() < 1e-12, "{a_u}");
        let (q, y, w) = ratios(2000e-6, a_d, a_u);
        assert!((q - 100.0 * 2000.0 / 270000.0).abs() < 1e-9, "{q}");
        assert!((y - 100.0 * 1000.0 / 270000.0).abs() < 1e-9, "{y}");
        assert!((w - 200.0).abs() < 1e-9, "{w}");
        let (a, b, r2) = linear_fit(&[2.0, 3.0, 4.0, 5.0, 6.0], &[5.0, 7.0, 9.0, 11.0, 13.0]);
        assert!((a - 1.0).abs() < 1e-12 && (b - 2.0).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
    }
}
