//! The CPU engine: blocks of W lanes that share a pair (and so a stiffness phase) step
//! together, so the per-lane loops of [`super::kernel`] vectorise; blocks run in parallel on
//! rayon. f64 is the reference; f32 runs the same code at the GPU's precision.

use super::kernel::{self, BlockParams, BlockSystem};
use super::real::Real;
use super::{Batch, Control, Engine, Finals};
use crate::error::{Error, Result};
use crate::model::layout::{LaneParams, LaneState, SystemParams, SystemState, NODE_STRIDE};
use rayon::prelude::*;

/// Lanes per block on AVX2 / baseline machines (8 f64 = two AVX2 vectors).
pub const BLOCK: usize = 8;
/// Lanes per block on AVX-512 machines (measured faster than 8 there: 4.5e8 vs 4.0e8 lane-steps/s).
pub const BLOCK_AVX512: usize = 16;

/// Scalar precision of a CPU run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// f64: the reference.
    F64,
    /// f32: the GPU's precision, same code.
    F32,
}

/// The CPU engine.
#[derive(Debug, Clone)]
pub struct CpuEngine {
    /// Scalar precision.
    pub precision: Precision,
}

impl Default for CpuEngine {
    fn default() -> Self {
        Self {
            precision: Precision::F64,
        }
    }
}

impl Engine for CpuEngine {
    fn describe(&self) -> String {
        let p = match self.precision {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        };
        format!(
            "cpu ({p}, {} threads, {})",
            rayon::current_num_threads(),
            simd_level()
        )
    }

    fn run_systems(&mut self, batch: &Batch, ctl: &Control) -> Result<Finals> {
        match self.precision {
            Precision::F64 => run_batch::<f64>(batch, ctl),
            Precision::F32 => run_batch::<f32>(batch, ctl),
        }
    }
}

/// The SIMD level the kernel dispatches to on this machine.
pub fn simd_level() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            return "avx512f";
        }
        if std::is_x86_feature_detected!("avx2") {
            return "avx2";
        }
    }
    "baseline"
}

/// Steps a block advances between progress/cancellation checks.
const STEPS_PER_SLICE: u32 = 8192;

/// Integrates every lane of `batch` in precision `T`; returns f64 final states in lane order.
pub fn run_batch<T: Real>(batch: &Batch, ctl: &Control) -> Result<Finals> {
    if simd_level() == "avx512f" {
        run_blocks::<T, BLOCK_AVX512>(batch, ctl)
    } else {
        run_blocks::<T, BLOCK>(batch, ctl)
    }
}

fn run_blocks<T: Real, const W: usize>(batch: &Batch, ctl: &Control) -> Result<Finals> {
    let sched = batch.schedule;
    sched.validate()?;
    batch.check_systems()?;
    let tlen = batch.kernel_table_len();
    let tables: Vec<T> = batch.kernel_tables(0..batch.tables.len());
    // Group lanes by table and coordinate count so each block shares one table and one D;
    // pad the last block of a group.
    let key = |i: usize| (batch.lanes[i].table, batch.dof(i));
    let mut order: Vec<usize> = (0..batch.lanes.len()).collect();
    order.sort_by_key(|&i| key(i));
    let mut blocks: Vec<Vec<usize>> = Vec::new();
    for group in order.chunk_by(|&a, &b| key(a) == key(b)) {
        for c in group.chunks(W) {
            blocks.push(c.to_vec());
        }
    }
    let total = sched.total_steps() as u32;
    type BlockResult<T> = Result<Vec<(usize, LaneState<f64>, SystemState<T>)>>;
    let results: Vec<BlockResult<T>> = blocks
        .par_iter()
        .map(|idx| {
            let pick = |l: usize| idx[l.min(idx.len() - 1)];
            let params: [LaneParams<T>; W] =
                std::array::from_fn(|l| batch.lanes[pick(l)].map(T::from_f64));
            let sys_params: [SystemParams<T>; W] = std::array::from_fn(|l| {
                batch
                    .systems
                    .get(pick(l))
                    .map_or_else(SystemParams::default, |s| s.map(T::from_f64))
            });
            let dof = batch.dof(idx[0]);
            let t = params[0].table as usize;
            if (t + 1) * tlen > tables.len() {
                return Err(Error::input(
                    "lane.table",
                    t,
                    "refers to a table that does not exist",
                ));
            }
            let table = &tables[t * tlen..(t + 1) * tlen];
            let slots = params[0].slots;
            let mut lanes: [LaneState<T>; W] =
                std::array::from_fn(|l| kernel::initial_state(&params[l]));
            let mut sys: [SystemState<T>; W] =
                std::array::from_fn(|l| kernel::initial_system_state(&sys_params[l]));
            let sp = BlockSystem::<T, W>::new(&sys_params);
            let mut k = 0;
            while k < total {
                if ctl.cancelled() {
                    return Err(Error::Cancelled);
                }
                let end = (k + STEPS_PER_SLICE).min(total);
                let span = Span {
                    m: sched.steps_per_mesh,
                    rb: sched.record_begin(),
                    k0: k,
                    k1: end,
                };
                let block = Block {
                    lanes: &mut lanes,
                    params: &params,
                    sys: &mut sys,
                    sp: &sp,
                };
                advance_dispatch::<T, W>(slots, dof, block, table, span);
                ctl.tick((end - k) as u64 * idx.len() as u64);
                k = end;
            }
            Ok(idx
                .iter()
                .enumerate()
                .map(|(l, &i)| (i, lanes[l].map(T::to_f64), sys[l]))
                .collect())
        })
        .collect();
    let mut out = vec![LaneState::<f64>::default(); batch.lanes.len()];
    let mut out_sys = vec![SystemState::<f64>::default(); batch.systems.len()];
    for r in results {
        for (i, s, y) in r? {
            out[i] = s;
            if let Some(o) = out_sys.get_mut(i) {
                *o = y.map(T::to_f64);
            }
        }
    }
    Ok((out, out_sys))
}

