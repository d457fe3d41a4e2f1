//! gearsweep's integration tests, one crate (one link step): each module tests one layer or
//! command; `common` holds the shared helpers and the GPU gate (a GPU test without an adapter
//! prints `SKIPPED <test>: no GPU adapter` and passes, or fails under GEARSWEEP_REQUIRE_GPU=1).

mod common;

mod accumulators;
mod cli_inputs;
mod cli_simulate;
mod cli_stiffness;
mod convergence;
mod dynamics;
mod export_views;
mod friction;
mod geometry;
mod gpu;
mod helical;
mod input_messages;
mod layers;
mod maps;
mod microgeometry;
mod nvh;
mod parquet;
mod report;
mod run_dir;
mod run_integrity;
mod sampling;
mod shard_merge;
mod simulate_spectrum;
mod stiffness;
mod sweep;
mod system;
