//! Leapfrog (centred differences, PHYSICS.md §4.1–§4.2) with PFC local damping: spheres
//! (gathering their loads in the same pass) and capsules (with the rotation of an
//! axisymmetric body, §6.5).

use crate::body::{Capsules, Spheres};
use crate::motion::gather::SphereLoads;
use glam::DVec3;
use rayon::prelude::*;

/// What the motion update saw, reduced deterministically (max, ties to the lower slot).
#[derive(Clone, Copy, Debug)]
pub struct MotionStats {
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
    // without branches: the signs of velocity components are a coin toss in a moving bed
    #[inline]
    fn sgn(x: f64) -> f64 {
        ((x > 0.0) as i8 - (x < 0.0) as i8) as f64
    }
    DVec3::new(
        f.x - alpha * f.x.abs() * sgn(v.x),
        f.y - alpha * f.y.abs() * sgn(v.y),
        f.z - alpha * f.z.abs() * sgn(v.z),
    )
}

/// Per-step inputs of the sphere update.
#[derive(Clone, Copy)]
pub struct SphereStep<'a> {
    pub dt: f64,
    pub gravity: DVec3,
    /// Local damping α per material.
    pub damping: &'a [f64],
    /// Compute Σ|F_c| + |m g| + |F_applied| per sphere into `applied_sum`.
    pub track: bool,
    /// Store each sphere's unbalanced force and moment (`Spheres::force`, `torque`), which
    /// only outputs and the equilibrium ratios read.
    pub keep: bool,
}

/// Spheres per task of the sphere update: long enough that a task's loop runs on plain
/// slices, short enough to balance two or more threads.
const SPHERES_PER_CHUNK: usize = 1024;

/// Gathers forces, damps and advances every sphere one step.
pub fn spheres(
    s: &mut Spheres,
    loads: SphereLoads<'_>,
    step: SphereStep<'_>,
    applied_sum: &mut Vec<f64>,
) -> MotionStats {
    let SphereStep { dt, gravity: g, damping, track, keep } = step;
    let n = s.len();
    let (mass, inertia, material, fixity, applied, at_build) =
        (&s.mass, &s.inertia, &s.material, &s.fixity, &s.applied_force, &s.position_at_build);
    applied_sum.resize(n, 0.0);
    const C: usize = SPHERES_PER_CHUNK;
    (
        s.position.par_chunks_mut(C),
        s.velocity.par_chunks_mut(C),
        s.spin.par_chunks_mut(C),
        s.force.par_chunks_mut(C),
        s.torque.par_chunks_mut(C),
        applied_sum.par_chunks_mut(C),
    )
        .into_par_iter()
        .enumerate()
        .map(|(c, (x, v, om, force, torque, applied_sum))| {
            let base = c * C;
            let r = base..base + x.len();
            let (mass, inertia, material, fixity, applied, at_build) = (
                &mass[r.clone()],
                &inertia[r.clone()],
                &material[r.clone()],
                &fixity[r.clone()],
                &applied[r.clone()],
                &at_build[r],
            );
            // folded in slot order: the outcome of merging one sphere at a time
            let mut stats = MotionStats::NONE;
            for i in 0..x.len() {
                let k = base + i;
                let m = mass[i];
                let mut f = m * g + applied[i];
                let mut t = DVec3::ZERO;
                let fsum = loads.gather(k, track, &mut f, &mut t);
                if keep {
                    force[i] = f;
                    torque[i] = t;
                }
                if track {
                    applied_sum[i] = fsum + (m * g).length() + applied[i].length();
                }
                let alpha = damping[material[i] as usize];
                let fix = fixity[i];
                // α = 0 leaves the loads as they are (F − 0·|F|·sign v = F for finite F)
                let damp = |f: DVec3, v: DVec3| if alpha == 0.0 { f } else { locally_damped(f, v, alpha) };
                if fix & 1 == 0 {
                    v[i] += damp(f, v[i]) * (dt / m);
                }
                if fix & 2 == 0 {
                    om[i] += damp(t, om[i]) * (dt / inertia[i]);
                }
                x[i] += v[i] * dt;
                let (xi, vi, wi) = (x[i], v[i], om[i]);
                // one test for nine numbers: a sum is finite only if every term is (∞ − ∞ is
                // NaN); it also flags terms near 1e307 whose sum overflows, long past the
                // speed guard
                let finite = (xi.element_sum() + vi.element_sum() + wi.element_sum()).is_finite();
                let speed_sq = if finite { vi.length_squared() } else { -1.0 };
                stats.max_displacement_sq =
                    stats.max_displacement_sq.max((xi - at_build[i]).length_squared());
                if speed_sq > stats.max_speed_sq || (speed_sq == stats.max_speed_sq && k < stats.fastest) {
                    stats.max_speed_sq = speed_sq;
                    stats.fastest = k;
                }
                if !finite && stats.non_finite.is_none() {
                    stats.non_finite = Some(k);
                }
            }
            stats
        })
        .reduce(|| MotionStats::NONE, MotionStats::merge)
}

/// What the capsule motion update saw.
pub struct CapsuleMotion {
    /// Largest displacement of any axis point since the last rebuild.
    pub max_displacement: f64,
    pub max_speed_sq: f64,
    /// The fastest capsule (`usize::MAX` when there are none).
    pub fastest: usize,
    /// First capsule with a non-finite state, if any.
    pub non_finite: Option<usize>,
}

/// Local damping, translation leapfrog and the rotation leapfrog of §6.5 for every capsule.
pub fn capsules(caps: &mut Capsules, damping: &[f64], dt: f64) -> CapsuleMotion {
    let mut m =
        CapsuleMotion { max_displacement: 0.0, max_speed_sq: 0.0, fastest: usize::MAX, non_finite: None };
    for c in 0..caps.len() {
        let alpha = damping[caps.material[c] as usize];
        let f = locally_damped(caps.force[c], caps.velocity[c], alpha);
        // in the piece's principal frame (body::capsules::damped_torque says why)
        let t =
            crate::body::capsules::damped_torque(caps.orientation[c], caps.torque[c], caps.spin[c], alpha);
        caps.velocity[c] += f * (dt / caps.mass[c]);
        caps.position[c] += caps.velocity[c] * dt;
        let (q, l, om) = crate::body::capsules::leapfrog_rotation(
            caps.orientation[c],
            caps.angular_momentum[c],
            t,
            caps.inertia_transverse[c],
            caps.inertia_axial[c],
            dt,
        );
        caps.orientation[c] = q;
        caps.angular_momentum[c] = l;
        caps.spin[c] = om;
        let moved = (caps.position[c] - caps.position_at_build[c]).length()
            + caps.half_length[c] * (caps.axis(c) - caps.axis_at_build[c]).length();
        m.max_displacement = m.max_displacement.max(moved);
        let finite =
            caps.position[c].is_finite() && caps.velocity[c].is_finite() && om.is_finite() && q.is_finite();
        if !finite && m.non_finite.is_none() {
            m.non_finite = Some(c);
        }
        let v2 = caps.velocity[c].length_squared();
        if v2 > m.max_speed_sq || m.fastest == usize::MAX && v2 == m.max_speed_sq {
            m.max_speed_sq = v2;
            m.fastest = c;
        }
    }
    m
}
