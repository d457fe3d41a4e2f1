//! gearsweep's integration tests, one crate (one link step): each module tests one layer or
//! command; `common` holds the shared helpers and the GPU gate (a GPU test without an adapter
//! prints `SKIPPED <test>: no GPU adapter` and passes, or fails under GEARSWEEP_REQUIRE_GPU=1).

mod common;

mod cli_simulate;
mod cli_stiffness;
mod convergence;
mod dynamics;
mod geometry;
mod gpu;
mod hardening2;
mod hardening3;
mod helical;
mod maps;
mod microgeometry;
mod nvh;
mod parquet;
mod report;
mod run_dir;
mod sampling;
mod shard_merge;
mod stiffness;
mod sweep;
mod system;
mod views;
mod views2;
mod views3;
