//! The loaded (quasi-static) transmission error: at each mesh phase the approach x along the
//! line of action that carries the load F_n on the tooth pairs in contact,
//!
//!   Σ_j k_j(φ)·max(0, x − e_j(φ)) = F_n,
//!
//! k_j the per-pair stiffness at pair j's contact point and e_j its unloaded gap (profile
//! relief). The left side is piecewise linear, continuous and non-decreasing in x, so the
//! solution is exact with an active set: sort the pairs by gap, add them one by one until the
//! next gap lies above the solution ([`solve_load_sharing`]). Without modifications
//! x = F_n / Σ_j k_j exactly.

use super::MAX_PAIRS;

/// Solves Σ_j k_j·max(0, x − e_j) = `load` for x (pairs with k_j ≤ 0 are out of contact and
/// ignored). `load` is in units of k·e (k \[N/m\] and e \[µm\]: load = F \[N\]·1e6). Returns NaN
/// when no pair is in contact. For `load` = 0 the result is the smallest gap.
pub fn solve_load_sharing(k: &[f64], e: &[f64], load: f64) -> f64 {
    let mut idx: [usize; 8] = [0; 8];
    let mut n = 0;
    for (j, &kj) in k.iter().enumerate().take(8) {
        if kj > 0.0 {
            idx[n] = j;
            n += 1;
        }
    }
    if n == 0 {
        return f64::NAN;
    }
    let idx = &mut idx[..n];
    idx.sort_by(|&a, &b| e[a].total_cmp(&e[b]));
    let (mut sk, mut ske) = (0.0, 0.0);
    let mut x = f64::NAN;
    for m in 0..n {
        sk += k[idx[m]];
        ske += k[idx[m]] * e[idx[m]];
        x = (load + ske) / sk;
        if m + 1 == n || x <= e[idx[m + 1]] {
            break;
        }
    }
    x
}

/// The loaded TE over one mesh cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedTe {
    /// Sample phases i/N.
    pub phase: Vec<f64>,
    /// Per-slot unloaded gap at each slot's contact point \[µm\].
    pub gap_um: Vec<[f64; MAX_PAIRS]>,
    /// Loaded TE x(φ) \[µm\].
    pub lte_um: Vec<f64>,
    /// Number of pairs carrying load at each sample.
    pub loaded_pairs: Vec<u32>,
    /// Whether the pair leaving at E and the pair entering at A carry no load at those points
    /// (then x(φ) has no jump; otherwise the load steps when a pair leaves or enters).
    pub continuous: bool,
}

/// Summary of a loaded-TE cycle \[µm\].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LteSummary {
    /// Mean over the cycle.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Peak-to-peak max − min.
    pub pp: f64,
}

impl LoadedTe {
    /// Solves the cycle at `samples` phases i/N for the normal load `force_n` \[N\], with
    /// per-slot stiffness `k(φ)` \[N/m\] and per-slot gaps `e(φ)` \[µm\] (slot j at s = (φ + j)·p_b
    /// from A). `exit_phase` = ε_α − ⌊ε_α⌋ (where the last slot leaves at E) is used for the
    /// continuity test: the LTE is continuous when neither the pair leaving at E nor the pair
    /// entering at A is loaded there.
    pub fn solve(
        k: &dyn Fn(f64) -> [f64; MAX_PAIRS],
        e: &dyn Fn(f64) -> [f64; MAX_PAIRS],
        force_n: f64,
        samples: usize,
        contact_ratio: f64,
    ) -> LoadedTe {
        let n = samples.max(1);
        let load = force_n * 1e6;
        let mut t = LoadedTe {
            phase: Vec::with_capacity(n),
            gap_um: Vec::with_capacity(n),
            lte_um: Vec::with_capacity(n),
            loaded_pairs: Vec::with_capacity(n),
            continuous: true,
        };
        for i in 0..n {
            let phase = i as f64 / n as f64;
            let (kk, ee) = (k(phase), e(phase));
            let x = solve_load_sharing(&kk, &ee, load);
            t.phase.push(phase);
            t.gap_um.push(ee);
            t.lte_um.push(x);
            t.loaded_pairs
                .push((0..MAX_PAIRS).filter(|&j| kk[j] > 0.0 && x > ee[j]).count() as u32);
        }
        t.continuous = ends_unloaded(k, e, load, contact_ratio);
        t
    }

    /// Mean, min, max, peak-to-peak.
    pub fn summary(&self) -> LteSummary {
        summarize(&self.lte_um)
    }

    /// The effective (loaded) contact ratio: the mean number of pairs carrying load, i.e. the
    /// loaded length of the path of contact over p_b (ε_α without modification).
    pub fn effective_contact_ratio(&self) -> f64 {
        self.loaded_pairs.iter().map(|&c| c as f64).sum::<f64>() / self.loaded_pairs.len() as f64
    }
}

/// Mean, min, max and peak-to-peak of `x`.
pub fn summarize(x: &[f64]) -> LteSummary {
    let min = x.iter().copied().fold(f64::INFINITY, f64::min);
    let max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    LteSummary {
        mean: x.iter().sum::<f64>() / x.len() as f64,
        min,
        max,
        pp: max - min,
    }
}

/// True when the pair about to leave at E and the pair just entered at A carry no load.
fn ends_unloaded(
    k: &dyn Fn(f64) -> [f64; MAX_PAIRS],
    e: &dyn Fn(f64) -> [f64; MAX_PAIRS],
    load: f64,
    contact_ratio: f64,
) -> bool {
    const TINY: f64 = 1e-9;
    let last = (contact_ratio.floor() as usize).min(MAX_PAIRS - 1);
    let exit = contact_ratio - contact_ratio.floor();
    let loaded = |phase: f64, j: usize| {
        let (kk, ee) = (k(phase), e(phase));
        if kk[j] <= 0.0 {
            return false;
        }
        let x = solve_load_sharing(&kk, &ee, load);
        x > ee[j] + 1e-9 * x.abs().max(1e-3)
    };
    !(loaded(exit - TINY, last) || loaded(TINY, 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn active_set_is_exact() {
        // Two pairs, k = 1 and 2, gaps 0 and 1: at load 0.5 only the first pair carries it.
        assert_eq!(solve_load_sharing(&[1.0, 2.0], &[0.0, 1.0], 0.5), 0.5);
        // At load 4: x = (4 + 2)/3 = 2 (both loaded: 1·2 + 2·1 = 4).
        assert_eq!(solve_load_sharing(&[1.0, 2.0], &[0.0, 1.0], 4.0), 2.0);
        // Order of the input does not matter; out-of-contact pairs are ignored.
        assert_eq!(
            solve_load_sharing(&[2.0, 0.0, 1.0], &[1.0, -5.0, 0.0], 4.0),
            2.0
        );
        assert!(solve_load_sharing(&[0.0], &[0.0], 1.0).is_nan());
    }
}
