//! Uniform cell grids, one per size level, so that mixed sizes stay linear: spheres of
//! similar size share a grid whose cells fit them; a small sphere looks for large
//! neighbours in the large spheres' grid (±1 cell), never the reverse.

use glam::DVec3;

/// One uniform grid over a box, built by counting sort (stable: items of a cell are in
/// ascending slot order).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    origin: DVec3,
    inv_cell: f64,
    dims: [i64; 3],
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of_item: Vec<u32>,
}

impl CellGrid {
    /// Bins `members` (slots into `pos`) over `[lo, hi]` with cells of at least `cell`.
    pub fn build(&mut self, members: &[u32], pos: &[DVec3], lo: DVec3, hi: DVec3, cell: f64) {
        let ext = (hi - lo).max(DVec3::splat(cell));
        let mut c = cell;
        // keep the cell count proportional to the members: sparse clouds get bigger cells
        let budget = (8 * members.len()).max(64) as f64;
        loop {
            let n = (ext / c).ceil() + DVec3::ONE;
            if n.x * n.y * n.z <= budget {
                break;
            }
            c *= 1.26;
        }
        self.origin = lo;
        self.inv_cell = 1.0 / c;
        let n = (ext / c).ceil() + DVec3::ONE;
        self.dims = [n.x as i64, n.y as i64, n.z as i64];
        let ncell = (self.dims[0] * self.dims[1] * self.dims[2]) as usize;
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        self.cell_of_item.clear();
        for &m in members {
            let k = self.linear(self.coords(pos[m as usize]));
            self.cell_of_item.push(k as u32);
            self.start[k + 1] += 1;
        }
        for k in 0..ncell {
            self.start[k + 1] += self.start[k];
        }
        self.items.clear();
        self.items.resize(members.len(), 0);
        let mut fill = self.start.clone();
        for (idx, &m) in members.iter().enumerate() {
            let k = self.cell_of_item[idx] as usize;
            self.items[fill[k] as usize] = m;
            fill[k] += 1;
        }
    }

    /// The cell edge [m] (at least the `cell` asked for, larger where the budget of cells
    /// per member made it grow).
    pub fn cell_size(&self) -> f64 {
        1.0 / self.inv_cell
    }

    #[inline]
    fn coords(&self, p: DVec3) -> [i64; 3] {
        let r = (p - self.origin) * self.inv_cell;
        [
            (r.x.floor() as i64).clamp(0, self.dims[0] - 1),
            (r.y.floor() as i64).clamp(0, self.dims[1] - 1),
            (r.z.floor() as i64).clamp(0, self.dims[2] - 1),
        ]
    }

    #[inline]
    fn linear(&self, c: [i64; 3]) -> usize {
        ((c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]) as usize
    }

    /// Calls `f` for every item in the cells overlapping the ball `(p, reach)`.
    #[inline]
    pub fn visit(&self, p: DVec3, reach: f64, mut f: impl FnMut(u32)) {
        if self.items.is_empty() {
            return;
        }
        let lo = self.coords(p - DVec3::splat(reach));
        let hi = self.coords(p + DVec3::splat(reach));
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let a = self.start[(row + lo[0]) as usize] as usize;
                let b = self.start[(row + hi[0] + 1) as usize] as usize;
                for &m in &self.items[a..b] {
                    f(m);
                }
            }
        }
    }
}

/// Spheres grouped by radius: level k holds radii in `[r_min 2^k, r_min 2^(k+1))`.
#[derive(Clone, Debug, Default)]
pub struct SizeLevels {
    pub levels: Vec<Level>,
    /// Level of each slot.
    pub of_slot: Vec<u8>,
}

#[derive(Clone, Debug, Default)]
pub struct Level {
    pub r_max: f64,
    pub members: Vec<u32>,
    pub grid: CellGrid,
}

