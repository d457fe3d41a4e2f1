//! gearsweep: spur-gear pair dynamics with time-varying mesh stiffness and backlash
//! (Atanasiu's model), integrated by RK4 on the CPU (f64 reference) or on a GPU (WGSL, f32)
//! over whole design spaces.
//!
//! Layers, lowest first (each names only those below it; `tests/it/layers.rs` holds it):
//! [`error`]/[`io`]/[`validity`] → [`geometry`] → [`stiffness`] → [`model`] → [`integrators`] →
//! [`sweep`] → [`case`] → [`export`] → [`analysis`] → [`job`]/[`mod@bench`];
//! the command line lives in the binary (`src/main.rs`, `src/cli/`), which alone uses anyhow.
//! See `docs/architecture.md`.
#![warn(missing_docs)]

pub mod analysis;
pub mod bench;
pub mod case;
pub mod error;
pub mod export;
pub mod geometry;
pub mod integrators;
pub mod io;
pub mod job;
pub mod model;
pub mod stiffness;
pub mod sweep;
pub mod validity;

pub use error::{Error, Result};

/// The git commit this build came from (`git rev-parse --short=12 HEAD` when it was built, or
/// the `GEARSWEEP_GIT_COMMIT` environment variable then), where known.
pub const GIT_COMMIT: Option<&str> = option_env!("GEARSWEEP_GIT_COMMIT");
