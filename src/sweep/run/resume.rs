//! Resuming: the manifest's chunk records, which chunks on disk are reusable, a directory
//! holding another plan, and a complete run resumed (checked, run.json rewritten if stale).

use super::*;

/// A complete run resumed: nothing left to integrate (the chunk files are gone once
/// results.csv is complete). results.csv is checked, and run.json too: where it is not this
/// run's (unreadable, another plan, rows, or an edited file, e.g. new `[[output.map]]`
/// tables), the maps are redrawn from results.csv and run.json is rewritten.
pub(super) fn finished_run(
    plan: &Plan,
    opts: &RunOptions,
    old: &Manifest,
    t0: Instant,
    plan_s: f64,
) -> Result<RunSummary> {
    let dir = &opts.out;
    let (k, n) = opts.shard;
    if let Some(problem) = output::final_files_problem(dir, old)? {
        return Err(Error::input(
            "--resume",
            dir.display(),
            format!(
                "the complete run's files cannot be trusted: {problem}; rerun it with --force (or into a new directory)"
            ),
        ));
    }
    let results = match crate::sweep::parquet::results_file(dir) {
        Some(r) => r,
        None => return Err(Error::Other(format!("{}: no results file", dir.display()))),
    };
    let (rows, diverged) = count_rows(&results)?;
    if rows != old.rows {
        return Err(Error::Other(format!(
            "{}: {rows} rows, but the finished run wrote {}: the file was changed; \
             rerun it with --force (or into a new directory)",
            results.display(),
            old.rows
        )));
    }
    // run.json is checked against this plan and file; where it is not this run's
    // (unreadable, another plan, rows, or an edited file, e.g. new [[output.map]]
    // tables), the maps are redrawn from results.csv and run.json is rewritten.
    let why = stale_run_json(dir, plan, opts, rows, diverged);
    if let Some(why) = &why {
        eprintln!("note: run.json {why}: rewriting it");
        let engines = engines_used(&old.done);
        let total_s = t0.elapsed().as_secs_f64() + plan_s;
        write_run_json(
            dir,
            plan,
            opts,
            RunJsonParts {
                engines,
                shard: [k, n],
                rows,
                diverged,
                lane_steps: 0,
                chunks: old.chunks.len(),
                chunks_reused: old.chunks.len(),
                rejected: &[],
                timings_s: Timings {
                    plan: plan_s,
                    integrate: 0.0,
                    write: 0.0,
                    maps: 0.0,
                    total: total_s,
                },
                integrate_s: 0.0,
                note: Some(format!(
                    "rewritten by a --resume of the complete run (run.json {why}); the results were computed earlier: timings and lane_steps are this process's"
                )),
            },
        )?;
    }
    Ok(RunSummary {
        figures_due: n == 1 && why.is_some(),
        figures_table: results.clone(),
        scratch: None,
        diverged,
        results,
        rows: old.rows,
        chunks_run: 0,
        chunks_reused: old.chunks.len(),
        rejected: vec![],
        lane_steps: 0,
        integrate_s: 0.0,
        total_s: t0.elapsed().as_secs_f64() + plan_s,
    })
}

/// Refuses to resume a directory that holds another plan or shard, with the command that
/// finishes the run it holds.
pub(super) fn refuse_another_plan(dir: &Path, old: &Manifest, manifest: &Manifest) -> Result<()> {
    let [k, n] = manifest.shard;
    if old.plan_sha256 != manifest.plan_sha256 || old.shard != manifest.shard {
        return Err(Error::input(
            "--resume",
            dir.display(),
            format!(
                "holds a different sweep (plan {} shard {}/{}; this file gives plan {} shard {k}/{n}): the file, --set values, pair files or gearsweep version changed. To finish the run it holds: `{}`; to replace it: the same command without --resume, with --force",
                &old.plan_sha256[..12.min(old.plan_sha256.len())],
                old.shard[0],
                old.shard[1],
                &manifest.plan_sha256[..12],
                resume_command(dir, old)
            ),
        ));
    }
    Ok(())
}

/// Chunks done (their records), rejected (messages) and to do.
pub(super) type ChunkCheck = (Vec<ChunkRecord>, Vec<String>, Vec<std::ops::Range<usize>>);

/// Which chunks are done (on disk and as the manifest recorded them: units, rows, SHA-256),
/// which were rejected (reported, deleted) and which are to do.
pub(super) fn verify_chunks(
    plan: &Plan,
    chunks: &[std::ops::Range<usize>],
    names: &[String],
    chunk_dir: &Path,
    header: &[String],
    recorded: &[ChunkRecord],
) -> Result<ChunkCheck> {
    // The run directory (the Poincaré chunks lie beside `chunks/`).
    let dir = chunk_dir.parent().unwrap_or(Path::new("."));
    let mut done: Vec<ChunkRecord> = Vec::new();
    let mut rejected: Vec<String> = Vec::new();
    let mut todo = Vec::new();
    for (c, name) in chunks.iter().zip(names) {
        let path = chunk_dir.join(name);
        let expect = c.len() * plan.rows_per_unit();
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                todo.push(c.clone());
                continue;
            }
            Err(e) => return Err(Error::io(&path, e)),
        };
        let sha = sha256_hex(&bytes);
        let want = ChunkRecord::expected(plan, c, name);
        let why = match recorded.iter().find(|r| r.file == *name) {
            None => Some("manifest.json has no record of it (written by a run killed before it recorded the chunk, or not by this run)".to_string()),
            Some(r) if r.units != want.units || r.points != want.points || r.rows != expect => Some(format!(
                "manifest.json records units {}..{} ({} rows), this sweep expects units {}..{} ({expect} rows)",
                r.units[0], r.units[1], r.rows, want.units[0], want.units[1]
            )),
            Some(r) if r.sha256 != sha => Some(format!(
                "its SHA-256 {} is not the {} recorded when it was written (the file was changed or replaced)",
                &sha[..12],
                &r.sha256[..12.min(r.sha256.len())]
            )),
            Some(r) if crate::sweep::poincare::chunk_problem(dir, name, &r.poincare_sha256).is_some() => {
                crate::sweep::poincare::chunk_problem(dir, name, &r.poincare_sha256)
            }
            Some(r) => match chunk_rows(&path, header) {
                Ok(Some(rows)) if rows == expect => {
                    done.push(r.clone());
                    None
                }
                Ok(rows) => Some(format!("{} rows, expected {expect}", rows.unwrap_or(0))),
                Err(e) => Some(e.to_string()),
            },
        };
        if let Some(why) = why {
            let msg = format!("chunk {}: {why}: not used, recomputed", path.display());
            eprintln!("warning: {msg}");
            rejected.push(msg);
            let _ = std::fs::remove_file(&path);
            todo.push(c.clone());
        }
    }
    Ok((done, rejected, todo))
}

