//! `DIR/poincare.csv`: the last `integration.poincare_samples` Poincaré samples of x_d (mesh
//! phase 0 of the record window, oldest first) of every converged lane, one row per sample:
//! `point_id`, (`direction` with `continuation = "both"`, as in results.csv), `sample`
//! (0 = oldest), `dte_um`.
//!
//! It follows results.csv through a run: each results chunk `chunks/units-A-B.csv` has a
//! poincare chunk `poincare-chunks/poincare-units-A-B.csv`, written atomically after it and
//! recorded in the chunk's manifest entry (`poincare_sha256`), so a resume reuses a chunk only
//! when both files are the ones recorded; at the end the chunks are concatenated in order into
//! `poincare.csv`; `merge` concatenates the shards' files in shard order. Rows are in results
//! order (unit order; each line of a continuation in ascending speed, as results.csv), so an
//! interrupted and resumed run writes the same bytes as an uninterrupted one.

use super::plan::{Direction, Plan};
use super::spec::Continuation;
use crate::error::{Error, Result};
use crate::model::layout::{LaneParams, LaneState};
use std::path::{Path, PathBuf};

/// File name of the assembled samples in the output directory.
pub const POINCARE_CSV: &str = "poincare.csv";
/// `poincare.parquet`: the same rows, typed, with `--format parquet|both`.
pub const POINCARE_PARQUET: &str = "poincare.parquet";
/// Directory of the poincare chunks in the output directory (beside `chunks/`, which holds
/// only results chunks); removed with `chunks/` once the run is complete.
pub const CHUNK_DIR: &str = "poincare-chunks";

/// The columns of poincare.csv for `plan`.
pub fn header(plan: &Plan) -> Vec<String> {
    let mut h = vec!["point_id".to_string()];
    if plan.continuation == Continuation::Both {
        h.push("direction".into());
    }
    h.push("sample".into());
    h.push("dte_um".into());
    h
}

/// How many samples each lane writes (`integration.poincare_samples` of the case).
pub fn count(plan: &Plan) -> Result<usize> {
    plan.file.case_doc_integration()?.poincare_count()
}

/// The rows of one lane: its last `count` samples, oldest first; none if it did not converge.
pub fn rows(
    plan: &Plan,
    count: usize,
    point: usize,
    direction: Option<Direction>,
    lane: &LaneParams<f64>,
    state: &LaneState<f64>,
) -> Vec<Vec<String>> {
    let m = crate::model::finalize(state, lane, &plan.schedule, 1.0, 1.0);
    if !m.converged {
        return vec![];
    }
    let dir = (plan.continuation == Continuation::Both)
        .then(|| direction.map_or("", |d| d.as_str()).to_string());
    crate::model::poincare_samples(state, count)
        .into_iter()
        .enumerate()
        .map(|(i, x)| {
            let mut r = vec![point.to_string()];
            r.extend(dir.clone());
            r.push(i.to_string());
            r.push(format!("{x}"));
            r
        })
        .collect()
}

/// The poincare chunk beside results chunk `results_chunk` (a file name in `chunks/`).
pub fn chunk_name(results_chunk: &str) -> String {
    format!("poincare-{results_chunk}")
}

/// Writes the poincare chunk of `results_chunk` atomically; returns its SHA-256 (hex).
/// `dir` is the run's output directory.
pub fn write_chunk(
    dir: &Path,
    results_chunk: &str,
    plan: &Plan,
    rows: &[Vec<String>],
) -> Result<String> {
    let bytes = super::output::csv_bytes(&header(plan), rows)?;
    crate::io::write_atomic(&dir.join(CHUNK_DIR).join(chunk_name(results_chunk)), &bytes)?;
    Ok(sha256_hex(&bytes))
}

/// Why the poincare chunk recorded beside `results_chunk` cannot be reused (missing, or not the
/// file whose SHA-256 the manifest recorded); `None` when it can.
pub fn chunk_problem(dir: &Path, results_chunk: &str, recorded_sha256: &str) -> Option<String> {
    let p = dir.join(CHUNK_DIR).join(chunk_name(results_chunk));
    match std::fs::read(&p) {
        Err(_) => Some(format!("its Poincaré chunk {} is missing", p.display())),
        Ok(_) if recorded_sha256.is_empty() => {
            Some("manifest.json records no Poincaré chunk for it".into())
        }
        Ok(b) if sha256_hex(&b) != recorded_sha256 => Some(format!(
            "its Poincaré chunk {} is not the one recorded (SHA-256 differs)",
            p.display()
        )),
        Ok(_) => None,
    }
}

/// Concatenates the poincare chunks of `results_chunks` (in order) into `DIR/poincare.csv`
/// (the header alone when there are none).
pub fn assemble(plan: &Plan, results_chunks: &[String], dir: &Path) -> Result<usize> {
    if results_chunks.is_empty() {
        let bytes = super::output::csv_bytes(&header(plan), &[])?;
        crate::io::write_atomic(&dir.join(POINCARE_CSV), &bytes)?;
        return Ok(0);
    }
    let parts: Vec<PathBuf> = results_chunks
        .iter()
        .map(|n| dir.join(CHUNK_DIR).join(chunk_name(n)))
        .collect();
    super::output::assemble(&parts, &dir.join(POINCARE_CSV))
}

/// Removes the poincare chunks of `dir` (a finished run, or a directory without a manifest).
pub fn remove_chunks(dir: &Path) {
    let _ = std::fs::remove_dir_all(dir.join(CHUNK_DIR));
}

/// Joins the shards' poincare.csv (in shard order) into `out/poincare.csv`. Shards written by a
/// gearsweep without Poincaré output give none: then no file is written and `None` returned.
pub fn merge_shards(plan: &Plan, shard_dirs: &[&Path], out: &Path) -> Result<Option<usize>> {
    let parts: Vec<PathBuf> = shard_dirs.iter().map(|d| d.join(POINCARE_CSV)).collect();
    if parts.iter().any(|p| !p.exists()) {
        if let Some(p) = parts.iter().find(|p| p.exists()) {
            return Err(Error::Other(format!(
                "{} exists but not every shard has a {POINCARE_CSV}: the shards were written by different gearsweep versions",
                p.display()
            )));
        }
        return Ok(None);
    }
    let header = super::output::csv_bytes(&header(plan), &[])?;
    for p in &parts {
        let b = std::fs::read(p).map_err(|e| Error::io(p, e))?;
        if !b.starts_with(&header) {
            return Err(Error::Parse {
                path: p.clone(),
                message: format!("not this sweep's {POINCARE_CSV} (its header differs)"),
            });
        }
    }
    super::output::assemble(&parts, &out.join(POINCARE_CSV)).map(Some)
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}
