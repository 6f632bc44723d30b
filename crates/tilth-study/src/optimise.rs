//! Optimisation of fitted surfaces in a box (Eq. 3.6): a dense grid finds the basin (the
//! surfaces are low-order polynomials, but can have several local optima in the box), a
//! compass search clipped to the box polishes it. Two objectives: the Pareto front of the
//! grid (non-dominated filter), with a normalised weighted-sum choice and a desirability
//! choice (both reported; the study file says which is "chosen").

use serde::Serialize;

/// Grid points per dimension so that the grid has at most ~2 million points.
pub fn grid_size(dim: usize, wanted: usize) -> usize {
    let cap = (2.0e6f64.powf(1.0 / dim as f64)).floor() as usize;
    wanted.clamp(2, cap.max(2))
}

/// Every grid point of the box, `m` per dimension.
pub fn grid(bounds: &[(f64, f64)], m: usize) -> Vec<Vec<f64>> {
    let d = bounds.len();
    let total = m.pow(d as u32);
    (0..total)
        .map(|mut k| {
            (0..d)
                .map(|j| {
                    let i = k % m;
                    k /= m;
                    bounds[j].0 + (bounds[j].1 - bounds[j].0) * i as f64 / (m - 1) as f64
                })
                .collect()
        })
        .collect()
}

