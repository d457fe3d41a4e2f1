//! Mesh stiffness of a spur or helical pair over one mesh cycle: the analytical ("improved") model of the
//! seed paper §3, ISO 6336 Method B as a cross-check, and the sampled table both engines use.
//!
//! - [`analytical`]: potential-energy tooth model (bending, shear, axial, root-circle correction),
//!   pair assembly and the sampled cycle ([`analytical_table`]).
//! - [`fillet`]: Sainsot et al. (2004) fillet-foundation compliance.
//! - [`helical`]: helical pairs by the slice method (exact cumulative integral over the face).
//! - [`hertz`]: linearised Hertzian contact (Yang & Sun 1985).
//! - [`iso6336`]: ISO 6336-1 Method B c'_th, c', c_γα.
//! - [`modification`]: tip/root relief (`[modification]`) and the per-pair unloaded gap.
//! - [`loaded_te`]: the loaded (quasi-static) transmission error (exact load sharing).
//! - [`quadrature`]: Gauss–Legendre (and an adaptive Simpson reference).

pub mod analytical;
mod cycle_csv;
pub mod fillet;
pub mod helical;
pub mod hertz;
pub mod iso6336;
pub mod loaded_te;
pub mod modification;
pub mod quadrature;
mod table;

pub use analytical::{
    analytical_table, AnalyticalModel, AnalyticalOptions, Elasticity, PairCompliance,
    ToothCompliance, ToothModel,
};
pub(crate) use cycle_csv::{check_uniform_phases, periodic_lerp, read_columns, Column};
pub use helical::{HelicalMesh, MeshModel, SliceMethod, HELICAL_GRID_INTERVALS};
pub use iso6336::*;
pub use loaded_te::{solve_load_sharing, LoadedTe, LteSummary};
pub use modification::{ModificationSpec, ReliefProfile};
pub use table::*;
