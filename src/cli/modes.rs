//! `gearsweep modes CASE.toml [--json] [--set KEY=VALUE]`: natural frequencies, mode shapes and
//! mesh strain-energy fractions of the linearised system ([`gearsweep::report::modes`]).

use gearsweep::model::{system::DEFAULT_MESH_ENERGY_THRESHOLD, Case, CaseFile};
use std::path::PathBuf;

/// Arguments of `gearsweep modes`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Case file, TOML (a `[system]` table adds shafts, drive inertias and bearings).
    pub file: PathBuf,
    /// Print exactly one JSON object on stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Override an input value, e.g. `--set system.bearing_stiffness_n_per_um=[300,300]`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// Runs `gearsweep modes`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let case = Case::resolve(CaseFile::load_with(
        &args.file,
        &args.sets,
        &gearsweep::sweep::keys::bare_set_key,
    )?)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&gearsweep::report::modes(&case))?
        );
    } else {
        print!(
            "{}",
            gearsweep::report::modes_text(&case, DEFAULT_MESH_ENERGY_THRESHOLD)
        );
    }
    Ok(())
}
