//! Stalk outcomes after a pass (studies.md §3.8), as pure functions of positions, bonds
//! and contact forces, so each definition is tested on constructed cases.
//!
//! * **Fully cut**: the graph of a stalk's intact bonds has at least two components that
//!   each hold at least `cut_share` (default 20 %) of its particles.
//! * **Partially cut** (defined here; the thesis counts it in the field effectiveness but
//!   does not define it for the model): not fully cut, and at some cross-section
//!   perpendicular to the stalk's axis at least `partial_share` (default 50 %) of the
//!   bonds crossing it are broken. The axis is the stalk's current principal axis, the
//!   sections are taken every sphere radius along it, and a bond crosses a section when
//!   its two ends lie on either side.
//! * **Uncut**: neither.
//! * Sinkage (a): z_s − (lowest particle bottom), z_s the original surface; (b): the
//!   downward displacement of the lowest particle bottom from its first value.
//! * Supporting / intrusion force: the largest single contact force on a selected
//!   particle, and the largest resultant of all contact forces on one selected particle.

use glam::DVec3;

/// What a stalk is after the pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    FullyCut,
    PartiallyCut,
    Uncut,
}

impl Verdict {
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::FullyCut => "fully_cut",
            Verdict::PartiallyCut => "partially_cut",
            Verdict::Uncut => "uncut",
        }
    }
}

/// Sizes of the connected components of `n` particles joined by `edges` (local indices),
/// largest first.
pub fn component_sizes(n: usize, edges: impl IntoIterator<Item = (usize, usize)>) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut a: usize) -> usize {
        while p[a] != a {
            p[a] = p[p[a]];
            a = p[a];
        }
        a
    }
    for (a, b) in edges {
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut size = vec![0usize; n];
    for a in 0..n {
        let r = root(&mut parent, a);
        size[r] += 1;
    }
    let mut out: Vec<usize> = size.into_iter().filter(|&s| s > 0).collect();
    out.sort_unstable_by(|a, b| b.cmp(a));
    out
}

/// Fully cut: at least two components of ≥ `share` × `n` particles each.
pub fn is_fully_cut(sizes: &[usize], n: usize, share: f64) -> bool {
    sizes.iter().filter(|&&s| s as f64 >= share * n as f64).count() >= 2
}

/// The unit principal axis of `points` (largest eigenvector of their covariance, by power
/// iteration from `guess`).
pub fn principal_axis(points: &[DVec3], guess: DVec3) -> DVec3 {
    let n = points.len().max(1) as f64;
    let c = points.iter().copied().sum::<DVec3>() / n;
    let mut m = [[0.0; 3]; 3];
    for p in points {
        let d = (*p - c).to_array();
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += d[i] * d[j];
            }
        }
    }
    let mut v = guess.normalize_or(DVec3::X);
    for _ in 0..100 {
        let a = v.to_array();
        let w = DVec3::new(
            m[0][0] * a[0] + m[0][1] * a[1] + m[0][2] * a[2],
            m[1][0] * a[0] + m[1][1] * a[1] + m[1][2] * a[2],
            m[2][0] * a[0] + m[2][1] * a[1] + m[2][2] * a[2],
        );
        if w.length() == 0.0 {
            break;
        }
        v = w.normalize();
    }
    v
}

/// The worst cross-section: over sections every `step` along the axial coordinates, the
/// largest share of the bonds crossing a section that are broken. `bonds` are (axial
/// coordinate of end 1, of end 2, intact). Sections crossed by fewer than half as many
/// bonds as the median section are skipped: near the ends one or two bonds cross, and a
/// chipped end sphere would read as a section 100 % broken. Returns (section position,
/// broken share); (NaN, 0) without bonds.
pub fn worst_section(bonds: &[(f64, f64, bool)], step: f64) -> (f64, f64) {
    let lo = bonds.iter().map(|b| b.0.min(b.1)).fold(f64::INFINITY, f64::min);
    let hi = bonds.iter().map(|b| b.0.max(b.1)).fold(f64::NEG_INFINITY, f64::max);
    let mut best = (f64::NAN, 0.0);
    // NaN or an empty range / step: nothing to section
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater)
        || step.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
    {
        return best;
    }
    let sections = ((hi - lo) / step).ceil() as usize;
    let counts: Vec<(f64, usize, usize)> = (0..sections)
        .map(|k| {
            let s = lo + (k as f64 + 0.5) * step;
            let (mut total, mut broken) = (0usize, 0usize);
            for &(a, b, intact) in bonds {
                if a.min(b) < s && s < a.max(b) {
                    total += 1;
                    broken += usize::from(!intact);
                }
            }
            (s, total, broken)
        })
        .collect();
    let mut totals: Vec<usize> = counts.iter().map(|c| c.1).filter(|&t| t > 0).collect();
    totals.sort_unstable();
    let Some(&median) = totals.get(totals.len() / 2) else { return best };
    for &(s, total, broken) in &counts {
        if total > 0 && 2 * total >= median && broken as f64 / total as f64 > best.1 {
            best = (s, broken as f64 / total as f64);
        }
    }
    best
}

