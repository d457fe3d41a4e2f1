//! Sampled designs of a `[sweep]` table: `method = "random" | "sobol" | "lhs" | "saltelli"`,
//! `samples = N`, `seed = S`, and keys that take a distribution instead of a list of values:
//!
//! ```toml
//! [sweep]
//! method = "sobol"
//! samples = 1024
//! seed = 7                                            # default 1, recorded in run.json
//! backlash_um = { nominal = 40, tol = 10 }            # uniform on 40 ± 10
//! load_n_per_mm = { normal = [50, 5], min = 35 }      # truncated normal
//! damping_ratio = { loguniform = [0.01, 0.1] }
//! excitation.ste_amplitude_um = { uniform = [0.5, 1.5] }
//! pair = { choice = ["pairs/gp1.toml", "pairs/gp2.toml"] }
//! speed_ratio = { from = 0.5, to = 1.5, steps = 11 }  # a grid axis: each sample at every speed
//! ```
//!
//! A design is a matrix of unit points u ∈ (0, 1)^k (k sampled keys), mapped to each key's
//! distribution by its inverse CDF (so quasi-random structure survives). The matrix is a pure
//! function of (method, samples, seed, k): every shard and every resumed run sees the same
//! values, which the plan stores as the values of the sampled keys' (zipped) axes.
//!
//! * `random`: independent uniforms from ChaCha8 seeded with `seed`.
//! * `sobol`: Owen-scrambled Sobol points ([`sobol_burley`], seeded; at most 2^16 points, 256
//!   dimensions).
//! * `lhs`: a Latin hypercube: per dimension a random permutation of the N strata, one uniform
//!   draw inside each stratum.
//! * `saltelli`: the A, B, AB_i design for Sobol indices (Saltelli 2010): A and B are columns
//!   1..k and k+1..2k of one 2k-dimensional scrambled Sobol sequence of N points; AB_i is A with
//!   column i from B. Rows are block-major: A (samples 0..N), B (N..2N), then AB_1 … AB_k, so a
//!   run has N (k + 2) samples.

use crate::error::{Error, Result};
use rand_chacha::rand_core::{Rng, SeedableRng};

/// The sampling method of a `[sweep]` table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The Cartesian grid of the axes (no sampled keys).
    #[default]
    Grid,
    /// Independent uniform random points.
    Random,
    /// Owen-scrambled Sobol points.
    Sobol,
    /// Latin hypercube.
    Lhs,
    /// Saltelli's A, B, AB_i design.
    Saltelli,
}

impl Method {
    /// Parses a method name.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "grid" => Method::Grid,
            "random" => Method::Random,
            "sobol" => Method::Sobol,
            "lhs" => Method::Lhs,
            "saltelli" => Method::Saltelli,
            _ => return None,
        })
    }
}

/// The default seed of a sampled design (recorded in run.json).
pub const DEFAULT_SEED: u64 = 1;

/// The largest base sample count of the Sobol-based methods (the sequence's length limit).
pub const MAX_SOBOL_SAMPLES: usize = 1 << 16;

/// The distribution of a sampled key.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Distribution {
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal (mean, sd), optionally truncated to [min, max].
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
        /// Lower truncation.
        min: Option<f64>,
        /// Upper truncation.
        max: Option<f64>,
    },
    /// Log-uniform on [lo, hi] (lo > 0).
    LogUniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// One of the listed values, each with probability 1/m (kept as TOML values; the key's
    /// parser reads them).
    Choice {
        /// The number of values.
        count: usize,
    },
}

/// The names of the distribution forms (a table with one of them is a sampled key).
pub const FORMS: [&str; 5] = ["uniform", "normal", "nominal", "choice", "loguniform"];

/// True when a `[sweep]` table value is a distribution (not a range, not a nesting level).
pub fn is_distribution(t: &toml::Table) -> bool {
    FORMS.iter().any(|k| t.contains_key(*k))
}

fn bad(key: &str, value: impl std::fmt::Display, rule: impl Into<String>) -> Error {
    Error::input(format!("sweep.{key}"), value, rule)
}

fn num(key: &str, whole: &toml::Value, v: &toml::Value) -> Result<f64> {
    let x = match v {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        _ => return Err(bad(key, whole, format!("{v} must be a number"))),
    };
    if !x.is_finite() {
        return Err(bad(key, whole, "the distribution's numbers must be finite"));
    }
    Ok(x)
}

