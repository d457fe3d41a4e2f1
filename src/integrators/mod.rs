//! The two engines that integrate the same equation from the same tables and lane layout:
//! [`cpu`] (rayon, f64 reference, also f32) and `gpu` (WGSL compute shader, f32).

pub mod backend;
pub mod cpu;
pub mod gpu;
pub mod kernel;
pub mod real;
pub mod simd;

use crate::error::Result;
use crate::model::layout::{
    LaneParams, LaneState, MetricGroups, SystemParams, SystemState, NODE_STRIDE, NODE_TRIG,
};
use crate::model::{NodeTable, Schedule};
use std::sync::atomic::AtomicBool;

/// Everything one run integrates: the shared schedule, one node table per pair, and the lanes.
#[derive(Debug, Clone)]
pub struct Batch {
    /// Steps per mesh and windows, shared by every lane.
    pub schedule: Schedule,
    /// Node tables (2M nodes each), indexed by `LaneParams::table`.
    pub tables: Vec<NodeTable>,
    /// The lanes.
    pub lanes: Vec<LaneParams<f64>>,
    /// Per-lane lumped systems (`[system]`): empty for a batch of SDOF lanes, else one per
    /// lane (`dof` 1 for an SDOF lane among them).
    pub systems: Vec<SystemParams<f64>>,
    /// The optional accumulator groups the engines integrate (default: all of them).
    pub groups: MetricGroups,
}

impl Batch {
    /// All node tables concatenated (table t starts at t × 2M × NODE_STRIDE).
    pub fn table_data(&self) -> Vec<f64> {
        self.tables
            .iter()
            .flat_map(|t| t.data.iter().copied())
            .collect()
    }

    /// Values per table.
    pub fn table_len(&self) -> usize {
        2 * self.schedule.steps_per_mesh as usize * NODE_STRIDE
    }

    /// Values per kernel table: 2M + 1 nodes (node 2M repeats node 0), as both engines read
    /// them.
    pub fn kernel_table_len(&self) -> usize {
        crate::model::layout::kernel_table_nodes(self.schedule.steps_per_mesh) * NODE_STRIDE
    }

    /// The kernel form of tables `range` in scalar `T`: each table followed by a copy of its
    /// node 0 (the one table layout of both engines), with every node's pad float
    /// ([`NODE_TRIG`]) set to the half-order phasor of step ends: node 2j holds cos(πj/M),
    /// node 2j − 1 holds sin(πj/M), evaluated in f64 from the integer j (exact phases, then
    /// one rounding to `T`).
    pub fn kernel_tables<T: real::Real>(&self, range: std::ops::Range<usize>) -> Vec<T> {
        let m = self.schedule.steps_per_mesh as usize;
        let trig = half_order_phasors(self.schedule.steps_per_mesh);
        let mut out = Vec::with_capacity(range.len() * self.kernel_table_len());
        for t in &self.tables[range] {
            let at = out.len();
            out.extend(t.data.iter().map(|&x| T::from_f64(x)));
            out.extend(t.data[..NODE_STRIDE].iter().map(|&x| T::from_f64(x)));
            for (n, &v) in trig.iter().enumerate().take(2 * m + 1) {
                out[at + n * NODE_STRIDE + NODE_TRIG] = T::from_f64(v);
            }
        }
        out
    }

    /// Coordinates of lane `i` (1: the SDOF).
    pub fn dof(&self, i: usize) -> u32 {
        self.systems.get(i).map_or(1, |s| s.dof.max(1))
    }

    /// Checks that `systems` is empty or has one entry per lane with 1..=MAX_DOF coordinates.
    pub fn check_systems(&self) -> Result<()> {
        use crate::model::layout::MAX_DOF;
        if !self.systems.is_empty() && self.systems.len() != self.lanes.len() {
            return Err(crate::Error::Other(format!(
                "batch has {} system entries for {} lanes",
                self.systems.len(),
                self.lanes.len()
            )));
        }
        if let Some(s) = self.systems.iter().find(|s| s.dof as usize > MAX_DOF) {
            return Err(crate::Error::input(
                "system.dof",
                s.dof,
                format!("must be 1..={MAX_DOF}"),
            ));
        }
        Ok(())
    }

    /// Total RK4 lane-steps of the batch.
    pub fn lane_steps(&self) -> u64 {
        self.lanes.len() as u64 * self.schedule.total_steps()
    }
}

/// The pad values of a kernel table's 2M + 1 nodes (see [`Batch::kernel_tables`]): node 2j
/// cos(πj/M), node 2j − 1 sin(πj/M). The argument is reduced to the first octant before the
/// f64 evaluation, so the values are correctly rounded to f32 in practice.
pub fn half_order_phasors(steps_per_mesh: u32) -> Vec<f64> {
    let m = steps_per_mesh as u64;
    // cos(πj/M) and sin(πj/M) for j in 0..=M with exact symmetric reduction.
    let cs = |j: u64| -> (f64, f64) {
        // θ = πj/M ∈ [0, π]; use sin/cos of the smaller of θ and π − θ.
        let (jj, neg_cos) = if 2 * j > m { (m - j, true) } else { (j, false) };
        let th = std::f64::consts::PI * jj as f64 / m as f64;
        let (s, c) = th.sin_cos();
        (if neg_cos { -c } else { c }, s)
    };
    (0..=2 * m)
        .map(|n| {
            if n % 2 == 0 {
                cs(n / 2).0
            } else {
                cs(n.div_ceil(2)).1
            }
        })
        .collect()
}

/// Progress and cancellation shared with a running engine.
#[derive(Default)]
pub struct Control<'a> {
    /// Called with the number of lane-steps completed since the last call.
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
    /// Set to request cancellation; the engine returns [`crate::Error::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
}

impl Control<'_> {
    /// Reports progress.
    pub fn tick(&self, lane_steps: u64) {
        if let Some(p) = self.progress {
            p(lane_steps)
        }
    }

    /// True when cancellation was requested.
    pub fn cancelled(&self) -> bool {
        self.cancel
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// An integration engine: integrates every lane of a batch and returns the final states.
pub trait Engine {
    /// A human-readable description (backend and adapter).
    fn describe(&self) -> String;
    /// Integrates the batch from each lane's initial state (`dte0_um`, `velocity0`).
    fn run(&mut self, batch: &Batch, ctl: &Control) -> Result<Vec<LaneState<f64>>> {
        self.run_systems(batch, ctl).map(|(s, _)| s)
    }
    /// [`run`](Self::run), also returning the final extra-coordinate states of lanes with a
    /// lumped system (one per lane when `batch.systems` is not empty, else none).
    fn run_systems(&mut self, batch: &Batch, ctl: &Control) -> Result<Finals>;
}

/// Final lane states and, for a batch with systems, their extra-coordinate states.
pub type Finals = (Vec<LaneState<f64>>, Vec<SystemState<f64>>);
