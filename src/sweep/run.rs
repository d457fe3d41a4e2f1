//! Running a plan: chunks of units through an [`Engine`], each finished chunk written to
//! `DIR/chunks/` atomically, then `results.csv`, `run.json` and the maps. A run that is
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
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// How to run a plan.
#[derive(Debug, Clone)]
pub struct RunOptions<'a> {
    /// Output directory.
    pub out: PathBuf,
    /// Finish the run recorded in `out` (a missing manifest starts afresh).
    pub resume: bool,
    /// Shard index (0-based) and shard count; `(0, 1)` is the whole grid.
    pub shard: (usize, usize),
    /// Cancellation flag (Ctrl-C).
    pub cancel: Option<&'a AtomicBool>,
    /// Draw a progress bar on stderr (the CLI passes "stderr is a terminal").
    pub progress: bool,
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
    /// Called with (lane-steps done since the last call, lane-steps this process will
    /// integrate), for progress displays other than the stderr bar (the Python binding's).
    pub on_progress: Option<OnProgress<'a>>,
}

/// A progress callback: (lane-steps done since the last call, lane-steps to integrate).
#[derive(Clone, Copy)]
pub struct OnProgress<'a>(pub &'a (dyn Fn(u64, u64) + Sync));

impl std::fmt::Debug for OnProgress<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("OnProgress(..)")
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
    /// Maps written.
    pub maps: Vec<PathBuf>,
    /// `report.html` and its size in bytes, when written.
    pub report: Option<(PathBuf, usize)>,
}

/// `run.json`: provenance of a sweep.
#[derive(Debug, serde::Serialize)]
struct RunJson<'a> {
    gearsweep_version: &'a str,
    /// The git commit of the build, where known.
    #[serde(skip_serializing_if = "Option::is_none")]
    commit: Option<&'a str>,
    /// The machine that wrote this run.json (its CPU, logical CPUs, OS).
    host: String,
    file: &'a Path,
    input_sha256: &'a str,
    plan_sha256: &'a str,
    sets: &'a [String],
    sweep: SweepJson<'a>,
    backend: &'a str,
    engine: &'a str,
    /// Every engine that computed chunks of these results (a resume may use another).
    engines: Vec<EngineJson>,
    shard: [usize; 2],
    lanes: usize,
    points: usize,
    rows: usize,
    diverged_rows: usize,
    steps_per_lane: u64,
    schedule: &'a crate::model::Schedule,
    lane_steps: u64,
    chunks: usize,
    chunks_reused: usize,
    /// Chunk files found on disk but not used, and why.
    chunks_rejected: &'a [String],
    timings_s: Timings,
    lane_steps_per_s: f64,
    pairs: Vec<PairJson>,
    /// How this run.json came to be, where it is not the run's own record (a rewrite).
    #[serde(skip_serializing_if = "Option::is_none")]
    note: Option<String>,
    /// The plan's warnings (a transient too short for the slowest decay); absent when none.
    #[serde(skip_serializing_if = "<[String]>::is_empty")]
    warnings: &'a [String],
    /// The sweep file's text as run (before `--set`), when it could be read as UTF-8: the HTML
    /// report shows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    input_text: Option<String>,
}

#[derive(Debug, serde::Serialize)]
struct EngineJson {
    backend: String,
    engine: String,
    chunks: usize,
    rows: usize,
}

#[derive(Debug, serde::Serialize)]
struct SweepJson<'a> {
    axes: &'a [super::spec::Axis],
    continuation: Continuation,
    chunk_lanes: usize,
    maps: Vec<serde_json::Value>,
    /// The sampled design (method, samples, seed, keys), when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    design: Option<&'a super::sampling::DesignInfo>,
}

#[derive(Debug, serde::Serialize)]
struct Timings {
    plan: f64,
    integrate: f64,
    write: f64,
    maps: f64,
    total: f64,
}

