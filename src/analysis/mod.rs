//! Statistics of a finished sweep: distribution summaries and exceedance probabilities of a
//! metric (`gearsweep stats`), and Sobol sensitivity indices of a `saltelli` run
//! (`gearsweep sensitivity`). [`estimators`] holds the pure estimators; [`run_stats`] reads a
//! run directory (results.csv or results.parquet and run.json) and draws the figures through
//! [`crate::export::stats_plot`].

pub mod estimators;
pub mod run_stats;

pub use run_stats::{sensitivity, stats, SensitivityReport, StatsReport, Summary};
