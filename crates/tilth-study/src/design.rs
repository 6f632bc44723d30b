//! Designs: which factor values each case gets. Full factorial, one factor at a time, an
//! explicit list, orthogonal arrays L(p²) for prime p (L25 for 5 levels), and Latin
//! hypercube samples.

/// SplitMix64: a tiny, well-mixed generator; used for case seeds and LHS draws so that both
/// depend only on the study seed and the case index (no RNG crate needed).
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of case `index` from the study seed: kept below 2⁶³ so it fits a TOML integer.
pub fn case_seed(study_seed: u64, index: usize) -> u64 {
    splitmix64(study_seed ^ splitmix64(index as u64 + 1)) >> 1
}

/// Every combination of the levels; the first factor varies slowest.
pub fn full_factorial(levels: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut runs = vec![vec![]];
    for lv in levels {
        let mut next = Vec::with_capacity(runs.len() * lv.len());
        for r in &runs {
            for &v in lv {
                let mut r = r.clone();
                r.push(v);
                next.push(r);
            }
        }
        runs = next;
    }
    runs
}

/// Each factor swept over its levels with the others at `base`; a point shared by two
/// sweeps (the base itself) is run once.
pub fn ofat(levels: &[Vec<f64>], base: &[f64]) -> Vec<Vec<f64>> {
    let mut runs: Vec<Vec<f64>> = Vec::new();
    for (f, lv) in levels.iter().enumerate() {
        for &v in lv {
            let mut r = base.to_vec();
            r[f] = v;
            if !runs.contains(&r) {
                runs.push(r);
            }
        }
    }
    runs
}

/// The orthogonal array L(p²) of strength 2 for a prime p: rows (i, j), i, j ∈ 0..p, and
/// p + 1 columns i, j, i + j, i + 2j, …, i + (p−1)j (mod p) — the Galois-field
/// construction. Any two columns hold every pair of levels exactly once. Returns level
/// indices, `columns` columns (≤ p + 1).
pub fn orthogonal_array(p: usize, columns: usize) -> Result<Vec<Vec<usize>>, String> {
    let prime = p >= 2 && (2..p).all(|d| p % d != 0);
    if !prime {
        return Err(format!(
            "an orthogonal array L(p²) needs a prime number of levels (2, 3, 5, 7, …); the factors have {p}"
        ));
    }
    if columns > p + 1 {
        return Err(format!(
            "L{} holds at most {} factors of {p} levels; the study has {columns}",
            p * p,
            p + 1
        ));
    }
    let mut rows = Vec::with_capacity(p * p);
    for i in 0..p {
        for j in 0..p {
            let mut r = vec![i, j];
            for k in 1..p {
                r.push((i + k * j) % p);
            }
            r.truncate(columns);
            rows.push(r);
        }
    }
    Ok(rows)
}

/// A Latin hypercube of `n` points in the unit cube of dimension `dim`: each axis cut
/// into n equal strata, each stratum used once, a uniform point inside it.
pub fn latin_hypercube(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut state = splitmix64(seed ^ 0x1A7E_5EED);
    let mut next = || {
        state = splitmix64(state);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pts = vec![vec![0.0; dim]; n];
    for d in 0..dim {
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = ((next() * (i + 1) as f64) as usize).min(i);
            perm.swap(i, j);
        }
        for (k, p) in pts.iter_mut().enumerate() {
            p[d] = (perm[k] as f64 + next()) / n as f64;
        }
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l25_is_orthogonal_every_pair_of_columns_balanced() {
        let a = orthogonal_array(5, 6).unwrap();
        assert_eq!(a.len(), 25);
        for c1 in 0..6 {
            for c2 in c1 + 1..6 {
                let mut count = [[0usize; 5]; 5];
                for r in &a {
                    count[r[c1]][r[c2]] += 1;
                }
                assert!(count.iter().flatten().all(|&c| c == 1), "columns {c1}, {c2}: {count:?}");
            }
            // each level 5 times per column
            for l in 0..5 {
                assert_eq!(a.iter().filter(|r| r[c1] == l).count(), 5);
            }
        }
        assert!(orthogonal_array(5, 7).unwrap_err().contains("at most 6"));
        assert!(orthogonal_array(4, 2).unwrap_err().contains("prime"));
    }

    #[test]
    fn factorial_ofat_and_lhs_shapes() {
        let f = full_factorial(&[vec![1.0, 2.0], vec![10.0, 20.0, 30.0]]);
        assert_eq!(f.len(), 6);
        assert_eq!(f[0], vec![1.0, 10.0]);
        assert_eq!(f[1], vec![1.0, 20.0]);
        assert_eq!(f[5], vec![2.0, 30.0]);
        // base (20, 17): α sweep includes 20 → (20, 17); β sweep without 17 → 10 runs
        let lv = vec![vec![10.0, 15.0, 20.0, 25.0, 30.0]; 2];
        assert_eq!(ofat(&lv, &[20.0, 17.0]).len(), 10);
        // base on both sweeps → shared point once: 9
        assert_eq!(ofat(&lv, &[20.0, 20.0]).len(), 9);
        let h = latin_hypercube(8, 3, 4);
        for d in 0..3 {
            let mut strata: Vec<usize> = h.iter().map(|p| (p[d] * 8.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..8).collect::<Vec<_>>());
        }
        assert_eq!(h, latin_hypercube(8, 3, 4));
        assert_ne!(case_seed(1, 0), case_seed(1, 1));
        assert!(case_seed(u64::MAX, 3) < 1 << 63);
    }
}
