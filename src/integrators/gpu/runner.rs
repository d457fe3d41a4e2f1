//! Running a [`Batch`] on the device: lane ordering and padding, batching by the adapter's
//! limits, buffers (allocated once, reused across batches and runs), chunked dispatch with
//! progress and cancellation between chunks, and read-back of the final `LaneState`s only.
//!
//! Dispatch plan (pure, see [`dispatch_plan`]): lanes are sorted by (slots, coordinates, table) and every such
//! group is padded to a multiple of the workgroup size (with copies of the group's own lanes),
//! so each workgroup integrates lanes of one table and one coordinate count;
//! the padded lane list is cut into batches of one slot count and one coordinate count (one
//! pipeline) that fit the storage-binding and buffer-size limits, each with the contiguous range
//! of tables it references. A batch is dispatched as a 2-D grid
//! (x ≤ 65 535 workgroups per row) in chunks of at most [`BatchLimits::max_chunk_steps`] steps.
//! Lanes with a lumped system (`dof` > 1) also upload their `SystemParams` and read back their
//! `SystemState` (bindings 5 and 6; one-element dummies for SDOF batches).

use super::kernel::{Rk4Kernel, SYSTEM_PARAMS_F32_BYTES, SYSTEM_STATE_F32_BYTES};
use crate::error::{Error, Result};
use crate::integrators::{kernel as cpu_kernel, Batch, Control, Finals};
use crate::model::layout::{
    ChunkUniform, LaneParams, LaneState, SystemParams, SystemState, LANE_PARAMS_F32_BYTES,
    LANE_STATE_F32_BYTES, MAX_DOF, MAX_PERIOD, NODE_STRIDE, NO_FRICTION,
};

/// Loop iterations one invocation may run per dispatch. Mesa llvmpipe/lavapipe silently ends
/// every loop of an invocation once 65 535 iterations have run *in total* (one counter shared by
/// all loops, each loop entry costing one more — measured, see the README); this budget keeps
/// a margin below that.
pub const LOOP_ITERATION_BUDGET: u32 = 49_152;

/// Upper bound on lane-steps per dispatch, so that a dispatch of a huge batch stays well below
/// GPU watchdog times and progress updates keep coming (≈ 0.01 s on an H100, seconds on lavapipe).
pub const MAX_LANE_STEPS_PER_DISPATCH: u64 = 1 << 30;

/// Steps per dispatch that keep an invocation's loop iterations within
/// [`LOOP_ITERATION_BUDGET`]: one per step, plus (if the compiler keeps it as a loop) the
/// Poincaré update's `MAX_PERIOD + 1` per mesh cycle and a few loop entries (the window start's
/// clearing loops, 16 + 10, fit the `2·per_cycle` margin). The same bound holds for lanes with
/// a lumped system: their loops over coordinates have trip counts fixed by the `DOF` pipeline
/// constant (≤ 5) and are unrolled by lavapipe's compiler (measured: 47 k-step dispatches of
/// D = 2..5 lanes give the states of 1 000-step ones, bit for bit, and the CPU's metrics; a
/// loop kept as a loop would cost ~200 iterations per step at D = 5 and cut them short).
pub fn loop_safe_chunk_steps(steps_per_mesh: u32) -> u32 {
    let m = steps_per_mesh.max(1) as u64;
    let per_cycle = MAX_PERIOD as u64 + 1;
    // C + (C/M + 2)·per_cycle + 8 ≤ budget  ⇒  C ≤ (budget − 2·per_cycle − 8)·M / (M + per_cycle)
    let avail = LOOP_ITERATION_BUDGET as u64 - 2 * per_cycle - 8;
    ((avail * m) / (m + per_cycle)).max(1) as u32
}

/// Size limits that decide how a run is cut into batches and chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BatchLimits {
    /// Lanes per workgroup.
    pub workgroup_size: u32,
    /// Largest storage-buffer binding (bytes) (`max_storage_buffer_binding_size`).
    pub max_binding_bytes: u64,
    /// Largest buffer (bytes) (`max_buffer_size`).
    pub max_buffer_bytes: u64,
    /// Workgroups per dispatch dimension (`max_compute_workgroups_per_dimension`).
    pub max_workgroups_per_dim: u32,
    /// Optional extra cap on lanes per batch (tests use it to force several batches).
    pub max_batch_lanes: Option<usize>,
    /// Optional cap on steps per dispatch (below the loop-safe and lane-step bounds).
    pub max_chunk_steps: Option<u32>,
    /// Bytes of the kernel's uniform table copy when batches should read their tables from it
    /// (batches are then cut so that their tables fit); `None`: storage only.
    pub uniform_table_bytes: Option<u64>,
}

