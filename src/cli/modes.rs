//! `gearsweep modes CASE.toml [--json] [--set KEY=VALUE]`: natural frequencies, mode shapes and
//! mesh strain-energy fractions of the linearised system ([`gearsweep::case::modes`]); a
//! sweep file gives the modes of its base case.

use gearsweep::case::Case;
use gearsweep::model::{system::DEFAULT_MESH_ENERGY_THRESHOLD, CaseFile};
use std::path::PathBuf;

/// Arguments of `gearsweep modes`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Case file, TOML (a `[system]` table adds shafts, drive inertias and bearings), or a
    /// sweep file (its base case).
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
    // A sweep file's base case (its tables without [sweep] and [output]) has modes too.
    let mut doc = gearsweep::model::read_command_file(&args.file)?;
    let swept = doc.as_table_mut().is_some_and(|t| {
        let s = t.remove("sweep").is_some();
        t.remove("output");
        // The modes do not depend on the speed, which a sweep file may leave to its axes.
        let op = t
            .entry("operating")
            .or_insert_with(|| toml::Value::Table(Default::default()));
        if let Some(op) = op.as_table_mut() {
            let speeds = ["pinion_speed_rad_s", "pinion_speed_rpm", "speed_ratio"];
            if s && !speeds.iter().any(|k| op.contains_key(*k)) {
                op.insert("speed_ratio".into(), toml::Value::Float(1.0));
            }
        }
        s
    });
    let case = if swept {
        Case::resolve(CaseFile::from_value_with(
            doc,
            &args.file,
            &args.sets,
            &gearsweep::sweep::keys::bare_set_key,
        )?)?
    } else {
        Case::resolve(CaseFile::load_command(
            &args.file,
            &args.sets,
            &gearsweep::sweep::keys::bare_set_key,
        )?)?
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&gearsweep::case::modes(&case))?
        );
    } else {
        print!(
            "{}",
            gearsweep::case::modes_text(&case, DEFAULT_MESH_ENERGY_THRESHOLD)
        );
    }
    Ok(())
}
