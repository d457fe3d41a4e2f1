//! Running a plan: chunks of units through an [`Engine`], each finished chunk written to
//! `DIR/chunks/` atomically, then `results.csv` and `run.json` (the figures are the caller's). A run that is
//! interrupted (Ctrl-C sets the cancel flag; a kill just stops) loses at most the chunks in
//! flight; `resume` re-plans from the file, checks the plan hash against `DIR/manifest.json`,
//! skips every chunk file already on disk and assembles the rest, so the final results have no
//! missing and no duplicated rows.
//!
//! With continuation the units of a chunk are lines; the chunk runs one batch per speed step
//! (all its lines as lanes), each lane starting from the final state of its previous speed:
//! x_d carries over, and the velocity (in µm per mesh period) is rescaled by the ratio of mesh
//! frequencies, v_b = v_a · f_mesh,a / f_mesh,b, so the physical velocity is continuous. A lane
//! that diverged restarts its line from the case's initial state.

use super::output::{self, chunk_name, chunk_rows, columns, csv_bytes, Manifest, CHUNK_DIR};
use super::plan::Plan;
use super::spec::Continuation;
use crate::error::{Error, Result};
use crate::integrators::{Batch, Control, Engine};
use crate::model::layout::{status, LaneParams, LaneState, SystemParams, SystemState};
use crate::model::NodeTable;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

mod chunk;
mod estimate;
mod resume;
mod run_json;

pub use chunk::{run_chunk, run_chunk_full};
pub use estimate::{estimate, Estimate};
use resume::*;
pub use resume::{resume_command, ChunkRecord};
use run_json::*;

/// How to run a plan.
#[derive(Clone)]
pub struct RunOptions<'a> {
    /// Output directory.
    pub out: PathBuf,
    /// Finish the run recorded in `out` (a missing manifest starts afresh).
    pub resume: bool,
    /// Shard index (0-based) and shard count; `(0, 1)` is the whole grid.
    pub shard: (usize, usize),
    /// Cancellation flag (Ctrl-C).
    pub cancel: Option<&'a AtomicBool>,
    /// The progress display ([`super::progress`]: the terminal bar, a callback, none).
    pub progress: &'a dyn super::progress::Progress,
    /// Stop, as an interruption would (the directory stays resumable), after this many chunks
    /// were written by this process (`--stop-after-chunks`: time-boxed jobs, and the resume
    /// tests).
    pub stop_after_chunks: Option<usize>,
    /// Which engine runs, in words (recorded in run.json).
    pub backend_note: String,
    /// The engine's backend name (`cpu`, `gpu`).
    pub backend: String,
    /// Which results files to write (`results.csv`, `results.parquet` or both).
    pub format: super::parquet::ResultsFormat,
    /// What run.json records as `sweep.maps` (the figure layer's account of the file's
    /// `[[output.map]]` tables; opaque here): a finished run whose run.json records other
    /// values is rewritten and its figures are due again.
    pub outputs_json: Vec<serde_json::Value>,
}

impl std::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("out", &self.out)
            .field("resume", &self.resume)
            .field("shard", &self.shard)
            .field("backend", &self.backend)
            .finish_non_exhaustive()
    }
}

/// What a finished run reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    /// results.csv.
    pub results: PathBuf,
    /// Rows in results.csv.
    pub rows: usize,
    /// Rows whose lane diverged (metrics empty, `converged = false`).
    pub diverged: usize,
    /// Chunks integrated by this process.
    pub chunks_run: usize,
    /// Chunks found on disk and reused.
    pub chunks_reused: usize,
    /// Chunk files found on disk but not used (no record, wrong SHA-256 or rows): why, each.
    pub rejected: Vec<String>,
    /// Lane-steps integrated by this process.
    pub lane_steps: u64,
    /// Seconds integrating (this process).
    pub integrate_s: f64,
    /// Seconds in total (this process).
    pub total_s: f64,
    /// The figures are due (one machine, and the results are new or run.json was
    /// rewritten): the caller draws them from [`figures_table`](Self::figures_table) — the sweep
    /// layer draws nothing.
    pub figures_due: bool,
    /// The table the maps read (results.csv; results_fine.csv for a refined map).
    pub figures_table: PathBuf,
    /// A file the caller removes once the figures are drawn (the assembled results.csv of a
    /// Parquet-only run).
    pub scratch: Option<PathBuf>,
}

