//! Polynomial response surfaces (the forms of Eqs. 3.2–3.5): user-listed terms over named
//! variables, least squares by QR, coefficient standard errors and p-values, R², adjusted
//! R², and a sequential (type-I) ANOVA table — each term's sum of squares is what it adds
//! to the terms listed before it, so the order of `terms` matters, as in Table 3.5.

use crate::linalg::{LsError, QrLs};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

/// One term: a product of variables raised to powers; no factors is the intercept "1".
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Term {
    pub label: String,
    /// (variable index, power ≥ 1), at most one entry per variable.
    pub powers: Vec<(usize, u32)>,
}

impl Term {
    /// Parses `"1"`, `"x"`, `"x*y"`, `"x^2"`, `"x^2*y"` over the variable names `vars`.
    pub fn parse(text: &str, vars: &[String]) -> Result<Term, String> {
        let t = text.trim();
        if t == "1" {
            return Ok(Term { label: "1".into(), powers: vec![] });
        }
        let mut powers: Vec<(usize, u32)> = Vec::new();
        for part in t.split('*') {
            let part = part.trim();
            let (name, pow) = match part.split_once('^') {
                Some((n, p)) => {
                    let p: u32 =
                        p.trim().parse().ok().filter(|&p| (1..=9).contains(&p)).ok_or_else(|| {
                            format!("term \"{text}\": power \"{}\" must be a whole number 1 to 9", p.trim())
                        })?;
                    (n.trim(), p)
                }
                None => (part, 1),
            };
            let Some(v) = vars.iter().position(|x| x == name) else {
                return Err(format!(
                    "term \"{text}\": \"{name}\" is not a factor of the study (factors: {}); terms are \
                     \"1\" or products like \"x\", \"x*y\", \"x^2*y\"",
                    vars.join(", ")
                ));
            };
            match powers.iter_mut().find(|(i, _)| *i == v) {
                Some(e) => e.1 += pow,
                None => powers.push((v, pow)),
            }
        }
        powers.sort();
        Ok(Term { label: t.to_string(), powers })
    }

    pub fn is_intercept(&self) -> bool {
        self.powers.is_empty()
    }

    pub fn eval(&self, x: &[f64]) -> f64 {
        self.powers.iter().map(|&(v, p)| x[v].powi(p as i32)).product()
    }

    /// ∂term/∂x_v.
    pub fn deriv(&self, x: &[f64], v: usize) -> f64 {
        let Some(&(_, pv)) = self.powers.iter().find(|(i, _)| *i == v) else { return 0.0 };
        let mut d = pv as f64 * x[v].powi(pv as i32 - 1);
        for &(i, p) in &self.powers {
            if i != v {
                d *= x[i].powi(p as i32);
            }
        }
        d
    }
}

/// One row of an ANOVA table.
#[derive(Clone, Debug, Serialize)]
pub struct AnovaRow {
    pub source: String,
    pub df: usize,
    pub ss: f64,
    pub ms: Option<f64>,
    pub f: Option<f64>,
    pub p: Option<f64>,
}

/// A fitted surface y = Σ cₖ termₖ(x).
#[derive(Clone, Debug, Serialize)]
pub struct SurfaceFit {
    pub variables: Vec<String>,
    pub terms: Vec<Term>,
    pub coef: Vec<f64>,
    /// Standard errors, t and two-sided p of the coefficients (`None` without residual df).
    pub se: Vec<Option<f64>>,
    pub t: Vec<Option<f64>>,
    pub p: Vec<Option<f64>>,
    pub n: usize,
    pub df_residual: usize,
    pub sse: f64,
    /// Total sum of squares: about the mean with an intercept, about zero without.
    pub sst: f64,
    pub r2: f64,
    pub adj_r2: Option<f64>,
    /// Term rows (sequential SS), then "model", "residual", "total".
    pub anova: Vec<AnovaRow>,
    pub fitted: Vec<f64>,
    pub observed: Vec<f64>,
}

/// Upper-tail probability of F(d1, d2) at `f`.
pub fn f_pvalue(f: f64, d1: usize, d2: usize) -> Option<f64> {
    let d = FisherSnedecor::new(d1 as f64, d2 as f64).ok()?;
    f.is_finite().then(|| d.sf(f.max(0.0)))
}

/// Two-sided p of a t statistic with `df` degrees of freedom.
pub fn t_pvalue(t: f64, df: usize) -> Option<f64> {
    let d = StudentsT::new(0.0, 1.0, df as f64).ok()?;
    t.is_finite().then(|| 2.0 * d.sf(t.abs()))
}