/// One finished chunk, as `manifest.json` records it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ChunkRecord {
    /// File name in `chunks/`.
    pub file: String,
    /// Work units `[start, end)`.
    pub units: [usize; 2],
    /// Point ids `[first, last + 1)` (with continuation a unit is a line of points).
    pub points: [usize; 2],
    /// Result rows.
    pub rows: usize,
    /// SHA-256 of the file's bytes.
    pub sha256: String,
    /// Backend that computed it (`cpu`, `gpu`).
    pub backend: String,
    /// The engine, in words (precision, adapter).
    pub engine: String,
    /// SHA-256 of the Poincaré chunk beside it ([`crate::sweep::poincare`]).
    #[serde(default)]
    pub poincare_sha256: String,
}

impl ChunkRecord {
    /// The record of chunk `units` with what the plan says (no hash, no engine).
    pub(super) fn expected(plan: &Plan, units: &Range<usize>, name: &str) -> Self {
        let (a, b) = if units.is_empty() {
            (0, 0)
        } else {
            let last = plan.unit(units.end - 1);
            let first = plan.unit(units.start).first_point;
            let end = last.first_point + last.points;
            (first.min(end), end.max(first))
        };
        ChunkRecord {
            file: name.to_string(),
            units: [units.start, units.end],
            points: [a, b],
            rows: units.len() * plan.rows_per_unit(),
            sha256: String::new(),
            backend: String::new(),
            engine: String::new(),
            poincare_sha256: String::new(),
        }
    }
}

/// Lower-case hex SHA-256 of `bytes`.
pub(super) fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The command that resumes the run recorded in `old` into `dir`.
pub fn resume_command(dir: &Path, old: &Manifest) -> String {
    use crate::sweep::lock::shell_quote;
    let mut c = format!(
        "gearsweep sweep {} --out {} --resume",
        shell_quote(&old.file.display().to_string()),
        shell_quote(&dir.display().to_string())
    );
    if old.shard[1] > 1 {
        c.push_str(&format!(" --shard {}/{}", old.shard[0], old.shard[1]));
    }
    for s in &old.sets {
        c.push_str(" --set ");
        c.push_str(&shell_quote(s));
    }
    c
}

/// Why `dir`, which holds the run `old`, is refused to a new run (no --resume) of `new`.
pub(super) fn occupied(dir: &Path, old: &Manifest, new: &Manifest) -> String {
    let same = old.plan_sha256 == new.plan_sha256 && old.shard == new.shard;
    let on_disk = old.done.len();
    match (same, old.complete) {
        (true, true) => format!(
            "already holds this sweep, complete ({} rows in results.csv): nothing is left to do; pass --resume to check it (and redraw edited [[output.map]] tables), --force to run it again from scratch, or choose another directory",
            old.rows
        ),
        (true, false) => format!(
            "holds an unfinished run of this sweep ({on_disk} of {} chunk(s) recorded): pass --resume to finish it, --force to start it again, or choose another directory",
            old.chunks.len()
        ),
        (false, complete) => format!(
            "already holds {} sweep of {}{}{}: pass --force to replace it with this one, or choose another directory{}",
            if complete { "a finished" } else { "an unfinished" },
            old.file.display(),
            if old.sets.is_empty() { String::new() } else { format!(" with --set {}", old.sets.join(" --set ")) },
            if old.shard[1] > 1 { format!(" (shard {}/{})", old.shard[0], old.shard[1]) } else { String::new() },
            if complete { String::new() } else { format!(" (to finish that one: `{}`)", resume_command(dir, old)) }
        ),
    }
}

/// Rows of `results` (CSV or Parquet) and how many of them diverged.
pub(super) fn count_rows(results: &Path) -> Result<(usize, usize)> {
    if crate::sweep::parquet::is_parquet(results) {
        return crate::sweep::parquet::count_rows(results);
    }
    let mut r = csv::Reader::from_path(results).map_err(|e| Error::Parse {
        path: results.into(),
        message: e.to_string(),
    })?;
    let col = r
        .headers()
        .ok()
        .and_then(|h| h.iter().position(|c| c == "converged"));
    let (mut rows, mut diverged) = (0, 0);
    for rec in r.records() {
        let rec = rec.map_err(|e| Error::Parse {
            path: results.into(),
            message: e.to_string(),
        })?;
        rows += 1;
        if col.and_then(|c| rec.get(c)) == Some("false") {
            diverged += 1;
        }
    }
    Ok((rows, diverged))
}