#[derive(Debug, serde::Serialize)]
struct PairJson {
    /// The structural axis values of this pair (empty: the file's own pair).
    inputs: Vec<String>,
    table: u32,
    mean_mesh_stiffness_n_per_um: f64,
    equivalent_mass_kg: f64,
    natural_frequency_hz: f64,
    contact_ratio: f64,
    geometric_backlash_um: f64,
    /// The `[system]`'s elastic modes (resonance lines of redrawn maps and curves); absent for
    /// the SDOF.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    modes: Vec<ModeJson>,
}

#[derive(Debug, serde::Serialize)]
struct ModeJson {
    frequency_hz: f64,
    mesh_energy_fraction: f64,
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
    output::check_outputs_planned(plan)?;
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

/// A complete run resumed: nothing left to integrate (the chunk files are gone once
/// results.csv is complete). results.csv is checked, and run.json too: where it is not this
/// run's (unreadable, another plan, rows, or an edited file, e.g. new `[[output.map]]`
/// tables), the maps are redrawn from results.csv and run.json is rewritten.
fn finished_run(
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
    let results = match super::parquet::results_file(dir) {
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
    let why = stale_run_json(dir, plan, rows, diverged);
    let mut maps = vec![];
    if let Some(why) = &why {
        eprintln!(
            "note: run.json {why}: rewriting it{}",
            if n == 1 && !plan.file.maps.is_empty() {
                " and redrawing the maps"
            } else {
                ""
            }
        );
        let tm = Instant::now();
        if n == 1 {
            maps = output::draw_maps(
                &results,
                &plan.file.maps,
                &dir.join("maps"),
                &output::resonance(plan),
            )?;
            maps.extend(output::draw_views(plan, dir)?);
        }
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
                    maps: tm.elapsed().as_secs_f64(),
                    total: total_s,
                },
                integrate_s: 0.0,
                note: Some(format!(
                    "rewritten by a --resume of the complete run (run.json {why}); the results were computed earlier: timings and lane_steps are this process's"
                )),
            },
        )?;
    }
    let report = if n == 1
        && (why.is_some() || !dir.join(crate::export::html_report::REPORT_HTML).is_file())
    {
        output::write_report(plan, dir)
    } else {
        None
    };
    Ok(RunSummary {
        report,
        diverged,
        results,
        rows: old.rows,
        chunks_run: 0,
        chunks_reused: old.chunks.len(),
        rejected: vec![],
        lane_steps: 0,
        integrate_s: 0.0,
        total_s: t0.elapsed().as_secs_f64() + plan_s,
        maps,
    })
}

/// Refuses to resume a directory that holds another plan or shard, with the command that
/// finishes the run it holds.
fn refuse_another_plan(dir: &Path, old: &Manifest, manifest: &Manifest) -> Result<()> {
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
type ChunkCheck = (Vec<ChunkRecord>, Vec<String>, Vec<std::ops::Range<usize>>);

/// Which chunks are done (on disk and as the manifest recorded them: units, rows, SHA-256),
/// which were rejected (reported, deleted) and which are to do.
fn verify_chunks(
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
            Some(r) if super::poincare::chunk_problem(dir, name, &r.poincare_sha256).is_some() => {
                super::poincare::chunk_problem(dir, name, &r.poincare_sha256)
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
    let bar = progress_bar(opts.progress, todo_work, plan, todo.len());
    let tick = |x: u64| {
        bar.inc(x);
        if let Some(f) = opts.on_progress {
            (f.0)(x, todo_work);
        }
    };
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
            bar.abandon();
            return Err(Error::Cancelled);
        }
        let (rows, samples) = match run_chunk_full(plan, c.clone(), engine, &mut tables, &ctl) {
            Ok(r) => r,
            Err(e) => {
                bar.abandon();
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
            bar.abandon();
            eprintln!(
                "stopped after {chunks_run} chunk(s) (--stop-after-chunks); the directory is resumable"
            );
            return Err(Error::Cancelled);
        }
    }
    bar.finish_and_clear();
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
    let tm = Instant::now();
    let maps = if n == 1 {
        let mut maps = output::draw_maps(
            &results,
            &plan.file.maps,
            &dir.join("maps"),
            &output::resonance(plan),
        )?;
        maps.extend(output::draw_views(plan, dir)?);
        maps
    } else {
        vec![] // shards: the merge draws the maps
    };
    let maps_s = tm.elapsed().as_secs_f64();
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
                maps: maps_s,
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
    let report = if n == 1 {
        output::write_report(plan, dir)
    } else {
        None // shards: the merge writes the report
    };
    // results.csv holds every row now: drop the chunk files (a kill before this line leaves
    // them, and --resume then just re-assembles).
    let _ = std::fs::remove_dir_all(&chunk_dir);
    super::poincare::remove_chunks(dir);
    let results = if opts.format.csv() {
        results
    } else {
        // Parquet only: results.csv was the assembly (and the maps' input); drop it.
        std::fs::remove_file(&results).map_err(|e| Error::io(&results, e))?;
        dir.join(super::parquet::RESULTS_PARQUET)
    };
    Ok(RunSummary {
        results,
        rows,
        diverged,
        chunks_run,
        chunks_reused: reused,
        rejected,
        lane_steps,
        integrate_s,
        total_s,
        maps,
        report,
    })
}

/// What [`write_run_json`] takes besides the plan and the options.
struct RunJsonParts<'a> {
    engines: Vec<EngineJson>,
    shard: [usize; 2],
    rows: usize,
    diverged: usize,
    lane_steps: u64,
    chunks: usize,
    chunks_reused: usize,
    rejected: &'a [String],
    timings_s: Timings,
    integrate_s: f64,
    note: Option<String>,
}

