//! The RK4 compute pipeline: the WGSL source, its explicit bind-group layout and the pipelines
//! specialised for one workgroup size (per slot count, coordinate count and table memory).

use super::context::GpuContext;
use crate::error::{Error, Result};
use crate::model::layout::{
    ChunkUniform, SpectrumOrders, SystemParams, SystemState, LANE_PARAMS_F32_BYTES,
    LANE_STATE_F32_BYTES, MAX_DOF,
};
use std::num::NonZeroU64;
use std::sync::{Mutex, OnceLock};

/// Size of the WGSL `SystemParams` struct \[bytes\] (binding 5's element).
pub const SYSTEM_PARAMS_F32_BYTES: usize = std::mem::size_of::<SystemParams<f32>>();
/// Size of the WGSL `SystemState` struct \[bytes\] (binding 6's element).
pub const SYSTEM_STATE_F32_BYTES: usize = std::mem::size_of::<SystemState<f32>>();

/// The WGSL source of the kernel body (`shaders/rk4.wgsl`); the generated prelude
/// ([`crate::model::layout::wgsl_prelude`]) goes before it, an entry-point file after it.
pub const RK4_WGSL: &str = include_str!("../../../shaders/rk4.wgsl");
/// The portable entry point (`shaders/rk4_entry.wgsl`).
pub const RK4_ENTRY_WGSL: &str = include_str!("../../../shaders/rk4_entry.wgsl");
/// The entry point that shares table reads through subgroup broadcasts
/// (`shaders/rk4_entry_subgroup.wgsl`; needs `Features::SUBGROUP`, subgroups of ≥ 8).
pub const RK4_ENTRY_SUBGROUP_WGSL: &str = include_str!("../../../shaders/rk4_entry_subgroup.wgsl");
/// Entry point of the kernel.
pub const ENTRY_POINT: &str = "main";

/// Default lanes per workgroup: a multiple of NVIDIA's warp (32) and AMD's wave (64), and the
/// best of 32–256 on lavapipe (see the README's bench figures).
pub const DEFAULT_WORKGROUP_SIZE: u32 = 64;

pub use crate::model::layout::UNIFORM_TABLE_VEC4S;

/// Pipelines of one coordinate count and spectrum flag: `SLOTS` = 1, 2, 3 ×
/// `TABLES_IN_UNIFORM` = false, true.
type PipelineSet<P> = [[P; 2]; 3];

/// A pipeline's specialisation: `(SLOTS, DOF, TABLES_IN_UNIFORM, SPECTRUM)` and the orders.
type PipelineKey = ((u32, u32, bool, bool, bool), SpectrumOrders);

/// The pipelines (one per tooth-pair slot count, coordinate count and table memory) and their
/// bind-group layout.
pub struct Rk4Kernel {
    /// Layout of group 0 (see [`Rk4Kernel::new`] for the bindings).
    pub layout: wgpu::BindGroupLayout,
    /// SDOF pipelines (`DOF` = 1, `SPECTRUM` = true) for `SLOTS` = 1, 2, 3 ×
    /// `TABLES_IN_UNIFORM` = false, true, specialised with `WG` = [`Rk4Kernel::workgroup_size`],
    /// compiled up front.
    pipelines: PipelineSet<wgpu::ComputePipeline>,
    /// The SDOF pipelines without the spectrum sums (`SPECTRUM` = false), compiled on first use.
    core_pipelines: PipelineSet<OnceLock<wgpu::ComputePipeline>>,
    /// The same for `DOF` = 2..=MAX_DOF (index `DOF − 2`), compiled on first use: one D = 5
    /// pipeline takes about 0.9 s on lavapipe (measured on 2 busy cores), so all 24 up front
    /// would add an estimated 10–20 s to every engine start, for runs that mostly never use them.
    sys_pipelines: [PipelineSet<OnceLock<wgpu::ComputePipeline>>; MAX_DOF - 1],
    /// Friction (issue 23): the SDOF pipelines with `FRICTION` = true (spectrum on), compiled
    /// on first use.
    fric_pipelines: PipelineSet<OnceLock<wgpu::ComputePipeline>>,
    /// Pipelines for spectrum orders other than the default list (nvh, issue 25), compiled on
    /// first use, by `(SLOTS, DOF, TABLES_IN_UNIFORM, orders)`.
    custom_pipelines: Mutex<Vec<(PipelineKey, wgpu::ComputePipeline)>>,
    /// The shader module and pipeline layout the lazy pipelines are compiled from.
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    device: wgpu::Device,
    /// Lanes per workgroup.
    pub workgroup_size: u32,
    /// Bytes of the uniform table copy (binding 4).
    pub uniform_table_bytes: u64,
    /// The pipelines share table reads through subgroup broadcasts.
    pub subgroup_loads: bool,
}