/// Runs (or resumes) `plan` into `opts.out`. `plan_s` is the time spent planning (for run.json).
pub fn run_sweep(
    plan: &Plan,
    engine: &mut dyn Engine,
    opts: &RunOptions,
    plan_s: f64,
) -> Result<RunSummary> {
    if let Some(spec) = &plan.file.refine {
        return super::refine::run(plan, engine, opts, plan_s, spec);
    }
    let t0 = Instant::now();
    let dir = &opts.out;
    let header = columns(plan);
    let (k, n) = opts.shard;
    let range = plan.shard(k, n)?;
    let chunks = plan.chunks(range.clone());
    let names: Vec<String> = chunks.iter().map(chunk_name).collect();
    let manifest = Manifest {
        gearsweep_version: env!("CARGO_PKG_VERSION").into(),
        plan_sha256: plan.plan_sha256.clone(),
        input_sha256: plan.file.input_sha256.clone(),
        file: plan.file.path.clone(),
        sets: plan.file.sets.clone(),
        shard: [k, n],
        units: [range.start, range.end],
        chunks: names.clone(),
        rows: range.len() * plan.rows_per_unit(),
        done: vec![],
        complete: false,
        files: Default::default(),
    };
    let old = output::read_manifest(dir)?;
    match &old {
        Some(old) if !opts.resume => {
            return Err(Error::input(
                "--out",
                dir.display(),
                occupied(dir, old, &manifest),
            ));
        }
        Some(old)
            if old.plan_sha256 == manifest.plan_sha256
                && old.shard == manifest.shard
                && old.complete
                && super::parquet::results_file(dir).is_some() =>
        {
            return finished_run(plan, opts, old, t0, plan_s);
        }
        Some(old) => refuse_another_plan(dir, old, &manifest)?,
        None => {
            // No manifest: chunk files left here (say, a deleted manifest) belong to no known
            // plan and must not be reused as this run's results.
            let stale = dir.join(CHUNK_DIR);
            if stale.exists() {
                std::fs::remove_dir_all(&stale).map_err(|e| Error::io(&stale, e))?;
            }
            super::poincare::remove_chunks(dir);
        }
    }
    let chunk_dir = dir.join(CHUNK_DIR);
    std::fs::create_dir_all(&chunk_dir).map_err(|e| Error::io(&chunk_dir, e))?;

    // Which chunks are already on disk, and whether each is the one the manifest recorded
    // (units, rows and SHA-256): anything else is recomputed, and said so.
    let recorded: &[ChunkRecord] = old.as_ref().map_or(&[], |m| m.done.as_slice());
    let (done, rejected, todo) =
        verify_chunks(plan, &chunks, &names, &chunk_dir, &header, recorded)?;
    let reused = done.len();
    let mut manifest = Manifest { done, ..manifest };
    output::write_manifest(dir, &manifest)?;
    let ti = Instant::now();
    let (lane_steps, chunks_run) = integrate_chunks(
        plan,
        engine,
        opts,
        &todo,
        &chunk_dir,
        &header,
        &mut manifest,
    )?;
    let integrate_s = ti.elapsed().as_secs_f64();
    finish_run(
        plan,
        opts,
        manifest,
        Finished {
            names: &names,
            chunks: chunks.len(),
            reused,
            rejected,
            lane_steps,
            chunks_run,
            integrate_s,
            t0,
            plan_s,
        },
    )
}

/// Integrates the chunks to do, writing each chunk file atomically and recording it in the
/// manifest; returns the lane-steps and chunks run. Stops (resumable) on cancellation or
/// `stop_after_chunks`.
fn integrate_chunks(
    plan: &Plan,
    engine: &mut dyn Engine,
    opts: &RunOptions,
    todo: &[std::ops::Range<usize>],
    chunk_dir: &Path,
    header: &[String],
    manifest: &mut Manifest,
) -> Result<(u64, usize)> {
    let dir = &opts.out;
    let todo_work: u64 = todo
        .iter()
        .flat_map(|c| c.clone())
        .map(|u| plan.unit_work(u))
        .sum();
    let bar = opts.progress;
    bar.start(
        todo_work,
        &format!(
            "{} lanes × {} steps, {} chunk(s)",
            plan.rows(),
            plan.schedule.total_steps(),
            todo.len()
        ),
    );
    let tick = |x: u64| bar.advance(x, todo_work);
    let ctl = Control {
        progress: Some(&tick),
        cancel: opts.cancel,
    };
    let mut tables = plan.tables.clone();
    let mut lane_steps = 0u64;
    let mut chunks_run = 0usize;
    let engine_name = engine.describe();
    for c in todo {
        if opts
            .cancel
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::SeqCst))
        {
            bar.finish(false);
            return Err(Error::Cancelled);
        }
        let (rows, samples) = match run_chunk_full(plan, c.clone(), engine, &mut tables, &ctl) {
            Ok(r) => r,
            Err(e) => {
                bar.finish(false);
                return Err(e);
            }
        };
        let name = chunk_name(c);
        let bytes = csv_bytes(header, &rows)?;
        crate::io::write_atomic(&chunk_dir.join(&name), &bytes)?;
        let poincare_sha256 = super::poincare::write_chunk(dir, &name, plan, &samples)?;
        // Recorded after the file is in place: a kill in between leaves a chunk without a
        // record, which the next resume recomputes.
        manifest.done.push(ChunkRecord {
            sha256: sha256_hex(&bytes),
            backend: opts.backend.clone(),
            engine: engine_name.clone(),
            poincare_sha256,
            ..ChunkRecord::expected(plan, c, &name)
        });
        manifest.done.sort_by_key(|r| r.units[0]);
        output::write_manifest(dir, manifest)?;
        lane_steps += c.clone().map(|u| plan.unit_work(u)).sum::<u64>();
        chunks_run += 1;
        if opts.stop_after_chunks.is_some_and(|a| chunks_run >= a) && chunks_run < todo.len() {
            bar.finish(false);
            eprintln!(
                "stopped after {chunks_run} chunk(s) (--stop-after-chunks); the directory is resumable"
            );
            return Err(Error::Cancelled);
        }
    }
    bar.finish(true);
    Ok((lane_steps, chunks_run))
}

