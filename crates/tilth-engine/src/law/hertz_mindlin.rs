//! Hertz–Mindlin (no slip), the default contact law of EDEM and LIGGGHTS users
//! (docs/physics.md): Hertz normal force, Mindlin's tangential stiffness without
//! micro-slip, dashpots set by the restitution coefficient, Coulomb limit.
//!
//! With R* = R₁R₂/(R₁+R₂), m* = m₁m₂/(m₁+m₂) and overlap δ:
//! F_n = 4/3 E* √R* δ^{3/2}, S_n = 2E*√(R*δ), S_t = 8G*√(R*δ),
//! F_n^d = −2√(5/6) β √(S_n m*) v_n, F_t^d = −2√(5/6) β √(S_t m*) v_t,
//! β = ln e/√(ln²e + π²). The tangential spring is incremental (F_t ← F_t − S_t Δδ_s,
//! carried with the contact plane) and capped at μ F_n (elastic part); while it slides
//! the shear dashpot is off. As in EDEM and LIGGGHTS (no force limit), the normal dashpot
//! may pull slightly at the end of a contact: clamping it would raise the restitution
//! above its target (the damping formula gives e back exactly only without the clamp).

use crate::law::linear::{damped_stiffness, Increments, LinearForce, LinearState};
use crate::material::HertzMindlinParams;
use glam::DVec3;

/// √(5/6), the factor of the dashpot in front of β√(S m*).
const DASHPOT: f64 = 0.912_870_929_175_276_9;

/// R* of pieces of radii `r1`, `r2` (`f64::INFINITY` for a wall: R* = the other radius).
#[inline]
pub fn effective_radius(r1: f64, r2: f64) -> f64 {
    1.0 / (1.0 / r1 + 1.0 / r2)
}

/// Tangent stiffnesses (S_n, S_t) at overlap `overlap` (0 when apart).
#[inline]
pub fn stiffness(p: &HertzMindlinParams, r_eff: f64, overlap: f64) -> (f64, f64) {
    let a = (r_eff * overlap.max(0.0)).sqrt();
    (2.0 * p.effective_young() * a, 8.0 * p.effective_shear() * a)
}

/// Advances the law one step. `state.normal` keeps the elastic Hertz force (for outputs
/// and the state hash), `state.shear` the elastic tangential force on end 2.
#[inline]
pub fn update(
    p: &HertzMindlinParams,
    r1: f64,
    r2: f64,
    inertial_mass: f64,
    inc: &Increments,
    state: &mut LinearState,
) -> LinearForce {
    let r_eff = effective_radius(r1, r2);
    let overlap = inc.overlap.max(0.0);
    let (sn, st) = stiffness(p, r_eff, overlap);
    let f_el = 2.0 / 3.0 * sn * overlap;
    // −2√(5/6)β ≥ 0: the dashpot coefficient per √(S m*)
    let c = -2.0 * DASHPOT * p.beta();
    let dash_n = -c * (sn * inertial_mass).sqrt() * inc.vn;
    let trial = state.shear - inc.ds * st;
    let limit = p.fric * f_el;
    let (shear, slip) = super::coulomb_cap(trial, limit);
    state.normal = f_el;
    state.shear = shear;
    let dash_s = if slip { DVec3::ZERO } else { -inc.vs * (c * (st * inertial_mass).sqrt()) };
    LinearForce { normal: f_el + dash_n, shear: shear + dash_s, slip }
}

/// (translational, rotational-shear) stiffness of one contact for the timestep estimate:
/// the tangent stiffnesses at the current overlap with the dashpot penalty of the
/// equivalent damping ratio √(5/6)|β|.
#[inline]
pub fn timestep_stiffness(p: &HertzMindlinParams, r1: f64, r2: f64, overlap: f64) -> (f64, f64) {
    let (sn, st) = stiffness(p, effective_radius(r1, r2), overlap);
    let ratio = -DASHPOT * p.beta();
    let ks = damped_stiffness(st, ratio);
    (damped_stiffness(sn, ratio) + ks, ks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn params() -> HertzMindlinParams {
        HertzMindlinParams { shear_modulus: 1e7, poisson: 0.25, restitution: 1.0, fric: 0.5 }
    }

    #[test]
    fn dashpot_constant_is_root_five_sixths() {
        assert!((DASHPOT - (5.0f64 / 6.0).sqrt()).abs() < 1e-16);
    }

    #[test]
    fn a_wall_leaves_the_sphere_radius() {
        assert_eq!(effective_radius(0.01, f64::INFINITY), 0.01);
        assert!((effective_radius(0.01, 0.01) - 0.005).abs() < 1e-18);
    }

    #[test]
    fn sliding_caps_the_elastic_shear_and_switches_the_dashpot_off() {
        let p = HertzMindlinParams { restitution: 0.5, ..params() };
        let mut s = LinearState::default();
        let inc = Increments::at(1e-5, 0.0, DVec3::new(1e3, 0.0, 0.0), 1e-6);
        let f = update(&p, 0.01, 0.01, 1e-3, &inc, &mut s);
        assert!(f.slip);
        assert!((f.shear.length() - 0.5 * s.normal).abs() < 1e-12 * s.normal);
        assert!(f.shear.x < 0.0);
    }
}
