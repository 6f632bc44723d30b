//! Law of motion: gather contact forces per body in a fixed order, PFC local damping,
//! leapfrog (centred differences, PHYSICS.md §4.1–§4.2), and the automatic timestep (§4.3).

use crate::law::linear::damped_stiffness;
use crate::world::World;
use glam::DVec3;
use rayon::prelude::*;

/// What the motion update saw, reduced deterministically (max, ties to the lower slot).
#[derive(Clone, Copy, Debug)]
pub(crate) struct MotionStats {
    pub max_displacement_sq: f64,
    pub max_speed_sq: f64,
    pub fastest: usize,
    /// Lowest slot with a non-finite state, if any.
    pub non_finite: Option<usize>,
}

impl MotionStats {
    const NONE: Self =
        Self { max_displacement_sq: 0.0, max_speed_sq: -1.0, fastest: usize::MAX, non_finite: None };

    fn merge(a: Self, b: Self) -> Self {
        let (max_speed_sq, fastest) = if b.max_speed_sq > a.max_speed_sq
            || (b.max_speed_sq == a.max_speed_sq && b.fastest < a.fastest)
        {
            (b.max_speed_sq, b.fastest)
        } else {
            (a.max_speed_sq, a.fastest)
        };
        let non_finite = match (a.non_finite, b.non_finite) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, y) => x.or(y),
        };
        Self {
            max_displacement_sq: a.max_displacement_sq.max(b.max_displacement_sq),
            max_speed_sq,
            fastest,
            non_finite,
        }
    }
}

/// PFC local damping of one generalized force: `F_i − α|F_i| sign(v_i)`, sign(0) = 0.
#[inline]
pub fn locally_damped(f: DVec3, v: DVec3, alpha: f64) -> DVec3 {
    #[inline]
    fn sgn(x: f64) -> f64 {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    }
    DVec3::new(
        f.x - alpha * f.x.abs() * sgn(v.x),
        f.y - alpha * f.y.abs() * sgn(v.y),
        f.z - alpha * f.z.abs() * sgn(v.z),
    )
}

/// Gathers forces, damps and advances every sphere one step.
pub(crate) fn advance(w: &mut World) -> MotionStats {
    let dt = w.dt;
    let g = w.settings.gravity;
    let track = w.track_equilibrium;
    let n = w.spheres.len();
    let pairs = &w.pairs.out;
    let adj = &w.adjacency;
    let wc = &w.wall_contacts;
    let cs = &w.capsule_contacts.spheres;
    let damping = &w.damping_of_material;
    let s = &mut w.spheres;
    let (mass, inertia, material, fixity, applied, at_build) =
        (&s.mass, &s.inertia, &s.material, &s.fixity, &s.applied_force, &s.position_at_build);
    w.applied_sum.resize(n, 0.0);
    let stats =
        (&mut s.position, &mut s.velocity, &mut s.spin, &mut s.force, &mut s.torque, &mut w.applied_sum)
            .into_par_iter()
            .enumerate()
            .map(|(k, (x, v, om, force, torque, applied_sum))| {
                let m = mass[k];
                let mut f = m * g + applied[k];
                let mut t = DVec3::ZERO;
                let mut fsum = 0.0;
                for &e in adj.of(k) {
                    let o = &pairs[(e >> 1) as usize];
                    let fc = if e & 1 == 1 { o.force2 } else { -o.force2 };
                    f += fc;
                    t += if e & 1 == 1 { o.torque2 } else { o.torque1 };
                    if track {
                        fsum += fc.length();
                    }
                }
                for c in wc.start[k] as usize..wc.start[k + 1] as usize {
                    let o = &wc.out[c];
                    f -= o.force2;
                    t += o.torque1;
                    if track {
                        fsum += o.force2.length();
                    }
                }
                if !cs.start.is_empty() {
                    for c in cs.start[k] as usize..cs.start[k + 1] as usize {
                        let o = &cs.out[c];
                        f += o.force2;
                        t += o.torque2;
                        if track {
                            fsum += o.force2.length();
                        }
                    }
                }
                *force = f;
                *torque = t;
                if track {
                    *applied_sum = fsum + (m * g).length() + applied[k].length();
                }
                let alpha = damping[material[k] as usize];
                let fix = fixity[k];
                if fix & 1 == 0 {
                    *v += locally_damped(f, *v, alpha) * (dt / m);
                }
                if fix & 2 == 0 {
                    *om += locally_damped(t, *om, alpha) * (dt / inertia[k]);
                }
                *x += *v * dt;
                let speed_sq = v.length_squared();
                let finite = x.is_finite() && v.is_finite() && om.is_finite();
                MotionStats {
                    max_displacement_sq: (*x - at_build[k]).length_squared(),
                    max_speed_sq: if finite { speed_sq } else { -1.0 },
                    fastest: k,
                    non_finite: (!finite).then_some(k),
                }
            })
            .reduce(|| MotionStats::NONE, MotionStats::merge);
    stats
}

