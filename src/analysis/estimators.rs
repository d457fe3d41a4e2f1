//! Pure estimators over plain numbers: moments, quantiles, the Wilson interval of a binomial
//! proportion, and Sobol sensitivity indices from a Saltelli design (Saltelli 2010 first-order,
//! Jansen 1999 total) with bootstrap intervals.

use rand_chacha::rand_core::{Rng, SeedableRng};

/// The quantile levels reported by `stats`.
pub const QUANTILES: [(f64, &str); 5] = [
    (0.01, "p01"),
    (0.05, "p05"),
    (0.50, "p50"),
    (0.95, "p95"),
    (0.99, "p99"),
];

/// Mean and sample standard deviation (n − 1) of `x` (NaN sd for n < 2).
pub fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, if x.len() < 2 { f64::NAN } else { v.sqrt() })
}

/// The `q`-quantile of sorted data, linearly interpolated between order statistics (type 7,
/// numpy's default): h = (n − 1) q.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The 95 % Wilson score interval of k successes in n trials (z = 1.96).
pub fn wilson(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [f64::NAN, f64::NAN];
    }
    let z = 1.959_963_984_540_054;
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let c = p + z * z / (2.0 * nf);
    let h = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt();
    let d = 1.0 + z * z / nf;
    [((c - h) / d).max(0.0), ((c + h) / d).min(1.0)]
}

/// First-order and total indices of one input, with bootstrap 95 % intervals.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Index {
    /// First-order index S_i (Saltelli 2010).
    pub first: f64,
    /// Total index S_Ti (Jansen 1999).
    pub total: f64,
    /// Bootstrap 2.5 % and 97.5 % quantiles of S_i.
    pub first_ci: [f64; 2],
    /// Bootstrap 2.5 % and 97.5 % quantiles of S_Ti.
    pub total_ci: [f64; 2],
}

/// Bootstrap resamples of the Sobol indices.
pub const BOOTSTRAP: usize = 1000;

fn point_indices(fa: &[f64], fb: &[f64], fab: &[Vec<f64>], rows: &[usize]) -> Vec<(f64, f64)> {
    let n = rows.len() as f64;
    // V over A ∪ B.
    let m = rows.iter().map(|&j| fa[j] + fb[j]).sum::<f64>() / (2.0 * n);
    let v = rows
        .iter()
        .map(|&j| (fa[j] - m).powi(2) + (fb[j] - m).powi(2))
        .sum::<f64>()
        / (2.0 * n);
    fab.iter()
        .map(|f| {
            let s = rows.iter().map(|&j| fb[j] * (f[j] - fa[j])).sum::<f64>() / n;
            let t = rows.iter().map(|&j| (fa[j] - f[j]).powi(2)).sum::<f64>() / (2.0 * n);
            (s / v, t / v)
        })
        .collect()
}