impl SizeLevels {
    /// Rebuilds levels and grids for the current positions. `margin` is the distance
    /// beyond touching at which pairs are listed (skin + reference gap). Each level's grid
    /// spans its own members' box, so a few small spheres in a corner of a large bin (stalks
    /// on soil) get cells near their own size instead of cells grown to fit the budget over
    /// the whole bin. A query from outside a grid's box clamps to its edge cells, which hold
    /// every member within reach.
    pub fn build(&mut self, pos: &[DVec3], radius: &[f64], margin: f64) {
        let n = pos.len();
        self.of_slot.clear();
        for l in &mut self.levels {
            l.members.clear();
            l.r_max = 0.0;
        }
        if n == 0 {
            return;
        }
        let r_min = radius.iter().cloned().fold(f64::INFINITY, f64::min).max(1e-300);
        let empty = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let mut boxes = vec![empty; self.levels.len()];
        for s in 0..n {
            let k = ((radius[s] / r_min).log2().floor().max(0.0) as usize).min(15);
            if self.levels.len() <= k {
                self.levels.resize_with(k + 1, Level::default);
                boxes.resize(k + 1, empty);
            }
            self.of_slot.push(k as u8);
            let l = &mut self.levels[k];
            l.members.push(s as u32);
            l.r_max = l.r_max.max(radius[s]);
            boxes[k] = (boxes[k].0.min(pos[s]), boxes[k].1.max(pos[s]));
        }
        for (l, &(lo, hi)) in self.levels.iter_mut().zip(&boxes) {
            if !l.members.is_empty() {
                let cell = 2.0 * l.r_max + margin;
                l.grid.build(&l.members, pos, lo, hi, cell);
            }
        }
    }

    /// Calls `f(j)` for every candidate neighbour `j` of slot `i` that `i` is responsible
    /// for: same level with `j > i`, or any larger level. Each pair is offered once.
    #[inline]
    pub fn candidates(&self, i: usize, p: DVec3, r: f64, margin: f64, mut f: impl FnMut(u32)) {
        let own = self.of_slot[i] as usize;
        for (k, l) in self.levels.iter().enumerate().skip(own) {
            if l.members.is_empty() {
                continue;
            }
            let reach = r + l.r_max + margin;
            if k == own {
                l.grid.visit(p, reach, |j| {
                    if j as usize > i {
                        f(j)
                    }
                });
            } else {
                l.grid.visit(p, reach, &mut f);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1,000 large spheres (r 5 mm) on a 1 m × 1 m lattice, 2 layers, and 60 small ones
    /// (r 1 mm) in a 30 mm cluster, partly among the large ones and partly above them
    /// (outside the large level's box). The small level's cells fit its own box (budget 480
    /// cells over 30 × 30 × 36 mm: < 10 mm, against > 10× that over the whole bin), and every
    /// pair within r_i + r_j + margin is offered exactly once, as brute force finds.
    #[test]
    fn small_level_gets_cells_of_its_own_box_and_finds_every_pair() {
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        for z in 0..2 {
            for y in 0..25 {
                for x in 0..20 {
                    pos.push(DVec3::new(0.05 * x as f64, 0.04 * y as f64, 0.0101 * z as f64 + 0.005));
                    rad.push(0.005);
                }
            }
        }
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..60 {
            let p = DVec3::new(0.49 + 0.03 * rnd(), 0.39 + 0.03 * rnd(), 0.0 + 0.036 * rnd());
            pos.push(p);
            rad.push(0.001);
        }
        let margin = 0.0004;
        let mut lv = SizeLevels::default();
        lv.build(&pos, &rad, margin);
        assert_eq!(lv.levels.len(), 3);
        assert_eq!(lv.levels[0].members.len(), 60);
        let small = lv.levels[0].grid.cell_size();
        assert!(small >= 2.0 * 0.001 + margin && small < 0.010, "small level's cell {small}");
        // the same members over the box of all spheres (as before): cells of ≈ 0.1 m
        let (lo, hi) = pos.iter().fold((pos[0], pos[0]), |(a, b), &p| (a.min(p), b.max(p)));
        let mut whole = CellGrid::default();
        whole.build(&lv.levels[0].members, &pos, lo, hi, 2.0 * 0.001 + margin);
        assert!(whole.cell_size() > 10.0 * small, "{} against {small}", whole.cell_size());
        let n = pos.len();
        let mut offered = vec![0u32; n * n];
        for i in 0..n {
            lv.candidates(i, pos[i], rad[i], margin, |j| offered[i * n + j as usize] += 1);
        }
        let mut pairs = [0; 3]; // small–small, small–large, large–large
        for i in 0..n {
            for j in (i + 1)..n {
                let cut = rad[i] + rad[j] + margin;
                let times = offered[i * n + j] + offered[j * n + i];
                if (pos[i] - pos[j]).length() < cut {
                    assert_eq!(times, 1, "pair {i} {j} offered {times} times");
                    pairs[(rad[i] > 0.002) as usize + (rad[j] > 0.002) as usize] += 1;
                } else {
                    assert!(times <= 1, "pair {i} {j} offered {times} times");
                }
            }
        }
        assert!(pairs.iter().all(|&k| k > 0), "{pairs:?}: every kind of pair should occur");
    }
}