/// The verdict from the component sizes and the worst section's broken share.
pub fn verdict(sizes: &[usize], n: usize, cut_share: f64, worst_broken: f64, partial_share: f64) -> Verdict {
    if is_fully_cut(sizes, n, cut_share) {
        Verdict::FullyCut
    } else if worst_broken >= partial_share {
        Verdict::PartiallyCut
    } else {
        Verdict::Uncut
    }
}

/// Cutting effectiveness [%]: (simulation) fully cut / total, and (field, §3.2) fully +
/// partially cut / total.
pub fn effectiveness(verdicts: &[Verdict]) -> (f64, f64) {
    let n = verdicts.len().max(1) as f64;
    let full = verdicts.iter().filter(|v| **v == Verdict::FullyCut).count() as f64;
    let part = verdicts.iter().filter(|v| **v == Verdict::PartiallyCut).count() as f64;
    (100.0 * full / n, 100.0 * (full + part) / n)
}

/// Sinkage (a): how far the lowest particle bottom is below the original surface z_s.
pub fn sinkage_below_surface(surface: f64, lowest_bottom: f64) -> f64 {
    surface - lowest_bottom
}

/// Sinkage (b): downward displacement of the lowest particle bottom from its first value.
pub fn downward_displacement(first_lowest: f64, lowest_bottom: f64) -> f64 {
    first_lowest - lowest_bottom
}

/// One sample of a stalk for [`EventSinkage`].
#[derive(Clone, Copy, Debug)]
pub struct EventSample {
    pub time: f64,
    /// Sinkage (a) now, z_s − lowest particle bottom [m] (NaN without a surface).
    pub sinkage: f64,
    /// Sinkage (b) now, the drop of the lowest particle bottom from its first sample [m].
    pub drop: f64,
    /// A tool touches one of the stalk's particles.
    pub touched: bool,
    /// The stalk is first fully cut at this sample.
    pub cut: bool,
}

/// Sinkage during the cutting event (studies.md §3.8), both definitions, over a window of
/// samples: it opens at the first sample at which a tool touches the stalk and closes at
/// the sample at which the stalk is first fully cut (that sample included). A stalk never
/// cut closes it at the last sample a tool touched it; one cut without a tool contact
/// seen (between samples) has the window from its first sample to the cut. No window
/// (never touched, never cut): NaN. Samples after the window do not count, so the disc
/// carrying the pieces down its furrow after the cut is not in it.
#[derive(Clone, Copy, Debug)]
pub struct EventSinkage {
    first_time: Option<f64>,
    start: Option<f64>,
    end: Option<f64>,
    closed: bool,
    /// Maxima (sinkage, drop) over the window up to `end`.
    done: (f64, f64),
    /// Maxima since `end` (still open: inside the window if touched again or cut).
    pending: (f64, f64),
    /// Maxima since the first sample (for a cut with no contact seen).
    all: (f64, f64),
    at_cut: f64,
}

impl Default for EventSinkage {
    fn default() -> Self {
        let none = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        Self {
            first_time: None,
            start: None,
            end: None,
            closed: false,
            done: none,
            pending: none,
            all: none,
            at_cut: f64::NAN,
        }
    }
}

fn max2(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0.max(b.0), a.1.max(b.1))
}

fn finite_or_nan(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        f64::NAN
    }
}