/// Sobol indices from the evaluations of a Saltelli design: `fa`, `fb` the N values at A and
/// B, `fab[i]` the N values at AB_i. Bootstrap: the N row indices resampled with replacement
/// (the same rows in A, B and every AB_i), [`BOOTSTRAP`] times from `seed`; percentile intervals.
pub fn sobol_indices(fa: &[f64], fb: &[f64], fab: &[Vec<f64>], seed: u64) -> Vec<Index> {
    let n = fa.len();
    let all: Vec<usize> = (0..n).collect();
    let point = point_indices(fa, fb, fab, &all);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut boots: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); fab.len()];
    let mut rows = vec![0usize; n];
    for _ in 0..BOOTSTRAP {
        for r in rows.iter_mut() {
            *r = (rng.next_u64() % n as u64) as usize;
        }
        for (b, (s, t)) in boots.iter_mut().zip(point_indices(fa, fb, fab, &rows)) {
            b.0.push(s);
            b.1.push(t);
        }
    }
    let ci = |v: &mut Vec<f64>| {
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        [quantile_sorted(v, 0.025), quantile_sorted(v, 0.975)]
    };
    point
        .into_iter()
        .zip(boots.iter_mut())
        .map(|((first, total), (bs, bt))| Index {
            first,
            total,
            first_ci: ci(bs),
            total_ci: ci(bt),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_moments_match_hand_values() {
        let x = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(quantile_sorted(&x, 0.5), 3.0);
        // h = 4 · 0.95 = 3.8: 4 + 0.8 · 6.
        assert!((quantile_sorted(&x, 0.95) - 8.8).abs() < 1e-12);
        let (m, s) = mean_sd(&x);
        assert_eq!(m, 4.0);
        assert!((s - (50.0f64 / 4.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn wilson_matches_the_closed_form() {
        // k = 0: upper end z²/(n + z²).
        let [lo, hi] = wilson(0, 100);
        let z2 = 1.959_963_984_540_054f64.powi(2);
        assert!(lo.abs() < 1e-15);
        assert!((hi - z2 / (100.0 + z2)).abs() < 1e-12);
        // Symmetric about 1/2 at k = n/2; covers p̂.
        let [lo, hi] = wilson(50, 100);
        assert!((lo + hi - 1.0).abs() < 1e-12 && lo < 0.5 && hi > 0.5);
        assert!((lo - 0.4038).abs() < 1e-3, "{lo}");
    }

    /// Evaluates `f` on a Saltelli design of N base samples over `k` inputs mapped from the
    /// unit cube by `map`, and returns the indices.
    fn saltelli(
        n: usize,
        k: usize,
        map: impl Fn(f64) -> f64,
        f: impl Fn(&[f64]) -> f64,
    ) -> Vec<Index> {
        use crate::sweep::sampling::{unit_design, Method};
        let d = unit_design(Method::Saltelli, n, k, 11).unwrap();
        let y: Vec<f64> = (0..d.rows)
            .map(|r| f(&(0..k).map(|j| map(d.get(r, j))).collect::<Vec<_>>()))
            .collect();
        let fa = y[..n].to_vec();
        let fb = y[n..2 * n].to_vec();
        let fab: Vec<Vec<f64>> = (0..k)
            .map(|i| y[(2 + i) * n..(3 + i) * n].to_vec())
            .collect();
        sobol_indices(&fa, &fb, &fab, 3)
    }

    fn inside(x: f64, ci: [f64; 2]) -> bool {
        ci[0] <= x && x <= ci[1]
    }

    #[test]
    fn ishigami_indices_are_inside_their_bootstrap_intervals() {
        use std::f64::consts::PI;
        let (a, b) = (7.0, 0.1);
        // Analytic: V1 = ½(1 + bπ⁴/5)², V2 = a²/8, V13 = b²π⁸(1/18 − 1/50).
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
        let v = v1 + v2 + v13;
        let first = [v1 / v, v2 / v, 0.0];
        let total = [(v1 + v13) / v, v2 / v, v13 / v];
        assert!((first[0] - 0.3139).abs() < 1e-4 && (total[2] - 0.2437).abs() < 1e-4);
        let idx = saltelli(
            4096,
            3,
            |u| -PI + 2.0 * PI * u,
            |x| x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin(),
        );
        for (i, s) in idx.iter().enumerate() {
            assert!(
                inside(first[i], s.first_ci),
                "S{}: {} {:?} vs {}",
                i + 1,
                s.first,
                s.first_ci,
                first[i]
            );
            assert!(
                inside(total[i], s.total_ci),
                "ST{}: {} {:?} vs {}",
                i + 1,
                s.total,
                s.total_ci,
                total[i]
            );
            assert!((s.first - first[i]).abs() < 0.03 && (s.total - total[i]).abs() < 0.03);
            assert!(s.first_ci[1] - s.first_ci[0] < 0.1, "{:?}", s.first_ci);
        }
    }

    #[test]
    fn linear_additive_indices_are_c_squared_over_the_sum() {
        let c = [1.0, 2.0, 3.0, 0.5];
        let sum: f64 = c.iter().map(|x| x * x).sum();
        let idx = saltelli(
            1024,
            4,
            |u| u,
            |x| x.iter().zip(&c).map(|(x, c)| c * x).sum(),
        );
        for (i, s) in idx.iter().enumerate() {
            let want = c[i] * c[i] / sum;
            assert!(inside(want, s.first_ci), "S{i}: {s:?} vs {want}");
            assert!(inside(want, s.total_ci), "ST{i}: {s:?} vs {want}");
        }
    }
}
