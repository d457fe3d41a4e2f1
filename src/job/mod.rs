//! The sweep job, one for every front door (the CLI's `sweep` and `merge`, the Python
//! binding's `sweep()`): plan → lock → stage (`force`) → run (resume, shards, cancellation →
//! a resumable directory) → outputs → figures. The top layer: it joins the sweep layer (which
//! runs and returns data) with the export layer (which draws), so neither names the other.
//! The front doors only parse their arguments, install their signal handling and print.

pub mod stage;

use crate::error::{Error, Result};
use crate::export::outputs::{self, OutputSpecs};
use crate::integrators::backend::Backend;
use crate::sweep::engine_choice::{open_for_plan, EngineChoice};
use crate::sweep::lock::{shell_quote, DirLock};
use crate::sweep::merge::{merge, MergeOptions, MergeSummary};
use crate::sweep::parquet::ResultsFormat;
use crate::sweep::progress::Progress;
use crate::sweep::run::Estimate;
use crate::sweep::shard::ShardArg;
use crate::sweep::{run_sweep, Plan, RunOptions, RunSummary, SweepFile};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// One sweep to run, as a front door asks for it.
pub struct SweepJob<'a> {
    /// The parsed sweep file (the CLI loads a path, Python a path or a dict).
    pub file: SweepFile,
    /// Output directory.
    pub out: PathBuf,
    /// Engine and GPU adapter (substring).
    pub backend: Backend,
    /// GPU adapter name (substring, case-insensitive).
    pub adapter: Option<String>,
    /// Finish the run in `out`.
    pub resume: bool,
    /// Replace what `out` holds (built beside it, swapped in when complete).
    pub force: bool,
    /// Remove a lock left by a process that is gone.
    pub break_lock: bool,
    /// Plan, estimate and check the outputs; write nothing.
    pub dry_run: bool,
    /// Stop (resumable) after this many chunks.
    pub stop_after_chunks: Option<usize>,
    /// Shard K/N or `auto`; `None`: the whole grid.
    pub shard: Option<ShardArg>,
    /// results.csv, results.parquet or both.
    pub format: ResultsFormat,
    /// Set to stop after the chunk in flight (a signal, a KeyboardInterrupt).
    pub cancel: &'a AtomicBool,
    /// The progress display.
    pub progress: &'a dyn Progress,
    /// Where the job's messages go (the CLI: stderr).
    pub say: &'a (dyn Fn(&str) + Sync),
}

/// What a finished job reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct JobSummary {
    /// The run's summary (results file in `out`).
    #[serde(flatten)]
    pub run: RunSummary,
    /// The figure files written (maps, curves, bifurcation diagrams).
    pub maps: Vec<PathBuf>,
    /// `report.html` in `out` and its size in bytes, when written.
    pub report: Option<(PathBuf, usize)>,
    /// The engine, in words.
    pub engine: String,
}

/// How a job ended.
#[derive(Debug)]
pub enum JobOutcome {
    /// `dry_run`: the plan's estimate and what `out` holds; nothing written.
    DryRun {
        /// The estimate (time, output size).
        estimate: Estimate,
        /// What `out` holds.
        out: String,
    },
    /// The run finished.
    Done(Box<JobSummary>),
}

