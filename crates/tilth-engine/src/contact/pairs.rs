//! Storage of sphere–sphere pairs and sphere–wall contacts (structure of arrays).

use crate::body::mesh::FeatureKey;
use crate::law::linear::LinearState;
use glam::DVec3;

/// `PairList::bond` value of a pair with no bond.
pub const NO_BOND: u32 = u32::MAX;

/// History a contact carries from step to step. A sphere pair needs no stored previous
/// normal: the leapfrog positions give it back exactly enough, x(n−1) = x(n) − v(n−½)Δt
/// (to round-off), and the two flags share the padding after the 32 B linear state, which
/// keeps the history at 40 bytes: the pair loop is memory-bound. Checkpoints and saved
/// bins store it as before the flags moved (`StoredHistory`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "StoredHistory", into = "StoredHistory")]
pub struct PairHistory {
    pub linear: LinearState,
    /// The shear reached the Coulomb limit in the last step (PFC's slip state).
    pub slip: bool,
    /// Active in the previous step (for the activation correction).
    pub active: bool,
}

const _: () = assert!(std::mem::size_of::<PairHistory>() == 40);

/// `PairHistory` as checkpoints and saved bins store it: the slip flag beside the linear
/// state, as it was stored before it moved out of it.
#[derive(serde::Serialize, serde::Deserialize)]
struct StoredHistory {
    linear: StoredLinear,
    active: bool,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct StoredLinear {
    normal: f64,
    shear: DVec3,
    slip: bool,
}

impl From<StoredHistory> for PairHistory {
    fn from(s: StoredHistory) -> Self {
        let StoredLinear { normal, shear, slip } = s.linear;
        PairHistory { linear: LinearState { normal, shear }, slip, active: s.active }
    }
}

impl From<PairHistory> for StoredHistory {
    fn from(h: PairHistory) -> Self {
        let LinearState { normal, shear } = h.linear;
        StoredHistory { linear: StoredLinear { normal, shear, slip: h.slip }, active: h.active }
    }
}

/// One sphere–wall contact's history: a wall's previous pose is not kept, so its normal is.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallSlot {
    pub history: PairHistory,
    /// Contact normal of the previous step (for carrying the shear force).
    pub normal_prev: DVec3,
}

/// What a contact contributes this step: force on end 2 and the torques on both ends.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairOut {
    pub force2: DVec3,
    pub torque1: DVec3,
    pub torque2: DVec3,
}

/// One sphere's sums of its pair loads in a step: force, torque and, while equilibrium is
/// tracked, Σ|F| (else 0). One cache line per sphere, because a pair adds to end 2's sums
/// at a slot the list does not walk in order: one line to fetch instead of three.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub struct PairSums {
    pub force: DVec3,
    pub torque: DVec3,
    pub magnitude: f64,
}

/// Sphere–sphere neighbour pairs; end 1 is the sphere with the lower stable id. The list is
/// grouped by end 1 (`start1`), and the groups are cut into tasks of `SPHERES_PER_TASK`
/// end-1 slots. Each pair adds its loads straight to both spheres' force and torque; tasks
/// run colour by colour (`colours`), and two tasks of one colour never touch the same
/// sphere, so every sphere takes its pairs' loads in one fixed order (colour, task, list
/// order): the sums are the same for any thread count, and no second pass gathers them.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct PairList {
    pub end1: Vec<u32>,
    pub end2: Vec<u32>,
    /// Model index of the material pair (chosen once, when the pair is made).
    pub model: Vec<u16>,
    /// Index into the bond list or `NO_BOND`.
    pub bond: Vec<u32>,
    pub history: Vec<PairHistory>,
    /// Pairs with end 1 in slot `a`: `start1[a]..start1[a + 1]`.
    #[serde(skip)]
    pub start1: Vec<u32>,
    /// Force on end 2 of each pair in the last step (zero for a pair apart), for outputs.
    #[serde(skip)]
    pub force2: Vec<DVec3>,
    /// Whether `force2` holds the last step's forces (that step kept them, and the list has
    /// not been rebuilt since).
    #[serde(skip)]
    pub(crate) force2_kept: bool,
    /// Per sphere slot: the sums of its pair loads in the last step, one cache line each.
    #[serde(skip)]
    pub sums: Vec<PairSums>,
    /// The task schedule of the pair kernel.
    #[serde(skip)]
    pub colours: TaskColours,
    /// Scratch of `group` (kept to spare allocations): the sort order, and the colours
    /// taken at each sphere while the tasks are coloured.
    #[serde(skip)]
    order: Vec<u32>,
    #[serde(skip)]
    taken: Vec<u64>,
}

