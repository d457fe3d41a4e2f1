//! The sampled mesh-stiffness cycle: per-pair ("slot") and total stiffness over one mesh period.
//!
//! Phase convention: phase φ ∈ [0, 1) spans one base pitch p_b. At phase φ the tooth pair in
//! slot `j` (j = 0, 1, 2) has its contact point at s = (φ + j)·p_b measured from point A (start
//! of engagement) along the line of action; it is in contact while s < AE. Slot 0 is always in
//! contact (ε_α ≥ 1); slot 1 is in contact for φ < ε_α − 1 (the double-contact zones AB/DE);
//! slot 2 only where ε_α > 2.
//!
//! This table is the single source of stiffness for both integrators. The CSV written by
//! `gearsweep stiffness --table` is the same format that `[stiffness] model = "table"` reads.

use super::cycle_csv::{check_uniform_phases, periodic_lerp, read_columns, Column};
use crate::error::{Error, Result};
use std::path::Path;

/// Most tooth pairs that can be in contact at once (ε_α < 3); defined with the geometry that
/// checks it.
pub use crate::geometry::MAX_PAIRS;

/// CSV header written and expected by [`MeshStiffnessTable::write_csv`] / [`read_csv`](MeshStiffnessTable::read_csv).
pub const CSV_HEADER: [&str; 6] = [
    "mesh_phase",
    "position_mm",
    "pair1_n_per_um",
    "pair2_n_per_um",
    "pair3_n_per_um",
    "total_n_per_um",
];

/// A stiffness in N/m as a message shows it: N/µm, 9 significant digits.
fn n_per_um(k: f64) -> String {
    let x = k / 1e6;
    crate::error::num(format!("{x:.8e}").parse().unwrap_or(x))
}

/// One mesh cycle of stiffness, sampled at phases `i/N`, i = 0..N.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshStiffnessTable {
    /// Sample phases in [0, 1), uniformly spaced, starting at 0.
    pub phase: Vec<f64>,
    /// Position of slot 0's contact point along the line of action, measured from T1 \[m\]
    /// (NaN when unknown, e.g. a user table without positions).
    pub position_m: Vec<f64>,
    /// Per-slot stiffness \[N/m\]; zero where that slot is out of contact.
    pub pair_n_per_m: Vec<[f64; MAX_PAIRS]>,
}

impl MeshStiffnessTable {
    /// `samples` phases i/N of a cycle whose slot 0 starts at `start_m` from T1 and advances
    /// one `pitch_m` per cycle, with per-slot stiffness `slot(phase)` (checked by
    /// [`validate`](Self::validate)).
    pub fn from_slots(
        samples: usize,
        start_m: f64,
        pitch_m: f64,
        slot: impl Fn(f64) -> [f64; MAX_PAIRS],
    ) -> crate::error::Result<Self> {
        if samples < 2 {
            return Err(crate::error::Error::input(
                "samples",
                samples,
                "a stiffness table needs at least 2 samples",
            ));
        }
        let mut t = MeshStiffnessTable {
            phase: Vec::with_capacity(samples),
            position_m: Vec::with_capacity(samples),
            pair_n_per_m: Vec::with_capacity(samples),
        };
        for i in 0..samples {
            let phase = i as f64 / samples as f64;
            t.phase.push(phase);
            t.position_m.push(start_m + phase * pitch_m);
            t.pair_n_per_m.push(slot(phase));
        }
        t.validate("stiffness table")?;
        Ok(t)
    }

    /// A table whose single slot has the constant stiffness `k_n_per_m`.
    pub fn constant(k_n_per_m: f64, samples: usize) -> Self {
        let n = samples.max(1);
        Self {
            phase: (0..n).map(|i| i as f64 / n as f64).collect(),
            position_m: vec![f64::NAN; n],
            pair_n_per_m: vec![[k_n_per_m, 0.0, 0.0]; n],
        }
    }

