//! Capsule (crop residue) contacts and motion: geometry per contact (PHYSICS.md §6.3),
//! the linear law, the gather per capsule in list order, and the rigid-body leapfrog
//! (§6.5). Capsule–sphere forces reach the spheres through the sphere gather in
//! `integrate.rs` (the list is sorted by sphere), so the results stay bit-identical for
//! any thread count.

use crate::body::mesh::{Feature, FeatureKey};
use crate::body::segment::{
    any_perpendicular, closest_on_segment, closest_segment_triangle, closest_segments,
};
use crate::body::{Wall, WallShape};
use crate::contact::capsule::{CapsuleWallHistory, END_P, END_Q, INTERIOR, MAX_CAPSULE_WALL_CONTACTS};
use crate::contact::{PairOut, WallSlot, MAX_WALL_CONTACTS};
use crate::forces::{split_increment, wall_hits, WallHit};
use crate::integrate::locally_damped;
use crate::law::carry_with_plane;
use crate::law::linear::{self, Increments};
use crate::material::LinearParams;
use crate::world::World;
use glam::DVec3;
use rayon::prelude::*;

/// Contact geometry handed to the law: unit normal from end 1 to end 2, gap, contact point.
#[derive(Clone, Copy)]
struct Touch {
    normal: DVec3,
    gap: f64,
    point: DVec3,
}

/// One linear contact step on a slot with its own stored normal (capsule contacts).
/// `u_rel`: velocity of end 2 minus end 1 at the contact point; `spin_sum`: ω₁ + ω₂.
/// Returns the force on end 2.
#[inline]
#[allow(clippy::too_many_arguments)]
fn linear_step(
    lp: &LinearParams,
    r1: f64,
    r2: f64,
    inertial_mass: f64,
    t: &Touch,
    u_rel: DVec3,
    spin_sum: DVec3,
    dt: f64,
    slot: &mut WallSlot,
) -> DVec3 {
    let just_activated = !slot.history.active;
    if !just_activated {
        let spin_angle = 0.5 * spin_sum.dot(t.normal) * dt;
        slot.history.linear.shear =
            carry_with_plane(slot.history.linear.shear, slot.normal_prev, t.normal, spin_angle);
    }
    let (dn, ds) = split_increment(u_rel, t.normal, dt);
    let (kn, ks) = lp.stiffness_for(r1, r2);
    let inc = Increments { overlap: lp.rgap - t.gap, dn, ds, dt };
    let f = linear::update(lp, kn, ks, inertial_mass, &inc, just_activated, false, &mut slot.history.linear);
    slot.normal_prev = t.normal;
    slot.history.active = true;
    t.normal * f.normal + f.shear
}

#[inline]
fn open(slot: &mut WallSlot, out: &mut PairOut) {
    if slot.history.active {
        *slot = WallSlot::default();
        *out = PairOut::default();
    }
}

/// Geometry of capsule `(p, q, r)` against sphere `(x, rs)`: capsule = end 1.
#[inline]
fn capsule_sphere_touch(p: DVec3, q: DVec3, r: f64, x: DVec3, rs: f64) -> Touch {
    let (_, on) = closest_on_segment(x, p, q);
    let d = x - on;
    let dist = d.length();
    let normal = if dist > 1e-12 * r { d / dist } else { any_perpendicular(q - p) };
    let gap = dist - r - rs;
    Touch { normal, gap, point: on + normal * (r + 0.5 * gap) }
}

/// Geometry of two capsules: capsule a = end 1.
#[inline]
fn capsule_pair_touch(
    pa: DVec3,
    qa: DVec3,
    ra: f64,
    ca: DVec3,
    pb: DVec3,
    qb: DVec3,
    rb: f64,
    cb: DVec3,
) -> Touch {
    let (_, _, x, y) = closest_segments(pa, qa, pb, qb);
    let d = y - x;
    let dist = d.length();
    let normal = if dist > 1e-12 * ra.min(rb) {
        d / dist
    } else {
        // axes cross: the normal of both axes, towards b
        let n = (qa - pa).cross(qb - pb);
        let n = if n.length_squared() > 0.0 { n.normalize() } else { any_perpendicular(qa - pa) };
        if n.dot(cb - ca) < 0.0 {
            -n
        } else {
            n
        }
    };
    let gap = dist - ra - rb;
    Touch { normal, gap, point: x + normal * (ra + 0.5 * gap) }
}

