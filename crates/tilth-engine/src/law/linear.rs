//! PFC linear contact model (PHYSICS.md §1.2, §1.4): springs with no tension, incremental
//! shear with a Coulomb limit, dashpots with modes, and the activation correction.

use crate::material::{LinMode, LinearParams};
use glam::DVec3;

/// History of the linear part of one contact. `normal` is compression-positive; `shear`
/// is the force on end 2, a world vector in the current contact plane. (Whether the
/// contact slid is the step's result, `LinearForce::slip`, kept by `PairHistory`.)
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearState {
    pub normal: f64,
    pub shear: DVec3,
}

/// One step's relative motion at a contact (PHYSICS.md §0.3).
#[derive(Clone, Copy, Debug)]
pub struct Increments {
    /// Overlap δ = g_r − g_c (≥ 0 when active).
    pub overlap: f64,
    /// Normal increment Δδ_n, opening positive.
    pub dn: f64,
    /// Shear increment Δδ_s (in the contact plane).
    pub ds: DVec3,
    /// The relative velocities they come from (`dn = vn Δt`, `ds = vs Δt`), for the
    /// dashpots (a multiplication where `dn/Δt` would take a division).
    pub vn: f64,
    pub vs: DVec3,
}

impl Increments {
    /// Increments of one step `dt` at relative velocities `vn` (normal, opening +) and
    /// `vs` (in the plane).
    #[inline(always)]
    pub fn at(overlap: f64, vn: f64, vs: DVec3, dt: f64) -> Self {
        Increments { overlap, dn: vn * dt, ds: vs * dt, vn, vs }
    }
}

/// Force of the linear part this step: normal (compression +) and shear on end 2,
/// dashpots included, and whether the shear reached the Coulomb limit (slip).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearForce {
    pub normal: f64,
    pub shear: DVec3,
    pub slip: bool,
}

/// Advances the linear model one step. `just_activated`: the contact was inactive in the
/// previous step. `bonded`: an intact parallel bond shares the contact (dp_mode 1/3's
/// tension cut-off then does not apply).
#[inline(always)]
pub fn update(
    p: &LinearParams,
    kn: f64,
    ks: f64,
    inertial_mass: f64,
    inc: &Increments,
    just_activated: bool,
    bonded: bool,
    state: &mut LinearState,
) -> LinearForce {
    let mut corr = 1.0;
    if just_activated && inc.dn != 0.0 {
        corr = -inc.overlap / inc.dn;
        if corr < 0.0 {
            corr = 1.0;
        }
    }
    let mut fnorm = match p.lin_mode {
        LinMode::Absolute => kn * inc.overlap,
        LinMode::Incremental => state.normal - corr * kn * inc.dn,
    };
    fnorm = fnorm.max(0.0);
    let trial = state.shear - inc.ds * (corr * ks);
    let limit = p.fric * fnorm;
    let (shear, slip) = super::coulomb_cap(trial, limit);
    state.normal = fnorm;
    state.shear = shear;

    let mut dash_n = 0.0;
    let mut dash_s = DVec3::ZERO;
    if p.dp_nratio > 0.0 {
        let cn = 2.0 * p.dp_nratio * (inertial_mass * kn).sqrt();
        dash_n = -cn * inc.vn;
        if (p.dp_mode == 1 || p.dp_mode == 3) && !bonded && fnorm + dash_n < 0.0 {
            dash_n = -fnorm;
        }
    }
    if p.dp_sratio > 0.0 && !((p.dp_mode == 2 || p.dp_mode == 3) && slip) {
        let cs = 2.0 * p.dp_sratio * (inertial_mass * ks).sqrt();
        dash_s = -inc.vs * cs;
    }
    LinearForce { normal: fnorm + dash_n, shear: shear + dash_s, slip }
}

/// Effective stiffness for the timestep estimate, with the dashpot penalty
/// `k/(√(1+β²) − β)²` (PHYSICS.md §4.3).
#[inline]
pub fn damped_stiffness(k: f64, beta: f64) -> f64 {
    let d = (1.0 + beta * beta).sqrt() - beta;
    k / (d * d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> LinearParams {
        LinearParams::stiff(1e5, 1e5)
    }

    /// §1.8 test 3: with rgap = 2e-4 and g_c = 1e-4 the overlap is 1e-4 and F_n = 10 N.
    #[test]
    fn reference_gap_overlap_gives_force() {
        let mut s = LinearState::default();
        let inc = Increments::at(2e-4 - 1e-4, 0.0, DVec3::ZERO, 1e-6);
        let f = update(&params(), 1e5, 1e5, 1.0, &inc, false, false, &mut s);
        assert!((f.normal - 10.0).abs() < 1e-12);
    }

    #[test]
    fn coulomb_limit_scales_shear_and_sets_slip() {
        let mut p = params();
        p.fric = 0.5;
        let mut s = LinearState::default();
        let inc = Increments::at(1e-5, 0.0, DVec3::new(100.0, 0.0, 0.0), 1e-6);
        let f = update(&p, 1e5, 1e5, 1.0, &inc, false, false, &mut s);
        // Fn = 1 N, trial shear 10 N → limited to 0.5 N opposite the increment
        assert!((f.normal - 1.0).abs() < 1e-12);
        assert!((f.shear - DVec3::new(-0.5, 0.0, 0.0)).length() < 1e-12);
        assert!(f.slip);
    }

    #[test]
    fn no_tension_in_the_spring_and_mode_one_caps_the_dashpot() {
        let mut p = params();
        p.lin_mode = LinMode::Incremental;
        p.dp_nratio = 0.5;
        p.dp_mode = 1;
        let mut s = LinearState { normal: 0.1, ..Default::default() };
        // opening fast: spring goes to 0, dashpot would pull → capped so total ≥ 0
        let inc = Increments::at(1e-7, 10.0, DVec3::ZERO, 1e-6);
        let f = update(&p, 1e5, 1e5, 1e-3, &inc, false, false, &mut s);
        assert_eq!(s.normal, 0.0);
        assert_eq!(f.normal, 0.0);
        p.dp_mode = 0;
        let mut s = LinearState { normal: 0.1, ..Default::default() };
        let f = update(&p, 1e5, 1e5, 1e-3, &inc, false, false, &mut s);
        assert!(f.normal < 0.0, "mode 0 lets the dashpot pull: {}", f.normal);
    }

    #[test]
    fn activation_correction_scales_the_first_increment() {
        let mut p = params();
        p.lin_mode = LinMode::Incremental;
        p.fric = 1.0;
        let mut s = LinearState::default();
        // closed by 1e-6 this step but only 2.5e-7 of it in contact: corr = 0.25
        let inc = Increments::at(2.5e-7, -1.0, DVec3::new(1.0, 0.0, 0.0), 1e-6);
        let f = update(&p, 1e5, 1e5, 1.0, &inc, true, false, &mut s);
        assert!((f.normal - 1e5 * 2.5e-7).abs() < 1e-15);
        assert!((s.shear.x + 0.25 * 1e5 * 1e-6).abs() < 1e-15);
    }

    #[test]
    fn dashpot_penalty_matches_spec() {
        assert!((damped_stiffness(1.0, 0.2) - 1.488).abs() < 1e-3);
        assert!((damped_stiffness(1.0, 0.5) - 2.618).abs() < 1e-3);
        assert!((damped_stiffness(1.0, 1.0) - 5.828).abs() < 1e-3);
    }
}
