//! Trend lines y(x) for one-factor sweeps (§2.10 item 5): linear y = a + bx, exponential
//! y = a·e^{bx}, logarithmic y = a + b·ln x, exponential plateau y = a − (a − b)·e^{−cx}.
//! All are least squares in y itself (the exponential and plateau by Levenberg–Marquardt,
//! the exponential started from the log-linear fit), and R² = 1 − SSE/SST in y, so the R²
//! of different models compare. (Spreadsheet exponential trend lines fit ln y instead and
//! report R² of ln y; that is a different number.)

use crate::linalg;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    Linear,
    Exponential,
    Logarithmic,
    Plateau,
}

impl Model {
    pub fn parse(s: &str) -> Option<Model> {
        Some(match s {
            "linear" => Model::Linear,
            "exponential" => Model::Exponential,
            "logarithmic" => Model::Logarithmic,
            "plateau" => Model::Plateau,
            _ => return None,
        })
    }
    /// The name a study file gives it.
    pub fn name(self) -> &'static str {
        match self {
            Model::Linear => "linear",
            Model::Exponential => "exponential",
            Model::Logarithmic => "logarithmic",
            Model::Plateau => "plateau",
        }
    }
    pub const ALL: [Model; 4] = [Model::Linear, Model::Exponential, Model::Logarithmic, Model::Plateau];

    pub fn eval(self, p: &[f64], x: f64) -> f64 {
        match self {
            Model::Linear => p[0] + p[1] * x,
            Model::Exponential => p[0] * (p[1] * x).exp(),
            Model::Logarithmic => p[0] + p[1] * x.ln(),
            Model::Plateau => p[0] - (p[0] - p[1]) * (-p[2] * x).exp(),
        }
    }

    /// ∂y/∂p.
    fn grad(self, p: &[f64], x: f64) -> Vec<f64> {
        match self {
            Model::Linear => vec![1.0, x],
            Model::Exponential => {
                let e = (p[1] * x).exp();
                vec![e, p[0] * x * e]
            }
            Model::Logarithmic => vec![1.0, x.ln()],
            Model::Plateau => {
                let e = (-p[2] * x).exp();
                vec![1.0 - e, e, (p[0] - p[1]) * x * e]
            }
        }
    }

    pub fn formula(self, p: &[f64]) -> String {
        let f = crate::fit::fmt_sig;
        match self {
            Model::Linear => format!("y = {} + {}·x", f(p[0]), f(p[1])),
            Model::Exponential => format!("y = {}·exp({}·x)", f(p[0]), f(p[1])),
            Model::Logarithmic => format!("y = {} + {}·ln(x)", f(p[0]), f(p[1])),
            Model::Plateau => format!("y = {} − ({} − {})·exp(−{}·x)", f(p[0]), f(p[0]), f(p[1]), f(p[2])),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct TrendFit {
    pub model: Model,
    pub params: Vec<f64>,
    pub r2: f64,
    pub sse: f64,
    pub formula: String,
}

fn sse(model: Model, p: &[f64], x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(&xi, &yi)| (yi - model.eval(p, xi)).powi(2)).sum()
}

/// Levenberg–Marquardt from `p0`; returns the parameters with the lowest SSE found.
fn levenberg_marquardt(model: Model, p0: Vec<f64>, x: &[f64], y: &[f64]) -> Vec<f64> {
    let np = p0.len();
    let mut p = p0;
    let mut s = sse(model, &p, x, y);
    if !s.is_finite() {
        return p;
    }
    let mut lambda = 1e-3;
    for _ in 0..500 {
        let mut jtj = vec![0.0; np * np];
        let mut jtr = vec![0.0; np];
        for (&xi, &yi) in x.iter().zip(y) {
            let g = model.grad(&p, xi);
            let r = yi - model.eval(&p, xi);
            for a in 0..np {
                jtr[a] += g[a] * r;
                for b in 0..np {
                    jtj[a * np + b] += g[a] * g[b];
                }
            }
        }
        let mut improved = false;
        for _ in 0..30 {
            let mut m = jtj.clone();
            for a in 0..np {
                m[a * np + a] += lambda * jtj[a * np + a].max(1e-300);
            }
            if let Some(dp) = linalg::solve(&m, &jtr) {
                let pn: Vec<f64> = p.iter().zip(&dp).map(|(a, d)| a + d).collect();
                let sn = sse(model, &pn, x, y);
                if sn.is_finite() && sn < s {
                    let small = dp.iter().zip(&p).all(|(d, v)| d.abs() <= 1e-13 * (v.abs() + 1e-13));
                    let rel = (s - sn) / s.max(1e-300);
                    p = pn;
                    s = sn;
                    lambda = (lambda * 0.3).max(1e-12);
                    improved = true;
                    if small || rel < 1e-15 {
                        return p;
                    }
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved || s == 0.0 {
            break;
        }
    }
    p
}

fn linear_ls(u: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let rows: Vec<Vec<f64>> = u.iter().map(|&v| vec![1.0, v]).collect();
    let q = linalg::QrLs::new(&rows, y).ok()?;
    let c = q.coefficients();
    Some((c[0], c[1]))
}

/// Fits `model` to (x, y). Errors say why the model does not apply (ln of x ≤ 0, too few
/// points, no convergence).
pub fn fit(model: Model, x: &[f64], y: &[f64]) -> Result<TrendFit, String> {
    let n = x.len();
    // one point more than parameters: as many points as parameters fit exactly, and an
    // R² of 1 that says nothing would be reported as a perfect fit
    let need = if model == Model::Plateau { 4 } else { 3 };
    if n < need {
        return Err(format!(
            "the {} model needs at least {need} points (one more than its parameters); {}",
            model.name(),
            if n == 1 { "there is 1".to_string() } else { format!("there are {n}") }
        ));
    }
    let params = match model {
        Model::Linear => {
            let (a, b) = linear_ls(x, y).ok_or("the x values are all equal")?;
            vec![a, b]
        }
        Model::Logarithmic => {
            if let Some(v) = x.iter().find(|v| **v <= 0.0) {
                return Err(format!("logarithmic needs x > 0; x = {v}"));
            }
            let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
            let (a, b) = linear_ls(&lx, y).ok_or("the x values are all equal")?;
            vec![a, b]
        }
        Model::Exponential => {
            // start from ln|y| = ln|a| + bx where y keeps one sign
            let sign = if y.iter().all(|v| *v > 0.0) {
                1.0
            } else if y.iter().all(|v| *v < 0.0) {
                -1.0
            } else {
                0.0
            };
            let start = if sign != 0.0 {
                let ly: Vec<f64> = y.iter().map(|v| (v * sign).ln()).collect();
                let (la, b) = linear_ls(x, &ly).ok_or("the x values are all equal")?;
                vec![sign * la.exp(), b]
            } else {
                vec![y.iter().sum::<f64>() / n as f64, 0.0]
            };
            levenberg_marquardt(model, start, x, y)
        }
        Model::Plateau => {
            let (xmin, xmax) =
                x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            let span = (xmax - xmin).max(1e-300);
            let at = |t: f64| {
                x.iter()
                    .zip(y)
                    .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
                    .map(|p| *p.1)
                    .unwrap_or(0.0)
            };
            let (y_lo, y_hi) = (at(xmin), at(xmax));
            let mut best: Option<(Vec<f64>, f64)> = None;
            for c in [0.3, 1.0, 3.0, 10.0] {
                let c = c / span;
                // a from the far end assuming the curve has nearly levelled off; b from y(x_min)
                let e = (-c * xmin).exp();
                let a = y_hi + (y_hi - y_lo) * 0.2;
                let b = if e > 0.0 { a - (a - y_lo) / e.max(1e-300) } else { y_lo };
                let p = levenberg_marquardt(model, vec![a, b, c], x, y);
                let s = sse(model, &p, x, y);
                if s.is_finite() && best.as_ref().is_none_or(|(_, bs)| s < *bs) {
                    best = Some((p, s));
                }
            }
            best.ok_or("did not converge")?.0
        }
    };
    let s = sse(model, &params, x, y);
    if !s.is_finite() || params.iter().any(|v| !v.is_finite()) {
        return Err(format!("the {} model did not converge", model.name()));
    }
    let mean = y.iter().sum::<f64>() / n as f64;
    let sst: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let r2 = if sst > 0.0 { 1.0 - s / sst } else { 1.0 };
    Ok(TrendFit { model, formula: model.formula(&params), params, r2, sse: s })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_name_the_model_as_a_study_file_does() {
        let e = fit(Model::Plateau, &[1.0, 2.0, 3.0], &[1.0, 2.0, 2.5]).unwrap_err();
        assert_eq!(
            e,
            "the plateau model needs at least 4 points (one more than its parameters); there are 3"
        );
        // two points fix a line exactly: no fit to report
        assert!(fit(Model::Linear, &[1.0, 2.0], &[1.0, 2.0]).unwrap_err().contains("at least 3 points"));
        // a sweep with one case done so far
        assert!(fit(Model::Linear, &[1.0], &[1.0]).unwrap_err().ends_with("; there is 1"));
    }

    #[test]
    fn each_model_recovers_its_parameters_from_exact_data() {
        let x = [10.0, 15.0, 20.0, 25.0, 30.0];
        let cases: [(Model, Vec<f64>); 4] = [
            (Model::Linear, vec![120.0, 2.5]),
            (Model::Exponential, vec![80.0, 0.031]),
            (Model::Logarithmic, vec![-40.0, 60.0]),
            (Model::Plateau, vec![300.0, 50.0, 0.08]),
        ];
        for (m, p) in cases {
            let y: Vec<f64> = x.iter().map(|&v| m.eval(&p, v)).collect();
            let f = fit(m, &x, &y).unwrap();
            for (a, b) in f.params.iter().zip(&p) {
                assert!((a - b).abs() <= 1e-6 * b.abs(), "{m:?}: {:?} vs {p:?}", f.params);
            }
            assert!((f.r2 - 1.0).abs() < 1e-12, "{m:?} R² {}", f.r2);
        }
    }

    #[test]
    fn r2_of_a_line_through_noisy_points_by_hand() {
        // x = 1..5, y = 2, 4, 5, 4, 5: b = Sxy/Sxx = 6/10, SSE = 2.4, SST = 6 → R² = 0.6
        let f = fit(Model::Linear, &[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 4.0, 5.0, 4.0, 5.0]).unwrap();
        assert!((f.params[1] - 0.6).abs() < 1e-14 && (f.params[0] - 2.2).abs() < 1e-14);
        assert!((f.r2 - 0.6).abs() < 1e-14);
        assert!(fit(Model::Logarithmic, &[0.0, 1.0, 2.0], &[1.0, 2.0, 3.0]).unwrap_err().contains("x > 0"));
    }
}
