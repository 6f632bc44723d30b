//! The statistics and solvers against numbers known independently: exact polynomials,
//! a textbook ANOVA, a hand-computed sequential ANOVA, closed-form p-values, known roots.

use tilth_study::fit::{f_pvalue, fit_surface, t_pvalue, Term};
use tilth_study::inverse::{self, Surfaces};

fn vars() -> Vec<String> {
    vec!["x".into(), "y".into()]
}

fn terms(t: &[&str]) -> Vec<Term> {
    t.iter().map(|s| Term::parse(s, &vars()).unwrap()).collect()
}

/// The Eq. 3.3 form (10-term cubic) on the Chapter 3 grid x = lg K_s, y = lg K_rs (5 × 5):
/// noise-free data from known coefficients come back to 1e-9 with R² = 1.
#[test]
fn cubic_surface_recovers_known_coefficients_on_the_log_stiffness_grid() {
    let ks = [1e4, 5e4, 1e5, 5e5, 1e6];
    let krs = [9.7, 97.0, 970.0, 9700.0, 97000.0];
    let t = terms(&["1", "x", "y", "x*y", "x^2", "y^2", "x^2*y", "x*y^2", "x^3", "y^3"]);
    let truth = [-812.5, 410.0, -35.25, 6.5, -66.0, 4.75, -1.25, 0.375, 3.5, -0.125];
    let mut xs = Vec::new();
    let mut y = Vec::new();
    for a in ks {
        for b in krs {
            let p = vec![f64::log10(a), f64::log10(b)];
            y.push(t.iter().zip(&truth).map(|(t, c)| c * t.eval(&p)).sum());
            xs.push(p);
        }
    }
    let f = fit_surface(&vars(), &t, &xs, &y).unwrap();
    for (k, (c, e)) in f.coef.iter().zip(&truth).enumerate() {
        assert!((c - e).abs() < 1e-9, "coefficient {k} ({}): {c} vs {e}", t[k].label);
    }
    assert!((f.r2 - 1.0).abs() < 1e-12, "R² {}", f.r2);
    assert_eq!(f.df_residual, 15);
    // the fitted surface reproduces the data
    for (p, v) in xs.iter().zip(&y) {
        assert!((f.eval(p) - v).abs() < 1e-9 * v.abs().max(1.0));
    }
}

/// Montgomery & Runger, Applied Statistics and Probability for Engineers, Chapter 11:
/// the oxygen-purity data of Example 11-1 (purity y [%] against hydrocarbon level x [%],
/// n = 20) and the book's numbers for it: β̂₁ = 14.947, β̂₀ = 74.283, SS_R = 152.13,
/// SS_E = 21.25, SS_T = 173.38, σ̂² = 1.18, F₀ = 128.86, se(β̂₁) = 1.317, R² = 0.877.
#[test]
fn anova_matches_montgomery_runger_example_11_1() {
    let x = [
        0.99, 1.02, 1.15, 1.29, 1.46, 1.36, 0.87, 1.23, 1.55, 1.40, 1.19, 1.15, 0.98, 1.01, 1.11, 1.20, 1.26,
        1.32, 1.43, 0.95,
    ];
    let y = [
        90.01, 89.05, 91.43, 93.74, 96.73, 94.45, 87.59, 91.77, 99.42, 93.65, 93.54, 92.52, 90.56, 89.54,
        89.85, 90.39, 93.25, 93.41, 94.98, 87.33,
    ];
    let v = vec!["x".to_string()];
    let t: Vec<Term> = ["1", "x"].iter().map(|s| Term::parse(s, &v).unwrap()).collect();
    let xs: Vec<Vec<f64>> = x.iter().map(|&a| vec![a]).collect();
    let f = fit_surface(&v, &t, &xs, &y).unwrap();
    let near = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol;
    assert!(near(f.coef[1], 14.947, 5e-4) && near(f.coef[0], 74.283, 5e-4), "{:?}", f.coef);
    let model = &f.anova[f.anova.len() - 3];
    let resid = &f.anova[f.anova.len() - 2];
    let total = &f.anova[f.anova.len() - 1];
    assert_eq!((model.source.as_str(), model.df, resid.df, total.df), ("model", 1, 18, 19));
    assert!(near(model.ss, 152.13, 5e-3), "SS_R {}", model.ss);
    assert!(near(resid.ss, 21.25, 5e-3), "SS_E {}", resid.ss);
    assert!(near(total.ss, 173.38, 5e-3), "SS_T {}", total.ss);
    assert!(near(resid.ms.unwrap(), 1.18, 5e-3));
    assert!(near(model.f.unwrap(), 128.86, 5e-3), "F {}", model.f.unwrap());
    assert!(near(f.se[1].unwrap(), 1.317, 5e-4), "se {}", f.se[1].unwrap());
    // with one regressor, t² = F and both tests give the same p
    assert!((f.t[1].unwrap().powi(2) - model.f.unwrap()).abs() < 1e-9 * model.f.unwrap());
    assert!((f.p[1].unwrap() - model.p.unwrap()).abs() < 1e-12);
    // R² = SS_R / SS_T = 0.877
    assert!(near(f.r2, 0.877, 5e-4), "R² {}", f.r2);
}