/// What [`finish_run`] reports besides the plan and the manifest.
struct Finished<'a> {
    names: &'a [String],
    chunks: usize,
    reused: usize,
    rejected: Vec<String>,
    lane_steps: u64,
    chunks_run: usize,
    integrate_s: f64,
    t0: Instant,
    plan_s: f64,
}

/// Assembles results.csv from the chunks, draws the maps (one machine; shards leave them to
/// the merge), writes run.json and the complete manifest, and drops the chunk files.
fn finish_run(
    plan: &Plan,
    opts: &RunOptions,
    manifest: Manifest,
    f: Finished,
) -> Result<RunSummary> {
    let dir = &opts.out;
    let (k, n) = opts.shard;
    let chunk_dir = dir.join(CHUNK_DIR);
    let Finished {
        names,
        chunks,
        reused,
        rejected,
        lane_steps,
        chunks_run,
        integrate_s,
        t0,
        plan_s,
    } = f;
    let tw = Instant::now();
    let results = dir.join("results.csv");
    let paths: Vec<PathBuf> = names.iter().map(|n| chunk_dir.join(n)).collect();
    let rows = output::assemble(&paths, &results)?;
    super::poincare::assemble(plan, names, dir)?;
    if rows != manifest.rows {
        return Err(Error::Other(format!(
            "results.csv has {rows} rows, expected {}",
            manifest.rows
        )));
    }
    let (_, diverged) = count_rows(&results)?;
    if opts.format.parquet() {
        super::parquet::write_from_csv(&results, &dir.join(super::parquet::RESULTS_PARQUET))?;
        // The Poincaré samples too (poincare.csv stays: the bifurcation diagrams read it).
        let pc = dir.join(super::poincare::POINCARE_CSV);
        if pc.is_file() {
            super::parquet::write_from_csv(&pc, &dir.join(super::poincare::POINCARE_PARQUET))?;
        }
    }
    let write_s = tw.elapsed().as_secs_f64();
    let total_s = t0.elapsed().as_secs_f64() + plan_s;
    write_run_json(
        dir,
        plan,
        opts,
        RunJsonParts {
            engines: engines_used(&manifest.done),
            shard: [k, n],
            rows,
            diverged,
            lane_steps,
            chunks,
            chunks_reused: reused,
            rejected: &rejected,
            timings_s: Timings {
                plan: plan_s,
                integrate: integrate_s,
                write: write_s,
                maps: 0.0,
                total: total_s,
            },
            integrate_s,
            note: None,
        },
    )?;
    // The digests of the files the run leaves (results.csv only where it stays).
    let keep: Vec<&str> = output::FINAL_FILES
        .into_iter()
        .filter(|n| {
            if n.ends_with(".parquet") {
                opts.format.parquet()
            } else {
                opts.format.csv() || *n != super::parquet::RESULTS_CSV
            }
        })
        .collect();
    let files = output::final_digests(dir, &keep)?;
    output::write_manifest(
        dir,
        &Manifest {
            complete: true,
            files,
            ..manifest
        },
    )?;
    // results.csv holds every row now: drop the chunk files (a kill before this line leaves
    // them, and --resume then just re-assembles).
    let _ = std::fs::remove_dir_all(&chunk_dir);
    super::poincare::remove_chunks(dir);
    // Parquet only: results.csv was the assembly (and the figures' input); the caller drops it
    // once the figures are drawn.
    let (results, scratch) = if opts.format.csv() {
        (results, None)
    } else {
        (dir.join(super::parquet::RESULTS_PARQUET), Some(results))
    };
    Ok(RunSummary {
        figures_due: n == 1, // shards: the merge draws the figures
        figures_table: scratch.clone().unwrap_or_else(|| results.clone()),
        scratch,
        results,
        rows,
        diverged,
        chunks_run,
        chunks_reused: reused,
        rejected,
        lane_steps,
        integrate_s,
        total_s,
    })
}