/// The `[[output.map]]` tables as run.json records them.
fn maps_json(plan: &Plan) -> Vec<serde_json::Value> {
    plan.file
        .maps
        .iter()
        .map(|m| serde_json::json!({ "x": m.x, "y": m.y, "metric": m.metric, "where": m.filters, "name": m.name }))
        .collect()
}

/// Writes `DIR/run.json` atomically.
fn write_run_json(dir: &Path, plan: &Plan, opts: &RunOptions, parts: RunJsonParts) -> Result<()> {
    // This process's engine; on a rewrite (a note, nothing integrated) the one engine that
    // computed the chunks; "mixed" when several did.
    let (backend, engine_note) = match parts.engines.as_slice() {
        [e] if parts.note.is_some() => (e.backend.clone(), e.engine.clone()),
        [] | [_] => (opts.backend.clone(), opts.backend_note.clone()),
        many => {
            let mut b: Vec<&str> = many.iter().map(|e| e.backend.as_str()).collect();
            b.sort_unstable();
            b.dedup();
            (
                format!("mixed ({})", b.join(", ")),
                format!("{} engines: see engines (chunks per engine)", many.len()),
            )
        }
    };
    let rj = RunJson {
        gearsweep_version: env!("CARGO_PKG_VERSION"),
        commit: crate::GIT_COMMIT,
        host: crate::io::host_cpu(),
        file: &plan.file.path,
        input_sha256: &plan.file.input_sha256,
        plan_sha256: &plan.plan_sha256,
        sets: &plan.file.sets,
        sweep: SweepJson {
            axes: &plan.axes,
            continuation: plan.continuation,
            chunk_lanes: plan.chunk_lanes,
            maps: maps_json(plan),
            design: plan.file.design.as_ref(),
        },
        backend: &backend,
        engine: &engine_note,
        engines: parts.engines,
        shard: parts.shard,
        lanes: parts.rows,
        points: plan.points,
        rows: parts.rows,
        diverged_rows: parts.diverged,
        steps_per_lane: plan.schedule.total_steps(),
        schedule: &plan.schedule,
        lane_steps: parts.lane_steps,
        chunks: parts.chunks,
        chunks_reused: parts.chunks_reused,
        chunks_rejected: parts.rejected,
        timings_s: parts.timings_s,
        lane_steps_per_s: if parts.integrate_s > 0.0 {
            parts.lane_steps as f64 / parts.integrate_s
        } else {
            0.0
        },
        pairs: pair_json(plan),
        warnings: &plan.warnings,
        note: parts.note,
        input_text: input_text(plan),
    };
    let text = serde_json::to_string_pretty(&rj).map_err(|e| Error::Other(e.to_string()))?;
    crate::io::write_atomic(&dir.join("run.json"), text.as_bytes())?;
    Ok(())
}

