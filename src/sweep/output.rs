//! Sweep outputs: the results table layout (columns and rows), chunk files, the resume
//! manifest, `results.csv` and `run.json` (the figures are the export layer's:
//! `export::outputs`).
//!
//! Every file is written atomically (temporary file, then rename), so a reader (or a resumed
//! run) sees either nothing or the whole file. Cells are shortest round-trip decimals, so a
//! resumed or re-run sweep reproduces results.csv byte for byte.

use super::plan::{Direction, Plan};
use crate::error::{Error, Result};
use crate::model::layout::{LaneParams, LaneState, SystemState};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// Name of the resume manifest in the output directory.
pub const MANIFEST: &str = "manifest.json";
/// Files that mark a directory as a sweep's output (`simulate --out` refuses it).
pub const MARKERS: [&str; 2] = [MANIFEST, "run.json"];
/// Directory of the chunk files.
pub const CHUNK_DIR: &str = "chunks";

/// The columns of results.csv for `plan` (see [`super::columns`]).
pub fn columns(plan: &Plan) -> Vec<String> {
    super::columns::header(plan)
}

/// The CSV cells of one result row (see [`super::columns::ResultRow`]).
pub fn row(
    plan: &Plan,
    point: usize,
    direction: Option<Direction>,
    lane: &LaneParams<f64>,
    state: &LaneState<f64>,
    sys: Option<&SystemState<f64>>,
) -> Vec<String> {
    super::columns::ResultRow::new(plan, point, direction, lane, state, sys).csv_cells()
}

/// The CSV bytes of a header and rows.
pub fn csv_bytes(header: &[String], rows: &[Vec<String>]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::Other(format!("csv: {e}"));
    w.write_record(header).map_err(err)?;
    for r in rows {
        w.write_record(r).map_err(err)?;
    }
    w.into_inner()
        .map_err(|e| Error::Other(format!("csv: {e}")))
}

/// File name of the chunk holding units `range`.
pub fn chunk_name(range: &std::ops::Range<usize>) -> String {
    format!("units-{:010}-{:010}.csv", range.start, range.end)
}

/// The resume manifest: identifies the sweep a directory belongs to and its chunks.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// gearsweep version that planned the run.
    pub gearsweep_version: String,
    /// [`Plan::plan_sha256`].
    pub plan_sha256: String,
    /// SHA-256 of the sweep file's bytes.
    pub input_sha256: String,
    /// The sweep file.
    pub file: PathBuf,
    /// `--set` overrides.
    pub sets: Vec<String>,
    /// Shard index (0-based) and count.
    pub shard: [usize; 2],
    /// Units of this shard.
    pub units: [usize; 2],
    /// Chunk files (in `chunks/`), in order.
    pub chunks: Vec<String>,
    /// The chunks finished so far: units, point ids, rows, SHA-256 and engine (resume checks them).
    #[serde(default)]
    pub done: Vec<super::run::ChunkRecord>,
    /// Expected rows in results.csv.
    pub rows: usize,
    /// True once results.csv is complete.
    pub complete: bool,
    /// SHA-256 of each final file of a complete run ([`FINAL_FILES`] present when it finished):
    /// merge and `--resume` verify them before they use a file.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub files: std::collections::BTreeMap<String, String>,
}

/// The final files of a run that [`Manifest::files`] records.
pub const FINAL_FILES: [&str; 4] = [
    "results.csv",
    "results.parquet",
    "poincare.csv",
    "poincare.parquet",
];