impl EventSinkage {
    pub fn add(&mut self, s: EventSample) {
        if self.closed {
            return;
        }
        let now = (s.sinkage, s.drop);
        self.first_time.get_or_insert(s.time);
        self.all = max2(self.all, now);
        if self.start.is_none() && s.touched {
            self.start = Some(s.time);
        }
        if self.start.is_some() {
            self.pending = max2(self.pending, now);
            if s.touched || s.cut {
                self.done = max2(self.done, self.pending);
                self.pending = (f64::NEG_INFINITY, f64::NEG_INFINITY);
                self.end = Some(s.time);
            }
        }
        if s.cut {
            if self.start.is_none() {
                self.start = self.first_time;
                self.end = Some(s.time);
                self.done = self.all;
            }
            self.at_cut = s.sinkage;
            self.closed = true;
        }
    }

    /// The window [start, end] [s], `None` when there is none.
    pub fn window(&self) -> Option<(f64, f64)> {
        self.start.zip(self.end)
    }

    /// Sinkage (a) over the window: max of z_s − lowest particle bottom [m].
    pub fn sinkage(&self) -> f64 {
        if self.window().is_some() {
            finite_or_nan(self.done.0)
        } else {
            f64::NAN
        }
    }

    /// Sinkage (b) over the window: max drop of the lowest particle bottom from its first
    /// sample [m].
    pub fn drop(&self) -> f64 {
        if self.window().is_some() {
            finite_or_nan(self.done.1)
        } else {
            f64::NAN
        }
    }

    /// Sinkage (a) at the sample of the cut [m] (NaN when not cut).
    pub fn at_cut(&self) -> f64 {
        self.at_cut
    }
}

/// One contact's force: particle `a`, the other particle (`None`: a wall) and the force on
/// `b`'s side (on the wall for a wall contact), so `a` receives `−force`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    pub a: usize,
    pub b: Option<usize>,
    pub force: DVec3,
}

/// The two force measures of §3.8 over a set of particles.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ForceMaxima {
    /// Largest single contact force magnitude touching a selected particle [N].
    pub single: f64,
    /// Largest magnitude of the resultant contact force on one selected particle [N].
    pub resultant: f64,
}

