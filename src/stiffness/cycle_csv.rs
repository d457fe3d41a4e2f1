//! Shared pieces of the two per-mesh-cycle CSV inputs (a stiffness table and an STE table):
//! reading named numeric columns with row/column-precise errors, the uniform-phase rule, and
//! periodic linear interpolation over the cycle.

use crate::error::{Error, Result};
use std::path::Path;

/// A requested column: its header name and whether the file must have it.
pub(crate) struct Column<'a> {
    /// Header name.
    pub name: &'a str,
    /// Missing column (or an empty cell) is an error when true.
    pub required: bool,
}

/// Reads `columns` from the CSV at `path`: one `Vec` per row, one entry per requested column,
/// `None` where an optional column is absent or its cell is empty. `field` prefixes messages.
pub(crate) fn read_columns(
    path: &Path,
    field: &str,
    columns: &[Column],
) -> Result<Vec<Vec<Option<f64>>>> {
    let parse_err = |e: csv::Error| Error::Parse {
        path: path.into(),
        message: e.to_string(),
    };
    let mut r = csv::Reader::from_path(path).map_err(parse_err)?;
    let headers = r.headers().map_err(parse_err)?.clone();
    let idx: Vec<Option<usize>> = columns
        .iter()
        .map(|c| headers.iter().position(|h| h.trim() == c.name))
        .collect();
    for (c, i) in columns.iter().zip(&idx) {
        if c.required && i.is_none() {
            return Err(Error::input(
                field,
                format!(
                    "header \"{}\"",
                    headers.iter().collect::<Vec<_>>().join(",")
                ),
                format!("missing column `{}`", c.name),
            ));
        }
    }
    let mut rows = Vec::new();
    for (row, rec) in r.records().enumerate() {
        let rec = rec.map_err(parse_err)?;
        let mut vals = Vec::with_capacity(columns.len());
        for (c, i) in columns.iter().zip(&idx) {
            let cell = i.and_then(|i| rec.get(i)).unwrap_or("").trim();
            if cell.is_empty() && !c.required {
                vals.push(None);
                continue;
            }
            let v = cell
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::input(
                        format!("{field} row {} column {}", row + 1, c.name),
                        format!("{cell:?}"),
                        "must be a finite number",
                    )
                })?;
            vals.push(Some(v));
        }
        rows.push(vals);
    }
    Ok(rows)
}

/// Checks that `phase` has at least 2 entries, spaced uniformly as i/N from 0.
pub(crate) fn check_uniform_phases(field: &str, phase: &[f64]) -> Result<()> {
    let n = phase.len();
    if n < 2 {
        return Err(Error::input(
            field,
            n,
            "a mesh-cycle table needs at least 2 rows",
        ));
    }
    for (i, &p) in phase.iter().enumerate() {
        let expect = i as f64 / n as f64;
        if (p - expect).abs() > 1e-6 {
            return Err(Error::input(
                format!("{field} row {}", i + 1),
                p,
                format!("mesh_phase must be uniformly spaced i/N from 0 (expected {expect:.6})"),
            ));
        }
    }
    Ok(())
}

/// Periodic linear interpolation of uniformly sampled per-slot rows (phases i/N) at any phase,
/// continuous in each physical tooth pair: on the last interval, from phase (N−1)/N to 1, slot
/// j runs into the value that the same pair has at phase 0 of the next cycle, where it is slot
/// j + 1 (the slot labels shift by one pair at φ = 1 → 0). The last slot holds its value there.
/// Interpolating slot j into row 0's slot j instead would blend two different pairs (the one
/// leaving single contact and the one entering at A) exactly where profile relief acts.
///
/// A table that uses slot 0 only (a total stiffness, or one STE for the mesh) has no per-pair
/// meaning: it is interpolated slot by slot, as a periodic function of the phase.
pub(crate) fn periodic_lerp<const K: usize>(rows: &[[f64; K]], phase: f64) -> [f64; K] {
    let n = rows.len();
    let p = phase.rem_euclid(1.0) * n as f64;
    let i0 = (p.floor() as usize).min(n - 1);
    let w = p - i0 as f64;
    let a = rows[i0];
    let per_pair = || rows.iter().any(|r| r[1..].iter().any(|v| *v != 0.0));
    let b: [f64; K] = if i0 + 1 < n {
        rows[i0 + 1]
    } else if !per_pair() {
        rows[0]
    } else {
        std::array::from_fn(|j| if j + 1 < K { rows[0][j + 1] } else { a[j] })
    };
    std::array::from_fn(|j| a[j] + w * (b[j] - a[j]))
}