/// Sequential (type I) sums of squares by hand: x₁ = 0..5, x₂ = 1,0,2,1,3,2,
/// y = 1,3,4,7,8,11. ȳ = 17/3, SS_T = Σy² − 6ȳ² = 260 − 578/3 = 202/3. x₁ alone:
/// S_xx = 17.5, S_xy = Σx₁y − 6·2.5·ȳ = 119 − 85 = 34, SS(x₁) = 34²/17.5 = 2312/35.
/// The full fit (normal equations) gives b = (10/9, 77/36, −19/36) and SS_E = 5/12, so
/// SS(x₂ | x₁) = SS_T − SS(x₁) − SS_E = 361/420. In the other order x₂ alone explains 22
/// and SS(x₁ | x₂) = 539/12: type I depends on the order, the total does not.
#[test]
fn sequential_sums_of_squares_by_hand_in_both_orders() {
    let x1 = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
    let x2 = [1.0, 0.0, 2.0, 1.0, 3.0, 2.0];
    let y = [1.0, 3.0, 4.0, 7.0, 8.0, 11.0];
    let xs: Vec<Vec<f64>> = x1.iter().zip(&x2).map(|(a, b)| vec![*a, *b]).collect();
    let eps = 1e-11;
    let f = fit_surface(&vars(), &terms(&["1", "x", "y"]), &xs, &y).unwrap();
    let ss: Vec<f64> = f.anova.iter().map(|r| r.ss).collect();
    assert!((ss[0] - 2312.0 / 35.0).abs() < eps, "{ss:?}");
    assert!((ss[1] - 361.0 / 420.0).abs() < eps, "{ss:?}");
    assert!((f.sse - 5.0 / 12.0).abs() < eps && (f.sst - 202.0 / 3.0).abs() < eps);
    for (c, e) in f.coef.iter().zip([10.0 / 9.0, 77.0 / 36.0, -19.0 / 36.0]) {
        assert!((c - e).abs() < eps);
    }
    // MS_E = (5/12)/3 = 5/36; F(x₂|x₁) = (361/420)/(5/36) = 6.18857…
    let mse = 5.0 / 36.0;
    assert!((f.anova[1].f.unwrap() - 361.0 / 420.0 / mse).abs() < 1e-9);
    // se(b) = √(MS_E · diag((XᵀX)⁻¹)), diag = 17/27, 11/108, 35/108
    for (s, d) in f.se.iter().zip([17.0 / 27.0, 11.0 / 108.0, 35.0 / 108.0]) {
        assert!((s.unwrap() - (mse * d).sqrt()).abs() < 1e-12);
    }
    let g = fit_surface(&vars(), &terms(&["1", "y", "x"]), &xs, &y).unwrap();
    assert!((g.anova[0].ss - 22.0).abs() < eps && (g.anova[1].ss - 539.0 / 12.0).abs() < eps);
    assert!((g.anova[2].ss - f.anova[2].ss).abs() < eps, "model SS is order-free");
    assert!((g.r2 - f.r2).abs() < 1e-14);
    // adjusted R² = 1 − (SS_E/3)/(SS_T/5)
    assert!((f.adj_r2.unwrap() - (1.0 - (5.0 / 36.0) / (202.0 / 15.0))).abs() < 1e-12);
}

