//! The seed paper's equation of motion (eqs. 1–9): spec, resolved case, lane layout shared
//! with the GPU shader, and the metric definitions.

mod mass;
mod spec;

pub use mass::*;
pub use spec::*;
pub mod columns;
pub mod divergence;
pub mod friction;
pub mod iso_kv;
pub mod layout;
mod metrics;
pub mod modes;
mod operating;
mod pair_model;
mod schedule;
pub mod spectrum;
pub mod system;

pub use metrics::*;
pub use operating::*;
pub use pair_model::*;
pub use schedule::*;