/// End-1 slots per task of the pair kernel: fixed, so that the schedule (and with it every
/// sum) does not depend on the thread count.
pub const SPHERES_PER_TASK: usize = 128;

/// The pair kernel's tasks sorted into colours: the tasks of colour `c` are
/// `task[start[c]..start[c + 1]]`, in task order, and touch disjoint sets of spheres; the
/// colours run one after the other.
///
/// `sweep` is the same work for one thread in an order close to plain task order. Run
/// colour by colour, each colour walks the whole sphere range again, so a bed larger than
/// the cache fetches every sphere's state once per colour. Any order in which every pair
/// of tasks that share a sphere keeps its colour-schedule order gives each sphere its
/// loads in the same order, so the sums are the same bit for bit: `sweep` is such an
/// order, the lowest-numbered task whose predecessors are done coming first.
#[derive(Clone, Debug, Default)]
pub struct TaskColours {
    pub task: Vec<u32>,
    pub start: Vec<u32>,
    pub sweep: Vec<u32>,
}

impl TaskColours {
    /// Greedy colouring in task order: a task takes the lowest colour that no earlier task
    /// touching one of its spheres has. Tasks that find all 64 colours taken go into a last
    /// class of one task each (run alone, in task order).
    fn build(start1: &[u32], end1: &[u32], end2: &[u32], bodies: usize, used: &mut Vec<u64>) -> Self {
        let groups = start1.len().saturating_sub(1).min(bodies);
        let tasks = groups.div_ceil(SPHERES_PER_TASK);
        used.clear();
        used.resize(bodies, 0);
        let mut colour = vec![0u8; tasks];
        for (t, c) in colour.iter_mut().enumerate() {
            let (a0, a1) = (t * SPHERES_PER_TASK, ((t + 1) * SPHERES_PER_TASK).min(groups));
            let pairs = start1[a0] as usize..start1[a1] as usize;
            let mut taken = 0u64;
            for k in pairs.clone() {
                taken |= used[end1[k] as usize] | used[end2[k] as usize];
            }
            *c = (!taken).trailing_zeros() as u8;
            if *c < 64 {
                let bit = 1u64 << *c;
                for k in pairs {
                    used[end1[k] as usize] |= bit;
                    used[end2[k] as usize] |= bit;
                }
            }
        }
        let mut task = Vec::with_capacity(tasks);
        let mut start = vec![0u32];
        for c in 0..64u8 {
            task.extend((0..tasks as u32).filter(|&t| colour[t as usize] == c));
            if task.len() > *start.last().unwrap() as usize {
                start.push(task.len() as u32);
            }
        }
        for t in (0..tasks as u32).filter(|&t| colour[t as usize] == 64) {
            task.push(t);
            start.push(task.len() as u32);
        }
        let sweep = Self::sweep(&task, start1, end1, end2, groups, bodies, used);
        TaskColours { task, start, sweep }
    }