    /// Number of samples in the cycle.
    pub fn len(&self) -> usize {
        self.phase.len()
    }

    /// True when the table has no samples.
    pub fn is_empty(&self) -> bool {
        self.phase.is_empty()
    }

    /// Number of slots that are ever in contact (1..=3).
    pub fn pairs(&self) -> usize {
        (0..MAX_PAIRS)
            .rev()
            .find(|&j| self.pair_n_per_m.iter().any(|k| k[j] > 0.0))
            .map_or(1, |j| j + 1)
    }

    /// Total stiffness of every sample \[N/m\].
    pub fn total(&self) -> impl Iterator<Item = f64> + '_ {
        self.pair_n_per_m.iter().map(|k| k.iter().sum::<f64>())
    }

    /// Mean total mesh stiffness k_m over the cycle \[N/m\] (uniform samples: arithmetic mean).
    pub fn mean(&self) -> f64 {
        self.total().sum::<f64>() / self.len() as f64
    }

    /// Largest total stiffness \[N/m\].
    pub fn max(&self) -> f64 {
        self.total().fold(f64::NEG_INFINITY, f64::max)
    }

    /// Smallest total stiffness \[N/m\].
    pub fn min(&self) -> f64 {
        self.total().fold(f64::INFINITY, f64::min)
    }

    /// Peak-to-peak ripple of the total stiffness relative to its mean, (max − min)/k_m.
    pub fn ripple(&self) -> f64 {
        (self.max() - self.min()) / self.mean()
    }

    /// Per-slot stiffness at any phase (periodic, linear interpolation between samples) \[N/m\].
    pub fn sample(&self, phase: f64) -> [f64; MAX_PAIRS] {
        periodic_lerp(&self.pair_n_per_m, phase)
    }

    /// Checks the invariants: at least 2 samples, uniform phases from 0, finite non-negative
    /// stiffness, slot 0 always positive.
    pub fn validate(&self, field: &str) -> Result<()> {
        check_uniform_phases(field, &self.phase)?;
        for (i, k) in self.pair_n_per_m.iter().enumerate() {
            if k.iter().any(|v| !v.is_finite() || *v < 0.0) {
                let um: Vec<String> = k.iter().map(|v| n_per_um(*v)).collect();
                return Err(Error::input(
                    format!("{field} row {}", i + 1),
                    format!("[{}] N/µm (pair1, pair2, pair3)", um.join(", ")),
                    "pair stiffnesses must be finite and >= 0",
                ));
            }
            for (j, v) in k.iter().enumerate() {
                crate::validity::check_as(
                    &format!("{field} row {} pair{}", i + 1, j + 1),
                    "stiffness.table.stiffness_n_per_um",
                    v * 1e-6,
                )?;
            }
            if k[0] <= 0.0 {
                return Err(Error::input(
                    format!("{field} row {}", i + 1),
                    format!("pair1 = {} N/µm", n_per_um(k[0])),
                    "pair1 (slot 0) must be in contact (> 0) over the whole cycle",
                ));
            }
        }
        Ok(())
    }

    /// Writes the cycle as CSV (units in the header), atomically.
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        self.write_csv_with(path, &[])
    }

    /// [`Self::write_csv`] with extra columns after the standard ones (name, one value per
    /// sample, written with 6 decimals), e.g. the per-pair gaps and the loaded TE. The reader
    /// ignores columns it does not know.
    pub fn write_csv_with(&self, path: &Path, extra: &[(&str, Vec<f64>)]) -> Result<()> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let csv_err = |e: csv::Error| Error::Other(format!("{}: {e}", path.display()));
        let mut head: Vec<&str> = CSV_HEADER.to_vec();
        head.extend(extra.iter().map(|(n, _)| *n));
        w.write_record(head).map_err(csv_err)?;
        for i in 0..self.len() {
            let k = self.pair_n_per_m[i];
            let pos = self.position_m[i] * 1e3;
            let mut rec = vec![
                format!("{:.8}", self.phase[i]),
                if pos.is_finite() {
                    format!("{pos:.6}")
                } else {
                    String::new()
                },
                format!("{:.6}", k[0] * 1e-6),
                format!("{:.6}", k[1] * 1e-6),
                format!("{:.6}", k[2] * 1e-6),
                format!("{:.6}", k.iter().sum::<f64>() * 1e-6),
            ];
            rec.extend(extra.iter().map(|(_, v)| format!("{:.6}", v[i])));
            w.write_record(rec).map_err(csv_err)?;
        }
        let bytes = w.into_inner().map_err(|e| Error::Other(e.to_string()))?;
        crate::io::write_atomic(path, &bytes)
    }

    /// Reads a CSV in the format of [`write_csv`](Self::write_csv). `total_n_per_um` is
    /// optional and, when present, must equal the sum of the pair columns (0.1 % tolerance).
    pub fn read_csv(path: &Path) -> Result<Self> {
        let field = path.display().to_string();
        let col = |name, required| Column { name, required };
        let rows = read_columns(
            path,
            &field,
            &[
                col("mesh_phase", true),
                col("position_mm", false),
                col("pair1_n_per_um", true),
                col("pair2_n_per_um", false),
                col("pair3_n_per_um", false),
                col("total_n_per_um", false),
            ],
        )?;
        let mut t = MeshStiffnessTable {
            phase: vec![],
            position_m: vec![],
            pair_n_per_m: vec![],
        };
        for (row, v) in rows.iter().enumerate() {
            let k: [f64; MAX_PAIRS] = std::array::from_fn(|j| v[2 + j].unwrap_or(0.0) * 1e6);
            if let Some(tot) = v[5] {
                let sum: f64 = k.iter().sum::<f64>() * 1e-6;
                if (tot - sum).abs() > 1e-3 * sum.abs().max(1.0) {
                    return Err(Error::input(
                        format!("{field} row {} column total_n_per_um", row + 1),
                        tot,
                        format!("must equal the sum of the pair columns ({sum:.6})"),
                    ));
                }
            }
            t.phase.push(v[0].unwrap_or(f64::NAN));
            t.position_m.push(v[1].map_or(f64::NAN, |p| p * 1e-3));
            t.pair_n_per_m.push(k);
        }
        t.validate(&field)?;
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_interpolates_periodically() {
        let t = MeshStiffnessTable {
            phase: vec![0.0, 0.5],
            position_m: vec![f64::NAN; 2],
            pair_n_per_m: vec![[1.0, 0.0, 0.0], [3.0, 2.0, 0.0]],
        };
        assert_eq!(t.sample(0.25), [2.0, 1.0, 0.0]);
        // The last interval runs each physical pair on: slot 0 into row 0's slot 1 (the same
        // pair one cycle later), slot 1 into row 0's slot 2.
        assert_eq!(t.sample(0.75), [1.5, 1.0, 0.0]);
        assert_eq!(t.sample(1.0), [1.0, 0.0, 0.0]);
        assert_eq!(t.pairs(), 2);
        assert_eq!(t.mean(), 3.0);
    }

    #[test]
    fn csv_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k.csv");
        let mut t = MeshStiffnessTable::constant(2.0e8, 8);
        t.pair_n_per_m[3][1] = 1.5e8;
        t.write_csv(&p).unwrap();
        let back = MeshStiffnessTable::read_csv(&p).unwrap();
        assert_eq!(back.len(), 8);
        assert!((back.mean() - t.mean()).abs() < 1.0);
        assert_eq!(back.pairs(), 2);
    }

    #[test]
    fn csv_rejects_bad_total() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k.csv");
        std::fs::write(
            &p,
            "mesh_phase,pair1_n_per_um,total_n_per_um\n0,200,200\n0.5,200,300\n",
        )
        .unwrap();
        let e = MeshStiffnessTable::read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("total_n_per_um") && e.contains("row 2"), "{e}");
    }
}