/// The stiffness-based critical timestep before the safety factor, and the body that
/// limits it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticalStep {
    pub dt: f64,
    /// Slot of the limiting sphere (`usize::MAX` when there are none).
    pub slot: usize,
}

/// PFC-style estimate (PHYSICS.md §4.3): per body √(m/k_t) and √(I/k_r) with the
/// stiffnesses of its active contacts summed (dashpot penalty included, bonds added):
/// `k_t = Σ(k_n + k_s)`, `k_r = Σ k_s R² (+ bond k̄_s J̄ + k̄_n Ī)`, since only shear springs
/// and bond moments resist a sphere's spin.
/// A body without contacts is taken to touch one body of its own kind through its
/// stiffest model, so a loose cloud still gets a safe step.
pub fn critical_timestep(w: &World) -> CriticalStep {
    critical_timestep_with(w, &mut Vec::new(), &mut Vec::new(), &mut Vec::new())
}

/// `critical_timestep` with caller-owned scratch buffers (no allocation in the step loop).
/// Contacts count when they touch now (gap ≤ rgap, or bonded), so the estimate is right
/// before the first force evaluation too.
pub(crate) fn critical_timestep_with(
    w: &World,
    kt: &mut Vec<f64>,
    kr: &mut Vec<f64>,
    capsule_k: &mut Vec<[f64; 3]>,
) -> CriticalStep {
    let s = &w.spheres;
    let n = s.len();
    kt.clear();
    kt.resize(n, 0.0);
    kr.clear();
    kr.resize(n, 0.0);
    let mats = &w.materials;
    // (translational, shear) effective stiffness of a linear contact
    let lin_k = |model: u16, r1: f64, r2: f64| {
        let lp = &mats.model(model).linear;
        let (kn, ks) = lp.stiffness_for(r1, r2);
        let ks = damped_stiffness(ks, lp.dp_sratio);
        (damped_stiffness(kn, lp.dp_nratio) + ks, ks)
    };
    for k in 0..w.pairs.len() {
        let (i, j) = (w.pairs.end1[k] as usize, w.pairs.end2[k] as usize);
        let gap = (s.position[j] - s.position[i]).length() - s.radius[i] - s.radius[j];
        let bonded = w.pairs.bond[k] != crate::contact::NO_BOND
            && w.bonds.status[w.pairs.bond[k] as usize] == crate::bonds::BondStatus::Bonded;
        if gap > mats.model(w.pairs.model[k]).linear.rgap && !bonded {
            continue;
        }
        let (k_lin, k_shear) = lin_k(w.pairs.model[k], s.radius[i], s.radius[j]);
        for (b, r) in [(i, s.radius[i]), (j, s.radius[j])] {
            kt[b] += k_lin;
            kr[b] += k_shear * r * r;
        }
    }
    for k in 0..w.bonds.len() {
        if w.bonds.status[k] != crate::bonds::BondStatus::Bonded {
            continue;
        }
        let (i, j) = (w.bonds.end1[k] as usize, w.bonds.end2[k] as usize);
        let p = mats.model(w.bonds.model[k]).bond.expect("bonded model");
        let (kbn, kbs) = p.stiffness_for(s.radius[i], s.radius[j]);
        let sec = p.section(s.radius[i], s.radius[j]);
        let k_t = (kbn + kbs) * sec.area;
        let k_rot = kbs * sec.polar + kbn * sec.inertia;
        for (b, r) in [(i, s.radius[i]), (j, s.radius[j])] {
            kt[b] += k_t;
            kr[b] += kbs * sec.area * r * r + k_rot;
        }
    }
    let wc = &w.wall_contacts;
    for c in 0..wc.len() {
        let b = wc.sphere[c] as usize;
        let touching = crate::forces::wall_contacts_now(w, c) as f64;
        if touching > 0.0 {
            let (k_lin, k_shear) = lin_k(wc.model[c], s.radius[b], f64::INFINITY);
            kt[b] += touching * k_lin;
            kr[b] += touching * k_shear * s.radius[b] * s.radius[b];
        }
    }
    let capsule_dt = crate::capsule_forces::critical_timestep(w, kt, kr, capsule_k);
    let mut best = CriticalStep { dt: capsule_dt, slot: usize::MAX };
    for b in 0..n {
        let (mut t, mut r) = (kt[b], kr[b]);
        if t == 0.0 {
            let own = mats.model_index(s.material[b], s.material[b]);
            let stiffest = mats
                .models()
                .iter()
                .enumerate()
                .filter(|(i, _)| own.is_none() || Some(*i as u16) == own)
                .map(|(i, _)| lin_k(i as u16, s.radius[b], s.radius[b]))
                .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
            t = stiffest.0;
            r = stiffest.1 * s.radius[b] * s.radius[b];
        }
        if t <= 0.0 {
            continue;
        }
        let dt_b =
            (s.mass[b] / t).sqrt().min(if r > 0.0 { (s.inertia[b] / r).sqrt() } else { f64::INFINITY });
        if dt_b < best.dt {
            best = CriticalStep { dt: dt_b, slot: b };
        }
    }
    best
}