    /// A one-thread order of the tasks that keeps the schedule order (`task`) of every
    /// two tasks sharing a sphere: the edges p → t join each task to the task before it
    /// in the schedule at each of its spheres; of the tasks whose predecessors are done
    /// the lowest-numbered runs next.
    fn sweep(
        schedule: &[u32],
        start1: &[u32],
        end1: &[u32],
        end2: &[u32],
        groups: usize,
        bodies: usize,
        last: &mut Vec<u64>,
    ) -> Vec<u32> {
        let tasks = schedule.len();
        const NONE: u64 = u64::MAX;
        last.clear();
        last.resize(bodies, NONE);
        // predecessors per task (deduplicated: a task meets the same one at many spheres)
        let mut before: Vec<Vec<u32>> = vec![Vec::new(); tasks];
        for &t in schedule {
            let (a0, a1) = (t as usize * SPHERES_PER_TASK, ((t as usize + 1) * SPHERES_PER_TASK).min(groups));
            for k in start1[a0] as usize..start1[a1] as usize {
                for s in [end1[k] as usize, end2[k] as usize] {
                    let p = last[s];
                    if p != t as u64 {
                        if p != NONE && !before[t as usize].contains(&(p as u32)) {
                            before[t as usize].push(p as u32);
                        }
                        last[s] = t as u64;
                    }
                }
            }
        }
        let mut waiting: Vec<u32> = before.iter().map(|b| b.len() as u32).collect();
        let mut after: Vec<Vec<u32>> = vec![Vec::new(); tasks];
        for (t, b) in before.iter().enumerate() {
            for &p in b {
                after[p as usize].push(t as u32);
            }
        }
        let mut ready: std::collections::BinaryHeap<std::cmp::Reverse<u32>> =
            (0..tasks as u32).filter(|&t| waiting[t as usize] == 0).map(std::cmp::Reverse).collect();
        let mut order = Vec::with_capacity(tasks);
        while let Some(std::cmp::Reverse(t)) = ready.pop() {
            order.push(t);
            for &n in &after[t as usize] {
                waiting[n as usize] -= 1;
                if waiting[n as usize] == 0 {
                    ready.push(std::cmp::Reverse(n));
                }
            }
        }
        debug_assert_eq!(order.len(), tasks, "the schedule order has no cycle");
        order
    }

    /// The colours, each the tasks that may run side by side.
    pub fn iter(&self) -> impl Iterator<Item = &[u32]> {
        self.start.windows(2).map(|w| &self.task[w[0] as usize..w[1] as usize])
    }
}

impl PairList {
    pub fn len(&self) -> usize {
        self.end1.len()
    }

    pub fn is_empty(&self) -> bool {
        self.end1.is_empty()
    }

    pub(crate) fn clear(&mut self) {
        self.end1.clear();
        self.end2.clear();
        self.model.clear();
        self.bond.clear();
        self.history.clear();
        self.start1.clear();
        self.force2.clear();
        self.sums.clear();
        self.colours = TaskColours::default();
    }

    /// Force on end 2 of pair `k` in the last step.
    #[inline]
    pub fn force2(&self, k: usize) -> DVec3 {
        self.force2[k]
    }

    /// Pairs of slot `a` as end 1 (the list must be grouped).
    #[inline]
    pub fn of_end1(&self, a: usize) -> std::ops::Range<usize> {
        if a + 1 >= self.start1.len() {
            return 0..0;
        }
        self.start1[a] as usize..self.start1[a + 1] as usize
    }

    /// Index of the pair with ends `a` (end 1) and `b`, if listed.
    #[inline]
    pub fn find(&self, a: u32, b: u32) -> Option<usize> {
        self.of_end1(a as usize).find(|&k| self.end2[k] == b)
    }

    /// Every pair sphere `slot` takes part in, with the other end (diagnostics).
    pub fn touching(&self, slot: usize) -> Vec<(usize, u32)> {
        let mut v: Vec<(usize, u32)> = self.of_end1(slot).map(|k| (k, self.end2[k])).collect();
        v.extend((0..self.len()).filter(|&k| self.end2[k] as usize == slot).map(|k| (k, self.end1[k])));
        v
    }