/// The sweep file's text, if it still has the bytes the plan hashed.
fn input_text(plan: &Plan) -> Option<String> {
    use sha2::Digest;
    let bytes = std::fs::read(&plan.file.path).ok()?;
    let sha = super::spec::hex(&sha2::Sha256::digest(&bytes));
    (sha == plan.file.input_sha256)
        .then(|| String::from_utf8(bytes).ok())
        .flatten()
}

/// Why `DIR/run.json` is not the record of this finished run (`None` when it is): unreadable,
/// another plan, file or `--set` values (an edited `[[output.map]]` changes the file), or
/// other row counts.
fn stale_run_json(dir: &Path, plan: &Plan, rows: usize, diverged: usize) -> Option<String> {
    let path = dir.join("run.json");
    let v: serde_json::Value = match std::fs::read(&path) {
        Err(e) => return Some(format!("cannot be read ({e})")),
        Ok(b) => match serde_json::from_slice(&b) {
            Ok(v) => v,
            Err(e) => return Some(format!("is not valid JSON ({e})")),
        },
    };
    let want = [
        ("plan_sha256", serde_json::json!(plan.plan_sha256)),
        ("input_sha256", serde_json::json!(plan.file.input_sha256)),
        ("sets", serde_json::json!(plan.file.sets)),
        ("rows", serde_json::json!(rows)),
        ("diverged_rows", serde_json::json!(diverged)),
    ];
    for (k, w) in want {
        if v.get(k) != Some(&w) {
            return Some(if k == "input_sha256" {
                "records another version of the sweep file (edited since, e.g. its [[output.map]] tables)".to_string()
            } else {
                format!(
                    "has {k} = {}, this run {w}",
                    v.get(k).map_or("(none)".into(), |x| x.to_string())
                )
            });
        }
    }
    if v.pointer("/sweep/maps") != Some(&serde_json::json!(maps_json(plan))) {
        return Some("records other [[output.map]] tables".into());
    }
    None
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
    /// SHA-256 of the Poincaré chunk beside it ([`super::poincare`]).
    #[serde(default)]
    pub poincare_sha256: String,
}

