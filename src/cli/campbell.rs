//! `gearsweep campbell DIR [--where COL=VALUE …] [--order-map [--log-color]] [--out FILE]`: the
//! Campbell diagram (or the order map) of a sweep with a speed axis (issue 25).

use gearsweep::export::maps::{self, campbell, ResultsTable};
use std::path::PathBuf;

/// Arguments of `gearsweep campbell`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep's output directory (results.csv; run.json for the [system] modes).
    pub dir: PathBuf,
    /// Keep only rows with COL = VALUE (repeatable): every swept column but the speed must be fixed.
    #[arg(long = "where", value_name = "COL=VALUE")]
    pub filters: Vec<String>,
    /// Draw the order map (amplitude over speed × order) instead of the Campbell diagram.
    #[arg(long)]
    pub order_map: bool,
    /// Log colour scale (order map).
    #[arg(long, requires = "order_map")]
    pub log_color: bool,
    /// Output file: .png, .svg or .csv (default DIR/curves/campbell.png or order_map.png).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

impl Args {
    /// The file written.
    pub fn out_file(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| {
            let stem = if self.order_map {
                "order_map"
            } else {
                "campbell"
            };
            self.dir.join("curves").join(format!("{stem}.png"))
        })
    }
}

/// Runs `gearsweep campbell`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let out = args.out_file();
    maps::output_kind(&out).map_err(maps::relabel_cli)?;
    let filters = args
        .filters
        .iter()
        .map(|f| maps::parse_filter("--where", f))
        .collect::<gearsweep::Result<Vec<_>>>()?;
    let results = args.dir.join("results.csv");
    if !results.is_file() {
        return Err(gearsweep::Error::input(
            "DIR",
            args.dir.display(),
            "no results.csv in it (expected a sweep's output directory)",
        )
        .into());
    }
    gearsweep::io::guard_output("--out", &out, &[&results])?;
    let t = ResultsTable::read(&results)?;
    let res = gearsweep::export::outputs::resonance_of_run(&args.dir);
    let field = if args.order_map {
        "order_map"
    } else {
        "campbell"
    };
    let d = campbell::NvhData::build(&t, &filters, &res, field).map_err(maps::relabel_cli)?;
    for n in &d.notes {
        eprintln!("note: {n}");
    }
    if let Some(p) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(p)?;
    }
    if args.order_map {
        maps::order_map::write_order_map(&d, args.log_color, &out)?;
    } else {
        campbell::write_campbell(&d, &out)?;
    }
    println!("wrote {}", out.display());
    Ok(())
}
