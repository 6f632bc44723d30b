//! Equilibrium ratios (PHYSICS.md §4.4), PFC's `ratio-average | ratio-maximum | ratio-local`.

/// The three ratios of unbalanced to applied force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ratios {
    pub average: f64,
    pub maximum: f64,
    pub local: f64,
}

/// Ratios from each free body's unbalanced force magnitude `F_u` and applied force
/// magnitude `A` (Σ|F_c| + |m g| + |F_applied|). Sums run in slot order (deterministic).
pub fn ratios(unbalanced: &[f64], applied: &[f64]) -> Ratios {
    let n = unbalanced.len();
    if n == 0 {
        return Ratios { average: 0.0, maximum: 0.0, local: 0.0 };
    }
    let mean_u = unbalanced.iter().sum::<f64>() / n as f64;
    let mean_a = applied.iter().sum::<f64>() / n as f64;
    let max_u = unbalanced.iter().cloned().fold(0.0, f64::max);
    let local =
        unbalanced.iter().zip(applied).map(|(u, a)| if *a > 0.0 { u / a } else { 0.0 }).fold(0.0, f64::max);
    let div = |x: f64| if mean_a > 0.0 { x / mean_a } else { 0.0 };
    Ratios { average: div(mean_u), maximum: div(max_u), local }
}

impl crate::world::World {
    /// Ratios of the last step (requires `track_equilibrium` during that step). Bodies with
    /// fixed translation are not free and do not count.
    pub fn equilibrium_ratios(&self) -> Ratios {
        let s = &self.spheres;
        let free: Vec<usize> = (0..s.len()).filter(|&k| s.fixity[k] & 1 == 0).collect();
        let u: Vec<f64> = free.iter().map(|&k| s.force[k].length()).collect();
        let a: Vec<f64> = free.iter().map(|&k| self.applied_sum.get(k).copied().unwrap_or(0.0)).collect();
        ratios(&u, &a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// PHYSICS.md §4.5 test 5.
    #[test]
    fn ratio_functions_on_the_two_body_case() {
        let r = ratios(&[1e-3, 0.0], &[1.0, 3.0]);
        assert!((r.average - 2.5e-4).abs() < 1e-18);
        assert!((r.maximum - 5e-4).abs() < 1e-18);
        assert!((r.local - 1e-3).abs() < 1e-18);
    }
}