impl ChunkRecord {
    /// The record of chunk `units` with what the plan says (no hash, no engine).
    fn expected(plan: &Plan, units: &Range<usize>, name: &str) -> Self {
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
fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The distinct engines of `done`, in order of first use, with their chunk and row counts.
fn engines_used(done: &[ChunkRecord]) -> Vec<EngineJson> {
    let mut v: Vec<EngineJson> = Vec::new();
    for r in done {
        match v
            .iter_mut()
            .find(|e| e.engine == r.engine && e.backend == r.backend)
        {
            Some(e) => {
                e.chunks += 1;
                e.rows += r.rows;
            }
            None => v.push(EngineJson {
                backend: r.backend.clone(),
                engine: r.engine.clone(),
                chunks: 1,
                rows: r.rows,
            }),
        }
    }
    v
}

/// The command that resumes the run recorded in `old` into `dir`.
pub fn resume_command(dir: &Path, old: &Manifest) -> String {
    use super::lock::shell_quote;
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
fn occupied(dir: &Path, old: &Manifest, new: &Manifest) -> String {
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

fn pair_json(plan: &Plan) -> Vec<PairJson> {
    plan.combos
        .iter()
        .map(|c| PairJson {
            inputs: plan.axes[..plan.structural]
                .iter()
                .zip(&c.index)
                .map(|(a, &i)| format!("{} = {}", a.written, a.values[i]))
                .collect(),
            table: c.table,
            mean_mesh_stiffness_n_per_um: c.pair.mean_stiffness_n_per_m * 1e-6,
            equivalent_mass_kg: c.pair.mass.equivalent_mass_kg,
            natural_frequency_hz: c.pair.natural_frequency_hz(),
            contact_ratio: c.pair.geometry.contact_ratio,
            geometric_backlash_um: c.pair.geometry.backlash_m * 1e6,
            modes: c.pair.system.as_ref().map_or(vec![], |s| {
                s.modes
                    .modes
                    .iter()
                    .map(|m| ModeJson {
                        frequency_hz: m.frequency_hz,
                        mesh_energy_fraction: m.mesh_energy_fraction,
                    })
                    .collect()
            }),
        })
        .collect()
}

/// Rows of `results` (CSV or Parquet) and how many of them diverged.
fn count_rows(results: &Path) -> Result<(usize, usize)> {
    if super::parquet::is_parquet(results) {
        return super::parquet::count_rows(results);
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

fn progress_bar(show: bool, total: u64, plan: &Plan, chunks: usize) -> ProgressBar {
    if !show || total == 0 {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}%  {steps} lane-steps  {rate}  ETA {eta}  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .with_key("steps", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{:.3e}/{:.3e}", s.pos() as f64, s.len().unwrap_or(0) as f64);
        })
        .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{:.2e} lane-steps/s", s.per_sec());
        }),
    );
    bar.set_message(format!(
        "{} lanes × {} steps, {} chunk(s)",
        plan.rows(),
        plan.schedule.total_steps(),
        chunks
    ));
    bar
}

/// Lanes of a batch, their final states and (with systems) their final system states.
type LanesAndStates = (
    Vec<LaneParams<f64>>,
    Vec<LaneState<f64>>,
    Vec<SystemState<f64>>,
);

/// Integrates the units of one chunk; returns its result rows in unit order (each unit's rows
/// in ascending point id).
pub fn run_chunk(
    plan: &Plan,
    units: Range<usize>,
    engine: &mut dyn Engine,
    tables: &mut Vec<NodeTable>,
    ctl: &Control,
) -> Result<Vec<Vec<String>>> {
    run_chunk_full(plan, units, engine, tables, ctl).map(|(rows, _)| rows)
}

/// A chunk's results rows and its Poincaré rows.
pub type ChunkRows = (Vec<Vec<String>>, Vec<Vec<String>>);

/// [`run_chunk`] with the chunk's Poincaré rows ([`super::poincare::rows`]) in the same order.
pub fn run_chunk_full(
    plan: &Plan,
    units: Range<usize>,
    engine: &mut dyn Engine,
    tables: &mut Vec<NodeTable>,
    ctl: &Control,
) -> Result<ChunkRows> {
    let count = super::poincare::count(plan)?;
    let mut run = |lanes: Vec<LaneParams<f64>>,
                   systems: Vec<SystemParams<f64>>,
                   tables: &mut Vec<NodeTable>|
     -> Result<LanesAndStates> {
        let batch = Batch {
            schedule: plan.schedule,
            tables: std::mem::take(tables),
            lanes,
            systems,
            groups: plan.file.metrics,
        };
        let out = engine.run_systems(&batch, ctl);
        *tables = batch.tables;
        let (states, sys) = out?;
        if states.len() != batch.lanes.len() || sys.len() != batch.systems.len() {
            return Err(Error::Other(format!(
                "engine returned {} states ({} system states) for {} lanes ({} systems)",
                states.len(),
                sys.len(),
                batch.lanes.len(),
                batch.systems.len()
            )));
        }
        Ok((batch.lanes, states, sys))
    };
    if plan.continuation == Continuation::None {
        let points: Vec<usize> = units.clone().map(|u| plan.unit(u).first_point).collect();
        let lanes: Vec<_> = points.iter().map(|&p| plan.lane(p)).collect();
        let systems = plan.systems(&points, &lanes);
        let (lanes, states, sys) = run(lanes, systems, tables)?;
        let mut rows = Vec::with_capacity(lanes.len());
        let mut samples = Vec::new();
        for (i, (&p, (l, s))) in points.iter().zip(lanes.iter().zip(&states)).enumerate() {
            rows.push(output::row(plan, p, None, l, s, sys.get(i)));
            samples.extend(super::poincare::rows(plan, count, p, None, l, s));
        }
        return Ok((rows, samples));
    }
    let us: Vec<_> = units.map(|u| plan.unit(u)).collect();
    let marches: Vec<Vec<usize>> = us.iter().map(|u| u.march()).collect();
    let mut rows: Vec<Vec<Vec<String>>> = vec![Vec::with_capacity(plan.speeds); us.len()];
    let mut samples: Vec<Vec<Vec<Vec<String>>>> = vec![Vec::with_capacity(plan.speeds); us.len()];
    // Carried state per line: (x_d [µm], v [µm per mesh period], f_mesh [Hz], the system's
    // coordinates and rates).
    type Carry = (f64, f64, f64, Option<SystemState<f64>>);
    let mut carry: Vec<Option<Carry>> = vec![None; us.len()];
    for s in 0..plan.speeds {
        let mut lanes = Vec::with_capacity(us.len());
        let mut fm = Vec::with_capacity(us.len());
        let points: Vec<usize> = marches.iter().map(|m| m[s]).collect();
        for (i, &point) in points.iter().enumerate() {
            let mut lane = plan.lane(point);
            let (c, op) = plan.point(point);
            let f = op.mesh_frequency_hz(&c.pair);
            if let Some((q, v, f_prev, _)) = carry[i] {
                lane.dte0_um = q;
                lane.velocity0 = v * f_prev / f;
            }
            lanes.push(lane);
            fm.push(f);
        }
        let mut systems = plan.systems(&points, &lanes);
        for (i, sp) in systems.iter_mut().enumerate() {
            if let Some((_, _, f_prev, Some(st))) = carry[i] {
                // The extra coordinates continue too; rates per mesh period rescale with f_mesh.
                sp.coord0 = st.coord;
                sp.rate0 = st.rate.map(|r| r * f_prev / fm[i]);
            }
        }
        let (lanes, states, sys) = run(lanes, systems, tables)?;
        for (i, (l, st)) in lanes.iter().zip(&states).enumerate() {
            rows[i].push(output::row(
                plan,
                marches[i][s],
                us[i].direction,
                l,
                st,
                sys.get(i),
            ));
            samples[i].push(super::poincare::rows(
                plan,
                count,
                marches[i][s],
                us[i].direction,
                l,
                st,
            ));
            carry[i] = (st.status == status::OK && st.q.is_finite() && st.v.is_finite())
                .then_some((st.q, st.v, fm[i], sys.get(i).copied()));
        }
    }
    for (i, u) in us.iter().enumerate() {
        if u.direction == Some(super::plan::Direction::Down) {
            rows[i].reverse();
            samples[i].reverse();
        }
    }
    Ok((
        rows.into_iter().flatten().collect(),
        samples.into_iter().flatten().flatten().collect(),
    ))
}

/// What a run will cost, printed before it integrates (and by `--dry-run`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Estimate {
    /// Grid points of the shard.
    pub points: usize,
    /// Result rows (lanes) of the shard.
    pub rows: usize,
    /// Chunks of the shard.
    pub chunks: usize,
    /// RK4 steps per lane.
    pub steps_per_lane: u64,
    /// Lane-steps of the shard.
    pub lane_steps: u64,
    /// Lanes and steps per lane of the calibration run.
    pub calibration: [u64; 2],
    /// Seconds the calibration run took.
    pub calibration_s: f64,
    /// Measured lane-steps per second.
    pub lane_steps_per_s: f64,
    /// Estimated seconds integrating.
    pub integrate_s: f64,
    /// Estimated bytes of results.csv (chunks/ holds as much again while the run lasts).
    pub results_bytes: u64,
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "plan: {} point(s), {} row(s) in {} chunk(s), {} × {} steps = {:.3e} lane-steps; \
             estimated {} integrating at {:.2e} lane-steps/s (calibrated on {} lanes × {} steps in {:.1} ms); \
             results.csv ≈ {} (chunks/ as much again while it runs)",
            self.points,
            self.rows,
            self.chunks,
            self.rows,
            self.steps_per_lane,
            self.lane_steps as f64,
            human_s(self.integrate_s),
            self.lane_steps_per_s,
            self.calibration[0],
            self.calibration[1],
            self.calibration_s * 1e3,
            human_bytes(self.results_bytes)
        )
    }
}

