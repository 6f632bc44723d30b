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
    /// beyond touching at which pairs are listed (skin + reference gap).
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
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for s in 0..n {
            let k = ((radius[s] / r_min).log2().floor().max(0.0) as usize).min(15);
            if self.levels.len() <= k {
                self.levels.resize_with(k + 1, Level::default);
            }
            self.of_slot.push(k as u8);
            let l = &mut self.levels[k];
            l.members.push(s as u32);
            l.r_max = l.r_max.max(radius[s]);
            lo = lo.min(pos[s]);
            hi = hi.max(pos[s]);
        }
        for l in &mut self.levels {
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