impl SweepJob<'_> {
    /// The command that resumes this job's run.
    pub fn resume_command(&self) -> String {
        let mut c = format!(
            "gearsweep sweep {} --out {} --resume",
            shell_quote(&self.file.path.display().to_string()),
            shell_quote(&self.out.display().to_string())
        );
        match self.shard {
            Some(ShardArg::Auto) => c.push_str(" --shard auto"),
            Some(ShardArg::Fixed { index, count }) => {
                c.push_str(&format!(" --shard {index}/{count}"))
            }
            None => {}
        }
        for s in &self.file.sets {
            c.push_str(" --set ");
            c.push_str(&shell_quote(s));
        }
        c
    }

    /// Runs the job. A cancellation (the flag) returns [`Error::Cancelled`]: the directory is
    /// resumable ([`resume_command`](Self::resume_command)), or unchanged for a `force` run.
    pub fn run(&self) -> Result<JobOutcome> {
        let t0 = Instant::now();
        if self.stop_after_chunks == Some(0) {
            return Err(Error::input(
                "--stop-after-chunks",
                0,
                "must be >= 1 (the number of chunks to integrate before stopping; leave it out to run them all)",
            ));
        }
        // Plan: everything is checked before anything is written.
        let plan = Plan::new(self.file.clone())?;
        let specs = OutputSpecs::of(&plan)?;
        let shard = crate::sweep::shard::resolve(self.shard)?;
        let ident = crate::sweep::shard::identity(&plan, &shard)?;
        let EngineChoice {
            mut engine,
            note,
            estimate: est,
        } = open_for_plan(
            &plan,
            self.backend,
            self.adapter.as_deref(),
            (shard.index, shard.count),
        )?;
        let plan_s = t0.elapsed().as_secs_f64();
        (self.say)(&format!(
            "sweep {}: {} points, {} lanes × {} steps, {} pair table(s), engine {note}",
            self.file.path.display(),
            plan.points,
            plan.rows(),
            plan.schedule.total_steps(),
            plan.tables.len()
        ));
        if self.shard.is_some() {
            (self.say)(&format!(
                "shard {}/{} ({}): units {}..{} of {}, {} rows",
                shard.index,
                shard.count,
                shard.source,
                ident.units[0],
                ident.units[1],
                ident.total_units,
                ident.rows
            ));
        }
        (self.say)(&est.to_string());
        for w in &plan.warnings {
            (self.say)(&format!("warning: {w}"));
        }
        check_planned(&plan, &specs)?;
        if self.dry_run {
            return Ok(JobOutcome::DryRun {
                estimate: est,
                out: stage::describe_out(&self.out),
            });
        }
        // The run writes its own files in out: none of them may be the sweep file.
        for name in crate::io::RUN_FILES {
            crate::io::guard_not_input("--out", &self.out.join(name), &[&self.file.path])?;
        }
        // Lock: the writer's lock of out, held until the job returns.
        let lock = DirLock::acquire(&self.out, "--out", self.break_lock)?;
        if let Some(n) = &lock.note {
            (self.say)(&format!("note: {n}"));
        }
        // Stage: --force on a directory holding a run builds the new run beside it.
        let holds_run = crate::sweep::output::read_manifest(&self.out)?.is_some();
        if self.force {
            // --force never runs into (or replaces) a directory of someone else's files.
            stage::only_gearsweep_files(&self.out)?;
        }
        let staging = if self.force && holds_run {
            let st = stage::sibling(&self.out, "new");
            if st.exists() {
                stage::only_gearsweep_files(&st)?;
                std::fs::remove_dir_all(&st).map_err(|e| Error::io(&st, e))?;
            }
            (self.say)(&format!(
                "--force: {} holds a run; building the new one in {} and swapping it in when complete",
                self.out.display(),
                st.display()
            ));
            Some(st)
        } else {
            None
        };
        let work = staging.clone().unwrap_or_else(|| self.out.clone());
        let opts = RunOptions {
            out: work.clone(),
            resume: self.resume,
            shard: (shard.index, shard.count),
            cancel: Some(self.cancel),
            progress: self.progress,
            stop_after_chunks: self.stop_after_chunks,
            backend: engine
                .describe()
                .split_whitespace()
                .next()
                .unwrap_or("")
                .to_string(),
            backend_note: format!("{}; {note}", engine.describe()),
            format: self.format,
            outputs_json: specs.run_json(),
        };
        // Run, then outputs (the shard record) and figures, all in the working directory.
        let result = run_sweep(&plan, engine.as_mut(), &opts, plan_s).and_then(|s| {
            if self.shard.is_some() {
                crate::sweep::shard::record(&work, &ident)?;
            }
            let (maps, report) = figures(&plan, &specs, &work, &s)?;
            Ok((s, maps, report))
        });
        let (mut s, maps, mut report) = match result {
            Err(e) => {
                if let Some(st) = &staging {
                    let _ = std::fs::remove_dir_all(st);
                }
                return Err(e);
            }
            Ok(x) => x,
        };
        if let Some(st) = &staging {
            stage::swap_in(st, &self.out)?;
            s.results = self.out.join(s.results.file_name().unwrap_or_default());
            if let Some((p, _)) = &mut report {
                *p = self.out.join(p.file_name().unwrap_or_default());
            }
        }
        drop(lock);
        Ok(JobOutcome::Done(Box::new(JobSummary {
            run: s,
            maps,
            report,
            engine: note,
        })))
    }
}

