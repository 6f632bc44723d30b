//! Small dense linear algebra on `f64`, through nalgebra: Householder QR least squares (the
//! sequential sums of squares of a type-I ANOVA fall out of `Qᵀy`) and LU with partial
//! pivoting for the Newton and Levenberg–Marquardt steps. QR rather than normal equations
//! keeps cubic surfaces on log stiffnesses (condition numbers of 1e6 and more) accurate.
//! This module only adds what the analyses need on top: the dependence test on R's
//! diagonal and the singularity threshold of a step.

use nalgebra::{DMatrix, DVector};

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
        let x = DMatrix::from_fn(n, p, |i, j| rows[i][j]);
        let col_norm: Vec<f64> = x.column_iter().map(|c| c.norm()).collect();
        let qr = x.qr();
        let r = qr.r();
        // |R_kk| is what is left of column k after removing the earlier columns
        if let Some(col) = (0..p).find(|&k| r[(k, k)].abs() <= 1e-11 * col_norm[k].max(f64::MIN_POSITIVE)) {
            return Err(LsError::Dependent { col });
        }
        let mut qty = DVector::from_column_slice(y);
        qr.q_tr_mul(&mut qty);
        let r = (0..p * p).map(|k| r[(k / p, k % p)]).collect();
        Ok(QrLs { n, p, r, qty: qty.as_slice().to_vec() })
    }

    fn r_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.p, self.p, &self.r)
    }

    /// The least-squares coefficients: R β = (Qᵀy)[..p].
    pub fn coefficients(&self) -> Vec<f64> {
        let b = DVector::from_column_slice(&self.qty[..self.p]);
        let beta = self.r_matrix().solve_upper_triangular(&b).expect("R has a non-zero diagonal");
        beta.as_slice().to_vec()
    }

    /// The residual sum of squares ‖y − Xβ‖².
    pub fn sse(&self) -> f64 {
        self.qty[self.p..].iter().map(|v| v * v).sum()
    }

    /// diag((XᵀX)⁻¹) = squared row norms of R⁻¹ (the variance factors of the coefficients).
    pub fn inverse_diag(&self) -> Vec<f64> {
        let eye = DMatrix::identity(self.p, self.p);
        let inv = self.r_matrix().solve_upper_triangular(&eye).expect("R has a non-zero diagonal");
        inv.row_iter().map(|row| row.norm_squared()).collect()
    }
}

/// Solves the square system `a x = b` (row-major, n × n) by LU with partial pivoting;
/// `None` when the matrix is singular to working precision (a pivot below 1e-14 of the
/// largest entry), so a Newton or Levenberg–Marquardt step is refused rather than huge.
pub fn solve(a: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    let lu = DMatrix::from_row_slice(n, n, a).lu();
    if lu.u().diagonal().iter().any(|d| d.abs() <= 1e-14 * scale) {
        return None;
    }
    let x = lu.solve(&DVector::from_column_slice(b))?;
    x.iter().all(|v| v.is_finite()).then(|| x.as_slice().to_vec())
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
