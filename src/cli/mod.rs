//! Command-line front end: clap argument structs and one thin `run` per subcommand.
//! The library does the work; these modules only parse, call and print.

use clap::{Parser, Subcommand};

pub mod bench;
pub mod campbell;
pub mod curve;
pub mod devices;
pub mod map;
pub mod merge;
pub mod modes;
pub mod report;
pub mod simulate;
pub mod stats;
pub mod stiffness;
pub mod sweep;

/// gearsweep: spur-gear dynamics with backlash, from one case to millions on a GPU.
#[derive(Debug, Parser)]
#[command(name = "gearsweep", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Pair geometry and the analytical mesh stiffness over one mesh cycle.
    Stiffness(stiffness::Args),
    /// Integrate one case (RK4) and report the response metrics.
    Simulate(simulate::Args),
    /// Measure integrator throughput (lane-RK4-steps per second) on the standard workload.
    Bench(bench::Args),
    /// Sweep a design space (grid of axes) and write results.csv, run.json and maps.
    Sweep(sweep::Args),
    /// Re-draw a resonance map (PNG, SVG or CSV matrix) from a sweep's results.csv.
    Map(map::Args),
    /// Draw a frequency-response curve (PNG, SVG or CSV) from a sweep's results.csv.
    Curve(curve::Args),
    /// Draw a bifurcation diagram (Poincaré samples vs speed) from a sweep directory.
    Bifurcation(curve::BifArgs),
    /// Draw the Campbell diagram (or the order map) of a sweep with a speed axis.
    Campbell(campbell::Args),
    /// List GPU adapters (backend, type, driver, limits) that `--backend gpu` can use.
    Devices(devices::Args),
    /// Natural frequencies, mode shapes and mesh energy fractions of a case's system.
    Modes(modes::Args),
    /// Merge the output directories of a sharded sweep into one results.csv, run.json and maps.
    Merge(merge::Args),
    /// Distribution of a metric over a sweep (n, mean, sd, quantiles, P(M > X)), optionally per grid axis value.
    Stats(stats::Args),
    /// Sobol sensitivity indices (first order, total) of a saltelli sweep's sampled keys.
    Sensitivity(stats::SensArgs),
    /// Write a sweep directory's self-contained HTML report (maps with readouts, worst points).
    Report(report::Args),
}

/// How a command that ran to its end finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Everything done (exit 0).
    Done,
    /// Finished, but `rows` of `of` integrated points diverged: their response metrics are
    /// empty (CSV) or null (JSON) (exit 3).
    Diverged {
        /// Diverged rows.
        rows: usize,
        /// All rows.
        of: usize,
    },
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<Outcome> {
    let done = |r: anyhow::Result<()>| r.map(|()| Outcome::Done);
    match cli.command {
        Command::Stiffness(a) => done(stiffness::run(a)),
        Command::Bench(a) => done(bench::run(a)),
        Command::Devices(a) => done(devices::run(a)),
        Command::Simulate(a) => simulate::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Map(a) => done(map::run(a)),
        Command::Curve(a) => done(curve::run(a)),
        Command::Bifurcation(a) => done(curve::run_bifurcation(a)),
        Command::Campbell(a) => done(campbell::run(a)),
        Command::Merge(a) => done(merge::run(a)),
        Command::Modes(a) => done(modes::run(a)),
        Command::Stats(a) => done(stats::run(a)),
        Command::Sensitivity(a) => done(stats::run_sensitivity(a)),
        Command::Report(a) => done(report::run(a)),
    }
}