/// Fits `terms` to the points `x` (one row of variable values per run) and responses `y`.
pub fn fit_surface(
    variables: &[String],
    terms: &[Term],
    x: &[Vec<f64>],
    y: &[f64],
) -> Result<SurfaceFit, String> {
    let n = y.len();
    let p = terms.len();
    if p == 0 {
        return Err("no terms to fit".into());
    }
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(format!("run {} has a non-finite response {}", i, y[i]));
    }
    if n < p {
        // checked here too: with no rows at all the solver cannot see the column count
        return Err(format!("{p} terms need at least {p} runs with results, but there are {n}"));
    }
    let rows: Vec<Vec<f64>> = x.iter().map(|xi| terms.iter().map(|t| t.eval(xi)).collect()).collect();
    let qr = QrLs::new(&rows, y).map_err(|e| match e {
        LsError::TooFewRows { n, p } => {
            format!("{p} terms need at least {p} runs with results, but there are {n}")
        }
        LsError::Dependent { col } => format!(
            "term \"{}\" cannot be told apart from the terms before it with these runs (the design \
             does not estimate it); remove it or add runs",
            terms[col].label
        ),
    })?;
    let coef = qr.coefficients();
    let sse = qr.sse().max(0.0);
    let intercept = terms.iter().any(Term::is_intercept);
    let mean = y.iter().sum::<f64>() / n as f64;
    let sst =
        if intercept { y.iter().map(|v| (v - mean).powi(2)).sum() } else { y.iter().map(|v| v * v).sum() };
    let df_res = n - p;
    let mse = (df_res > 0).then(|| sse / df_res as f64);
    let diag = qr.inverse_diag();
    let se: Vec<Option<f64>> = diag.iter().map(|d| mse.map(|m| (m * d).sqrt())).collect();
    let t: Vec<Option<f64>> =
        coef.iter().zip(&se).map(|(c, s)| s.filter(|&s| s > 0.0).map(|s| c / s)).collect();
    let pv: Vec<Option<f64>> = t.iter().map(|t| t.and_then(|t| t_pvalue(t, df_res))).collect();

    let ftest = |ms: f64| -> (Option<f64>, Option<f64>) {
        match mse {
            Some(m) if m > 0.0 => {
                let f = ms / m;
                (Some(f), f_pvalue(f, 1, df_res))
            }
            _ => (None, None),
        }
    };
    let mut anova = Vec::new();
    let mut ss_model = 0.0;
    for (k, term) in terms.iter().enumerate() {
        if term.is_intercept() {
            continue;
        }
        let ss = qr.qty[k] * qr.qty[k];
        ss_model += ss;
        let (f, p) = ftest(ss);
        anova.push(AnovaRow { source: term.label.clone(), df: 1, ss, ms: Some(ss), f, p });
    }
    let df_model = if intercept { p - 1 } else { p };
    let ms_model = (df_model > 0).then(|| ss_model / df_model as f64);
    let (f_model, p_model) = match (ms_model, mse) {
        (Some(a), Some(m)) if m > 0.0 => (Some(a / m), f_pvalue(a / m, df_model, df_res)),
        _ => (None, None),
    };
    anova.push(AnovaRow {
        source: "model".into(),
        df: df_model,
        ss: ss_model,
        ms: ms_model,
        f: f_model,
        p: p_model,
    });
    anova.push(AnovaRow { source: "residual".into(), df: df_res, ss: sse, ms: mse, f: None, p: None });
    anova.push(AnovaRow {
        source: "total".into(),
        df: if intercept { n - 1 } else { n },
        ss: sst,
        ms: None,
        f: None,
        p: None,
    });
    let r2 = if sst > 0.0 { 1.0 - sse / sst } else { 1.0 };
    let df_tot = if intercept { n - 1 } else { n };
    let adj_r2 = (df_res > 0 && sst > 0.0).then(|| 1.0 - (sse / df_res as f64) / (sst / df_tot as f64));
    let fitted: Vec<f64> = rows.iter().map(|r| r.iter().zip(&coef).map(|(a, b)| a * b).sum()).collect();
    Ok(SurfaceFit {
        variables: variables.to_vec(),
        terms: terms.to_vec(),
        coef,
        se,
        t,
        p: pv,
        n,
        df_residual: df_res,
        sse,
        sst,
        r2,
        adj_r2,
        anova,
        fitted,
        observed: y.to_vec(),
    })
}

impl SurfaceFit {
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.terms.iter().zip(&self.coef).map(|(t, c)| c * t.eval(x)).sum()
    }

    pub fn grad(&self, x: &[f64]) -> Vec<f64> {
        (0..self.variables.len())
            .map(|v| self.terms.iter().zip(&self.coef).map(|(t, c)| c * t.deriv(x, v)).sum())
            .collect()
    }

    /// The equation as text, e.g. `y = 1.2 + 3.4·x − 0.5·x^2`.
    pub fn equation(&self, response: &str) -> String {
        let mut s = format!("{response} =");
        for (k, (t, c)) in self.terms.iter().zip(&self.coef).enumerate() {
            let sign = if *c < 0.0 {
                "−"
            } else if k == 0 {
                ""
            } else {
                "+"
            };
            let mag = fmt_sig(c.abs());
            let body = if t.is_intercept() { mag } else { format!("{mag}·{}", t.label) };
            s.push_str(&format!(" {sign}{}{body}", if sign.is_empty() { "" } else { " " }));
        }
        s
    }
}

/// Six significant digits, scientific outside 1e-3..1e6.
pub fn fmt_sig(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if v.fract() == 0.0 && a < 1e6 {
        return format!("{v}");
    }
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        format!("{v:.5e}")
    } else {
        let digits = if a == 0.0 { 0 } else { (5 - a.log10().floor() as i32).clamp(0, 9) as usize };
        format!("{v:.digits$}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vars() -> Vec<String> {
        vec!["x".into(), "y".into()]
    }

    #[test]
    fn terms_parse_merge_powers_and_differentiate() {
        let t = Term::parse("x^2*y*x", &vars()).unwrap();
        assert_eq!(t.powers, vec![(0, 3), (1, 1)]);
        assert_eq!(t.eval(&[2.0, 5.0]), 40.0);
        assert_eq!(t.deriv(&[2.0, 5.0], 0), 60.0);
        assert_eq!(t.deriv(&[2.0, 5.0], 1), 8.0);
        let e = Term::parse("x*z", &vars()).unwrap_err();
        assert!(e.contains("\"z\" is not a factor") && e.contains("x, y"), "{e}");
        assert!(Term::parse("x^0", &vars()).unwrap_err().contains("power"));
    }
}