/// Compass search from `x` inside the box: tries ± steps along each axis, halves the step
/// when nothing improves; stops at 1e-10 of the box span.
fn polish(f: &dyn Fn(&[f64]) -> f64, mut x: Vec<f64>, bounds: &[(f64, f64)], step0: f64) -> (Vec<f64>, f64) {
    let mut fx = f(&x);
    let mut step = step0;
    while step > 1e-10 {
        let mut improved = false;
        for j in 0..x.len() {
            for s in [1.0, -1.0] {
                let mut y = x.clone();
                let (lo, hi) = bounds[j];
                y[j] = (y[j] + s * step * (hi - lo)).clamp(lo, hi);
                let fy = f(&y);
                if fy < fx {
                    x = y;
                    fx = fy;
                    improved = true;
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    (x, fx)
}

/// The minimum of `f` in the box: grid of `m` per dimension, then polished.
pub fn minimise(f: &dyn Fn(&[f64]) -> f64, bounds: &[(f64, f64)], m: usize) -> (Vec<f64>, f64) {
    let m = grid_size(bounds.len(), m);
    let pts = grid(bounds, m);
    let best = pts
        .into_iter()
        .map(|p| {
            let v = f(&p);
            (p, v)
        })
        .filter(|(_, v)| v.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match best {
        Some((p, _)) => polish(f, p, bounds, 1.0 / (m - 1) as f64),
        None => (bounds.iter().map(|(a, b)| 0.5 * (a + b)).collect(), f64::NAN),
    }
}

/// A point of the Pareto front: variables and both objective values (as goals say: the
/// values themselves, not negated).
#[derive(Clone, Debug, Serialize)]
pub struct ParetoPoint {
    pub x: Vec<f64>,
    pub f: [f64; 2],
}

/// The non-dominated points of `pts` for minimising both `g` values (`g` = objective
/// values already turned into "smaller is better").
pub fn pareto_filter(pts: &[(Vec<f64>, [f64; 2])]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..pts.len()).filter(|&i| pts[i].1.iter().all(|v| v.is_finite())).collect();
    order.sort_by(|&a, &b| pts[a].1[0].total_cmp(&pts[b].1[0]).then(pts[a].1[1].total_cmp(&pts[b].1[1])));
    let mut front = Vec::new();
    let mut best2 = f64::INFINITY;
    for i in order {
        if pts[i].1[1] < best2 {
            best2 = pts[i].1[1];
            front.push(i);
        }
    }
    front
}

/// The result of a two-objective optimisation.
#[derive(Clone, Debug, Serialize)]
pub struct TwoObjective {
    pub front: Vec<ParetoPoint>,
    /// Minimum of w₁u₁ + w₂u₂ with uᵢ the objective rescaled to [0, 1] over the front
    /// (0 = its best value on the front).
    pub weighted_sum: ParetoPoint,
    pub weights: [f64; 2],
    /// Maximum of √(d₁d₂), dᵢ = 1 at the best value of objective i in the box and 0 at
    /// its worst (Derringer–Suich, linear).
    pub desirability: ParetoPoint,
    pub desirability_value: f64,
}

/// `objs[i](x)` with `minimise[i]` (false: maximise) over the box on an m-per-axis grid.
pub fn two_objective(
    objs: [&dyn Fn(&[f64]) -> f64; 2],
    minimise: [bool; 2],
    bounds: &[(f64, f64)],
    m: usize,
    weights: [f64; 2],
) -> Option<TwoObjective> {
    let m = grid_size(bounds.len(), m);
    let pts: Vec<(Vec<f64>, [f64; 2])> = grid(bounds, m)
        .into_iter()
        .map(|x| {
            let v = [objs[0](&x), objs[1](&x)];
            let g = [if minimise[0] { v[0] } else { -v[0] }, if minimise[1] { v[1] } else { -v[1] }];
            (x, g)
        })
        .collect();
    let idx = pareto_filter(&pts);
    if idx.is_empty() {
        return None;
    }
    let real = |g: [f64; 2]| [if minimise[0] { g[0] } else { -g[0] }, if minimise[1] { g[1] } else { -g[1] }];
    let front: Vec<ParetoPoint> =
        idx.iter().map(|&i| ParetoPoint { x: pts[i].0.clone(), f: real(pts[i].1) }).collect();
    // weighted sum on front-normalised objectives
    let lo = |k: usize| idx.iter().map(|&i| pts[i].1[k]).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| idx.iter().map(|&i| pts[i].1[k]).fold(f64::NEG_INFINITY, f64::max);
    let (l0, h0, l1, h1) = (lo(0), hi(0), lo(1), hi(1));
    let u = |v: f64, l: f64, h: f64| if h > l { (v - l) / (h - l) } else { 0.0 };
    let ws = idx
        .iter()
        .min_by(|&&a, &&b| {
            let sa = weights[0] * u(pts[a].1[0], l0, h0) + weights[1] * u(pts[a].1[1], l1, h1);
            let sb = weights[0] * u(pts[b].1[0], l0, h0) + weights[1] * u(pts[b].1[1], l1, h1);
            sa.total_cmp(&sb)
        })
        .copied()?;
    // desirability over the whole box's range of each objective
    let all_lo =
        |k: usize| pts.iter().map(|p| p.1[k]).filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min);
    let all_hi =
        |k: usize| pts.iter().map(|p| p.1[k]).filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    let (a0, b0, a1, b1) = (all_lo(0), all_hi(0), all_lo(1), all_hi(1));
    let d = |i: usize| (1.0 - u(pts[i].1[0], a0, b0)).max(0.0) * (1.0 - u(pts[i].1[1], a1, b1)).max(0.0);
    let de = idx.iter().max_by(|&&a, &&b| d(a).total_cmp(&d(b))).copied()?;
    Some(TwoObjective {
        front,
        weighted_sum: ParetoPoint { x: pts[ws].0.clone(), f: real(pts[ws].1) },
        weights,
        desirability: ParetoPoint { x: pts[de].0.clone(), f: real(pts[de].1) },
        desirability_value: d(de).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_of_a_shifted_bowl_and_a_boundary_minimum() {
        let f = |x: &[f64]| (x[0] - 0.3).powi(2) + 2.0 * (x[1] + 0.7).powi(2);
        let (x, v) = minimise(&f, &[(-1.0, 1.0), (-1.0, 1.0)], 51);
        assert!((x[0] - 0.3).abs() < 1e-8 && (x[1] + 0.7).abs() < 1e-8 && v < 1e-15, "{x:?}");
        // the same bowl in a box that excludes its centre: the minimum sits on x₁ = 0
        let (x, _) = minimise(&f, &[(-1.0, 1.0), (0.0, 1.0)], 51);
        assert!((x[0] - 0.3).abs() < 1e-8 && x[1] == 0.0, "{x:?}");
    }

    #[test]
    fn pareto_front_of_two_distances_is_the_segment_between_the_centres() {
        // f1 = |x − a|², f2 = |x − b|²: the Pareto set is the segment a–b
        let a = [0.2, 0.2];
        let b = [0.8, 0.6];
        let f1 = move |x: &[f64]| (x[0] - a[0]).powi(2) + (x[1] - a[1]).powi(2);
        let f2 = move |x: &[f64]| (x[0] - b[0]).powi(2) + (x[1] - b[1]).powi(2);
        let r = two_objective([&f1, &f2], [true, true], &[(0.0, 1.0), (0.0, 1.0)], 101, [0.5, 0.5]).unwrap();
        assert!(r.front.len() > 10);
        for p in &r.front {
            // distance from the segment a–b: grid points next to it, within two cells (0.02)
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t = ((p.x[0] - a[0]) * dx + (p.x[1] - a[1]) * dy) / (dx * dx + dy * dy);
            let t = t.clamp(0.0, 1.0);
            let dist = ((p.x[0] - a[0] - t * dx).powi(2) + (p.x[1] - a[1] - t * dy).powi(2)).sqrt();
            assert!(dist < 0.02, "{p:?} is {dist} off the segment");
        }
        // no front point dominates another
        for p in &r.front {
            for q in &r.front {
                assert!(!(q.f[0] < p.f[0] && q.f[1] < p.f[1]));
            }
        }
        // equal weights on a symmetric problem: the chosen point is near the middle
        let m = r.weighted_sum.x.clone();
        assert!((m[0] - 0.5).abs() < 0.03 && (m[1] - 0.4).abs() < 0.03, "{m:?}");
        // a maximised objective: max −f2 is min f2; same front
        let g2 = move |x: &[f64]| -f2(x);
        let r2 =
            two_objective([&f1, &g2], [true, false], &[(0.0, 1.0), (0.0, 1.0)], 101, [0.5, 0.5]).unwrap();
        assert_eq!(r2.front.len(), r.front.len());
    }
}