impl BatchLimits {
    /// The limits of a device for workgroup size `wg`.
    pub fn from_device(limits: &wgpu::Limits, wg: u32) -> Self {
        Self {
            workgroup_size: wg,
            max_binding_bytes: limits.max_storage_buffer_binding_size,
            max_buffer_bytes: limits.max_buffer_size,
            max_workgroups_per_dim: limits.max_compute_workgroups_per_dimension,
            max_batch_lanes: None,
            max_chunk_steps: None,
            uniform_table_bytes: None,
        }
    }

    /// Lanes per batch: the state array (the largest per-lane buffer) must fit one binding and
    /// one buffer; a multiple of the workgroup size.
    pub fn lanes_per_batch(&self) -> usize {
        let bytes = self.max_binding_bytes.min(self.max_buffer_bytes);
        let mut n = (bytes / LANE_STATE_F32_BYTES as u64).min(u32::MAX as u64 / 2) as usize;
        if let Some(c) = self.max_batch_lanes {
            n = n.min(c);
        }
        let wg = self.workgroup_size as usize;
        (n / wg * wg).max(wg)
    }

    /// Steps per dispatch for a batch of `lanes` lanes.
    pub fn chunk_steps(&self, steps_per_mesh: u32, lanes: usize) -> u32 {
        let by_work =
            (MAX_LANE_STEPS_PER_DISPATCH / lanes.max(1) as u64).clamp(1, u32::MAX as u64) as u32;
        let mut c = loop_safe_chunk_steps(steps_per_mesh).min(by_work);
        if let Some(m) = self.max_chunk_steps {
            c = c.min(m.max(1));
        }
        c
    }

    /// The 2-D grid for `workgroups` workgroups: (x, y) with x ≤ the per-dimension limit.
    pub fn grid(&self, workgroups: u32) -> Result<(u32, u32)> {
        let x = workgroups.clamp(1, self.max_workgroups_per_dim.max(1));
        let y = workgroups.div_ceil(x);
        if y > self.max_workgroups_per_dim {
            return Err(Error::Gpu(format!(
                "{workgroups} workgroups do not fit a 2-D dispatch on this adapter"
            )));
        }
        Ok((x, y))
    }
}

/// One batch of the plan: a range of the padded lane list and the tables it references.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlannedBatch {
    /// Range in [`DispatchPlan::lanes`] (a multiple of the workgroup size long).
    pub lanes: std::ops::Range<usize>,
    /// Tables `tables.start..tables.end` of the run are uploaded; lane tables are rebased.
    pub tables: std::ops::Range<usize>,
    /// Tooth-pair slots of every lane of the batch (selects the pipeline).
    pub slots: u32,
    /// Coordinates of every lane of the batch (1: SDOF; selects the pipeline).
    pub dof: u32,
    /// The batch's tables fit the uniform copy and are read from it.
    pub uniform_tables: bool,
    /// Friction lanes (issue 23): each lane's friction table follows its stiffness table
    /// ([`interleave_friction`]); selects the friction pipeline.
    pub friction: bool,
}

/// Friction (issue 23): `batch` with each friction lane's stiffness and friction tables copied
/// to two consecutive indices (t, t + 1) after the batch's own tables, so a planned batch's
/// table range holds both; frictionless lanes keep theirs.
pub fn interleave_friction(batch: &Batch) -> Batch {
    let mut out = batch.clone();
    let mut at: std::collections::HashMap<(u32, u32), u32> = Default::default();
    for l in out
        .lanes
        .iter_mut()
        .filter(|l| l.friction_table != NO_FRICTION)
    {
        let t = *at.entry((l.table, l.friction_table)).or_insert_with(|| {
            out.tables.push(batch.tables[l.table as usize].clone());
            out.tables
                .push(batch.tables[l.friction_table as usize].clone());
            (out.tables.len() - 2) as u32
        });
        (l.table, l.friction_table) = (t, t + 1);
    }
    out
}

/// How a run's lanes map onto device lanes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DispatchPlan {
    /// Device lane → input lane; `None` for padding lanes (copies whose results are dropped).
    pub lanes: Vec<Option<usize>>,
    /// Input lane whose parameters each device lane runs (its own, or its group's last lane).
    pub source: Vec<usize>,
    /// The batches, in order.
    pub batches: Vec<PlannedBatch>,
}