/// Lower-case hex SHA-256 of a file's bytes.
pub fn sha256_file(path: &Path) -> Result<String> {
    use sha2::Digest;
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The SHA-256 of each of `names` (final files of `dir`) that exists.
pub fn final_digests(
    dir: &Path,
    names: &[&str],
) -> Result<std::collections::BTreeMap<String, String>> {
    let mut m = std::collections::BTreeMap::new();
    for n in names {
        let p = dir.join(n);
        if p.is_file() {
            m.insert(n.to_string(), sha256_file(&p)?);
        }
    }
    Ok(m)
}

/// What is wrong with the final files of the complete run in `dir` (manifest `m`), if
/// anything: a recorded file missing or with another SHA-256 (edited, damaged), or a final
/// file present that the run did not write (a stray results.csv beside a Parquet run).
pub fn final_files_problem(dir: &Path, m: &Manifest) -> Result<Option<String>> {
    if m.files.is_empty() {
        return Ok(Some(
            "its manifest.json records no SHA-256 of its final files (written by an older gearsweep), so they cannot be verified".into(),
        ));
    }
    for (name, want) in &m.files {
        let p = dir.join(name);
        if !p.is_file() {
            return Ok(Some(format!(
                "{} is missing (the run wrote it: its manifest.json records it)",
                p.display()
            )));
        }
        let got = sha256_file(&p)?;
        if &got != want {
            return Ok(Some(format!(
                "{} is not the file the run wrote (SHA-256 {} here, {} in its manifest.json): it was edited or damaged",
                p.display(),
                &got[..12],
                &want[..12.min(want.len())]
            )));
        }
    }
    if let Some(stray) = FINAL_FILES
        .iter()
        .find(|n| !m.files.contains_key(**n) && dir.join(n).is_file())
    {
        return Ok(Some(format!(
            "{} is not a file the run wrote (its manifest.json records {}): remove it",
            dir.join(stray).display(),
            m.files.keys().cloned().collect::<Vec<_>>().join(", ")
        )));
    }
    Ok(None)
}

/// Reads `DIR/manifest.json` when present.
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let p = dir.join(MANIFEST);
    match std::fs::read(&p) {
        Ok(b) => serde_json::from_slice(&b)
            .map(Some)
            .map_err(|e| Error::Parse {
                path: p,
                message: e.to_string(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(p, e)),
    }
}

/// Writes the manifest atomically.
pub fn write_manifest(dir: &Path, m: &Manifest) -> Result<()> {
    let text = serde_json::to_string_pretty(m).map_err(|e| Error::Other(e.to_string()))?;
    crate::io::write_atomic(&dir.join(MANIFEST), text.as_bytes())
}

/// Rows of an existing chunk file, checking its header; `None` if it does not exist.
pub fn chunk_rows(path: &Path, header: &[String]) -> Result<Option<usize>> {
    let f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(path, e)),
    };
    let mut r = csv::Reader::from_reader(std::io::BufReader::new(f));
    let h: Vec<String> = r
        .headers()
        .map_err(|e| Error::Parse {
            path: path.into(),
            message: e.to_string(),
        })?
        .iter()
        .map(String::from)
        .collect();
    if h != header {
        return Err(Error::Parse {
            path: path.into(),
            message: "chunk columns differ from this sweep's".into(),
        });
    }
    let mut n = 0;
    for rec in r.records() {
        rec.map_err(|e| Error::Parse {
            path: path.into(),
            message: e.to_string(),
        })?;
        n += 1;
    }
    Ok(Some(n))
}

/// Concatenates the chunk files (in order, one header) into `dest` atomically; returns rows.
pub fn assemble(chunks: &[PathBuf], dest: &Path) -> Result<usize> {
    let mut rows = 0usize;
    crate::io::write_atomic_with(dest, |tmp| {
        let f = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        let mut w = std::io::BufWriter::new(f);
        for (i, c) in chunks.iter().enumerate() {
            let f = std::fs::File::open(c).map_err(|e| Error::io(c, e))?;
            for (j, line) in std::io::BufReader::new(f).lines().enumerate() {
                let line = line.map_err(|e| Error::io(c, e))?;
                if j == 0 && i > 0 {
                    continue;
                }
                if j > 0 {
                    rows += 1;
                }
                writeln!(w, "{line}").map_err(|e| Error::io(tmp, e))?;
            }
        }
        let f = w.into_inner().map_err(|e| Error::io(tmp, e.into_error()))?;
        f.sync_all().map_err(|e| Error::io(tmp, e))
    })?;
    Ok(rows)
}