fn two(key: &str, whole: &toml::Value, form: &str, v: &toml::Value) -> Result<(f64, f64)> {
    match v.as_array().map(|a| a.as_slice()) {
        Some([a, b]) => Ok((num(key, whole, a)?, num(key, whole, b)?)),
        _ => Err(bad(
            key,
            whole,
            format!(
                "`{form}` takes two numbers, [{}]",
                if form == "normal" {
                    "mean, sd"
                } else {
                    "lo, hi"
                }
            ),
        )),
    }
}

/// Parses a distribution table of key `key`. Returns the distribution and, for `choice`, the
/// listed TOML values (parsed by the caller as the key's values).
pub fn parse_distribution(key: &str, t: &toml::Table) -> Result<(Distribution, Vec<toml::Value>)> {
    let whole = toml::Value::Table(t.clone());
    let forms: Vec<&str> = FORMS
        .iter()
        .copied()
        .filter(|f| t.contains_key(*f))
        .collect();
    if forms.len() != 1 {
        return Err(bad(
            key,
            &whole,
            format!(
                "give exactly one distribution form, not {}",
                forms.join(" and ")
            ),
        ));
    }
    let form = forms[0];
    let allowed: &[&str] = match form {
        "normal" => &["normal", "min", "max"],
        "nominal" => &["nominal", "tol"],
        other => std::slice::from_ref(FORMS.iter().find(|f| **f == other).expect("a form")),
    };
    if let Some(k) = t.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(bad(
            key,
            &whole,
            format!(
                "unknown field `{k}` of a `{form}` distribution (allowed: {})",
                allowed.join(", ")
            ),
        ));
    }
    let v = &t[form];
    let d = match form {
        "uniform" | "loguniform" => {
            let (lo, hi) = two(key, &whole, form, v)?;
            if lo >= hi {
                return Err(bad(key, &whole, format!("`{form}` needs lo < hi")));
            }
            if form == "loguniform" {
                if lo <= 0.0 {
                    return Err(bad(key, &whole, "`loguniform` needs lo > 0"));
                }
                Distribution::LogUniform { lo, hi }
            } else {
                Distribution::Uniform { lo, hi }
            }
        }
        "nominal" => {
            let x = num(key, &whole, v)?;
            let tol = t.get("tol").ok_or_else(|| {
                bad(
                    key,
                    &whole,
                    "`nominal` needs `tol` (uniform on nominal ± tol)",
                )
            })?;
            let tol = num(key, &whole, tol)?;
            if tol <= 0.0 {
                return Err(bad(key, &whole, "`tol` must be > 0"));
            }
            Distribution::Uniform {
                lo: x - tol,
                hi: x + tol,
            }
        }
        "normal" => {
            let (mean, sd) = two(key, &whole, form, v)?;
            if sd <= 0.0 {
                return Err(bad(key, &whole, "the normal's sd must be > 0"));
            }
            let min = t.get("min").map(|m| num(key, &whole, m)).transpose()?;
            let max = t.get("max").map(|m| num(key, &whole, m)).transpose()?;
            if let (Some(a), Some(b)) = (min, max) {
                if a >= b {
                    return Err(bad(key, &whole, "truncation needs min < max"));
                }
            }
            // A truncation window far in a tail has (numerically) no probability.
            let (pa, pb) = normal_window(mean, sd, min, max);
            if pb - pa < 1e-12 {
                return Err(bad(
                    key,
                    &whole,
                    "the truncation window [min, max] holds (numerically) none of the normal's probability",
                ));
            }
            Distribution::Normal { mean, sd, min, max }
        }
        "choice" => {
            let a = v
                .as_array()
                .filter(|a| !a.is_empty())
                .ok_or_else(|| bad(key, &whole, "`choice` takes a non-empty list of values"))?;
            return Ok((Distribution::Choice { count: a.len() }, a.clone()));
        }
        _ => unreachable!("a known form"),
    };
    Ok((d, vec![]))
}

