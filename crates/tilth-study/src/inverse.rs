//! Inverse solution: the points where n fitted surfaces equal n measured targets at once
//! (Eqs. 3.2 = F_D and 3.3 = R_I in §2.10). Polynomial systems have several roots, and the
//! thesis warns against limiting the search to the sampled box: damped Newton runs from a
//! grid of starts over a search box (by default wider than the sampled one), and the
//! converged points are deduplicated.

use crate::linalg;
use serde::Serialize;

/// One root of the system.
#[derive(Clone, Debug, Serialize)]
pub struct Root {
    /// Variables in analysis units (transformed).
    pub x: Vec<f64>,
    /// Surface value − target at the root.
    pub residual: Vec<f64>,
    /// Inside the sampled box.
    pub inside: bool,
    /// How many starts converged to it (a rough sign of its basin).
    pub starts: usize,
}

/// `f(x) − target` and its Jacobian for each equation.
pub trait System {
    fn dim(&self) -> usize;
    fn values(&self, x: &[f64]) -> Vec<f64>;
    fn jacobian(&self, x: &[f64]) -> Vec<f64>;
}

/// Fitted surfaces set equal to targets.
pub struct Surfaces<'a> {
    pub surfaces: Vec<&'a crate::fit::SurfaceFit>,
    pub targets: Vec<f64>,
}

impl System for Surfaces<'_> {
    fn dim(&self) -> usize {
        self.surfaces.len()
    }
    fn values(&self, x: &[f64]) -> Vec<f64> {
        self.surfaces.iter().zip(&self.targets).map(|(s, t)| s.eval(x) - t).collect()
    }
    fn jacobian(&self, x: &[f64]) -> Vec<f64> {
        self.surfaces.iter().flat_map(|s| s.grad(x)).collect()
    }
}

/// Newton with backtracking on ‖F/scale‖² from one start; `None` if it does not converge.
fn newton(sys: &dyn System, start: &[f64], scale: &[f64], span: &[f64]) -> Option<Vec<f64>> {
    let n = sys.dim();
    let norm = |f: &[f64]| f.iter().zip(scale).map(|(v, s)| (v / s).powi(2)).sum::<f64>();
    let mut x = start.to_vec();
    let mut f = sys.values(&x);
    let mut phi = norm(&f);
    for _ in 0..200 {
        if phi.sqrt() < 1e-11 {
            return Some(x);
        }
        let j = sys.jacobian(&x);
        let neg: Vec<f64> = f.iter().map(|v| -v).collect();
        let dx = linalg::solve(&j, &neg)?;
        // limit a step to the search span so a near-singular Jacobian cannot fling x away
        let big = dx.iter().zip(span).map(|(d, s)| d.abs() / s).fold(0.0, f64::max);
        let cap = if big > 1.0 { 1.0 / big } else { 1.0 };
        let mut t = cap;
        let mut moved = false;
        for _ in 0..40 {
            let xn: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a + t * d).collect();
            let fnew = sys.values(&xn);
            let pn = norm(&fnew);
            if pn.is_finite() && pn < phi * (1.0 - 1e-4 * t) {
                x = xn;
                f = fnew;
                phi = pn;
                moved = true;
                break;
            }
            t *= 0.5;
        }
        if !moved {
            return (phi.sqrt() < 1e-8).then_some(x);
        }
        if dx.iter().zip(span).all(|(d, s)| (t * d).abs() < 1e-15 * s) {
            return (phi.sqrt() < 1e-8).then_some(x);
        }
    }
    let _ = n;
    (phi.sqrt() < 1e-8).then_some(x)
}

/// All roots found from `starts`ⁿ starting points over `search` (per variable (lo, hi)),
/// each flagged inside/outside `sampled`. `scale` sets what "zero" means per equation
/// (e.g. the spread of the fitted response). Roots outside `search` are dropped.
pub fn solve_all(
    sys: &dyn System,
    search: &[(f64, f64)],
    sampled: &[(f64, f64)],
    starts: usize,
    scale: &[f64],
) -> Vec<Root> {
    let n = sys.dim();
    let span: Vec<f64> = search.iter().map(|(a, b)| (b - a).abs().max(1e-300)).collect();
    let starts = starts.max(2);
    let total = starts.pow(n as u32);
    let mut roots: Vec<Root> = Vec::new();
    for k in 0..total {
        let mut idx = k;
        let x0: Vec<f64> = (0..n)
            .map(|d| {
                let i = idx % starts;
                idx /= starts;
                search[d].0 + (search[d].1 - search[d].0) * i as f64 / (starts - 1) as f64
            })
            .collect();
        let Some(x) = newton(sys, &x0, scale, &span) else { continue };
        let within =
            x.iter().zip(search).zip(&span).all(|((v, (a, b)), s)| *v >= a - 1e-9 * s && *v <= b + 1e-9 * s);
        if !within {
            continue;
        }
        if let Some(r) = roots
            .iter_mut()
            .find(|r| r.x.iter().zip(&x).zip(&span).all(|((a, b), s)| (a - b).abs() < 1e-6 * s))
        {
            r.starts += 1;
            continue;
        }
        let inside =
            x.iter().zip(sampled).all(|(v, (a, b))| *v >= a.min(*b) - 1e-12 && *v <= a.max(*b) + 1e-12);
        roots.push(Root { residual: sys.values(&x), x, inside, starts: 1 });
    }
    roots.sort_by(|a, b| b.inside.cmp(&a.inside).then(a.x[0].total_cmp(&b.x[0])));
    roots
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x² + y² = 25 and x − y = 1: roots (4, 3) and (−3, −4).
    struct Circle;
    impl System for Circle {
        fn dim(&self) -> usize {
            2
        }
        fn values(&self, x: &[f64]) -> Vec<f64> {
            vec![x[0] * x[0] + x[1] * x[1] - 25.0, x[0] - x[1] - 1.0]
        }
        fn jacobian(&self, x: &[f64]) -> Vec<f64> {
            vec![2.0 * x[0], 2.0 * x[1], 1.0, -1.0]
        }
    }

    #[test]
    fn finds_both_roots_of_circle_and_line_inside_and_outside() {
        let r = solve_all(&Circle, &[(-6.0, 6.0), (-6.0, 6.0)], &[(0.0, 5.0), (0.0, 5.0)], 9, &[1.0, 1.0]);
        assert_eq!(r.len(), 2, "{r:?}");
        assert!(r[0].inside && (r[0].x[0] - 4.0).abs() < 1e-10 && (r[0].x[1] - 3.0).abs() < 1e-10, "{r:?}");
        assert!(!r[1].inside && (r[1].x[0] + 3.0).abs() < 1e-10 && (r[1].x[1] + 4.0).abs() < 1e-10, "{r:?}");
        // a search box that excludes (−3, −4) keeps only (4, 3)
        let r = solve_all(&Circle, &[(0.0, 6.0), (0.0, 6.0)], &[(0.0, 5.0), (0.0, 5.0)], 7, &[1.0, 1.0]);
        assert_eq!(r.len(), 1);
    }
}