/// Force maxima over the particles `selected` (of `n`) from `contacts`.
pub fn force_maxima(contacts: &[ContactForce], n: usize, selected: impl Fn(usize) -> bool) -> ForceMaxima {
    let mut sum = vec![DVec3::ZERO; n];
    let mut single: f64 = 0.0;
    for c in contacts {
        let hit_a = selected(c.a);
        let hit_b = c.b.is_some_and(&selected);
        if hit_a || hit_b {
            single = single.max(c.force.length());
        }
        sum[c.a] -= c.force;
        if let Some(b) = c.b {
            sum[b] += c.force;
        }
    }
    let resultant = (0..n).filter(|&k| selected(k)).map(|k| sum[k].length()).fold(0.0, f64::max);
    ForceMaxima { single, resultant }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of 10 particles: cutting one link in the middle gives two halves of 5
    /// (fully cut); two cuts at 3 and 7 give 3 + 4 + 3 (every piece ≥ 20 %: fully cut);
    /// a nick (a ladder with one rung's rail broken) leaves it connected (not cut).
    #[test]
    fn cut_detection_on_constructed_bond_graphs() {
        let chain = |cuts: &[usize]| -> Vec<(usize, usize)> {
            (0..9).filter(|k| !cuts.contains(k)).map(|k| (k, k + 1)).collect()
        };
        let one = component_sizes(10, chain(&[4]));
        assert_eq!(one, vec![5, 5]);
        assert!(is_fully_cut(&one, 10, 0.2));
        let two = component_sizes(10, chain(&[2, 6]));
        assert_eq!(two, vec![4, 3, 3]);
        assert!(is_fully_cut(&two, 10, 0.2));
        // a chip: one end particle off is 1 of 10 (< 20 %), not a cut
        let chip = component_sizes(10, chain(&[0]));
        assert_eq!(chip, vec![9, 1]);
        assert!(!is_fully_cut(&chip, 10, 0.2));
        // a ladder of two rails of 10 with rungs: breaking rail A's link 4–5 is a nick
        let mut ladder: Vec<(usize, usize)> = Vec::new();
        for k in 0..9 {
            if k != 4 {
                ladder.push((k, k + 1));
            }
            ladder.push((10 + k, 11 + k));
        }
        ladder.extend((0..10).map(|k| (k, 10 + k)));
        let nick = component_sizes(20, ladder.clone());
        assert_eq!(nick, vec![20]);
        assert!(!is_fully_cut(&nick, 20, 0.2));
        // the nicked section: 1 of the 2 rail links crossing x = 4.5 is broken: 50 %
        let axial = |k: usize| (k % 10) as f64;
        let mut bonds: Vec<(f64, f64, bool)> =
            ladder.iter().map(|&(a, b)| (axial(a), axial(b), true)).collect();
        bonds.push((4.0, 5.0, false));
        let (at, share) = worst_section(&bonds, 1.0);
        assert!((at - 4.5).abs() < 1e-12 && (share - 0.5).abs() < 1e-12, "{at} {share}");
        assert_eq!(verdict(&nick, 20, 0.2, share, 0.5), Verdict::PartiallyCut);
        assert_eq!(verdict(&nick, 20, 0.2, share, 0.6), Verdict::Uncut);
        assert_eq!(verdict(&one, 10, 0.2, 1.0, 0.5), Verdict::FullyCut);
        let v = [Verdict::FullyCut, Verdict::PartiallyCut, Verdict::Uncut, Verdict::FullyCut];
        assert_eq!(effectiveness(&v), (50.0, 75.0));
    }

    /// A rod of 10 sections each crossed by 8 bonds, one of them broken (12.5 %), and one
    /// extra sphere at the end held by a single broken bond: the end section (1 bond,
    /// 100 % broken) is below half the median count (8) and skipped, so the worst section
    /// is a middle one at 12.5 %, and 4 of 8 broken at x = 5.5 reads 50 %.
    #[test]
    fn a_chipped_end_is_not_a_broken_section() {
        let mut bonds: Vec<(f64, f64, bool)> = Vec::new();
        for k in 0..10 {
            for r in 0..8 {
                bonds.push((k as f64, k as f64 + 1.0, !(r == 0 && k == 3)));
            }
        }
        bonds.push((10.0, 11.0, false));
        let (at, share) = worst_section(&bonds, 1.0);
        assert!((at - 3.5).abs() < 1e-12 && (share - 0.125).abs() < 1e-12, "{at} {share}");
        for r in 0..4 {
            bonds[5 * 8 + r].2 = false;
        }
        let (at, share) = worst_section(&bonds, 1.0);
        assert!((at - 5.5).abs() < 1e-12 && (share - 0.5).abs() < 1e-12, "{at} {share}");
    }

    #[test]
    fn principal_axis_of_a_rod_along_y() {
        let pts: Vec<DVec3> =
            (0..20).map(|k| DVec3::new(0.001 * (k % 2) as f64, 0.01 * k as f64, 0.0)).collect();
        let a = principal_axis(&pts, DVec3::new(1.0, 0.2, 0.0));
        assert!(a.y.abs() > 0.999, "{a}");
    }

    /// Surface at 0.200 m; the stalk's lowest bottom starts at 0.2005 m (resting 0.5 mm
    /// above) and sinks to 0.192 m: sinkage (a) 8 mm below z_s, (b) 8.5 mm down.
    #[test]
    fn sinkage_by_both_definitions() {
        assert!((sinkage_below_surface(0.2, 0.192) - 0.008).abs() < 1e-15);
        assert!((downward_displacement(0.2005, 0.192) - 0.0085).abs() < 1e-15);
    }

    fn sample(time: f64, sinkage: f64, touched: bool, cut: bool) -> EventSample {
        EventSample { time, sinkage, drop: sinkage + 0.001, touched, cut }
    }

    /// Resting at 3 mm, the tool arrives at t = 2 (4 mm), leaves it untouched at t = 3
    /// (7 mm), touches again at t = 4 (5 mm), cuts at t = 5 (6 mm); afterwards the pieces
    /// go down to 100 mm. The window is [2, 5]: 7 mm (the untouched sample inside it
    /// counts), drop 8 mm, 6 mm at the cut; the run maximum (100 mm) is not in it.
    #[test]
    fn event_sinkage_ends_at_the_cut() {
        let mut e = EventSinkage::default();
        let data = [
            (0.0, 0.003, false, false),
            (1.0, 0.003, false, false),
            (2.0, 0.004, true, false),
            (3.0, 0.007, false, false),
            (4.0, 0.005, true, false),
            (5.0, 0.006, true, true),
            (6.0, 0.100, true, false),
            (7.0, 0.100, false, false),
        ];
        for (t, z, touch, cut) in data {
            e.add(sample(t, z, touch, cut));
        }
        assert_eq!(e.window(), Some((2.0, 5.0)));
        assert!((e.sinkage() - 0.007).abs() < 1e-15, "{}", e.sinkage());
        assert!((e.drop() - 0.008).abs() < 1e-15, "{}", e.drop());
        assert!((e.at_cut() - 0.006).abs() < 1e-15);
    }

    /// Never cut: the window ends at the last contact (t = 3, 9 mm); the 50 mm after the
    /// tool has left (t = 4) is outside it.
    #[test]
    fn event_sinkage_of_an_uncut_stalk_ends_at_the_last_contact() {
        let mut e = EventSinkage::default();
        for (t, z, touch) in [
            (0.0, 0.002, false),
            (1.0, 0.004, true),
            (2.0, 0.006, false),
            (3.0, 0.009, true),
            (4.0, 0.050, false),
        ] {
            e.add(sample(t, z, touch, false));
        }
        assert_eq!(e.window(), Some((1.0, 3.0)));
        assert!((e.sinkage() - 0.009).abs() < 1e-15);
        assert!(e.at_cut().is_nan());
    }

    /// Cut with no contact seen: the window is every sample up to the cut; never touched
    /// and never cut: no window (NaN); without a surface sinkage (a) is NaN, (b) is kept.
    #[test]
    fn event_sinkage_without_contact_or_surface() {
        let mut e = EventSinkage::default();
        for (t, z, cut) in [(0.0, 0.008, false), (1.0, 0.005, true), (2.0, 0.090, false)] {
            e.add(sample(t, z, false, cut));
        }
        assert_eq!(e.window(), Some((0.0, 1.0)));
        assert!((e.sinkage() - 0.008).abs() < 1e-15);
        let mut never = EventSinkage::default();
        never.add(sample(0.0, 0.004, false, false));
        assert!(never.window().is_none() && never.sinkage().is_nan() && never.drop().is_nan());
        let mut bare = EventSinkage::default();
        bare.add(EventSample { time: 0.0, sinkage: f64::NAN, drop: 0.002, touched: true, cut: true });
        assert!(bare.sinkage().is_nan() && (bare.drop() - 0.002).abs() < 1e-15);
    }

    /// Three particles: 0 and 1 soil, 2 stalk. Contacts: 0–1 pushes 1 by (0, 0, 3) N,
    /// 1–2 pushes 2 by (0, 0, 4) N, and particle 0 presses a wall with (0, 0, −5) N.
    /// Soil: single max 5 N (the wall contact); resultants: 0 gets −(0,0,3) − (0,0,−5)
    /// = (0,0,2) → 2 N, 1 gets (0,0,3) − (0,0,4) → 1 N: resultant max 2 N. Stalk: single
    /// 4 N, resultant 4 N. Restricted to particle 1 (the soil under the stalk): 4 N, 1 N.
    #[test]
    fn force_variants_on_a_constructed_case() {
        let c = [
            ContactForce { a: 0, b: Some(1), force: DVec3::new(0.0, 0.0, 3.0) },
            ContactForce { a: 1, b: Some(2), force: DVec3::new(0.0, 0.0, 4.0) },
            ContactForce { a: 0, b: None, force: DVec3::new(0.0, 0.0, -5.0) },
        ];
        let soil = force_maxima(&c, 3, |k| k < 2);
        assert_eq!(soil, ForceMaxima { single: 5.0, resultant: 2.0 });
        let stalk = force_maxima(&c, 3, |k| k == 2);
        assert_eq!(stalk, ForceMaxima { single: 4.0, resultant: 4.0 });
        let under = force_maxima(&c, 3, |k| k == 1);
        assert_eq!(under, ForceMaxima { single: 4.0, resultant: 1.0 });
    }
}
