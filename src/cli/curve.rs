//! `gearsweep curve DIR/results.csv --x COL --metric COL [--series COL] [--where COL=VALUE …]
//! [--reduce max|min|mean] [--speed-axis ratio|rad_s|rpm] [--log-y] --out FILE.png|.svg|.csv`
//! and `gearsweep bifurcation DIR --x COL [--where …] --out FILE`.

use gearsweep::export::maps::{self, views::ViewData, BifurcationSpec, CurveSpec, ResultsTable};
use std::path::PathBuf;

/// Arguments of `gearsweep curve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep's results.csv.
    pub results: PathBuf,
    /// Column on the horizontal axis, e.g. speed_ratio.
    #[arg(long)]
    pub x: String,
    /// Column on the vertical axis, e.g. dynamic_factor (ISO 6336-1 K_v is drawn beside it when present).
    #[arg(long)]
    pub metric: String,
    /// One line per value of this column.
    #[arg(long)]
    pub series: Option<String>,
    /// Keep only rows with COL = VALUE (repeatable).
    #[arg(long = "where", value_name = "COL=VALUE")]
    pub filters: Vec<String>,
    /// Combine rows on one point (every other varying swept column): max, min or mean.
    #[arg(long, value_name = "max|min|mean")]
    pub reduce: Option<String>,
    /// Show a speed x axis as speed ratio, rad/s or rpm.
    #[arg(long, value_name = "ratio|rad_s|rpm")]
    pub speed_axis: Option<String>,
    /// Log scale on y.
    #[arg(long)]
    pub log_y: bool,
    /// Mesh energy fraction (0..1, default 0.10) from which a [system] mode recorded in the
    /// run's run.json gets a resonance line.
    #[arg(long, allow_negative_numbers = true, value_name = "FRACTION")]
    pub mode_energy_threshold: Option<f64>,
    /// Output file: .png, .svg or .csv.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// Arguments of `gearsweep bifurcation`.
#[derive(Debug, clap::Args)]
pub struct BifArgs {
    /// A sweep's output directory (results.csv and poincare.csv).
    pub dir: PathBuf,
    /// Column of results.csv on the horizontal axis, e.g. speed_ratio.
    #[arg(long)]
    pub x: String,
    /// Keep only points with COL = VALUE (repeatable).
    #[arg(long = "where", value_name = "COL=VALUE")]
    pub filters: Vec<String>,
    /// Show a speed x axis as speed ratio, rad/s or rpm.
    #[arg(long, value_name = "ratio|rad_s|rpm")]
    pub speed_axis: Option<String>,
    /// Output file: .png, .svg or .csv.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

fn filters(f: &[String]) -> gearsweep::Result<Vec<(String, String)>> {
    f.iter().map(|f| maps::parse_filter("--where", f)).collect()
}

fn speed_axis(s: &Option<String>) -> gearsweep::Result<Option<maps::SpeedAxis>> {
    s.as_deref()
        .map(|s| maps::SpeedAxis::parse("--speed-axis", s))
        .transpose()
}

fn input_file(field: &str, p: &std::path::Path, what: &str) -> gearsweep::Result<()> {
    if p.is_file() {
        Ok(())
    } else {
        Err(gearsweep::Error::input(
            field,
            p.display(),
            format!("no such file (expected {what})"),
        ))
    }
}

/// Runs `gearsweep curve`.
pub fn run(args: Args) -> anyhow::Result<()> {
    maps::output_kind(&args.out).map_err(maps::relabel_cli)?;
    let spec = CurveSpec {
        x: args.x.clone(),
        metric: args.metric,
        series: args.series,
        filters: filters(&args.filters)?,
        reduce: args
            .reduce
            .as_deref()
            .map(|r| maps::Reduce::parse("--reduce", r))
            .transpose()?,
        name: None,
        log_y: args.log_y,
        speed_axis: maps::check_speed_axis("--speed-axis", speed_axis(&args.speed_axis)?, &args.x)?,
        mode_energy_threshold: args
            .mode_energy_threshold
            .map(|v| maps::check_mode_energy_threshold("--mode-energy-threshold", v))
            .transpose()?,
    };
    input_file("RESULTS", &args.results, "a sweep's results.csv")?;
    gearsweep::io::guard_output("--out", &args.out, &[&args.results])?;
    let t = ResultsTable::read(&args.results)?;
    let res = gearsweep::export::outputs::resonance_of_run(
        args.results.parent().unwrap_or(std::path::Path::new(".")),
    );
    let d = ViewData::curve_with(&t, &spec, &res).map_err(maps::relabel_cli)?;
    for n in &d.notes {
        eprintln!("note: {n}");
    }
    d.write(&args.out)?;
    println!("wrote {}", args.out.display());
    Ok(())
}

/// Runs `gearsweep bifurcation`.
pub fn run_bifurcation(args: BifArgs) -> anyhow::Result<()> {
    maps::output_kind(&args.out).map_err(maps::relabel_cli)?;
    let spec = BifurcationSpec {
        speed_axis: maps::check_speed_axis("--speed-axis", speed_axis(&args.speed_axis)?, &args.x)?,
        x: args.x,
        filters: filters(&args.filters)?,
        name: None,
    };
    let results = args.dir.join("results.csv");
    let poincare = args.dir.join(gearsweep::sweep::poincare::POINCARE_CSV);
    input_file("DIR", &results, "a sweep directory with results.csv")?;
    input_file("DIR", &poincare, "a sweep directory with poincare.csv")?;
    gearsweep::io::guard_output("--out", &args.out, &[&results, &poincare])?;
    let d = ViewData::bifurcation(
        &ResultsTable::read(&results)?,
        &ResultsTable::read(&poincare)?,
        &spec,
    )
    .map_err(maps::relabel_cli)?;
    for n in &d.notes {
        eprintln!("note: {n}");
    }
    d.write(&args.out)?;
    println!("wrote {}", args.out.display());
    Ok(())
}
