//! `gearsweep report DIR [--out FILE]`

use std::path::PathBuf;

/// Arguments of `gearsweep report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A finished sweep's output directory (run.json, results.csv, maps/).
    pub dir: PathBuf,
    /// The page to write (default DIR/report.html).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Runs `gearsweep report`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let s = gearsweep::export::html_report::write_report(&args.dir, args.out.as_deref())?;
    println!(
        "wrote {} ({:.1} kB: {} rows, {} map(s), {} figure(s)); it is self-contained: open it in a browser, send it as it is",
        s.path.display(),
        s.bytes as f64 / 1e3,
        s.rows,
        s.maps,
        s.figures
    );
    Ok(())
}
