//! `gearsweep map DIR/results.csv --x COL --y COL --metric COL [--where COL=VALUE ...] --out FILE`

use crate::export::maps::{self, MapSpec, ResultsTable};
use std::path::PathBuf;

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
    /// Output file: .png or .svg picture, or .csv matrix (rows y, columns x).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// Runs `gearsweep map`.
pub fn run(args: Args) -> anyhow::Result<()> {
    maps::output_kind(&args.out)?;
    let filters = args
        .filters
        .iter()
        .map(|f| maps::parse_filter("--where", f))
        .collect::<crate::Result<Vec<_>>>()?;
    let spec = MapSpec {
        x: args.x,
        y: args.y,
        metric: args.metric,
        filters,
        ..MapSpec::default()
    };
    if !args.results.is_file() {
        return Err(crate::Error::input(
            "RESULTS",
            args.results.display(),
            "no such file (expected a sweep's results.csv)",
        )
        .into());
    }
    let table = ResultsTable::read(&args.results)?;
    for note in maps::draw_map(&table, &spec, &args.out, None)? {
        eprintln!("note: {note}");
    }
    println!("wrote {}", args.out.display());
    Ok(())
}