/// The standard normal CDF Φ(x).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// The standard normal quantile Φ⁻¹(p), 0 < p < 1: Acklam's rational approximation refined by
/// one Halley step on [`normal_cdf`] (relative error near machine precision).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let lo = 0.02425;
    let x = if p < lo {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - lo {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // One Halley step.
    let e = normal_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (x * x / 2.0).exp();
    x - u / (1.0 + x * u / 2.0)
}

fn normal_window(mean: f64, sd: f64, min: Option<f64>, max: Option<f64>) -> (f64, f64) {
    (
        min.map_or(0.0, |a| normal_cdf((a - mean) / sd)),
        max.map_or(1.0, |b| normal_cdf((b - mean) / sd)),
    )
}

impl Distribution {
    /// The value at unit coordinate u ∈ (0, 1) (inverse CDF); for `choice` the index of the
    /// chosen value, as a number.
    pub fn at(&self, u: f64) -> f64 {
        match *self {
            Distribution::Uniform { lo, hi } => lo + u * (hi - lo),
            Distribution::LogUniform { lo, hi } => (lo.ln() + u * (hi / lo).ln()).exp(),
            Distribution::Normal { mean, sd, min, max } => {
                let (pa, pb) = normal_window(mean, sd, min, max);
                let x = mean + sd * normal_quantile(pa + u * (pb - pa));
                // Rounding in the far tail must not leave the window.
                x.clamp(
                    min.unwrap_or(f64::NEG_INFINITY),
                    max.unwrap_or(f64::INFINITY),
                )
            }
            Distribution::Choice { count } => ((u * count as f64) as usize).min(count - 1) as f64,
        }
    }
}

/// The unit points of a design: `rows` × `k`, row-major, every coordinate in (0, 1).
#[derive(Debug, Clone, PartialEq)]
pub struct UnitDesign {
    /// Number of rows (samples run).
    pub rows: usize,
    /// Number of dimensions (sampled keys).
    pub k: usize,
    /// Row-major coordinates.
    pub u: Vec<f64>,
}

impl UnitDesign {
    /// Coordinate `j` of row `r`.
    pub fn get(&self, r: usize, j: usize) -> f64 {
        self.u[r * self.k + j]
    }
}

/// 24-bit Sobol coordinate to the middle of its cell: strictly inside (0, 1).
fn sobol_u(i: usize, dim: usize, seed: u64) -> f64 {
    let s = sobol_burley::sample(i as u32, dim as u32, seed as u32 ^ (seed >> 32) as u32) as f64;
    s + 0.5 / (1u64 << 24) as f64
}

fn chacha_u(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// Rows of a design of `n` base samples over `k` keys.
pub fn rows(method: Method, n: usize, k: usize) -> usize {
    match method {
        Method::Saltelli => n * (k + 2),
        _ => n,
    }
}

/// The unit design of `method` with `n` base samples over `k` dimensions from `seed`.
pub fn unit_design(method: Method, n: usize, k: usize, seed: u64) -> Result<UnitDesign> {
    let sobolish = matches!(method, Method::Sobol | Method::Saltelli);
    if n == 0 {
        return Err(bad("samples", n, "must be >= 1"));
    }
    if sobolish && n > MAX_SOBOL_SAMPLES {
        return Err(bad(
            "samples",
            n,
            format!("the Sobol sequence has at most {MAX_SOBOL_SAMPLES} points (2^16); use method = \"random\" or \"lhs\" for more"),
        ));
    }
    let dims = if method == Method::Saltelli { 2 * k } else { k };
    if sobolish && dims > 256 {
        return Err(bad(
            "method",
            format!("{method:?}").to_lowercase(),
            format!("the Sobol sequence has 256 dimensions; {dims} are needed"),
        ));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let u = match method {
        Method::Grid => return Err(bad("method", "grid", "a grid has no sampled design")),
        Method::Random => (0..n * k).map(|_| chacha_u(&mut rng)).collect(),
        Method::Sobol => (0..n)
            .flat_map(|i| (0..k).map(move |j| sobol_u(i, j, seed)))
            .collect(),
        Method::Lhs => {
            let mut u = vec![0.0; n * k];
            for j in 0..k {
                let mut perm: Vec<usize> = (0..n).collect();
                for i in (1..n).rev() {
                    let r = (rng.next_u64() % (i as u64 + 1)) as usize;
                    perm.swap(i, r);
                }
                for (i, &p) in perm.iter().enumerate() {
                    u[i * k + j] = (p as f64 + chacha_u(&mut rng)) / n as f64;
                }
            }
            u
        }
        Method::Saltelli => {
            let a = |i: usize, j: usize| sobol_u(i, j, seed);
            let b = |i: usize, j: usize| sobol_u(i, k + j, seed);
            let mut u = Vec::with_capacity(n * (k + 2) * k);
            for i in 0..n {
                u.extend((0..k).map(|j| a(i, j)));
            }
            for i in 0..n {
                u.extend((0..k).map(|j| b(i, j)));
            }
            for c in 0..k {
                for i in 0..n {
                    u.extend((0..k).map(|j| if j == c { b(i, j) } else { a(i, j) }));
                }
            }
            u
        }
    };
    Ok(UnitDesign {
        rows: rows(method, n, k),
        k,
        u,
    })
}

/// The centred L2 discrepancy of points in [0, 1]^k (Hickernell 1998), closed form; smaller is
/// more uniform.
pub fn centred_l2_discrepancy(d: &UnitDesign) -> f64 {
    let n = d.rows as f64;
    let k = d.k as i32;
    let mut s1 = 0.0;
    for r in 0..d.rows {
        let mut p = 1.0;
        for j in 0..d.k {
            let z = (d.get(r, j) - 0.5).abs();
            p *= 1.0 + 0.5 * z - 0.5 * z * z;
        }
        s1 += p;
    }
    let mut s2 = 0.0;
    for r in 0..d.rows {
        for q in 0..d.rows {
            let mut p = 1.0;
            for j in 0..d.k {
                let (x, y) = (d.get(r, j), d.get(q, j));
                p *= 1.0 + 0.5 * (x - 0.5).abs() + 0.5 * (y - 0.5).abs() - 0.5 * (x - y).abs();
            }
            s2 += p;
        }
    }
    ((13.0f64 / 12.0).powi(k) - 2.0 / n * s1 + s2 / (n * n)).sqrt()
}

/// What run.json records of a sampled design.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DesignInfo {
    /// The method.
    pub method: Method,
    /// Base samples N (`samples`).
    pub samples: usize,
    /// The seed.
    pub seed: u64,
    /// Samples run: N, or N (k + 2) for `saltelli`.
    pub rows: usize,
    /// The sampled keys (as written, in design-dimension order) and their distributions.
    pub keys: Vec<SampledKeyInfo>,
}

/// One sampled key of a design.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SampledKeyInfo {
    /// The key as written.
    pub key: String,
    /// Its results column(s).
    pub columns: Vec<String>,
    /// Its distribution.
    pub distribution: Distribution,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_quantile_inverts_the_cdf() {
        for p in [1e-10, 1e-4, 0.01, 0.1, 0.3, 0.5, 0.77, 0.975, 0.999_99] {
            let x = normal_quantile(p);
            assert!((normal_cdf(x) - p).abs() < 1e-13 * p.max(1e-3), "{p}: {x}");
        }
        assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-12);
    }

    #[test]
    fn designs_are_deterministic_and_inside_the_cube() {
        for m in [Method::Random, Method::Sobol, Method::Lhs, Method::Saltelli] {
            let a = unit_design(m, 64, 3, 9).unwrap();
            assert_eq!(a, unit_design(m, 64, 3, 9).unwrap());
            assert_ne!(
                a,
                unit_design(m, 64, 3, 10).unwrap(),
                "{m:?}: the seed matters"
            );
            assert!(a.u.iter().all(|&u| u > 0.0 && u < 1.0));
            assert_eq!(a.u.len(), a.rows * 3);
        }
    }

    #[test]
    fn lhs_has_one_point_per_stratum() {
        let d = unit_design(Method::Lhs, 50, 4, 3).unwrap();
        for j in 0..4 {
            let mut s: Vec<usize> = (0..50).map(|r| (d.get(r, j) * 50.0) as usize).collect();
            s.sort_unstable();
            assert_eq!(s, (0..50).collect::<Vec<_>>());
        }
    }

    #[test]
    fn saltelli_blocks_share_columns() {
        let (n, k) = (16, 3);
        let d = unit_design(Method::Saltelli, n, k, 5).unwrap();
        assert_eq!(d.rows, n * (k + 2));
        for c in 0..k {
            for i in 0..n {
                let ab = (2 + c) * n + i;
                for j in 0..k {
                    let want = if j == c { d.get(n + i, j) } else { d.get(i, j) };
                    assert_eq!(d.get(ab, j), want);
                }
            }
        }
    }

    #[test]
    fn sobol_is_more_uniform_than_random() {
        let s = centred_l2_discrepancy(&unit_design(Method::Sobol, 256, 4, 1).unwrap());
        let r = centred_l2_discrepancy(&unit_design(Method::Random, 256, 4, 1).unwrap());
        assert!(s < 0.5 * r, "sobol {s} vs random {r}");
    }

    #[test]
    fn marginals_match_their_distributions() {
        let n = 4096;
        let d = unit_design(Method::Random, n, 1, 2).unwrap();
        let draw =
            |dist: &Distribution| -> Vec<f64> { (0..n).map(|r| dist.at(d.get(r, 0))).collect() };
        let stats = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            let v = x.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64;
            let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (m, v.sqrt(), lo, hi)
        };
        let se = 1.0 / (n as f64).sqrt();
        // Uniform 30..50: mean 40, sd 20/√12.
        let (m, s, lo, hi) = stats(&draw(&Distribution::Uniform { lo: 30.0, hi: 50.0 }));
        assert!(
            (m - 40.0).abs() < 4.0 * 5.77 * se && (s - 5.7735).abs() < 0.2,
            "{m} {s}"
        );
        assert!(lo >= 30.0 && hi <= 50.0 && lo < 30.1 && hi > 49.9);
        // Normal (10, 2).
        let (m, s, ..) = stats(&draw(&Distribution::Normal {
            mean: 10.0,
            sd: 2.0,
            min: None,
            max: None,
        }));
        assert!(
            (m - 10.0).abs() < 4.0 * 2.0 * se && (s - 2.0).abs() < 0.1,
            "{m} {s}"
        );
        // Normal truncated to [mean, ∞): the half-normal, mean μ + σ√(2/π).
        let (m, _, lo, _) = stats(&draw(&Distribution::Normal {
            mean: 0.0,
            sd: 1.0,
            min: Some(0.0),
            max: None,
        }));
        assert!(
            lo >= 0.0 && (m - (2.0 / std::f64::consts::PI).sqrt()).abs() < 4.0 * se,
            "{m}"
        );
        // Log-uniform 0.01..0.1: mean (hi − lo)/ln(hi/lo).
        let (m, _, lo, hi) = stats(&draw(&Distribution::LogUniform { lo: 0.01, hi: 0.1 }));
        let want = 0.09 / 10f64.ln();
        assert!(
            (m - want).abs() < 4.0 * 0.026 * se && lo >= 0.01 && hi <= 0.1,
            "{m} {want}"
        );
        // Choice of 3: each index about a third.
        let c = draw(&Distribution::Choice { count: 3 });
        for i in 0..3 {
            let f = c.iter().filter(|&&x| x == i as f64).count() as f64 / n as f64;
            assert!((f - 1.0 / 3.0).abs() < 4.0 * 0.4714 * se, "{i}: {f}");
        }
    }

    #[test]
    fn distribution_errors_name_the_rule() {
        let t = |s: &str| -> toml::Table {
            toml::from_str(&format!("x = {s}"))
                .map(|v: toml::Table| v["x"].as_table().unwrap().clone())
                .unwrap()
        };
        for (src, want) in [
            ("{ uniform = [2, 1] }", "lo < hi"),
            ("{ uniform = [1] }", "two numbers"),
            ("{ loguniform = [0, 1] }", "lo > 0"),
            ("{ nominal = 40 }", "tol"),
            ("{ nominal = 40, tol = -1 }", "> 0"),
            ("{ normal = [1, 0] }", "sd must be > 0"),
            ("{ normal = [0, 1], min = 50 }", "none of the normal"),
            ("{ choice = [] }", "non-empty"),
            ("{ uniform = [0, 1], sd = 2 }", "unknown field `sd`"),
            ("{ uniform = [0, 1], choice = [1] }", "exactly one"),
        ] {
            let e = parse_distribution("backlash_um", &t(src))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(want) && e.contains("sweep.backlash_um"),
                "{src}: {e}"
            );
        }
    }
}