/// The plan-time checks of the figure tables: on a stand-in of the results (a refined map:
/// its columns, with `refine_level`).
fn check_planned(plan: &Plan, specs: &OutputSpecs) -> Result<()> {
    if plan.file.refine.is_some() {
        let mut header = crate::sweep::output::columns(plan);
        header.push(crate::sweep::refine::REFINE_LEVEL.into());
        return outputs::check_header(specs, &header);
    }
    outputs::check_outputs_planned(plan, specs)
}

/// The figure files written and the report (path, bytes), when written.
type Figures = (Vec<PathBuf>, Option<(PathBuf, usize)>);

/// Draws the figures a run left due, records their time in run.json, writes the report and
/// drops the run's scratch file. A figure that fails removes run.json, so `--resume` redraws.
fn figures(plan: &Plan, specs: &OutputSpecs, dir: &Path, s: &RunSummary) -> Result<Figures> {
    let tm = Instant::now();
    let maps = if s.figures_due {
        match outputs::draw(plan, specs, dir, &s.figures_table) {
            Ok(m) => m,
            Err(e) => {
                let _ = std::fs::remove_file(dir.join("run.json"));
                return Err(e);
            }
        }
    } else {
        vec![]
    };
    if s.figures_due {
        record_figure_time(dir, tm.elapsed().as_secs_f64())?;
    }
    // The report: with new figures, or where a whole run's report is missing.
    let report_missing = !dir.join(crate::export::html_report::REPORT_HTML).is_file();
    let report = if s.figures_due || (report_missing && is_whole(dir)) {
        outputs::write_report(plan, dir)
    } else {
        None
    };
    if let Some(f) = &s.scratch {
        std::fs::remove_file(f).map_err(|e| Error::io(f, e))?;
    }
    Ok((maps, report))
}

/// Whether `dir` holds a whole run (not one shard of several).
fn is_whole(dir: &Path) -> bool {
    crate::sweep::output::read_manifest(dir)
        .ok()
        .flatten()
        .is_some_and(|m| m.shard[1] == 1)
}

/// Adds the figures' seconds to run.json's `timings_s` (`maps`, and `total`).
fn record_figure_time(dir: &Path, maps_s: f64) -> Result<()> {
    let path = dir.join("run.json");
    let Ok(bytes) = std::fs::read(&path) else {
        return Ok(());
    };
    let mut v: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| Error::Other(format!("{}: {e}", path.display())))?;
    if let Some(t) = v.get_mut("timings_s").and_then(|t| t.as_object_mut()) {
        t.insert("maps".into(), serde_json::json!(maps_s));
        if let Some(total) = t.get("total").and_then(|x| x.as_f64()) {
            t.insert("total".into(), serde_json::json!(total + maps_s));
        }
    }
    let text = serde_json::to_string_pretty(&v).map_err(|e| Error::Other(e.to_string()))?;
    crate::io::write_atomic(&path, text.as_bytes())
}

/// What a merge job reports.
#[derive(Debug, Clone)]
pub struct MergeJobSummary {
    /// The merge's summary.
    pub merge: MergeSummary,
    /// The figure files written.
    pub maps: Vec<PathBuf>,
    /// `report.html` and its size, when written.
    pub report: Option<(PathBuf, usize)>,
    /// The lock's note (a stale lock taken over), if any.
    pub lock_note: Option<String>,
}

/// `gearsweep merge`: lock → merge the shards → figures → report.
pub fn merge_job(opts: &MergeOptions, break_lock: bool) -> Result<MergeJobSummary> {
    // A merge refused for its inputs writes nothing: the lock's directory goes again if the
    // lock created it.
    let lock = DirLock::acquire(&opts.out, "--out", break_lock)?;
    let lock_note = lock.note.clone();
    let m = merge(opts)?;
    let specs = OutputSpecs::of(&m.plan)?;
    let tm = Instant::now();
    let maps = outputs::draw(&m.plan, &specs, &opts.out, &m.figures_table);
    let maps = match maps {
        Ok(x) => x,
        Err(e) => {
            let _ = std::fs::remove_file(opts.out.join("run.json"));
            return Err(e);
        }
    };
    record_figure_time(&opts.out, tm.elapsed().as_secs_f64())?;
    if let Some(f) = &m.scratch {
        std::fs::remove_file(f).map_err(|e| Error::io(f, e))?;
    }
    let report = outputs::write_report(&m.plan, &opts.out);
    drop(lock);
    Ok(MergeJobSummary {
        merge: m,
        maps,
        report,
        lock_note,
    })
}