    /// The stable order of the pairs by end 1 into `order`, and `start1`; false when the
    /// list is already grouped.
    fn sort_order(&mut self, bodies: usize) -> bool {
        counting_starts(&self.end1, bodies, &mut self.start1);
        let order = &mut self.order;
        order.clear();
        order.resize(self.end1.len(), 0);
        let mut fill = self.start1.clone();
        for (k, &a) in self.end1.iter().enumerate() {
            order[fill[a as usize] as usize] = k as u32;
            fill[a as usize] += 1;
        }
        order.iter().enumerate().any(|(i, &k)| i != k as usize)
    }

    /// Groups the ends only (right after the list is filled, before models and history
    /// are looked up: sorting 8 B per pair instead of 54).
    pub(crate) fn group_ends(&mut self, bodies: usize) {
        if self.sort_order(bodies) {
            pick(&mut self.end1, &self.order);
            pick(&mut self.end2, &self.order);
        }
    }

    /// Sorts the pairs by end 1 (stably, so an already grouped list keeps its order) and
    /// builds the end-1 groups, the task colours and zeroed outputs for `bodies` spheres.
    pub(crate) fn group(&mut self, bodies: usize) {
        if self.sort_order(bodies) {
            let order = &self.order;
            pick(&mut self.end1, order);
            pick(&mut self.end2, order);
            pick(&mut self.model, order);
            pick(&mut self.bond, order);
            pick(&mut self.history, order);
        }
        self.colours = TaskColours::build(&self.start1, &self.end1, &self.end2, bodies, &mut self.taken);
        self.force2.clear();
        self.force2.resize(self.len(), DVec3::ZERO);
        self.force2_kept = false;
        self.sums.clear();
        self.sums.resize(bodies, PairSums::default());
    }

    /// Frees what a list need not keep while it waits as the spare (its outputs), rebuilt
    /// by `group`.
    pub(crate) fn release_loads(&mut self) {
        self.force2 = Vec::new();
    }
}

/// `v[i] = old v[order[i]]`.
fn pick<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
    *v = order.iter().map(|&k| v[k as usize]).collect();
}

/// `starts[b]..starts[b + 1]`: where the entries with key `b` go when sorted by key.
fn counting_starts(keys: &[u32], bodies: usize, starts: &mut Vec<u32>) {
    starts.clear();
    starts.resize(bodies + 1, 0);
    for &b in keys {
        starts[b as usize + 1] += 1;
    }
    for b in 0..bodies {
        starts[b + 1] += starts[b];
    }
}

/// Most simultaneous contacts of one sphere with one wall (a mesh's concave corner: 3).
pub const MAX_WALL_CONTACTS: usize = 3;

/// History of one sphere's contacts with one wall: one slot for planes and rectangles,
/// up to `MAX_WALL_CONTACTS` for meshes, each with the mesh feature it sits on.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallHistory {
    pub count: u8,
    pub keys: [FeatureKey; MAX_WALL_CONTACTS],
    pub slots: [WallSlot; MAX_WALL_CONTACTS],
}

impl WallHistory {
    pub fn active(&self) -> &[WallSlot] {
        &self.slots[..self.count as usize]
    }
}

/// Sphere–wall entries, grouped by sphere slot (`start[s]..start[s+1]`). For a mesh, an
/// entry lists the triangles near the sphere (`tri_start[e]..tri_start[e+1]` in `tris`).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct WallContacts {
    pub sphere: Vec<u32>,
    pub wall: Vec<u16>,
    pub model: Vec<u16>,
    pub history: Vec<WallHistory>,
    /// `force2`: force on the wall; `torque1`: torque on the sphere; `torque2`: moment on
    /// the wall about its centre of rotation.
    #[serde(skip)]
    pub out: Vec<PairOut>,
    pub start: Vec<u32>,
    pub tri_start: Vec<u32>,
    pub tris: Vec<u32>,
    /// Contact-steps in which a sphere centre crossed a two-sided wall surface (a thin
    /// shell: the sphere is pushed out of the far side). Should stay 0.
    pub crossings: u64,
}