fn human_s(s: f64) -> String {
    if s < 0.01 {
        "< 0.01 s".into()
    } else if s < 90.0 {
        format!("{s:.2} s")
    } else if s < 5400.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b < 1e3 {
        format!("{b} B")
    } else if b < 1e6 {
        format!("{:.1} kB", b / 1e3)
    } else if b < 1e9 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.2} GB", b / 1e9)
    }
}

/// Estimates shard `(k, n)` of `plan` on `engine`: a short calibration run (at most 1 024 lanes
/// spread over the shard, at most four mesh cycles) gives the engine's throughput and the bytes
/// of a result row. It writes nothing and leaves no state behind.
pub fn estimate(plan: &Plan, engine: &mut dyn Engine, shard: (usize, usize)) -> Result<Estimate> {
    let range = plan.shard(shard.0, shard.1)?;
    let chunks = plan.chunks(range.clone()).len();
    let rows = range.len() * plan.rows_per_unit();
    let steps_per_lane = plan.schedule.total_steps();
    let lane_steps: u64 = range.clone().map(|u| plan.unit_work(u)).sum();
    let (points, first) = if range.is_empty() {
        (0, 0)
    } else {
        let a = plan.unit(range.start).first_point;
        let last = plan.unit(range.end - 1);
        let b = last.first_point + last.points;
        let (lo, hi) = (a.min(b), a.max(b));
        (hi - lo, lo)
    };
    let mut est = Estimate {
        points,
        rows,
        chunks,
        steps_per_lane,
        lane_steps,
        calibration: [0, 0],
        calibration_s: 0.0,
        lane_steps_per_s: 0.0,
        integrate_s: 0.0,
        results_bytes: 0,
    };
    let header = columns(plan);
    let header_bytes = csv_bytes(&header, &[])?.len() as u64;
    if points == 0 {
        est.results_bytes = header_bytes;
        return Ok(est);
    }
    let schedule = if plan.schedule.transient_mesh_cycles + plan.schedule.record_mesh_cycles > 4 {
        crate::model::Schedule {
            transient_mesh_cycles: 2,
            record_mesh_cycles: 2,
            ..plan.schedule
        }
    } else {
        plan.schedule
    };
    let lanes_n = points.min(plan.chunk_lanes.max(1)).min(1024);
    let picks: Vec<usize> = (0..lanes_n).map(|i| first + i * points / lanes_n).collect();
    let lanes: Vec<_> = picks.iter().map(|&p| plan.lane(p)).collect();
    let ctl = Control::default();
    // Warm-up (thread pool, GPU pipeline and buffers), then the timed run.
    let warm = Batch {
        schedule: crate::model::Schedule {
            transient_mesh_cycles: 0,
            record_mesh_cycles: 1,
            ..plan.schedule
        },
        tables: plan.tables.clone(),
        lanes: lanes[..1].to_vec(),
        systems: plan.systems(&picks[..1], &lanes[..1]),
        groups: plan.file.metrics,
    };
    engine.run(&warm, &ctl)?;
    let batch = Batch {
        schedule,
        tables: warm.tables,
        systems: plan.systems(&picks, &lanes),
        groups: plan.file.metrics,
        lanes,
    };
    let t = Instant::now();
    let (states, sys) = engine.run_systems(&batch, &ctl)?;
    let dt = t.elapsed().as_secs_f64().max(1e-6);
    let rate = batch.lane_steps() as f64 / dt;
    let direction = (plan.continuation == Continuation::Both).then_some(super::plan::Direction::Up);
    let sample: Vec<Vec<String>> = picks
        .iter()
        .zip(batch.lanes.iter().zip(&states))
        .enumerate()
        .map(|(i, (&p, (l, s)))| output::row(plan, p, direction, l, s, sys.get(i)))
        .collect();
    let bytes = csv_bytes(&header, &sample)?.len() as u64 - header_bytes;
    est.calibration = [batch.lanes.len() as u64, schedule.total_steps()];
    est.calibration_s = dt;
    est.lane_steps_per_s = rate;
    est.integrate_s = lane_steps as f64 / rate;
    est.results_bytes = header_bytes + (bytes as f64 / sample.len() as f64 * rows as f64) as u64;
    Ok(est)
}
