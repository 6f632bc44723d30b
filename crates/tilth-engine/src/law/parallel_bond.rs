//! The bonded part of PFC's linear parallel bond model (PHYSICS.md §3.4–§3.5): force and
//! moment increments, peripheral stresses with `pb_mcf`, tensile then shear failure.

use crate::material::{BondParams, BondSection};
use glam::DVec3;

/// Bond force and moment. `normal` is compression-positive; `shear` and `bend` are world
/// vectors in the contact plane; all act on end 2.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondLoad {
    pub normal: f64,
    pub shear: DVec3,
    pub twist: f64,
    pub bend: DVec3,
}

/// How a bond failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Failure {
    Tension,
    Shear,
}

/// Peripheral stresses of a bond: σ̄ (tension +), τ̄, and the shear strength τ̄_c.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondStresses {
    pub sigma: f64,
    pub tau: f64,
    pub shear_strength: f64,
}

/// σ̄ = −F̄_n/Ā + β̄|M̄_b|R̄/Ī, τ̄ = |F̄_s|/Ā + β̄|M̄_t|R̄/J̄, τ̄_c = c̄ − σ_n tan φ̄ with
/// σ_n = −F̄_n/Ā capped at σ̄_c (PHYSICS.md §3.5).
#[inline]
pub fn stresses(p: &BondParams, sec: &BondSection, load: &BondLoad) -> BondStresses {
    let sn = -load.normal * sec.inv_area;
    let sigma = sn + p.pb_mcf * load.bend.length() * sec.r_over_inertia;
    let tau = load.shear.length() * sec.inv_area + p.pb_mcf * load.twist.abs() * sec.r_over_polar;
    let shear_strength = if p.pb_fa == 0.0 { p.pb_coh } else { p.pb_coh - sn.min(p.pb_ten) * p.pb_fa.tan() };
    BondStresses { sigma, tau, shear_strength }
}

/// Adds one step's increments (`dn` opening +, `ds` in-plane, `dtheta` = (ω₂ − ω₁)Δt) to a
/// bond whose stored vectors were already carried into the current plane `n`, then checks
/// failure. On failure the load is zeroed.
#[inline]
pub fn update(
    p: &BondParams,
    kbn: f64,
    kbs: f64,
    sec: &BondSection,
    n: DVec3,
    dn: f64,
    ds: DVec3,
    dtheta: DVec3,
    load: &mut BondLoad,
) -> Option<Failure> {
    let dtt = dtheta.dot(n);
    let dtb = dtheta - n * dtt;
    load.normal -= kbn * sec.area * dn;
    load.shear -= ds * (kbs * sec.area);
    load.twist -= kbs * sec.polar * dtt;
    load.bend -= dtb * (kbn * sec.inertia);
    let s = stresses(p, sec, load);
    let failure = if s.sigma >= p.pb_ten {
        Some(Failure::Tension)
    } else if s.tau >= s.shear_strength {
        Some(Failure::Shear)
    } else {
        None
    };
    if failure.is_some() {
        *load = BondLoad::default();
    }
    failure
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::BondStiffness;

    /// PHYSICS.md §3.9 test 5: τ̄_c = 1e5 + 5e4·tan 30° under a 5e4 Pa compressive stress.
    #[test]
    fn shear_strength_rises_under_compression() {
        let p = BondParams {
            stiffness: BondStiffness::Fixed { pb_kn: 1e10, pb_ks: 1e10 },
            pb_rmul: 1.0,
            pb_mcf: 1.0,
            pb_ten: 1e9,
            pb_coh: 1e5,
            pb_fa: 30f64.to_radians(),
        };
        let sec = p.section(5e-3, 5e-3);
        let load = BondLoad { normal: 5e4 * sec.area, ..Default::default() };
        let s = stresses(&p, &sec, &load);
        assert!((s.shear_strength - 1.288675e5).abs() < 1.0, "{}", s.shear_strength);
        assert!((s.sigma + 5e4).abs() < 1e-6);
    }

    #[test]
    fn section_of_five_millimetre_balls() {
        let p = BondParams {
            stiffness: BondStiffness::Deformability { pb_emod: 1e8, pb_kratio: 1.0 },
            pb_rmul: 1.0,
            pb_mcf: 1.0,
            pb_ten: 0.0,
            pb_coh: 0.0,
            pb_fa: 0.0,
        };
        let s = p.section(5e-3, 5e-3);
        assert!((s.area - 7.85398e-5).abs() < 1e-10);
        assert!((s.inertia - 4.90874e-10).abs() < 1e-15);
        assert!((s.polar - 9.81748e-10).abs() < 1e-15);
        let (kn, _) = p.stiffness_for(5e-3, 5e-3);
        assert!((kn - 1e10).abs() < 1e-3);
        assert!((kn * s.area - 7.85398e5).abs() < 1.0);
    }
}
