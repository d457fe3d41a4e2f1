//! Design-space sweeps: a case file plus a `[sweep]` table of axes, integrated as one grid.
//!
//! [`spec`] parses the sweep file, [`plan`] resolves it into a grid of lanes, distinct pair
//! models and node tables, work units, shards and chunks; [`run`] integrates the chunks
//! through any [`crate::integrators::Engine`] with on-disk progress and resume; [`output`]
//! owns the results table, the manifest, `run.json` and the hand-off to the map drawer;
//! [`lock`] is the writer's lock of an output directory.

pub mod columns;
pub mod engine_choice;
pub mod keys;
pub mod lock;
pub mod merge;
pub mod output;
pub mod parquet;
pub mod plan;
pub mod poincare;
pub mod progress;
pub mod refine;
pub mod run;
pub mod sampling;
pub mod shard;
pub mod spec;

pub use plan::{partition, Direction, Plan, Unit};
pub use run::{run_sweep, RunOptions, RunSummary};
pub use spec::{Continuation, SweepFile};