/// One contact of a capsule with a wall: the capsule part, the wall feature, the normal
/// (capsule → wall), the distance from the axis point to the surface, the axis point.
#[derive(Clone, Copy, Default)]
struct CapsuleWallHit {
    part: u8,
    key: FeatureKey,
    normal: DVec3,
    distance: f64,
    axis_point: DVec3,
}

/// The contacts of a capsule with a wall (PHYSICS.md §6.3): each end sphere as a sphere
/// (feature-suppressed on meshes), plus for meshes one interior contact where the open
/// segment is closest to an edge or vertex not already touched by an end. Returns the
/// count and whether the axis pierced a triangle.
fn capsule_wall_hits(
    wl: &Wall,
    p: DVec3,
    q: DVec3,
    r: f64,
    centre: DVec3,
    rgap: f64,
    tris: &[u32],
    out: &mut [CapsuleWallHit; MAX_CAPSULE_WALL_CONTACTS],
) -> (usize, bool) {
    let mut n = 0;
    /// Adds a hit; beyond the capacity the farthest gives way.
    fn push(out: &mut [CapsuleWallHit; MAX_CAPSULE_WALL_CONTACTS], h: CapsuleWallHit, n: &mut usize) {
        if *n < MAX_CAPSULE_WALL_CONTACTS {
            out[*n] = h;
            *n += 1;
        } else if let Some(far) = (0..*n).max_by(|&i, &j| out[i].distance.total_cmp(&out[j].distance)) {
            if h.distance < out[far].distance {
                out[far] = h;
            }
        }
    }
    let mut ends = [WallHit::default(); MAX_WALL_CONTACTS];
    for (part, x) in [(END_P, p), (END_Q, q)] {
        let k = wall_hits(wl, x, r, rgap, tris, &mut ends);
        for h in &ends[..k] {
            push(
                out,
                CapsuleWallHit { part, key: h.key, normal: h.normal, distance: h.distance, axis_point: x },
                &mut n,
            );
        }
    }
    let WallShape::Mesh(m) = &wl.shape else {
        return (n, false);
    };
    let (pl, ql) = (m.to_local(p), m.to_local(q));
    let mut best: Option<(FeatureKey, crate::body::segment::SegmentTriangle)> = None;
    for &t in tris {
        let [a, b, c] = m.data.triangle(t);
        let st = closest_segment_triangle(pl, ql, a, b, c);
        if st.pierces {
            // deep penetration: push the capsule back to the side of its centre
            let nt = (b - a).cross(c - a).normalize();
            // (a centre exactly on the plane counts as in front of it)
            let front = if nt.dot(m.to_local(centre) - a) < 0.0 { -1.0 } else { 1.0 };
            let back = if nt.dot(pl - a) * front < 0.0 { pl } else { ql };
            let depth = (nt.dot(back - a)).abs();
            let normal = -(m.rotation * (nt * front));
            let hit = CapsuleWallHit {
                part: INTERIOR,
                key: FeatureKey::of(Feature::Face, t, m.data.triangles[t as usize]),
                normal,
                distance: -depth,
                axis_point: m.to_world(st.on_segment),
            };
            push(out, hit, &mut n);
            return (n, true);
        }
        if st.feature == Feature::Face || st.t <= 1e-9 || st.t >= 1.0 - 1e-9 || st.distance - r > rgap {
            continue;
        }
        if best.as_ref().map_or(true, |(_, b)| st.distance < b.distance) {
            best = Some((FeatureKey::of(st.feature, t, m.data.triangles[t as usize]), st));
        }
    }
    if let Some((key, st)) = best {
        let tris_of = |t: u32| m.data.triangles[t as usize];
        let covered = out[..n].iter().any(|h| h.key == key || key.covered_by(h.key, tris_of));
        if !covered && st.distance > 1e-12 * r {
            let a = m.to_world(st.on_segment);
            let b = m.to_world(st.on_triangle);
            push(
                out,
                CapsuleWallHit {
                    part: INTERIOR,
                    key,
                    normal: (b - a) / st.distance,
                    distance: st.distance,
                    axis_point: a,
                },
                &mut n,
            );
        }
    }
    (n, false)
}

