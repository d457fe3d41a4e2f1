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
    #[arg(long, value_name = "FRACTION")]
    pub mode_energy_threshold: Option<f64>,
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
    check_out(&args.results, &args.out)?;
    let table = ResultsTable::read(&args.results)?;
    // The modes of a [system] run, from its run.json (none: the f_n family, as always).
    let res =
        gearsweep::sweep::output::resonance_of_run(args.results.parent().unwrap_or(Path::new(".")));
    for note in maps::draw_map_with(&table, &spec, &args.out, &res)? {
        eprintln!("note: {note}");
    }
    println!("wrote {}", args.out.display());
    Ok(())
}

/// `--out` must be neither the input nor a file of a run directory (one holding
/// `manifest.json`) other than one in its `maps/`.
fn check_out(results: &Path, out: &Path) -> gearsweep::Result<()> {
    let abs = |p: &Path| -> PathBuf {
        // The file may not exist yet: resolve its directory, keep its name.
        let a = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        match (a.parent(), a.file_name()) {
            (Some(d), Some(n)) => std::fs::canonicalize(d).map_or(a.clone(), |d| d.join(n)),
            _ => a,
        }
    };
    let (input, target) = (abs(results), abs(out));
    let same_file = std::fs::canonicalize(out)
        .ok()
        .zip(std::fs::canonicalize(results).ok())
        .is_some_and(|(a, b)| a == b);
    if same_file || input == target {
        return Err(gearsweep::Error::input(
            "--out",
            out.display(),
            "is the input results.csv: the map would overwrite its own data; write it elsewhere (e.g. DIR/maps/NAME.png)",
        ));
    }
    for dir in target.ancestors().skip(1) {
        if dir.join(gearsweep::sweep::output::MANIFEST).is_file() {
            let inside = target.strip_prefix(dir).unwrap_or(&target);
            let in_maps = inside.components().count() >= 2
                && inside
                    .components()
                    .next()
                    .is_some_and(|c| c.as_os_str() == "maps");
            if !in_maps {
                return Err(gearsweep::Error::input(
                    "--out",
                    out.display(),
                    format!(
                        "is a file of the run directory {} outside its maps/ (results, manifest and run.json are the run's own): write maps to {}",
                        dir.display(),
                        dir.join("maps").join(target.file_name().unwrap_or_default()).display()
                    ),
                ));
            }
            break;
        }
    }
    Ok(())
}
