//! The GPU engine: the WGSL twin of the CPU kernel (`shaders/rk4.wgsl`) on wgpu, f32.
//!
//! - [`context`]: instance, adapter selection (`--adapter NAME`, [`context::ADAPTER_ENV`]),
//!   device with the adapter's limits;
//! - [`kernel`]: the shader, its bind-group layout and the pipelines for one workgroup size
//!   (per slot count, coordinate count — SDOF or a lumped `[system]` — and table memory);
//! - [`runner`]: lane ordering/padding, limit-based batching, chunked dispatch, read-back.
//!
//! The engine uploads parameters, tables and initial states once per batch, integrates in
//! chunks (progress and cancellation between chunks) and reads back only the final
//! `LaneState`s (and, for lanes with a lumped system, their `SystemState`s); the host turns them
//! into metrics with [`crate::model::finalize`].

pub mod context;
pub mod kernel;
pub mod runner;

use crate::error::Result;
use crate::integrators::{Batch, Control, Engine};
use context::GpuContext;
use kernel::Rk4Kernel;
use runner::{BatchLimits, Runner};

/// Tuning knobs of the GPU engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GpuOptions {
    /// Lanes per workgroup (the shader's `WG` override constant).
    pub workgroup_size: u32,
    /// Optional cap on lanes per batch (below the adapter's limits).
    pub max_batch_lanes: Option<usize>,
    /// Optional cap on steps per dispatch (below the loop-safe bound).
    pub max_chunk_steps: Option<u32>,
    /// Where the kernel reads the stiffness tables from.
    pub tables: TableMemory,
    /// Share table reads through subgroup broadcasts (`None`: on CPU adapters that support it).
    pub subgroup_loads: Option<bool>,
}

/// Where the kernel reads the stiffness tables from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TableMemory {
    /// The uniform copy on CPU (software) adapters such as lavapipe, where it is several times
    /// faster; storage on GPUs (whose uniform-address storage reads are broadcasts anyway, and
    /// which then need not cut batches at 64 KiB of tables).
    #[default]
    Auto,
    /// The uniform copy whenever the tables of a batch fit it (batches are cut to fit).
    Uniform,
    /// The storage buffer only.
    Storage,
}

impl Default for GpuOptions {
    fn default() -> Self {
        Self {
            workgroup_size: kernel::DEFAULT_WORKGROUP_SIZE,
            max_batch_lanes: None,
            max_chunk_steps: None,
            tables: TableMemory::Auto,
            subgroup_loads: None,
        }
    }
}

/// The GPU engine: a device, the compiled kernel and a runner with reusable buffers.
pub struct GpuEngine {
    ctx: GpuContext,
    kernel: Rk4Kernel,
    runner: Runner,
}

/// Opens the GPU engine with default options on the adapter whose name contains `adapter`
/// (else [`context::ADAPTER_ENV`], else the best adapter).
pub fn open(adapter: Option<&str>) -> Result<GpuEngine> {
    GpuEngine::new(GpuContext::open(adapter)?, GpuOptions::default())
}

impl GpuEngine {
    /// Compiles the kernel on `ctx` with `options`.
    pub fn new(ctx: GpuContext, options: GpuOptions) -> Result<Self> {
        let cpu_adapter = ctx.info.device_type == wgpu::DeviceType::Cpu;
        let subgroup = options.subgroup_loads.unwrap_or(
            cpu_adapter && kernel::subgroup_loads_supported(&ctx, options.workgroup_size),
        );
        let kernel = Rk4Kernel::new(&ctx, options.workgroup_size, subgroup)?;
        let mut limits = BatchLimits::from_device(&ctx.limits, options.workgroup_size);
        limits.max_batch_lanes = options.max_batch_lanes;
        limits.max_chunk_steps = options.max_chunk_steps;
        let uniform = match options.tables {
            TableMemory::Auto => cpu_adapter,
            TableMemory::Uniform => true,
            TableMemory::Storage => false,
        };
        limits.uniform_table_bytes = uniform.then_some(kernel.uniform_table_bytes);
        Ok(Self {
            ctx,
            kernel,
            runner: Runner::new(limits),
        })
    }

    /// The device context.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// The batching limits in use.
    pub fn limits(&self) -> &BatchLimits {
        &self.runner.limits
    }
}

impl Engine for GpuEngine {
    fn describe(&self) -> String {
        let loads = if self.kernel.subgroup_loads {
            ", subgroup table reads"
        } else {
            ""
        };
        format!(
            "gpu (f32, wgpu, {}, workgroup {}{loads})",
            self.ctx.describe(),
            self.kernel.workgroup_size
        )
    }

    fn run_systems(&mut self, batch: &Batch, ctl: &Control) -> Result<super::Finals> {
        self.runner
            .run(&self.ctx.device, &self.ctx.queue, &self.kernel, batch, ctl)
    }
}