impl WallContacts {
    pub fn len(&self) -> usize {
        self.sphere.len()
    }

    pub fn is_empty(&self) -> bool {
        self.sphere.is_empty()
    }

    /// Number of active sphere–wall contacts (mesh features counted one by one).
    pub fn active_count(&self) -> usize {
        self.history.iter().map(|h| h.count as usize).sum()
    }

    pub(crate) fn clear(&mut self) {
        self.sphere.clear();
        self.wall.clear();
        self.model.clear();
        self.history.clear();
        self.out.clear();
        self.start.clear();
        self.tri_start.clear();
        self.tris.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checkpoints and saved bins written before the slip flag moved out of the linear
    /// state read back the same: a history has the bytes of the old layout (the linear
    /// state with its slip flag, then the active flag), and those bytes read back to it.
    #[test]
    fn a_history_is_stored_in_the_layout_of_earlier_checkpoints() {
        #[derive(serde::Serialize)]
        struct OldLinear {
            normal: f64,
            shear: DVec3,
            slip: bool,
        }
        #[derive(serde::Serialize)]
        struct OldHistory {
            linear: OldLinear,
            active: bool,
        }
        for (slip, active) in [(true, false), (false, true), (true, true)] {
            let h = PairHistory {
                linear: LinearState { normal: 1.25, shear: DVec3::new(-0.5, 2.0, 3.5e-9) },
                slip,
                active,
            };
            let old = OldHistory {
                linear: OldLinear { normal: 1.25, shear: DVec3::new(-0.5, 2.0, 3.5e-9), slip },
                active,
            };
            let bytes = postcard::to_allocvec(&h).unwrap();
            assert_eq!(bytes, postcard::to_allocvec(&old).unwrap());
            assert_eq!(postcard::from_bytes::<PairHistory>(&bytes).unwrap(), h);
        }
    }

    /// A list of `pairs` of spheres near each other in slot order (as after the slab
    /// reordering), with a few long-range ones, grouped as the kernel sees it.
    fn list(bodies: usize, pairs: usize, seed: u64) -> PairList {
        let mut p = PairList::default();
        let mut s = seed;
        let mut next = |m: usize| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 33) as usize % m
        };
        for _ in 0..pairs {
            let a = next(bodies);
            let b = if next(10) == 0 { next(bodies) } else { (a + 1 + next(300)).min(bodies - 1) };
            if a != b {
                p.end1.push(a as u32);
                p.end2.push(b as u32);
            }
        }
        p.model = vec![0; p.end1.len()];
        p.bond = vec![NO_BOND; p.end1.len()];
        p.history = vec![PairHistory::default(); p.end1.len()];
        p.group(bodies);
        p
    }

    /// The spheres task `t` touches.
    fn touched(p: &PairList, t: usize) -> Vec<u32> {
        let groups = p.start1.len() - 1;
        let (a0, a1) = (t * SPHERES_PER_TASK, ((t + 1) * SPHERES_PER_TASK).min(groups));
        let mut v: Vec<u32> =
            (p.start1[a0] as usize..p.start1[a1] as usize).flat_map(|k| [p.end1[k], p.end2[k]]).collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    #[test]
    fn tasks_of_one_colour_touch_disjoint_spheres_and_every_task_runs_once() {
        let bodies = 20_000;
        let p = list(bodies, 60_000, 7);
        let tasks = bodies.div_ceil(SPHERES_PER_TASK);
        let mut seen = vec![0u32; tasks];
        let mut colours = 0;
        for colour in p.colours.iter() {
            colours += 1;
            let mut owner = vec![u32::MAX; bodies];
            for &t in colour {
                seen[t as usize] += 1;
                for s in touched(&p, t as usize) {
                    assert_eq!(
                        owner[s as usize],
                        u32::MAX,
                        "sphere {s} in tasks {} and {t}",
                        owner[s as usize]
                    );
                    owner[s as usize] = t;
                }
            }
            // in task order within a colour
            assert!(colour.windows(2).all(|w| w[0] < w[1]));
        }
        assert!(seen.iter().all(|&n| n == 1), "every task exactly once");
        // long-range pairs (a tenth of them) make conflicts, but far fewer colours than tasks
        assert!(colours > 1 && colours < 64, "{colours} colours");
    }

    /// Every sphere's touching tasks in the order a schedule runs them.
    fn order_at_spheres(p: &PairList, bodies: usize, schedule: &[u32]) -> Vec<Vec<u32>> {
        let mut at = vec![Vec::new(); bodies];
        for &t in schedule {
            for s in touched(p, t as usize) {
                at[s as usize].push(t);
            }
        }
        at
    }

    /// The one-thread sweep runs every task once, and at every sphere its tasks in the
    /// colour schedule's order (which is what keeps the sums bit for bit), while staying
    /// closer to plain task order than colour by colour.
    #[test]
    fn the_sweep_keeps_the_schedule_order_at_every_sphere() {
        for (bodies, pairs, seed) in [(20_000, 60_000, 7), (5_000, 20_000, 3)] {
            let p = list(bodies, pairs, seed);
            let c = &p.colours;
            let tasks = bodies.div_ceil(SPHERES_PER_TASK);
            let mut sorted = c.sweep.clone();
            sorted.sort();
            assert_eq!(sorted, (0..tasks as u32).collect::<Vec<_>>(), "every task once");
            assert_eq!(order_at_spheres(&p, bodies, &c.sweep), order_at_spheres(&p, bodies, &c.task));
        }
        // a bed's pairs are local in slot order: there the sweep walks the tasks almost in
        // order (colour by colour walks the whole range once per colour)
        let bodies = 20_000;
        let mut p = PairList::default();
        for a in 0..bodies - 1 {
            for d in [1, 37, 290] {
                if a + d < bodies {
                    p.end1.push(a as u32);
                    p.end2.push((a + d) as u32);
                }
            }
        }
        p.model = vec![0; p.end1.len()];
        p.bond = vec![NO_BOND; p.end1.len()];
        p.history = vec![PairHistory::default(); p.end1.len()];
        p.group(bodies);
        let c = &p.colours;
        assert_eq!(order_at_spheres(&p, bodies, &c.sweep), order_at_spheres(&p, bodies, &c.task));
        // how far from its place in plain task order each task runs
        let displaced =
            |o: &[u32]| o.iter().enumerate().map(|(i, &t)| (i as i64 - t as i64).abs()).max().unwrap();
        let tasks = bodies.div_ceil(SPHERES_PER_TASK) as i64;
        assert!(c.iter().count() > 1);
        assert!(displaced(&c.sweep) <= 16, "{}", displaced(&c.sweep));
        assert!(displaced(&c.task) > tasks / 2, "{} of {tasks}", displaced(&c.task));
    }

    #[test]
    fn tasks_that_find_every_colour_taken_run_alone() {
        // every task touches sphere 0: 64 colours of one task, then 6 tasks alone
        let bodies = 70 * SPHERES_PER_TASK;
        let mut p = PairList::default();
        for t in 0..70 {
            p.end1.push((t * SPHERES_PER_TASK + 1) as u32);
            p.end2.push(0);
        }
        p.model = vec![0; 70];
        p.bond = vec![NO_BOND; 70];
        p.history = vec![PairHistory::default(); 70];
        p.group(bodies);
        let colours: Vec<&[u32]> = p.colours.iter().collect();
        assert_eq!(colours.len(), 70);
        for (c, tasks) in colours.iter().enumerate() {
            assert_eq!(*tasks, &[c as u32][..]);
        }
    }
}