/// Orders, pads and batches the lanes of `batch` (no device needed).
pub fn dispatch_plan(batch: &Batch, limits: &BatchLimits) -> Result<DispatchPlan> {
    let wg = limits.workgroup_size as usize;
    let ntab = batch.tables.len();
    for (i, l) in batch.lanes.iter().enumerate() {
        if l.table as usize >= ntab {
            return Err(Error::input(
                format!("lanes[{i}].table"),
                l.table,
                format!("refers to a table that does not exist ({ntab} tables)"),
            ));
        }
        if !(1..=3).contains(&l.slots) {
            return Err(Error::input(
                format!("lanes[{i}].slots"),
                l.slots,
                "must be 1, 2 or 3",
            ));
        }
        if l.friction_table != NO_FRICTION && (l.friction_table != l.table + 1 || batch.dof(i) != 1)
        {
            return Err(Error::input(
                format!("lanes[{i}].friction_table"),
                l.friction_table,
                "must follow the lane's table (interleave_friction) on an SDOF lane",
            ));
        }
        if batch.dof(i) as usize > MAX_DOF {
            return Err(Error::input(
                format!("systems[{i}].dof"),
                batch.dof(i),
                format!("must be 1..={MAX_DOF}"),
            ));
        }
    }
    let mut order: Vec<usize> = (0..batch.lanes.len()).collect();
    let key = |i: usize| {
        let l = &batch.lanes[i];
        (
            l.slots,
            batch.dof(i),
            l.friction_table != NO_FRICTION,
            l.table,
        )
    };
    order.sort_by_key(|&i| key(i));
    let mut slots = Vec::with_capacity(order.len() + wg);
    let mut source = Vec::with_capacity(order.len() + wg);
    for group in order.chunk_by(|&a, &b| key(a) == key(b)) {
        slots.extend(group.iter().map(|&i| Some(i)));
        source.extend_from_slice(group);
        let last = group[group.len() - 1];
        while slots.len() % wg != 0 {
            slots.push(None);
            source.push(last);
        }
    }
    let table_bytes = device_table_bytes(batch);
    let max_lanes = limits.lanes_per_batch();
    let mut max_tables =
        (limits.max_binding_bytes.min(limits.max_buffer_bytes) / table_bytes.max(1)) as usize;
    if max_tables == 0 && !slots.is_empty() {
        return Err(Error::Gpu(format!(
            "one stiffness table ({table_bytes} bytes) exceeds the adapter's storage binding limit"
        )));
    }
    let uniform_tables = limits.uniform_table_bytes.is_some_and(|u| u >= table_bytes);
    if let (true, Some(u)) = (uniform_tables, limits.uniform_table_bytes) {
        max_tables = max_tables.min((u / table_bytes) as usize);
    }
    let mut batches: Vec<PlannedBatch> = Vec::new();
    let mut start = 0;
    while start < slots.len() {
        let (s0, d0, f0, t0) = key(source[start]);
        let t0 = t0 as usize;
        let mut end = start;
        let mut t1 = t0;
        // A friction lane also reads table t + 1 (its friction table).
        let extra = f0 as usize;
        while end < slots.len() {
            let (s, d, f, t) = key(source[end]);
            let t = t as usize;
            if s != s0
                || d != d0
                || f != f0
                || end - start + wg > max_lanes
                || t + 1 + extra - t0 > max_tables
            {
                break;
            }
            t1 = t;
            end += wg;
        }
        if t1 + 1 + extra - t0 > max_tables {
            return Err(Error::Gpu(
                "a friction lane's two tables exceed the adapter's table binding".into(),
            ));
        }
        batches.push(PlannedBatch {
            lanes: start..end,
            tables: t0..t1 + 1 + extra,
            slots: s0,
            dof: d0,
            uniform_tables,
            friction: f0,
        });
        start = end;
    }
    Ok(DispatchPlan {
        lanes: slots,
        source,
        batches,
    })
}

/// Bytes of one table on the device: 2M + 1 nodes (node 2M repeats node 0) of 8 f32.
pub fn device_table_bytes(batch: &Batch) -> u64 {
    (batch.kernel_table_len() * 4) as u64
}

/// The device form of tables `range`: the kernel tables in f32.
fn device_tables(batch: &Batch, range: std::ops::Range<usize>) -> Vec<f32> {
    batch.kernel_tables::<f32>(range)
}

