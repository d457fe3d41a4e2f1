//! `gearsweep sweep FILE.toml --out DIR [--backend auto|gpu|cpu] [--adapter NAME] [--resume]
//! [--force] [--break-lock] [--dry-run] [--set key=value ...]`
//!
//! Exit codes: 0 done, 1 runtime failure, 2 bad input (or a refused `--out`), 130 interrupted
//! by SIGINT, SIGTERM or SIGHUP (the directory is resumable).

use gearsweep::integrators::backend::Backend;
use gearsweep::sweep::lock::{shell_quote, DirLock, LOCK_FILE};
use gearsweep::sweep::output;
use gearsweep::sweep::parquet::ResultsFormat;
use gearsweep::sweep::{run_sweep, Plan, RunOptions, SweepFile};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Arguments of `gearsweep sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Sweep file (TOML): a case plus a `[sweep]` table of axes.
    pub file: PathBuf,
    /// Output directory: results.csv, run.json, maps/ (and chunks/ while running).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Engine: auto (the GPU engine on a real GPU; where the only adapter is CPU-type, such as
    /// lavapipe, whichever engine integrates this sweep's calibration lanes faster; the CPU
    /// engine when there is none; it says which and why), gpu or cpu.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    pub backend: Backend,
    /// GPU adapter name (substring, case-insensitive).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Finish an interrupted sweep in DIR (skips the chunks already on disk).
    #[arg(long)]
    pub resume: bool,
    /// Override an input value, e.g. `--set operating.load_n_per_mm=50` or `--set sweep.backlash_um=[10,20]`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Replace what DIR holds (a finished run, an unfinished one or another sweep's): the new
    /// run is built beside it and swapped in when complete; refused if DIR holds files that are
    /// not gearsweep's.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Remove DIR's lock (`DIR/gearsweep.lock`) left by a process that is gone, e.g. one on a
    /// node that failed (a lock of this host whose process is gone is taken over without it).
    #[arg(long)]
    pub break_lock: bool,
    /// Stop after integrating N chunks in this process, as an interruption would (exit 130,
    /// the directory stays resumable): for time-boxed scheduler jobs.
    #[arg(long, allow_negative_numbers = true, value_name = "N")]
    pub stop_after_chunks: Option<usize>,
    /// Print the plan (points, lane-steps, estimated time and output size) and exit; writes nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Run only shard K of N (0-based) of the grid, or `auto` from the scheduler's environment
    /// (SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX); combine the shards with `gearsweep merge`.
    #[arg(long, allow_hyphen_values = true, value_name = "K/N|auto", value_parser = gearsweep::sweep::shard::parse_arg)]
    pub shard: Option<gearsweep::sweep::shard::ShardArg>,
    /// Results file(s): results.csv, results.parquet (typed columns, same rows) or both.
    #[arg(long, value_enum, default_value_t = ResultsFormat::Csv)]
    pub format: ResultsFormat,
}

static CANCEL: AtomicBool = AtomicBool::new(false);

/// Runs `gearsweep sweep`.
pub fn run(args: Args) -> anyhow::Result<super::Outcome> {
    let t0 = Instant::now();
    // Everything is checked before anything is written.
    if args.stop_after_chunks == Some(0) {
        return Err(gearsweep::Error::input(
            "--stop-after-chunks",
            0,
            "must be >= 1 (the number of chunks to integrate before stopping; leave it out to run them all)",
        )
        .into());
    }
    let plan = Plan::new(SweepFile::load(&args.file, &args.sets)?)?;
    let shard = gearsweep::sweep::shard::resolve(args.shard)?;
    let shard_ident = gearsweep::sweep::shard::identity(&plan, &shard)?;
    let gearsweep::sweep::engine_choice::EngineChoice {
        mut engine,
        note,
        estimate: est,
    } = gearsweep::sweep::engine_choice::open_for_plan(
        &plan,
        args.backend,
        args.adapter.as_deref(),
        (shard.index, shard.count),
    )?;
    let plan_s = t0.elapsed().as_secs_f64();
    eprintln!(
        "sweep {}: {} points, {} lanes × {} steps, {} pair table(s), engine {note}",
        args.file.display(),
        plan.points,
        plan.rows(),
        plan.schedule.total_steps(),
        plan.tables.len()
    );
    if args.shard.is_some() {
        eprintln!(
            "shard {}/{} ({}): units {}..{} of {}, {} rows",
            shard.index,
            shard.count,
            shard.source,
            shard_ident.units[0],
            shard_ident.units[1],
            shard_ident.total_units,
            shard_ident.rows
        );
    }
    eprintln!("{est}");
    for w in &plan.warnings {
        eprintln!("warning: {w}");
    }
    if args.dry_run {
        // The output specs, as the run checks them before its first lane.
        output::check_outputs_planned(&plan)?;
        eprintln!(
            "--dry-run: nothing integrated, nothing written; --out {}",
            describe_out(&args.out)
        );
        return Ok(super::Outcome::Done);
    }

    // The run writes its own files in --out: none of them may be the sweep file.
    for name in gearsweep::io::RUN_FILES {
        gearsweep::io::guard_not_input("--out", &args.out.join(name), &[&args.file])?;
    }
    // The writer's lock of --out, held until this command ends (released on errors and on
    // SIGINT/SIGTERM/SIGHUP too).
    let lock = DirLock::acquire(&args.out, "--out", args.break_lock)?;
    if let Some(n) = &lock.note {
        eprintln!("note: {n}");
    }
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            // Second signal: stop now (the finished chunks are on disk).
            gearsweep::sweep::lock::release_all();
            std::process::exit(130);
        }
        eprintln!("\nsignal received: stopping after dropping the chunk in flight (a second signal stops at once)");
    });
    // --force on a directory holding a run: build the new run beside it, swap when complete.
    if args.force && output::read_manifest(&args.out)?.is_none() {
        // No run to replace: --force still never runs into a directory of someone else's files.
        only_gearsweep_files(&args.out)?;
    }
    let staging = if args.force && output::read_manifest(&args.out)?.is_some() {
        only_gearsweep_files(&args.out)?;
        let st = sibling(&args.out, "new");
        if st.exists() {
            only_gearsweep_files(&st)?;
            std::fs::remove_dir_all(&st).map_err(|e| gearsweep::Error::io(&st, e))?;
        }
        eprintln!(
            "--force: {} holds a run; building the new one in {} and swapping it in when complete",
            args.out.display(),
            st.display()
        );
        Some(st)
    } else {
        None
    };
    let work = staging.clone().unwrap_or_else(|| args.out.clone());
    let opts = RunOptions {
        out: work.clone(),
        resume: args.resume,
        shard: (shard.index, shard.count),
        cancel: Some(&CANCEL),
        progress: std::io::stderr().is_terminal(),
        stop_after_chunks: args.stop_after_chunks,
        backend: engine
            .describe()
            .split_whitespace()
            .next()
            .unwrap_or("")
            .to_string(),
        backend_note: format!("{}; {note}", engine.describe()),
        format: args.format,
        on_progress: None,
    };
    let result = run_sweep(&plan, engine.as_mut(), &opts, plan_s).and_then(|s| {
        if args.shard.is_some() {
            gearsweep::sweep::shard::record(&work, &shard_ident)?;
        }
        Ok(s)
    });
    let mut s = match result {
        Err(e) => {
            if let Some(st) = &staging {
                let _ = std::fs::remove_dir_all(st);
            }
            if matches!(e, gearsweep::Error::Cancelled) {
                let what = if staging.is_some() {
                    format!(
                        "{} is unchanged (the --force run was dropped)",
                        args.out.display()
                    )
                } else {
                    format!(
                        "the finished chunks are in {}; it is resumable: `{}`",
                        args.out.display(),
                        resume_hint(&args, &plan)
                    )
                };
                return Err(anyhow::Error::new(gearsweep::Error::Cancelled)
                    .context(format!("interrupted by a signal: {what}")));
            }
            return Err(e.into());
        }
        Ok(s) => s,
    };
    if let Some(st) = &staging {
        swap_in(st, &args.out)?;
        s.results = args.out.join(s.results.file_name().unwrap_or_default());
    }
    drop(lock);
    println!(
        "wrote {}{} ({} rows{}), run.json{}",
        s.results.display(),
        if args.format == ResultsFormat::Both {
            " and results.parquet"
        } else {
            ""
        },
        s.rows,
        if s.chunks_reused > 0 {
            format!(", {} chunk(s) reused", s.chunks_reused)
        } else {
            String::new()
        },
        if s.maps.is_empty() {
            String::new()
        } else {
            format!(", {} map file(s) in maps/", s.maps.len())
        }
    );
    if let Some((p, bytes)) = &s.report {
        println!(
            "wrote {} ({:.1} kB): open it in a browser",
            args.out.join(p.file_name().unwrap_or_default()).display(),
            *bytes as f64 / 1e3
        );
    }
    println!(
        "{:.2} s total, {:.2} s integrating, {:.3e} lane-steps/s",
        s.total_s,
        s.integrate_s,
        if s.integrate_s > 0.0 {
            s.lane_steps as f64 / s.integrate_s
        } else {
            0.0
        }
    );
    if s.diverged > 0 {
        eprintln!("warning: {} of {} rows diverged (|x_d| beyond 1e4 times the lane's scale max(static deflection, backlash, STE amplitude, 1 µm), or NaN): their metrics are empty, converged = false (exit 3)", s.diverged, s.rows);
        return Ok(super::Outcome::Diverged {
            rows: s.diverged,
            of: s.rows,
        });
    }
    Ok(super::Outcome::Done)
}

/// The command that resumes this run.
fn resume_hint(args: &Args, plan: &Plan) -> String {
    let mut c = format!(
        "gearsweep sweep {} --out {} --resume",
        shell_quote(&args.file.display().to_string()),
        shell_quote(&args.out.display().to_string())
    );
    if let Some(sh) = args.shard {
        match sh {
            gearsweep::sweep::shard::ShardArg::Auto => c.push_str(" --shard auto"),
            gearsweep::sweep::shard::ShardArg::Fixed { index, count } => {
                c.push_str(&format!(" --shard {index}/{count}"))
            }
        }
    }
    for s in &plan.file.sets {
        c.push_str(" --set ");
        c.push_str(&shell_quote(s));
    }
    c
}

/// What `--out` holds, for `--dry-run`.
fn describe_out(dir: &Path) -> String {
    if !dir.exists() {
        return format!("{} does not exist (it would be created)", dir.display());
    }
    match output::read_manifest(dir) {
        Ok(Some(m)) => format!(
            "{} holds a{} run of {} ({} of {} chunk(s) recorded)",
            dir.display(),
            if m.complete {
                " finished"
            } else {
                "n unfinished"
            },
            m.file.display(),
            m.done.len(),
            m.chunks.len()
        ),
        Ok(None) => format!("{} exists and holds no run", dir.display()),
        Err(e) => format!("{}: {e}", dir.display()),
    }
}

/// `DIR`'s sibling `.NAME.gearsweep-TAG` (same filesystem, so renames are atomic).
fn sibling(dir: &Path, tag: &str) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty());
    let p = format!(".{name}.gearsweep-{tag}");
    parent.map_or_else(|| PathBuf::from(&p), |d| d.join(&p))
}

/// Whether `name` (in a run directory, or in its `sub`directory) is a file gearsweep writes.
fn is_ours(sub: Option<&str>, name: &str, is_dir: bool) -> bool {
    let tmp = name.ends_with(".tmp") || name.contains(".tmp.");
    match sub {
        None if is_dir => matches!(name, "chunks" | "maps" | "curves" | "poincare-chunks"),
        None => {
            tmp || matches!(
                name,
                "manifest.json"
                    | "run.json"
                    | "results.csv"
                    | "results.parquet"
                    | "report.html"
                    | "poincare.csv"
                    | "poincare.parquet"
                    | ".header.csv"
                    | LOCK_FILE
                    | gearsweep::sweep::lock::BREAK_FILE
            )
        }
        Some(_) if is_dir => false,
        Some("chunks") => tmp || (name.starts_with("units-") && name.ends_with(".csv")),
        Some("poincare-chunks") => {
            tmp || (name.starts_with("poincare-units-") && name.ends_with(".csv"))
        }
        Some(_) => tmp || [".png", ".svg", ".csv"].iter().any(|e| name.ends_with(e)),
    }
}

/// Refuses (exit 2) unless every entry of `dir` is one of gearsweep's run files.
fn only_gearsweep_files(dir: &Path) -> gearsweep::Result<()> {
    let mut foreign = Vec::new();
    let list = |d: &Path| -> gearsweep::Result<Vec<(String, bool)>> {
        let mut v = Vec::new();
        for e in std::fs::read_dir(d).map_err(|e| gearsweep::Error::io(d, e))? {
            let e = e.map_err(|e| gearsweep::Error::io(d, e))?;
            let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
            v.push((e.file_name().to_string_lossy().into_owned(), is_dir));
        }
        Ok(v)
    };
    for (name, is_dir) in list(dir)? {
        if !is_ours(None, &name, is_dir) {
            foreign.push(name);
        } else if is_dir {
            for (n, d) in list(&dir.join(&name))? {
                if !is_ours(Some(&name), &n, d) {
                    foreign.push(format!("{name}/{n}"));
                }
            }
        }
    }
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    Err(gearsweep::Error::input(
        "--force",
        dir.display(),
        format!(
            "holds files that are not gearsweep's ({}): --force replaces only a run directory of gearsweep's own files; move them away, or choose another directory",
            foreign.join(", ")
        ),
    ))
}

/// Replaces `dir` by the finished run in `staging`: two renames on one filesystem, then the
/// old run (gearsweep's files only, checked before) is removed.
fn swap_in(staging: &Path, dir: &Path) -> gearsweep::Result<()> {
    let old = sibling(dir, "old");
    if old.exists() {
        only_gearsweep_files(&old)?;
        std::fs::remove_dir_all(&old).map_err(|e| gearsweep::Error::io(&old, e))?;
    }
    std::fs::rename(dir, &old).map_err(|e| gearsweep::Error::io(dir, e))?;
    if let Err(e) = std::fs::rename(staging, dir) {
        let _ = std::fs::rename(&old, dir);
        return Err(gearsweep::Error::Other(format!(
            "--force: could not move the new run {} to {}: {e}; {} is unchanged",
            staging.display(),
            dir.display(),
            dir.display()
        )));
    }
    std::fs::remove_dir_all(&old).map_err(|e| gearsweep::Error::io(&old, e))
}
