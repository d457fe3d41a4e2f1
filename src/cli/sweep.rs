//! `gearsweep sweep FILE.toml --out DIR [--backend auto|gpu|cpu] [--adapter NAME] [--resume]
//! [--force] [--break-lock] [--dry-run] [--set key=value ...]`
//!
//! Exit codes: 0 done, 1 runtime failure, 2 bad input (or a refused `--out`), 130 interrupted
//! by SIGINT, SIGTERM or SIGHUP (the directory is resumable).

use gearsweep::integrators::backend::Backend;
use gearsweep::job::{JobOutcome, SweepJob};
use gearsweep::sweep::parquet::ResultsFormat;
use gearsweep::sweep::progress::{NoProgress, Progress, TerminalBar};
use gearsweep::sweep::SweepFile;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Arguments of `gearsweep sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Sweep file (TOML): a case plus a `[sweep]` table of axes.
    pub file: PathBuf,
    /// Output directory: results.csv, run.json, maps/ (and chunks/ while running).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Engine: auto (the GPU engine on a real GPU, the CPU engine when the only adapters are
    /// CPU-type such as lavapipe or there are none; it says which and why), gpu or cpu.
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

/// Runs `gearsweep sweep`: the library's [`SweepJob`] with this command's arguments, signal
/// handling and printing.
pub fn run(args: Args) -> anyhow::Result<super::Outcome> {
    let file = SweepFile::load(&args.file, &args.sets)?;
    let bar = TerminalBar::new();
    let progress: &dyn Progress = if std::io::stderr().is_terminal() {
        &bar
    } else {
        &NoProgress
    };
    if !args.dry_run {
        let _ = ctrlc::set_handler(|| {
            if CANCEL.swap(true, Ordering::SeqCst) {
                // Second signal: stop now (the finished chunks are on disk).
                gearsweep::sweep::lock::release_all();
                std::process::exit(130);
            }
            eprintln!("\nsignal received: stopping after dropping the chunk in flight (a second signal stops at once)");
        });
    }
    let job = SweepJob {
        file,
        out: args.out.clone(),
        backend: args.backend,
        adapter: args.adapter.clone(),
        resume: args.resume,
        force: args.force,
        break_lock: args.break_lock,
        dry_run: args.dry_run,
        stop_after_chunks: args.stop_after_chunks,
        shard: args.shard,
        format: args.format,
        cancel: &CANCEL,
        progress,
        say: &|m: &str| eprintln!("{m}"),
    };
    // Whether a --force run is built beside a run it replaces (then an interruption leaves
    // --out unchanged).
    let staged = args.force
        && gearsweep::sweep::output::read_manifest(&args.out)
            .ok()
            .flatten()
            .is_some();
    let s = match job.run() {
        Ok(JobOutcome::DryRun { out, .. }) => {
            eprintln!("--dry-run: nothing integrated, nothing written; --out {out}");
            return Ok(super::Outcome::Done);
        }
        Ok(JobOutcome::Done(s)) => s,
        Err(gearsweep::Error::Cancelled) => {
            let what = if staged {
                format!(
                    "{} is unchanged (the --force run was dropped)",
                    args.out.display()
                )
            } else {
                format!(
                    "the finished chunks are in {}; it is resumable: `{}`",
                    args.out.display(),
                    job.resume_command()
                )
            };
            return Err(anyhow::Error::new(gearsweep::Error::Cancelled)
                .context(format!("interrupted by a signal: {what}")));
        }
        Err(e) => return Err(e.into()),
    };
    let run = &s.run;
    println!(
        "wrote {}{} ({} rows{}), run.json{}",
        run.results.display(),
        if args.format == ResultsFormat::Both {
            " and results.parquet"
        } else {
            ""
        },
        run.rows,
        if run.chunks_reused > 0 {
            format!(", {} chunk(s) reused", run.chunks_reused)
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
        run.total_s,
        run.integrate_s,
        if run.integrate_s > 0.0 {
            run.lane_steps as f64 / run.integrate_s
        } else {
            0.0
        }
    );
    if run.diverged > 0 {
        eprintln!("warning: {} of {} rows diverged (|x_d| beyond 1e4 times the lane's scale max(static deflection, backlash, STE amplitude, 1 µm), or NaN): their metrics are empty, converged = false (exit 3)", run.diverged, run.rows);
        return Ok(super::Outcome::Diverged {
            rows: run.diverged,
            of: run.rows,
        });
    }
    Ok(super::Outcome::Done)
}
