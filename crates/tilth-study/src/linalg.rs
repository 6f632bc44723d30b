//! Small dense linear algebra on `f64`: Householder QR least squares (the sequential sums of
//! squares of a type-I ANOVA fall out of `Qᵀy`) and Gaussian elimination for the Newton and
//! Levenberg–Marquardt steps. The problems are tiny (a few dozen runs, ≤ 10 terms), so
//! clarity beats blocking; QR rather than normal equations keeps cubic surfaces on log
//! stiffnesses (condition numbers of 1e6 and more) accurate.

/// The QR factorisation of a design matrix `X` (n × p, n ≥ p) applied to one response.
#[derive(Clone, Debug)]
pub struct QrLs {
    pub n: usize,
    pub p: usize,
    /// Upper triangle R (p × p, row-major).
    pub r: Vec<f64>,
    /// `Qᵀy` (length n): the first p are the effects of the columns in order, the rest
    /// the residual components.
    pub qty: Vec<f64>,
}

/// Why a least-squares problem has no unique solution.
#[derive(Clone, Debug, PartialEq)]
pub enum LsError {
    /// Fewer rows than columns.
    TooFewRows { n: usize, p: usize },
    /// Column `col` is (numerically) a linear combination of the columns before it.
    Dependent { col: usize },
}

impl QrLs {
    /// Factorises `rows` (each of length p) and applies the reflections to `y`.
    pub fn new(rows: &[Vec<f64>], y: &[f64]) -> Result<Self, LsError> {
        let n = rows.len();
        let p = rows.first().map_or(0, |r| r.len());
        if n < p {
            return Err(LsError::TooFewRows { n, p });
        }
        // column-major working copy
        let mut a = vec![0.0; n * p];
        for (i, row) in rows.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                a[j * n + i] = v;
            }
        }
        let col_norm: Vec<f64> =
            (0..p).map(|j| a[j * n..(j + 1) * n].iter().map(|v| v * v).sum::<f64>().sqrt()).collect();
        let mut b = y.to_vec();
        let mut r = vec![0.0; p * p];
        for k in 0..p {
            let norm: f64 = a[k * n + k..(k + 1) * n].iter().map(|v| v * v).sum::<f64>().sqrt();
            // what is left of column k after removing the earlier columns, relative to its size
            if norm <= 1e-11 * col_norm[k].max(f64::MIN_POSITIVE) {
                return Err(LsError::Dependent { col: k });
            }
            let x0 = a[k * n + k];
            let alpha = if x0 >= 0.0 { -norm } else { norm };
            let mut v: Vec<f64> = a[k * n + k..(k + 1) * n].to_vec();
            v[0] -= alpha;
            let vv: f64 = v.iter().map(|t| t * t).sum();
            let reflect = |col: &mut [f64]| {
                let d: f64 = v.iter().zip(col.iter()).map(|(a, b)| a * b).sum();
                let s = 2.0 * d / vv;
                for (c, vi) in col.iter_mut().zip(&v) {
                    *c -= s * vi;
                }
            };
            for j in k..p {
                reflect(&mut a[j * n + k..(j + 1) * n]);
            }
            reflect(&mut b[k..]);
            for j in k..p {
                r[k * p + j] = a[j * n + k];
            }
        }
        Ok(QrLs { n, p, r, qty: b })
    }

    /// The least-squares coefficients: R β = (Qᵀy)[..p].
    pub fn coefficients(&self) -> Vec<f64> {
        let p = self.p;
        let mut beta = self.qty[..p].to_vec();
        for i in (0..p).rev() {
            let mut s = beta[i];
            for j in i + 1..p {
                s -= self.r[i * p + j] * beta[j];
            }
            beta[i] = s / self.r[i * p + i];
        }
        beta
    }

    /// The residual sum of squares ‖y − Xβ‖².
    pub fn sse(&self) -> f64 {
        self.qty[self.p..].iter().map(|v| v * v).sum()
    }

    /// diag((XᵀX)⁻¹) = squared row norms of R⁻¹ (the variance factors of the coefficients).
    pub fn inverse_diag(&self) -> Vec<f64> {
        let p = self.p;
        // R⁻¹ column by column (upper triangular)
        let mut inv = vec![0.0; p * p];
        for c in 0..p {
            for i in (0..=c).rev() {
                let mut s = if i == c { 1.0 } else { 0.0 };
                for j in i + 1..=c {
                    s -= self.r[i * p + j] * inv[j * p + c];
                }
                inv[i * p + c] = s / self.r[i * p + i];
            }
        }
        (0..p).map(|i| (0..p).map(|c| inv[i * p + c] * inv[i * p + c]).sum()).collect()
    }
}

/// Solves the square system `a x = b` (row-major, n × n) by Gaussian elimination with
/// partial pivoting; `None` when the matrix is singular to working precision.
pub fn solve(a: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let mut m = a.to_vec();
    let mut x = b.to_vec();
    let scale = m.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    for k in 0..n {
        let piv = (k..n).max_by(|&i, &j| m[i * n + k].abs().total_cmp(&m[j * n + k].abs()))?;
        if m[piv * n + k].abs() <= 1e-14 * scale {
            return None;
        }
        if piv != k {
            for j in 0..n {
                m.swap(k * n + j, piv * n + j);
            }
            x.swap(k, piv);
        }
        for i in k + 1..n {
            let f = m[i * n + k] / m[k * n + k];
            if f != 0.0 {
                for j in k..n {
                    m[i * n + j] -= f * m[k * n + j];
                }
                x[i] -= f * x[k];
            }
        }
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for j in i + 1..n {
            s -= m[i * n + j] * x[j];
        }
        x[i] = s / m[i * n + i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qr_solves_an_exact_system_and_reports_dependence() {
        // y = 1 + 2 t exactly
        let rows: Vec<Vec<f64>> = (0..4).map(|i| vec![1.0, i as f64]).collect();
        let y: Vec<f64> = (0..4).map(|i| 1.0 + 2.0 * i as f64).collect();
        let q = QrLs::new(&rows, &y).unwrap();
        let b = q.coefficients();
        assert!((b[0] - 1.0).abs() < 1e-14 && (b[1] - 2.0).abs() < 1e-14, "{b:?}");
        assert!(q.sse() < 1e-26);
        // (XᵀX)⁻¹ for t = 0..3: XᵀX = [[4, 6], [6, 14]], det 20 → diag 14/20, 4/20
        let d = q.inverse_diag();
        assert!((d[0] - 0.7).abs() < 1e-14 && (d[1] - 0.2).abs() < 1e-14, "{d:?}");
        let dep: Vec<Vec<f64>> = (0..4).map(|i| vec![1.0, i as f64, 2.0 * i as f64 - 3.0]).collect();
        assert_eq!(QrLs::new(&dep, &y).unwrap_err(), LsError::Dependent { col: 2 });
        assert_eq!(QrLs::new(&rows[..1], &y[..1]).unwrap_err(), LsError::TooFewRows { n: 1, p: 2 });
    }

    #[test]
    fn gauss_solves_and_detects_singular() {
        let x = solve(&[0.0, 2.0, 1.0, 1.0], &[4.0, 3.0]).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 2.0).abs() < 1e-15);
        assert!(solve(&[1.0, 2.0, 2.0, 4.0], &[1.0, 1.0]).is_none());
    }
}