/// Device buffers of a run, sized for its largest batch and reused while they are big enough.
pub struct Buffers {
    lanes: usize,
    table_bytes: u64,
    /// Lanes the system buffers hold (0: one-element dummies, for SDOF runs).
    sys_lanes: usize,
    uniform: wgpu::Buffer,
    params: wgpu::Buffer,
    tables: wgpu::Buffer,
    states: wgpu::Buffer,
    staging: wgpu::Buffer,
    utables: wgpu::Buffer,
    sys_params: wgpu::Buffer,
    sys_states: wgpu::Buffer,
    sys_staging: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl Buffers {
    fn new(
        device: &wgpu::Device,
        kernel: &Rk4Kernel,
        lanes: usize,
        table_bytes: u64,
        sys_lanes: usize,
    ) -> Result<Self> {
        use wgpu::BufferUsages as U;
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let buf = |label: &str, size: u64, usage: U| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16),
                usage,
                mapped_at_creation: false,
            })
        };
        let uniform = buf(
            "chunk uniform",
            std::mem::size_of::<ChunkUniform>() as u64,
            U::UNIFORM | U::COPY_DST,
        );
        let params = buf(
            "lane params",
            (lanes * LANE_PARAMS_F32_BYTES) as u64,
            U::STORAGE | U::COPY_DST,
        );
        let tables = buf("node tables", table_bytes, U::STORAGE | U::COPY_DST);
        let state_bytes = (lanes * LANE_STATE_F32_BYTES) as u64;
        let states = buf(
            "lane states",
            state_bytes,
            U::STORAGE | U::COPY_DST | U::COPY_SRC,
        );
        let staging = buf("state read-back", state_bytes, U::MAP_READ | U::COPY_DST);
        let utables = buf(
            "node tables (uniform copy)",
            kernel.uniform_table_bytes,
            U::UNIFORM | U::COPY_DST,
        );
        let sys_n = sys_lanes.max(1);
        let sys_params = buf(
            "system params",
            (sys_n * SYSTEM_PARAMS_F32_BYTES) as u64,
            U::STORAGE | U::COPY_DST,
        );
        let sys_state_bytes = (sys_n * SYSTEM_STATE_F32_BYTES) as u64;
        let sys_states = buf(
            "system states",
            sys_state_bytes,
            U::STORAGE | U::COPY_DST | U::COPY_SRC,
        );
        let sys_staging = buf(
            "system state read-back",
            sys_state_bytes,
            U::MAP_READ | U::COPY_DST,
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("rk4"),
            layout: &kernel.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: tables.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: states.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: utables.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: sys_params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: sys_states.as_entire_binding(),
                },
            ],
        });
        let e1 = pollster::block_on(val.pop());
        let e2 = pollster::block_on(oom.pop());
        if let Some(e) = e1.or(e2) {
            return Err(Error::Gpu(format!(
                "allocating buffers for {lanes} lanes: {e}"
            )));
        }
        Ok(Self {
            lanes,
            table_bytes,
            sys_lanes,
            uniform,
            params,
            tables,
            states,
            staging,
            utables,
            sys_params,
            sys_states,
            sys_staging,
            bind_group,
        })
    }
}

/// Runs batches on one device; keeps its buffers between runs.
pub struct Runner {
    /// The limits that cut runs into batches and chunks.
    pub limits: BatchLimits,
    buffers: Option<Buffers>,
    /// The tables now in `buffers` (and whether the uniform copy holds them too): a sweep's
    /// repeated runs over the same pairs upload them once.
    uploaded: Option<(Vec<f32>, bool)>,
}

fn wait(device: &wgpu::Device, idx: wgpu::SubmissionIndex) -> Result<()> {
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(idx),
            timeout: None,
        })
        .map(|_| ())
        .map_err(|e| Error::Gpu(format!("waiting for the device: {e}")))
}

impl Runner {
    /// A runner for `limits` (no buffers yet).
    pub fn new(limits: BatchLimits) -> Self {
        Self {
            limits,
            buffers: None,
            uploaded: None,
        }
    }