/// How many contacts capsule-wall entry `e` has at the current positions (timestep).
fn capsule_wall_contacts_now(w: &World, e: usize) -> usize {
    let cw = &w.capsule_contacts.walls;
    let c = cw.capsule[e] as usize;
    let caps = &w.capsules;
    let (p, q) = caps.ends(c);
    let rgap = w.materials.model(cw.model[e]).linear.rgap;
    let tris = &cw.tris[cw.tri_start[e] as usize..cw.tri_start[e + 1] as usize];
    let mut hits = [CapsuleWallHit::default(); MAX_CAPSULE_WALL_CONTACTS];
    capsule_wall_hits(
        &w.walls[cw.wall[e] as usize],
        p,
        q,
        caps.radius[c],
        caps.position[c],
        rgap,
        tris,
        &mut hits,
    )
    .0
}

/// Evaluates every capsule contact and gathers the capsule forces; adds the capsule-wall
/// loads to the walls (after the sphere-wall loads, which zero them).
pub(crate) fn evaluate(w: &mut World) {
    if w.capsules.is_empty() {
        return;
    }
    let caps = &w.capsules;
    let s = &w.spheres;
    let materials = &w.materials;
    let walls = &w.walls;
    let dt = w.dt;
    let cc = &mut w.capsule_contacts;

    let l = &mut cc.spheres;
    let (cap, sph, model) = (&l.capsule, &l.sphere, &l.model);
    (&mut l.history, &mut l.out).into_par_iter().enumerate().for_each(|(k, (slot, out))| {
        let (c, j) = (cap[k] as usize, sph[k] as usize);
        let lp = &materials.model(model[k]).linear;
        let (p, q) = caps.ends(c);
        let (r, xs, rs) = (caps.radius[c], s.position[j], s.radius[j]);
        let t = capsule_sphere_touch(p, q, r, xs, rs);
        if t.gap > lp.rgap {
            open(slot, out);
            return;
        }
        let u1 = caps.velocity_at(c, t.point);
        let u2 = s.velocity[j] + s.spin[j].cross(t.point - xs);
        let (m1, m2) = (caps.mass[c], s.mass[j]);
        let f2 = linear_step(lp, r, rs, m1 * m2 / (m1 + m2), &t, u2 - u1, caps.spin[c] + s.spin[j], dt, slot);
        *out = PairOut {
            force2: f2,
            torque1: (t.point - caps.position[c]).cross(-f2),
            torque2: (t.point - xs).cross(f2),
        };
    });

    let l = &mut cc.pairs;
    let (ea, eb, model) = (&l.a, &l.b, &l.model);
    (&mut l.history, &mut l.out).into_par_iter().enumerate().for_each(|(k, (slot, out))| {
        let (a, b) = (ea[k] as usize, eb[k] as usize);
        let lp = &materials.model(model[k]).linear;
        let (pa, qa) = caps.ends(a);
        let (pb, qb) = caps.ends(b);
        let (ra, rb) = (caps.radius[a], caps.radius[b]);
        let t = capsule_pair_touch(pa, qa, ra, caps.position[a], pb, qb, rb, caps.position[b]);
        if t.gap > lp.rgap {
            open(slot, out);
            return;
        }
        let u1 = caps.velocity_at(a, t.point);
        let u2 = caps.velocity_at(b, t.point);
        let (m1, m2) = (caps.mass[a], caps.mass[b]);
        let f2 =
            linear_step(lp, ra, rb, m1 * m2 / (m1 + m2), &t, u2 - u1, caps.spin[a] + caps.spin[b], dt, slot);
        *out = PairOut {
            force2: f2,
            torque1: (t.point - caps.position[a]).cross(-f2),
            torque2: (t.point - caps.position[b]).cross(f2),
        };
    });

    let l = &mut cc.walls;
    let (cap, wall, model, tri_start, tris) = (&l.capsule, &l.wall, &l.model, &l.tri_start, &l.tris);
    let piercings: u64 = (&mut l.history, &mut l.out)
        .into_par_iter()
        .enumerate()
        .map(|(k, (hist, out))| {
            let c = cap[k] as usize;
            let wl = &walls[wall[k] as usize];
            let lp = &materials.model(model[k]).linear;
            let (p, q) = caps.ends(c);
            let (r, xc) = (caps.radius[c], caps.position[c]);
            let mut hits = [CapsuleWallHit::default(); MAX_CAPSULE_WALL_CONTACTS];
            let list = &tris[tri_start[k] as usize..tri_start[k + 1] as usize];
            let (n, pierced) = capsule_wall_hits(wl, p, q, r, xc, lp.rgap, list, &mut hits);
            if n == 0 {
                if hist.count > 0 {
                    *hist = CapsuleWallHistory::default();
                    *out = PairOut::default();
                }
                return pierced as u64;
            }
            let old = *hist;
            let mut new = CapsuleWallHistory { count: n as u8, ..Default::default() };
            let (mut force, mut torque, mut moment) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
            for (h, hit) in hits[..n].iter().enumerate() {
                let same =
                    (0..old.count as usize).find(|&o| old.keys[o] == hit.key && old.parts[o] == hit.part);
                // a single contact of this part moving to a neighbouring feature keeps its history
                let moved = || {
                    let mut of_part = (0..old.count as usize).filter(|&o| old.parts[o] == hit.part);
                    let first = of_part.next();
                    let single_now = hits[..n].iter().filter(|x| x.part == hit.part).count() == 1;
                    first.filter(|_| of_part.next().is_none() && single_now)
                };
                let mut slot = match same.or_else(moved) {
                    Some(o) => old.slots[o],
                    None => WallSlot::default(),
                };
                let gap = hit.distance - r;
                let t =
                    Touch { normal: hit.normal, gap, point: hit.axis_point + hit.normal * (r + 0.5 * gap) };
                let u1 = caps.velocity_at(c, t.point);
                let u2 = wl.velocity_at(t.point);
                let f2 = linear_step(
                    lp,
                    r,
                    f64::INFINITY,
                    caps.mass[c],
                    &t,
                    u2 - u1,
                    caps.spin[c] + wl.spin,
                    dt,
                    &mut slot,
                );
                force += f2;
                torque += (t.point - xc).cross(-f2);
                moment += (t.point - wl.center_of_rotation).cross(f2);
                new.parts[h] = hit.part;
                new.keys[h] = hit.key;
                new.slots[h] = slot;
            }
            *hist = new;
            *out = PairOut { force2: force, torque1: torque, torque2: moment };
            pierced as u64
        })
        .sum();
    cc.piercings += piercings;

    // gather per capsule, in list order
    let caps = &mut w.capsules;
    let g = w.settings.gravity;
    for c in 0..caps.len() {
        caps.force[c] = caps.mass[c] * g;
        caps.torque[c] = DVec3::ZERO;
    }
    let l = &cc.spheres;
    for k in 0..l.capsule.len() {
        let c = l.capsule[k] as usize;
        caps.force[c] -= l.out[k].force2;
        caps.torque[c] += l.out[k].torque1;
    }
    let l = &cc.pairs;
    for k in 0..l.a.len() {
        let (a, b) = (l.a[k] as usize, l.b[k] as usize);
        caps.force[a] -= l.out[k].force2;
        caps.torque[a] += l.out[k].torque1;
        caps.force[b] += l.out[k].force2;
        caps.torque[b] += l.out[k].torque2;
    }
    let l = &cc.walls;
    for k in 0..l.capsule.len() {
        if l.history[k].count == 0 {
            continue;
        }
        let c = l.capsule[k] as usize;
        caps.force[c] -= l.out[k].force2;
        caps.torque[c] += l.out[k].torque1;
        let wl = &mut w.walls[l.wall[k] as usize];
        wl.force += l.out[k].force2;
        wl.moment += l.out[k].torque2;
    }
}