/// The full shader: the prelude generated from `src/model/layout.rs` (with a uniform table
/// copy of `vec4s` vec4s), `shaders/rk4.wgsl`, and the subgroup or the portable entry point.
pub fn shader_source(vec4s: u32, subgroup_loads: bool) -> String {
    let entry = if subgroup_loads {
        RK4_ENTRY_SUBGROUP_WGSL
    } else {
        RK4_ENTRY_WGSL
    };
    format!(
        "{}\n{RK4_WGSL}\n{entry}",
        crate::model::layout::wgsl_prelude(vec4s)
    )
}

/// True when `ctx` can run the subgroup entry point: `Features::SUBGROUP` on the device and
/// subgroups of at least 8 invocations (one step's 16 table floats in two loads), all full.
pub fn subgroup_loads_supported(ctx: &GpuContext, workgroup_size: u32) -> bool {
    // Every subgroup must be full (all its invocations live lanes of the workgroup), so the
    // workgroup size must be a multiple of the largest subgroup size.
    ctx.device.features().contains(wgpu::Features::SUBGROUP)
        && ctx.info.subgroup_min_size >= 8
        && workgroup_size % ctx.info.subgroup_max_size.max(1) == 0
}

fn storage(binding: u32, read_only: bool, min_size: usize) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: NonZeroU64::new(min_size as u64),
        },
        count: None,
    }
}

impl Rk4Kernel {
    /// Compiles the kernel for `workgroup_size` lanes per workgroup on `ctx`'s device; with
    /// `subgroup_loads` the subgroup entry point is used (see [`subgroup_loads_supported`]).
    ///
    /// Bindings of group 0:
    /// 0. uniform [`ChunkUniform`]: steps of this dispatch, lane count, grid row width, h;
    /// 1. storage, read: `LaneParams<f32>` per lane;
    /// 2. storage, read: the batch's node tables as `vec4<f32>` (two per node, 2M + 1 nodes per
    ///    table: node 2M repeats node 0);
    /// 3. storage, read_write: `LaneState<f32>` per lane (state + accumulators between chunks);
    /// 4. uniform: the same tables when they fit in 64 KiB (read when `TABLES_IN_UNIFORM`);
    /// 5. storage, read: [`SystemParams<f32>`] per lane (lumped systems, read when `DOF` > 1;
    ///    a one-element dummy for SDOF batches);
    /// 6. storage, read_write: [`SystemState<f32>`] per lane (coordinates 1..DOF, their rates
    ///    and element-force extremes between chunks, when `DOF` > 1; else a dummy).
    pub fn new(ctx: &GpuContext, workgroup_size: u32, subgroup_loads: bool) -> Result<Self> {
        if subgroup_loads && !subgroup_loads_supported(ctx, workgroup_size) {
            return Err(Error::Gpu(format!(
                "{}: subgroup table reads need subgroups of >= 8 invocations and a workgroup \
                 size ({workgroup_size}) that is a multiple of the subgroup size ({})",
                ctx.info.name, ctx.info.subgroup_max_size
            )));
        }
        let max_wg = ctx
            .limits
            .max_compute_invocations_per_workgroup
            .min(ctx.limits.max_compute_workgroup_size_x);
        if workgroup_size == 0 || workgroup_size > max_wg {
            return Err(Error::input(
                "workgroup size",
                workgroup_size,
                format!("must be in 1..={max_wg} on this adapter"),
            ));
        }
        let vec4s =
            UNIFORM_TABLE_VEC4S.min((ctx.limits.max_uniform_buffer_binding_size / 16) as u32);
        let uniform_table_bytes = vec4s as u64 * 16;
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("rk4.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shader_source(vec4s, subgroup_loads).into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("rk4 bindings"),
            entries: &[
                // 0: the chunk uniform.
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: NonZeroU64::new(
                            std::mem::size_of::<ChunkUniform>() as u64
                        ),
                    },
                    count: None,
                },
                // 1: lane parameters.
                storage(1, true, LANE_PARAMS_F32_BYTES),
                // 2: node tables (at least one node: two vec4).
                storage(2, true, 32),
                // 3: lane states.
                storage(3, false, LANE_STATE_F32_BYTES),
                // 4: uniform copy of the tables.
                wgpu::BindGroupLayoutEntry {
                    binding: 4,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: NonZeroU64::new(uniform_table_bytes),
                    },
                    count: None,
                },
                // 5: system parameters.
                storage(5, true, SYSTEM_PARAMS_F32_BYTES),
                // 6: system states.
                storage(6, false, SYSTEM_STATE_F32_BYTES),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("rk4"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipelines = [1, 2, 3].map(|s| {
            [false, true].map(|u| {
                compile(
                    device,
                    &pipeline_layout,
                    &module,
                    workgroup_size,
                    ((s, 1, u, true, false), SpectrumOrders::DEFAULT),
                )
            })
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("compiling rk4.wgsl: {e}")));
        }
        Ok(Self {
            layout,
            pipelines,
            core_pipelines: Default::default(),
            sys_pipelines: Default::default(),
            fric_pipelines: Default::default(),
            custom_pipelines: Default::default(),
            module,
            pipeline_layout,
            device: device.clone(),
            workgroup_size,
            uniform_table_bytes,
            subgroup_loads,
        })
    }

    /// The pipeline for lanes with `slots` tooth-pair slots (1..=3) and `dof` coordinates
    /// (1..=MAX_DOF), reading the tables from the uniform copy when `uniform_tables`, with the
    /// spectrum sums at `orders` when `spectrum` (lumped-system pipelines always have them).
    /// All but the SDOF spectrum pipelines of the default orders are compiled on their first
    /// use. `friction` (issue 23; SDOF only): the friction pipeline (spectrum always on).
    pub fn pipeline(
        &self,
        slots: u32,
        dof: u32,
        uniform_tables: bool,
        (spectrum, orders): (bool, &SpectrumOrders),
        friction: bool,
    ) -> Result<wgpu::ComputePipeline> {
        if !(1..=3).contains(&slots) {
            return Err(Error::input("slots", slots, "must be 1, 2 or 3"));
        }
        if friction && dof != 1 {
            return Err(Error::input("dof", dof, "friction lanes have 1 coordinate"));
        }
        let (s, u) = (slots as usize - 1, uniform_tables as usize);
        let spec = spectrum || dof > 1 || friction;
        if spec && *orders != SpectrumOrders::DEFAULT && (1..=MAX_DOF as u32).contains(&dof) {
            return self.custom_pipeline(((slots, dof, uniform_tables, true, friction), *orders));
        }
        match dof as usize {
            1 if spectrum && !friction => Ok(self.pipelines[s][u].clone()),
            d @ 1..=MAX_DOF => {
                let cell = if friction {
                    &self.fric_pipelines[s][u]
                } else if d == 1 {
                    &self.core_pipelines[s][u]
                } else {
                    &self.sys_pipelines[d - 2][s][u]
                };
                if let Some(p) = cell.get() {
                    return Ok(p.clone());
                }
                let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
                let p = compile(
                    &self.device,
                    &self.pipeline_layout,
                    &self.module,
                    self.workgroup_size,
                    (
                        (slots, dof, uniform_tables, spec, friction),
                        default_orders(spec),
                    ),
                );
                if let Some(e) = pollster::block_on(scope.pop()) {
                    return Err(Error::Gpu(format!(
                        "compiling rk4.wgsl for {dof} coordinates: {e}"
                    )));
                }
                Ok(cell.get_or_init(|| p).clone())
            }
            _ => Err(Error::input("dof", dof, format!("must be 1..={MAX_DOF}"))),
        }
    }

    /// The pipeline of a run with non-default spectrum orders (nvh, issue 25).
    fn custom_pipeline(&self, key: PipelineKey) -> Result<wgpu::ComputePipeline> {
        let mut cache = self
            .custom_pipelines
            .lock()
            .map_err(|_| Error::Gpu("pipeline cache poisoned".into()))?;
        if let Some((_, p)) = cache.iter().find(|(k, _)| *k == key) {
            return Ok(p.clone());
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let p = compile(
            &self.device,
            &self.pipeline_layout,
            &self.module,
            self.workgroup_size,
            key,
        );
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "compiling rk4.wgsl for spectrum orders {:?}: {e}",
                key.1.orders().collect::<Vec<_>>()
            )));
        }
        cache.push((key, p.clone()));
        Ok(p)
    }
}

