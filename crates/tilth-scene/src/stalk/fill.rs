//! Filling a cylinder with a given number of equal spheres without large overlaps
//! (studies.md §3.5: "random generation inside the cylinder, then radius expansion or
//! settling to the target count without a large initial overlap").
//!
//! Method (collective rearrangement): the centres are drawn uniformly in the region where
//! a whole sphere fits (distance from the axis ≤ R − r, |axial| ≤ L/2 − r); then sweeps
//! move every overlapping pair apart along its line of centres (half each, to a
//! separation slightly beyond contact) and put any centre that left the region back on
//! its boundary. The cylinder is only this projection: there is no wall to remove. The
//! sweeps stop when the largest overlap is at most `max_overlap` × the sphere diameter.

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest overall solid fraction (sphere volume / cylinder volume) accepted: below the
/// random close packing of equal spheres (≈ 0.64) and its reduction near a curved wall.
pub const MAX_SOLID_FRACTION: f64 = 0.60;
/// Default bound on the largest overlap after the fill, as a share of the sphere diameter.
pub const DEFAULT_MAX_OVERLAP: f64 = 1e-3;
/// Sweeps allowed before the fill gives up.
pub const MAX_SWEEPS: usize = 20_000;
/// Pairs are pushed to this multiple of the contact distance, so that fixing one
/// overlap does not leave the pair exactly touching.
const PUSH: f64 = 1.0 + 2e-3;

/// Why a cylinder could not be filled.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FillError {
    #[error(
        "a sphere of radius {r} m does not fit in a cylinder of radius {radius} m and length {length} m"
    )]
    DoesNotFit { radius: f64, length: f64, r: f64 },
    #[error(
        "{count} spheres are a solid fraction of {fraction:.3} of the cylinder, above the {max} that \
         random packing reaches"
    )]
    TooMany { count: usize, fraction: f64, max: f64 },
    #[error(
        "after {sweeps} sweeps the largest overlap is still {overlap:.3e} of a diameter (bound {bound:.1e})"
    )]
    NoConvergence { sweeps: usize, overlap: f64, bound: f64 },
}

/// The result of a fill: centres in the cylinder's frame (axis along z, centre at the
/// origin), the largest remaining overlap as a share of the diameter, and the sweeps used.
#[derive(Clone, Debug)]
pub struct Fill {
    pub centres: Vec<DVec3>,
    pub max_overlap: f64,
    pub sweeps: usize,
}

/// Solid fraction of `count` spheres of radius `r` in a cylinder of `radius` and `length`.
pub fn solid_fraction(radius: f64, length: f64, r: f64, count: usize) -> f64 {
    count as f64 * 4.0 / 3.0 * r.powi(3) / (radius * radius * length)
}