/// What the capsule motion update saw.
pub(crate) struct CapsuleMotion {
    /// Largest displacement of any axis point since the last rebuild.
    pub max_displacement: f64,
    pub max_speed_sq: f64,
    /// First capsule with a non-finite state, if any.
    pub non_finite: Option<usize>,
}

/// Local damping, translation leapfrog and the rotation leapfrog of §6.5 for every capsule.
pub(crate) fn advance(w: &mut World) -> CapsuleMotion {
    let dt = w.dt;
    let caps = &mut w.capsules;
    let damping = &w.damping_of_material;
    let mut m = CapsuleMotion { max_displacement: 0.0, max_speed_sq: 0.0, non_finite: None };
    for c in 0..caps.len() {
        let alpha = damping[caps.material[c] as usize];
        let f = locally_damped(caps.force[c], caps.velocity[c], alpha);
        let t = locally_damped(caps.torque[c], caps.spin[c], alpha);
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
        m.max_speed_sq = m.max_speed_sq.max(caps.velocity[c].length_squared());
    }
    m
}

/// Critical timestep of the capsules (before the safety factor): translation √(m/Σk),
/// tumbling √(I_t/Σk·ℓ²) with ℓ the lever of each contact, axial spin √(I_a/Σk_s r²).
/// Also adds the capsule contacts to the spheres' stiffness sums `kt`, `kr`.
/// `sums` is scratch space (per capsule: translation, tumbling, axial stiffness sums).
pub(crate) fn critical_timestep(w: &World, kt: &mut [f64], kr: &mut [f64], sums: &mut Vec<[f64; 3]>) -> f64 {
    let caps = &w.capsules;
    if caps.is_empty() {
        return f64::INFINITY;
    }
    let mats = &w.materials;
    let lin_k = |model: u16, r1: f64, r2: f64| {
        let lp = &mats.model(model).linear;
        let (kn, ks) = lp.stiffness_for(r1, r2);
        let ks = crate::law::linear::damped_stiffness(ks, lp.dp_sratio);
        (crate::law::linear::damped_stiffness(kn, lp.dp_nratio) + ks, ks)
    };
    let nc = caps.len();
    sums.clear();
    sums.resize(nc, [0.0; 3]);
    let cc = &w.capsule_contacts;
    let s = &w.spheres;
    let l = &cc.spheres;
    for k in 0..l.capsule.len() {
        let (c, j) = (l.capsule[k] as usize, l.sphere[k] as usize);
        let (p, q) = caps.ends(c);
        let t = capsule_sphere_touch(p, q, caps.radius[c], s.position[j], s.radius[j]);
        if t.gap > mats.model(l.model[k]).linear.rgap {
            continue;
        }
        let (k_lin, k_sh) = lin_k(l.model[k], caps.radius[c], s.radius[j]);
        kt[j] += k_lin;
        kr[j] += k_sh * s.radius[j] * s.radius[j];
        sums[c][0] += k_lin;
        sums[c][1] += k_lin * (t.point - caps.position[c]).length_squared();
        sums[c][2] += k_sh * caps.radius[c] * caps.radius[c];
    }
    let l = &cc.pairs;
    for k in 0..l.a.len() {
        let (a, b) = (l.a[k] as usize, l.b[k] as usize);
        let (pa, qa) = caps.ends(a);
        let (pb, qb) = caps.ends(b);
        let t = capsule_pair_touch(
            pa,
            qa,
            caps.radius[a],
            caps.position[a],
            pb,
            qb,
            caps.radius[b],
            caps.position[b],
        );
        if t.gap > mats.model(l.model[k]).linear.rgap {
            continue;
        }
        let (k_lin, k_sh) = lin_k(l.model[k], caps.radius[a], caps.radius[b]);
        for c in [a, b] {
            sums[c][0] += k_lin;
            sums[c][1] += k_lin * (t.point - caps.position[c]).length_squared();
            sums[c][2] += k_sh * caps.radius[c] * caps.radius[c];
        }
    }
    let l = &cc.walls;
    for k in 0..l.capsule.len() {
        let c = l.capsule[k] as usize;
        let n = capsule_wall_contacts_now(w, k) as f64;
        if n > 0.0 {
            let (k_lin, k_sh) = lin_k(l.model[k], caps.radius[c], f64::INFINITY);
            let lever = caps.half_length[c] + caps.radius[c];
            sums[c][0] += n * k_lin;
            sums[c][1] += n * k_lin * lever * lever;
            sums[c][2] += n * k_sh * caps.radius[c] * caps.radius[c];
        }
    }
    let mut dt = f64::INFINITY;
    for c in 0..nc {
        let [mut t, mut r, mut a] = sums[c];
        if t == 0.0 {
            // a free capsule: as if touching one body of its own kind (as for spheres),
            // or, without such a model, through its material's stiffest model
            let m = caps.material[c];
            let (k_lin, k_sh) = match mats.model_index(m, m) {
                Some(own) => lin_k(own, caps.radius[c], caps.radius[c]),
                None => (0..mats.len() as u16)
                    .filter_map(|o| mats.model_index(m, o))
                    .map(|i| lin_k(i, caps.radius[c], caps.radius[c]))
                    .fold((0.0, 0.0), |x, y| if y.0 > x.0 { y } else { x }),
            };
            let lever = caps.half_length[c] + caps.radius[c];
            t = k_lin;
            r = k_lin * lever * lever;
            a = k_sh * caps.radius[c] * caps.radius[c];
        }
        if t > 0.0 {
            dt = dt.min((caps.mass[c] / t).sqrt());
        }
        if r > 0.0 {
            dt = dt.min((caps.inertia_transverse[c] / r).sqrt());
        }
        if a > 0.0 {
            dt = dt.min((caps.inertia_axial[c] / a).sqrt());
        }
    }
    dt
}
