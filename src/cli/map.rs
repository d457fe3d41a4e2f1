//! `gearsweep map DIR/results.csv --x COL --y COL --metric COL [--where COL=VALUE ...] --out FILE`

use gearsweep::export::maps::{self, MapSpec, ResultsTable};
use std::path::{Path, PathBuf};

/// Arguments of `gearsweep map`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep's results.csv.
    pub results: PathBuf,
    /// Column on the horizontal axis, e.g. speed_ratio.
    #[arg(long)]
    pub x: String,
    /// Column on the vertical axis, e.g. backlash_um.
    #[arg(long)]
    pub y: String,
    /// Column drawn as colour (e.g. dte_pp_um, regime, period), or hysteresis:COL for |up − down|.
    #[arg(long)]
    pub metric: String,
    /// Keep only rows with COL = VALUE (repeatable); every other varying column must be fixed.
    #[arg(long = "where", value_name = "COL=VALUE")]
    pub filters: Vec<String>,
    /// Combine the rows of a cell (every other varying swept column): max, min or mean.
    #[arg(long, value_name = "max|min|mean")]
    pub reduce: Option<String>,
    /// Mesh energy fraction (0..1, default 0.10) from which a [system] mode recorded in the
    /// run's run.json gets a resonance line.
    #[arg(long, allow_negative_numbers = true, value_name = "FRACTION")]
    pub mode_energy_threshold: Option<f64>,
    /// Output file: .png or .svg picture, or .csv matrix (rows y, columns x).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// Runs `gearsweep map`.
pub fn run(args: Args) -> anyhow::Result<()> {
    maps::output_kind(&args.out).map_err(maps::relabel_cli)?;
    let filters = args
        .filters
        .iter()
        .map(|f| maps::parse_filter("--where", f))
        .collect::<gearsweep::Result<Vec<_>>>()?;
    let spec = MapSpec {
        x: args.x,
        y: args.y,
        metric: args.metric,
        filters,
        reduce: args
            .reduce
            .as_deref()
            .map(|r| maps::Reduce::parse("--reduce", r))
            .transpose()?,
        mode_energy_threshold: args
            .mode_energy_threshold
            .map(|v| maps::check_mode_energy_threshold("--mode-energy-threshold", v))
            .transpose()?,
        ..MapSpec::default()
    };
    if !args.results.is_file() {
        return Err(gearsweep::Error::input(
            "RESULTS",
            args.results.display(),
            "no such file (expected a sweep's results.csv)",
        )
        .into());
    }
    gearsweep::io::guard_output("--out", &args.out, &[&args.results])?;
    let table = ResultsTable::read(&args.results)?;
    // The modes of a [system] run, from its run.json (none: the f_n family, as always).
    let res = gearsweep::export::outputs::resonance_of_run(
        args.results.parent().unwrap_or(Path::new(".")),
    );
    for note in maps::draw_map_with(&table, &spec, &args.out, &res).map_err(maps::relabel_cli)? {
        eprintln!("note: {note}");
    }
    println!("wrote {}", args.out.display());
    Ok(())
}