/// Fills the cylinder of `radius` and `length` with `count` spheres of radius `r`
/// (seeded), until the largest overlap is at most `max_overlap` × 2r.
pub fn fill_cylinder(
    radius: f64,
    length: f64,
    r: f64,
    count: usize,
    seed: u64,
    max_overlap: f64,
) -> Result<Fill, FillError> {
    let (rho_max, z_max) = (radius - r, 0.5 * length - r);
    if !(rho_max >= 0.0 && z_max >= 0.0) {
        return Err(FillError::DoesNotFit { radius, length, r });
    }
    let fraction = solid_fraction(radius, length, r, count);
    if fraction > MAX_SOLID_FRACTION {
        return Err(FillError::TooMany { count, fraction, max: MAX_SOLID_FRACTION });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p: Vec<DVec3> = (0..count)
        .map(|_| {
            let rho = rho_max * rng.gen::<f64>().sqrt();
            let th = rng.gen_range(0.0..std::f64::consts::TAU);
            DVec3::new(rho * th.cos(), rho * th.sin(), rng.gen_range(-z_max..=z_max))
        })
        .collect();
    let project = |q: &mut DVec3| {
        let h = (q.x * q.x + q.y * q.y).sqrt();
        if h > rho_max {
            let k = rho_max / h;
            q.x *= k;
            q.y *= k;
        }
        q.z = q.z.clamp(-z_max, z_max);
    };
    let grid = Grid::new(rho_max, z_max, 2.0 * r);
    let (mut cells, mut order) = (Vec::new(), Vec::new());
    let d = 2.0 * r;
    let mut worst = f64::INFINITY;
    for sweep in 1..=MAX_SWEEPS {
        grid.sort(&p, &mut cells, &mut order);
        worst = 0.0;
        for i in 0..count {
            let ci = grid.cell(p[i]);
            for nb in grid.neighbours(ci) {
                for &j in &order[cells[nb] as usize..cells[nb + 1] as usize] {
                    let j = j as usize;
                    if j <= i {
                        continue;
                    }
                    let v = p[j] - p[i];
                    let dist = v.length();
                    if dist >= d {
                        continue;
                    }
                    worst = f64::max(worst, (d - dist) / d);
                    let n = if dist > 1e-12 * d { v / dist } else { DVec3::X };
                    let shift = n * (0.5 * (PUSH * d - dist));
                    p[i] -= shift;
                    p[j] += shift;
                    project(&mut p[i]);
                    project(&mut p[j]);
                }
            }
        }
        if worst <= max_overlap {
            return Ok(Fill { centres: p, max_overlap: worst, sweeps: sweep });
        }
    }
    Err(FillError::NoConvergence { sweeps: MAX_SWEEPS, overlap: worst, bound: max_overlap })
}

/// The largest overlap between any two of `centres` (radius `r`), as a share of 2r
/// (brute force; for tests and reports).
pub fn largest_overlap(centres: &[DVec3], r: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..centres.len() {
        for j in i + 1..centres.len() {
            let dist = (centres[j] - centres[i]).length();
            worst = worst.max((2.0 * r - dist) / (2.0 * r));
        }
    }
    worst
}

/// A uniform cell grid over the centre region's bounding box.
struct Grid {
    lo: DVec3,
    cell: f64,
    dims: [usize; 3],
}

impl Grid {
    fn new(rho: f64, z: f64, cell: f64) -> Self {
        let lo = DVec3::new(-rho, -rho, -z);
        let n = |span: f64| ((span / cell).floor() as usize + 1).max(1);
        Grid { lo, cell, dims: [n(2.0 * rho), n(2.0 * rho), n(2.0 * z)] }
    }

    fn coords(&self, q: DVec3) -> [usize; 3] {
        let f = (q - self.lo) / self.cell;
        let c = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 1);
        [c(f.x, self.dims[0]), c(f.y, self.dims[1]), c(f.z, self.dims[2])]
    }

    fn cell(&self, q: DVec3) -> [usize; 3] {
        self.coords(q)
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Counting sort of the spheres by cell: `order[cells[c]..cells[c + 1]]` are in cell c.
    fn sort(&self, p: &[DVec3], cells: &mut Vec<u32>, order: &mut Vec<u32>) {
        let total = self.dims.iter().product::<usize>();
        cells.clear();
        cells.resize(total + 1, 0);
        for q in p {
            cells[self.index(self.coords(*q)) + 1] += 1;
        }
        for c in 0..total {
            cells[c + 1] += cells[c];
        }
        order.clear();
        order.resize(p.len(), 0);
        let mut fill: Vec<u32> = cells[..total].to_vec();
        for (k, q) in p.iter().enumerate() {
            let c = self.index(self.coords(*q));
            order[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
    }

    /// The flat indices of the (up to 27) cells around `c`.
    fn neighbours(&self, c: [usize; 3]) -> impl Iterator<Item = usize> + '_ {
        let range = |v: usize, n: usize| v.saturating_sub(1)..=(v + 1).min(n - 1);
        let (rx, ry, rz) = (range(c[0], self.dims[0]), range(c[1], self.dims[1]), range(c[2], self.dims[2]));
        rz.flat_map(move |z| {
            let rx = rx.clone();
            ry.clone().flat_map(move |y| rx.clone().map(move |x| self.index([x, y, z])))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 25 mm calibration stalk (§3.5): 1,264 spheres of 2 mm in Ø22.8 × 25 mm, solid
    /// fraction 0.519; every centre inside the region, largest overlap within the bound
    /// (checked by brute force, not by the fill's own grid).
    #[test]
    fn calibration_stalk_hits_its_count_within_the_overlap_bound() {
        let (radius, length, r) = (0.0114, 0.025, 0.001);
        let f = fill_cylinder(radius, length, r, 1264, 7, DEFAULT_MAX_OVERLAP).unwrap();
        assert_eq!(f.centres.len(), 1264);
        assert!((solid_fraction(radius, length, r, 1264) - 0.519).abs() < 1e-3);
        let worst = largest_overlap(&f.centres, r);
        assert!(worst <= DEFAULT_MAX_OVERLAP, "largest overlap {worst}");
        for c in &f.centres {
            assert!((c.x * c.x + c.y * c.y).sqrt() <= radius - r + 1e-12);
            assert!(c.z.abs() <= 0.5 * length - r + 1e-12);
        }
    }

    #[test]
    fn a_count_the_cylinder_cannot_hold_is_refused() {
        // 0.65 of the cylinder's volume: beyond random close packing
        let n = (0.65 * 0.0114f64.powi(2) * 0.025 / (4.0 / 3.0 * 1e-9)) as usize;
        let e = fill_cylinder(0.0114, 0.025, 0.001, n, 1, DEFAULT_MAX_OVERLAP).unwrap_err();
        assert!(matches!(e, FillError::TooMany { .. }), "{e}");
        let e = fill_cylinder(0.0009, 0.025, 0.001, 10, 1, DEFAULT_MAX_OVERLAP).unwrap_err();
        assert!(matches!(e, FillError::DoesNotFit { .. }), "{e}");
    }

    /// Same seed, same packing; another seed, another one.
    #[test]
    fn the_fill_is_seeded() {
        let a = fill_cylinder(0.005, 0.01, 0.001, 60, 3, DEFAULT_MAX_OVERLAP).unwrap();
        let b = fill_cylinder(0.005, 0.01, 0.001, 60, 3, DEFAULT_MAX_OVERLAP).unwrap();
        let c = fill_cylinder(0.005, 0.01, 0.001, 60, 4, DEFAULT_MAX_OVERLAP).unwrap();
        assert_eq!(a.centres, b.centres);
        assert_ne!(a.centres, c.centres);
    }
}