/// p-values against closed forms: for F(1, 3) the p of F equals the two-sided p of t = √F
/// with 3 df, and the t(3) CDF is ½ + (1/π)[u/(1 + u²) + atan u], u = t/√3.
/// For F(2, 2), P(F > f) = 1/(1 + f). And they equal statrs' own answers.
#[test]
fn p_values_agree_with_closed_forms_and_statrs() {
    use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};
    for f in [0.5, 1.0, 4.5, 10.13, 34.1] {
        let t: f64 = f64::sqrt(f);
        let u = t / 3f64.sqrt();
        let cdf = 0.5 + (u / (1.0 + u * u) + u.atan()) / std::f64::consts::PI;
        let p_closed = 2.0 * (1.0 - cdf);
        let p = f_pvalue(f, 1, 3).unwrap();
        assert!((p - p_closed).abs() < 1e-12, "F = {f}: {p} vs {p_closed}");
        assert!((t_pvalue(t, 3).unwrap() - p_closed).abs() < 1e-12);
        assert!((f_pvalue(f, 2, 2).unwrap() - 1.0 / (1.0 + f)).abs() < 1e-12);
        let s = 1.0 - FisherSnedecor::new(1.0, 3.0).unwrap().cdf(f);
        assert!((p - s).abs() < 1e-12);
        let st = 2.0 * (1.0 - StudentsT::new(0.0, 1.0, 3.0).unwrap().cdf(t));
        assert!((t_pvalue(t, 3).unwrap() - st).abs() < 1e-12);
    }
    // the textbook 5 % critical value of F(1, 3) is 10.13
    assert!((f_pvalue(10.128, 1, 3).unwrap() - 0.05).abs() < 1e-4);
}

/// Two fitted surfaces with known common roots: F = x² + y² (from 9 exact points) set
/// to 25 and G = x − y set to 1 cross at (4, 3), inside the sampled box [0, 5]², and at
/// (−3, −4), outside it; both are found when the search box is wide enough.
#[test]
fn inverse_solver_finds_known_roots_inside_and_outside_the_box() {
    let mut xs = Vec::new();
    for a in [0.0, 2.5, 5.0] {
        for b in [0.0, 2.5, 5.0] {
            xs.push(vec![a, b]);
        }
    }
    let yf: Vec<f64> = xs.iter().map(|p| p[0] * p[0] + p[1] * p[1]).collect();
    let yg: Vec<f64> = xs.iter().map(|p| p[0] - p[1]).collect();
    let f = fit_surface(&vars(), &terms(&["1", "x", "y", "x*y", "x^2", "y^2"]), &xs, &yf).unwrap();
    let g = fit_surface(&vars(), &terms(&["1", "x", "y"]), &xs, &yg).unwrap();
    let sys = Surfaces { surfaces: vec![&f, &g], targets: vec![25.0, 1.0] };
    let sampled = [(0.0, 5.0), (0.0, 5.0)];
    // the default search box of the study: sampled box widened by its span on each side
    let wide = [(-5.0, 10.0), (-5.0, 10.0)];
    let roots = inverse::solve_all(&sys, &wide, &sampled, 15, &[50.0, 10.0]);
    assert_eq!(roots.len(), 2, "{roots:?}");
    let inside = roots.iter().find(|r| r.inside).unwrap();
    let outside = roots.iter().find(|r| !r.inside).unwrap();
    assert!((inside.x[0] - 4.0).abs() < 1e-9 && (inside.x[1] - 3.0).abs() < 1e-9, "{inside:?}");
    assert!((outside.x[0] + 3.0).abs() < 1e-9 && (outside.x[1] + 4.0).abs() < 1e-9, "{outside:?}");
    // limited to the sampled box, the outside root is (rightly) missed
    let only = inverse::solve_all(&sys, &sampled, &sampled, 15, &[50.0, 10.0]);
    assert_eq!(only.len(), 1);
    // a target no point reaches (x² + y² = −1): no root
    let none = Surfaces { surfaces: vec![&f, &g], targets: vec![-1.0, 1.0] };
    assert!(inverse::solve_all(&none, &wide, &sampled, 15, &[50.0, 10.0]).is_empty());
}