    /// Integrates every lane of `batch` on `device`; returns the final states in lane order and,
    /// when `batch.systems` is not empty, the final system states (one per lane; an SDOF lane's
    /// is its initial state, as on the CPU engine).
    pub fn run(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        kernel: &Rk4Kernel,
        batch: &Batch,
        ctl: &Control,
    ) -> Result<Finals> {
        let sched = batch.schedule;
        let spectrum = batch.groups.integrates_spectrum();
        let orders = batch.groups.orders;
        sched.validate()?;
        batch.check_systems()?;
        if kernel.workgroup_size != self.limits.workgroup_size {
            return Err(Error::Gpu(
                "kernel and runner disagree on the workgroup size".into(),
            ));
        }
        let table_len = batch.table_len();
        for (t, tab) in batch.tables.iter().enumerate() {
            if tab.data.len() != table_len {
                return Err(Error::input(
                    format!("tables[{t}]"),
                    format!("{} values", tab.data.len()),
                    format!("must hold 2M × {NODE_STRIDE} = {table_len} values"),
                ));
            }
        }
        let interleaved;
        let batch = if batch.lanes.iter().any(|l| l.friction_table != NO_FRICTION) {
            interleaved = interleave_friction(batch);
            &interleaved
        } else {
            batch
        };
        let plan = dispatch_plan(batch, &self.limits)?;
        let mut out = vec![LaneState::<f64>::default(); batch.lanes.len()];
        // SDOF lanes keep their initial system state (the CPU engine's `store` skips D = 1).
        let mut out_sys: Vec<SystemState<f64>> = batch
            .systems
            .iter()
            .map(|s| cpu_kernel::initial_system_state(&s.map(|x| x as f32)).map(f64::from))
            .collect();
        if batch.lanes.is_empty() {
            return Ok((out, out_sys));
        }
        // Buffers for the largest batch (kept if the previous run's are big enough).
        let need_lanes = plan
            .batches
            .iter()
            .map(|b| b.lanes.len())
            .max()
            .unwrap_or(0);
        let need_sys_lanes = plan
            .batches
            .iter()
            .filter(|b| b.dof > 1)
            .map(|b| b.lanes.len())
            .max()
            .unwrap_or(0);
        let need_tables = plan
            .batches
            .iter()
            .map(|b| b.tables.len())
            .max()
            .unwrap_or(0) as u64
            * device_table_bytes(batch);
        if self.buffers.as_ref().is_none_or(|b| {
            b.lanes < need_lanes || b.table_bytes < need_tables || b.sys_lanes < need_sys_lanes
        }) {
            self.buffers = None; // free the old ones first
            self.uploaded = None;
            self.buffers = Some(Buffers::new(
                device,
                kernel,
                need_lanes,
                need_tables,
                need_sys_lanes,
            )?);
        }
        let Some(bufs) = self.buffers.as_ref() else {
            return Err(Error::Gpu("buffers missing".into()));
        };
        let total = sched.total_steps() as u32;
        let rb = sched.record_begin();
        let m = sched.steps_per_mesh;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let uploaded = &mut self.uploaded;
        let result = (|| -> Result<()> {
            for pb in &plan.batches {
                let n = pb.lanes.len();
                let sys = pb.dof > 1;
                let pipeline = kernel.pipeline(
                    pb.slots,
                    pb.dof,
                    pb.uniform_tables,
                    (spectrum, &orders),
                    pb.friction,
                )?;
                let real = plan.lanes[pb.lanes.clone()]
                    .iter()
                    .filter(|s| s.is_some())
                    .count() as u64;
                // Upload once per batch: parameters (tables rebased), tables, initial states.
                let params: Vec<LaneParams<f32>> = plan.source[pb.lanes.clone()]
                    .iter()
                    .map(|&i| {
                        let mut p = batch.lanes[i].to_f32();
                        p.table -= pb.tables.start as u32;
                        if p.friction_table != NO_FRICTION {
                            p.friction_table -= pb.tables.start as u32;
                        }
                        p
                    })
                    .collect();
                let tables = device_tables(batch, pb.tables.clone());
                let states: Vec<LaneState<f32>> =
                    params.iter().map(cpu_kernel::initial_state).collect();
                queue.write_buffer(&bufs.params, 0, bytemuck::cast_slice(&params));
                let fresh = uploaded
                    .as_ref()
                    .is_none_or(|(t, u)| *t != tables || (pb.uniform_tables && !u));
                if fresh {
                    queue.write_buffer(&bufs.tables, 0, bytemuck::cast_slice(&tables));
                    if pb.uniform_tables {
                        queue.write_buffer(&bufs.utables, 0, bytemuck::cast_slice(&tables));
                    }
                    *uploaded = Some((tables, pb.uniform_tables));
                }
                queue.write_buffer(&bufs.states, 0, bytemuck::cast_slice(&states));
                drop((params, states));
                if sys {
                    let sp: Vec<SystemParams<f32>> = plan.source[pb.lanes.clone()]
                        .iter()
                        .map(|&i| batch.systems[i].map(|x| x as f32))
                        .collect();
                    let ss: Vec<SystemState<f32>> =
                        sp.iter().map(cpu_kernel::initial_system_state).collect();
                    queue.write_buffer(&bufs.sys_params, 0, bytemuck::cast_slice(&sp));
                    queue.write_buffer(&bufs.sys_states, 0, bytemuck::cast_slice(&ss));
                }

                let wg = self.limits.workgroup_size;
                let groups = (n / wg as usize) as u32;
                let (gx, gy) = self.limits.grid(groups)?;
                let chunk = self.limits.chunk_steps(m, n);
                let mut pending: Option<(wgpu::SubmissionIndex, u64)> = None;
                let mut k = 0u32;
                let bytes = (n * LANE_STATE_F32_BYTES) as u64;
                let sys_bytes = (n * SYSTEM_STATE_F32_BYTES) as u64;
                loop {
                    if ctl.cancelled() {
                        if let Some((idx, _)) = pending.take() {
                            wait(device, idx)?;
                        }
                        return Err(Error::Cancelled);
                    }
                    let end = k.saturating_add(chunk).min(total);
                    let last = end == total;
                    let u = ChunkUniform::new(m, rb, k, end, n as u32, gx * wg);
                    queue.write_buffer(&bufs.uniform, 0, bytemuck::bytes_of(&u));
                    let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("rk4 chunk"),
                    });
                    if end > k {
                        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                            label: Some("rk4"),
                            timestamp_writes: None,
                        });
                        pass.set_pipeline(&pipeline);
                        pass.set_bind_group(0, &bufs.bind_group, &[]);
                        pass.dispatch_workgroups(gx, gy, 1);
                    }
                    if last {
                        enc.copy_buffer_to_buffer(&bufs.states, 0, &bufs.staging, 0, bytes);
                        if sys {
                            enc.copy_buffer_to_buffer(
                                &bufs.sys_states,
                                0,
                                &bufs.sys_staging,
                                0,
                                sys_bytes,
                            );
                        }
                    }
                    let idx = queue.submit([enc.finish()]);
                    // Keep one chunk in flight: wait for the previous one, then report it.
                    if let Some((pidx, ticks)) = pending.replace((idx, real * (end - k) as u64)) {
                        wait(device, pidx)?;
                        ctl.tick(ticks);
                    }
                    k = end;
                    if last {
                        break;
                    }
                }
                if let Some((idx, ticks)) = pending.take() {
                    wait(device, idx)?;
                    ctl.tick(ticks);
                }
                // Read back the summaries only.
                let got: Vec<LaneState<f32>> = read_back(device, &bufs.staging, bytes)?;
                for (s, slot) in got.iter().zip(&plan.lanes[pb.lanes.clone()]) {
                    if let Some(i) = slot {
                        out[*i] = s.to_f64();
                    }
                }
                if sys {
                    let got: Vec<SystemState<f32>> =
                        read_back(device, &bufs.sys_staging, sys_bytes)?;
                    for (s, slot) in got.iter().zip(&plan.lanes[pb.lanes.clone()]) {
                        if let Some(i) = slot {
                            out_sys[*i] = s.map(f64::from);
                        }
                    }
                }
            }
            Ok(())
        })();
        let err = pollster::block_on(scope.pop());
        result?;
        if let Some(e) = err {
            return Err(Error::Gpu(format!("dispatch: {e}")));
        }
        Ok((out, out_sys))
    }
}

/// Maps the first `bytes` of the read-back buffer `staging` (its copy submitted), copies them
/// out as `T`s and unmaps it.
fn read_back<T: bytemuck::Pod>(
    device: &wgpu::Device,
    staging: &wgpu::Buffer,
    bytes: u64,
) -> Result<Vec<T>> {
    let slice = staging.slice(..bytes);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Gpu(format!("waiting for the read-back: {e}")))?;
    rx.recv()
        .map_err(|_| Error::Gpu("read-back callback dropped".into()))?
        .map_err(|e| Error::Gpu(format!("mapping the read-back buffer: {e}")))?;
    let got = {
        let view = slice
            .get_mapped_range()
            .map_err(|e| Error::Gpu(format!("read-back view: {e}")))?;
        bytemuck::pod_collect_to_vec(&view)
    };
    staging.unmap();
    Ok(got)
}