/// The orders of the cached pipelines: the default list with the spectrum sums, none without.
fn default_orders(spectrum: bool) -> SpectrumOrders {
    if spectrum {
        SpectrumOrders::DEFAULT
    } else {
        SpectrumOrders::NONE
    }
}

/// The pipeline of `module` for `(SLOTS, DOF, TABLES_IN_UNIFORM, SPECTRUM)` and the spectrum
/// orders (`SPEC_*`) with `WG` = `workgroup_size`.
fn compile(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    workgroup_size: u32,
    ((slots, dof, uniform, spectrum, friction), orders): PipelineKey,
) -> wgpu::ComputePipeline {
    let mut constants = vec![
        ("WG", workgroup_size as f64),
        ("SLOTS", slots as f64),
        ("TABLES_IN_UNIFORM", uniform as u8 as f64),
        ("DOF", dof as f64),
        ("SPECTRUM", spectrum as u8 as f64),
        ("FRICTION", friction as u8 as f64),
        ("SPEC_POWERS", orders.powers() as f64),
    ];
    constants.extend(orders.wgsl_constants());
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("rk4"),
        layout: Some(layout),
        module,
        entry_point: Some(ENTRY_POINT),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants: &constants,
            // The kernel uses no workgroup memory.
            zero_initialize_workgroup_memory: false,
        },
        cache: None,
    })
}
