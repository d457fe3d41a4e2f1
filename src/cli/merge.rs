//! `gearsweep merge DIR... --out DIR [--file SWEEP.toml]`

use gearsweep::job::merge_job;
use gearsweep::sweep::merge::MergeOptions;
use std::path::PathBuf;

/// Arguments of `gearsweep merge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Shard output directories of one sweep (`gearsweep sweep ... --shard K/N --out DIR`), any order.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output directory: results.csv, run.json, manifest.json and maps/ of the whole sweep.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The sweep file, if it is no longer at the path the shards recorded (it must be the same file).
    #[arg(long, value_name = "SWEEP.toml")]
    pub file: Option<PathBuf>,
    /// Remove the lock of --out (`gearsweep.lock`) left by a merge that is gone.
    #[arg(long)]
    pub break_lock: bool,
    /// Merged results file(s): results.csv, results.parquet or both (shards may hold either).
    #[arg(long, value_enum, default_value_t = gearsweep::sweep::parquet::ResultsFormat::Csv)]
    pub format: gearsweep::sweep::parquet::ResultsFormat,
}

/// Runs `gearsweep merge` (the library's [`merge_job`]).
pub fn run(args: Args) -> anyhow::Result<()> {
    let j = merge_job(
        &MergeOptions {
            dirs: args.dirs,
            out: args.out,
            file: args.file,
            format: args.format,
        },
        args.break_lock,
    )?;
    if let Some(n) = &j.lock_note {
        eprintln!("note: {n}");
    }
    let s = &j.merge;
    println!(
        "merged {} shard(s) ({}) into {} ({} rows), run.json{}",
        s.shards,
        s.backends.join(", "),
        s.results.display(),
        s.rows,
        if j.maps.is_empty() {
            String::new()
        } else {
            format!(", {} map file(s) in maps/", j.maps.len())
        }
    );
    if let Some((p, bytes)) = &j.report {
        println!("wrote {} ({:.1} kB)", p.display(), *bytes as f64 / 1e3);
    }
    Ok(())
}