/// One block's lanes, parameters and system state/parameters.
struct Block<'a, T: Real, const W: usize> {
    lanes: &'a mut [LaneState<T>; W],
    params: &'a [LaneParams<T>; W],
    sys: &'a mut [SystemState<T>; W],
    sp: &'a BlockSystem<T, W>,
}

/// The steps a call advances: global steps `k0..k1` with M = `m` and the window at `rb`.
#[derive(Clone, Copy)]
struct Span {
    m: u32,
    rb: u32,
    k0: u32,
    k1: u32,
}

/// Runs the block kernel through the widest SIMD variant this CPU supports.
fn advance_dispatch<T: Real, const W: usize>(
    slots: u32,
    dof: u32,
    b: Block<'_, T, W>,
    table: &[T],
    span: Span,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            unsafe { advance_avx512::<T, W>(slots, dof, b, table, span) };
            return;
        }
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { advance_avx2::<T, W>(slots, dof, b, table, span) };
            return;
        }
    }
    advance_any::<T, W>(slots, dof, b, table, span)
}

/// A copy of [`advance_any`] compiled with a target feature (the kernel is `inline(always)`, so
/// it is vectorised for that instruction set).
macro_rules! simd_variant {
    ($name:ident, $feature:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        unsafe fn $name<T: Real, const W: usize>(
            slots: u32,
            dof: u32,
            b: Block<'_, T, W>,
            table: &[T],
            span: Span,
        ) {
            advance_any::<T, W>(slots, dof, b, table, span)
        }
    };
}
simd_variant!(advance_avx2, "avx2");
simd_variant!(advance_avx512, "avx512f");

/// The kernel instantiation for a block's slot count (1..=3) and coordinate count (1..=5).
#[inline(always)]
fn advance_any<T: Real, const W: usize>(
    slots: u32,
    dof: u32,
    b: Block<'_, T, W>,
    table: &[T],
    Span { m, rb, k0, k1 }: Span,
) {
    macro_rules! go {
        ($s:literal, $d:literal) => {
            kernel::advance::<T, $s, $d, W>(b.lanes, b.params, (b.sys, b.sp), table, m, rb, k0, k1)
        };
    }
    macro_rules! by_dof {
        ($s:literal) => {
            match dof {
                1 => go!($s, 1),
                2 => go!($s, 2),
                3 => go!($s, 3),
                4 => go!($s, 4),
                _ => go!($s, 5),
            }
        };
    }
    match slots {
        1 => by_dof!(1),
        2 => by_dof!(2),
        _ => by_dof!(3),
    }
}

/// One recorded instant of a single-lane trajectory.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Global step index after which this sample was taken (0 = initial state).
    pub step: u32,
    /// x_d \[µm\].
    pub q: f64,
    /// dx_d/dτ \[µm per mesh period\].
    pub v: f64,
    /// Elastic tooth force Σκ_j g(u_j) \[µm of k_m deflection\].
    pub force: f64,
    /// Total stiffness Σκ_j at this phase (relative to k_m).
    pub stiffness: f64,
    /// Contact state code.
    pub contact: u32,
}

/// Integrates one lane in f64 with the same kernel and calls `f` every `every` steps
/// (and for the initial state) — for time series; the sweep path never stores trajectories.
pub fn trajectory(
    p: &LaneParams<f64>,
    table: &[f64],
    steps_per_mesh: u32,
    total_steps: u32,
    every: u32,
    mut f: impl FnMut(Sample),
) {
    let bp = BlockParams::<f64, 1>::new(std::slice::from_ref(p));
    let (mut q, mut v) = ([p.dte0_um], [p.velocity0]);
    let (h, sixth) = kernel::step_sizes::<f64>(steps_per_mesh);
    // The kernel table: 2M + 1 nodes (node 2M repeats node 0).
    let table: Vec<f64> = table.iter().chain(&table[..NODE_STRIDE]).copied().collect();
    let emit = |k: u32, q: f64, v: f64, node: &[f64], f: &mut dyn FnMut(Sample)| {
        let (force, st) = kernel::observe::<f64, 3, 1>(&[q], node, &bp);
        f(Sample {
            step: k,
            q,
            v,
            force: force[0],
            stiffness: node[0] + node[1] + node[2],
            contact: st[0],
        });
    };
    emit(0, q[0], v[0], &table[0..NODE_STRIDE], &mut f);
    for k in 0..total_steps {
        let nodes = kernel::step_nodes(&table, k % steps_per_mesh);
        kernel::rk4_step::<f64, 3, 1>(&mut q, &mut v, nodes, &bp, h, sixth);
        if (k + 1) % every.max(1) == 0 {
            emit(k + 1, q[0], v[0], nodes[2], &mut f);
        }
    }
}
