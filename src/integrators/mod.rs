//! The two engines that integrate the same equation from the same tables and lane layout:
//! [`cpu`] (rayon, f64 reference, also f32) and `gpu` (WGSL compute shader, f32).

pub mod backend;
pub mod cpu;
pub mod gpu;
pub mod kernel;
pub mod real;

use crate::error::Result;
use crate::model::layout::{LaneParams, LaneState, NODE_STRIDE};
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
    /// node 0 (the one table layout of both engines).
    pub fn kernel_tables<T: real::Real>(&self, range: std::ops::Range<usize>) -> Vec<T> {
        let mut out = Vec::with_capacity(range.len() * self.kernel_table_len());
        for t in &self.tables[range] {
            out.extend(t.data.iter().map(|&x| T::from_f64(x)));
            out.extend(t.data[..NODE_STRIDE].iter().map(|&x| T::from_f64(x)));
        }
        out
    }

    /// Total RK4 lane-steps of the batch.
    pub fn lane_steps(&self) -> u64 {
        self.lanes.len() as u64 * self.schedule.total_steps()
    }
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
    fn run(&mut self, batch: &Batch, ctl: &Control) -> Result<Vec<LaneState<f64>>>;
}
