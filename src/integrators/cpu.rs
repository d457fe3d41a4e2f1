//! The CPU engine: blocks of W lanes that share a pair (and so a stiffness phase) step
//! together, so the per-lane loops of [`super::kernel`] vectorise; blocks run in parallel on
//! rayon. f64 is the reference; f32 runs the same code at the GPU's precision.

use super::kernel::{self, BlockParams, BlockSystem};
use super::real::Real;
use super::simd::{Lanes, Vector};
use super::{Batch, Control, Engine, Finals};
use crate::error::{Error, Result};
use crate::model::layout::{LaneParams, LaneState, SystemParams, SystemState, NODE_STRIDE};
use rayon::prelude::*;

/// AVX2 vectors per block: each stage of a step is computed for this many independent
/// vectors side by side, so their dependency chains overlap (measured: docs/performance.md).
/// The array vectors of the other instruction sets ([`Lanes`]: 8 f64 / 16 f32 lanes on
/// AVX-512, 2 / 4 on the baseline) run one vector per block.
pub const BLOCK_VECTORS: usize = 3;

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
            Precision::F64 => run_batch_full::<f64>(batch, ctl),
            Precision::F32 => run_batch_full::<f32>(batch, ctl),
        }
    }
}

/// The SIMD level the kernel dispatches to on this machine.
pub fn simd_level() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        #[cfg(not(debug_assertions))]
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
pub fn run_batch<T: CpuReal>(batch: &Batch, ctl: &Control) -> Result<Vec<LaneState<f64>>> {
    run_batch_full::<T>(batch, ctl).map(|(s, _)| s)
}

/// [`run_batch`] with the final system states (one per lane of a batch with systems).
pub fn run_batch_full<T: CpuReal>(batch: &Batch, ctl: &Control) -> Result<Finals> {
    T::run_blocks(batch, ctl)
}

/// A scalar the CPU engine runs in (f64, f32): it picks the vector type and block of this
/// CPU's widest instruction set.
pub trait CpuReal: Real {
    /// Integrates `batch` with the widest vector this CPU supports.
    fn run_blocks(batch: &Batch, ctl: &Control) -> Result<Finals>;
}

macro_rules! cpu_real {
    ($t:ty, $avx2:ty, $wide:literal, $base:literal) => {
        impl CpuReal for $t {
            fn run_blocks(batch: &Batch, ctl: &Control) -> Result<Finals> {
                #[cfg(target_arch = "x86_64")]
                {
                    #[cfg(not(debug_assertions))]
                    if std::is_x86_feature_detected!("avx512f") {
                        return run_blocks::<Lanes<$t, $wide>, 1, Avx512>(batch, ctl);
                    }
                    if std::is_x86_feature_detected!("avx2") {
                        return run_blocks::<$avx2, BLOCK_VECTORS, Avx2>(batch, ctl);
                    }
                }
                run_blocks::<Lanes<$t, $base>, 1, Baseline>(batch, ctl)
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
cpu_real!(f64, super::simd::F64x4, 8, 2);
#[cfg(target_arch = "x86_64")]
cpu_real!(f32, super::simd::F32x8, 16, 4);
#[cfg(not(target_arch = "x86_64"))]
cpu_real!(f64, Lanes<f64, 2>, 2, 2);
#[cfg(not(target_arch = "x86_64"))]
cpu_real!(f32, Lanes<f32, 4>, 4, 4);

/// An instruction set the block kernel is compiled for: each kernel instantiation (slots,
/// coordinates, groups) is its own function with that target feature, so the vector types'
/// intrinsics inline into it and the instantiations compile in parallel.
trait Isa {
    /// Advances a block through the `(S, D, SPEC, FRIC)` kernel compiled for this instruction
    /// set (`tables`: the stiffness table and the friction table, empty without `FRIC`).
    ///
    /// # Safety
    /// The CPU must support the instruction set (`CpuReal::run_blocks` detects it first).
    unsafe fn advance<
        V: Vector,
        const S: usize,
        const D: usize,
        const G: usize,
        const SPEC: bool,
        const FRIC: bool,
    >(
        b: Block<'_, V, G>,
        tables: (&[V::T], &[V::T]),
        span: Span,
    );
}

/// Generates an [`Isa`] whose kernels are compiled with `$feature` (none: the baseline).
macro_rules! isa {
    ($name:ident, $doc:literal $(, $feature:literal)?) => {
        #[doc = $doc]
        struct $name;
        impl Isa for $name {
            $(#[target_feature(enable = $feature)])?
            unsafe fn advance<
                V: Vector,
                const S: usize,
                const D: usize,
                const G: usize,
                const SPEC: bool,
                const FRIC: bool,
            >(
                b: Block<'_, V, G>,
                (table, ftable): (&[V::T], &[V::T]),
                Span {
                    m,
                    rb,
                    k0,
                    k1,
                    orders,
                }: Span,
            ) {
                kernel::advance::<V, S, D, G, SPEC, FRIC>(
                    b.lanes,
                    b.params,
                    (b.sys, b.sp),
                    (table, ftable, &orders),
                    m,
                    rb,
                    k0,
                    k1,
                )
            }
        }
    };
}
// Debug and test builds (debug assertions on) leave the AVX-512 instantiations out: the
// kernel's instantiations are most of the crate's compile time, and an AVX-512 machine runs
// the AVX2 path there (the vector types' bit-identity tests cover both shapes).
#[cfg(all(target_arch = "x86_64", not(debug_assertions)))]
isa!(
    Avx512,
    "AVX-512F (array vectors compiled to zmm instructions).",
    "avx512f"
);
#[cfg(target_arch = "x86_64")]
isa!(Avx2, "AVX2 (the intrinsic vectors).", "avx2");
isa!(Baseline, "The target's baseline instruction set.");

fn run_blocks<V: Vector, const G: usize, I: Isa>(batch: &Batch, ctl: &Control) -> Result<Finals>
where
    V::T: Real,
{
    type T<V> = <V as Vector>::T;
    let w = G * V::LANES;
    let sched = batch.schedule;
    sched.validate()?;
    batch.check_systems()?;
    let tlen = batch.kernel_table_len();
    let tables: Vec<T<V>> = batch.kernel_tables(0..batch.tables.len());
    // Group lanes by table, friction table and coordinate count so each block shares one
    // table, one friction table and one D; pad the last block of a group.
    let key = |i: usize| {
        (
            batch.lanes[i].table,
            batch.lanes[i].friction_table,
            batch.dof(i),
        )
    };
    let mut order: Vec<usize> = (0..batch.lanes.len()).collect();
    order.sort_by_key(|&i| key(i));
    let mut blocks: Vec<Vec<usize>> = Vec::new();
    for group in order.chunk_by(|&a, &b| key(a) == key(b)) {
        for c in group.chunks(w) {
            blocks.push(c.to_vec());
        }
    }
    let total = sched.total_steps() as u32;
    let spectrum = batch.groups.integrates_spectrum();
    type BlockResult<T> = Result<Vec<(usize, LaneState<f64>, SystemState<T>)>>;
    let results: Vec<BlockResult<T<V>>> = blocks
        .par_iter()
        .map(|idx| {
            let pick = |l: usize| idx[l.min(idx.len() - 1)];
            let params: Vec<LaneParams<T<V>>> = (0..w)
                .map(|l| batch.lanes[pick(l)].map(T::<V>::from_f64))
                .collect();
            let sys_params: Vec<SystemParams<T<V>>> = (0..w)
                .map(|l| {
                    batch
                        .systems
                        .get(pick(l))
                        .map_or_else(SystemParams::default, |s| s.map(T::<V>::from_f64))
                })
                .collect();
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
            // Friction (issue 23): the block's friction table, empty for frictionless lanes.
            let ft = params[0].friction_table;
            let friction = ft != crate::model::layout::NO_FRICTION;
            let ftable: &[T<V>] = if !friction {
                &[]
            } else if (ft as usize + 1) * tlen <= tables.len() && dof == 1 {
                &tables[ft as usize * tlen..(ft as usize + 1) * tlen]
            } else {
                return Err(Error::input(
                    "lane.friction_table",
                    ft,
                    "refers to a table that does not exist, or friction on a lumped system",
                ));
            };
            let slots = params[0].slots;
            let mut lanes: Vec<LaneState<T<V>>> =
                params.iter().map(kernel::initial_state).collect();
            let mut sys: Vec<SystemState<T<V>>> = sys_params
                .iter()
                .map(kernel::initial_system_state)
                .collect();
            let sp = BlockSystem::<V, G>::new(&sys_params);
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
                    orders: batch.groups.orders,
                };
                let block = Block {
                    lanes: &mut lanes,
                    params: &params,
                    sys: &mut sys,
                    sp: &sp,
                };
                let kind = Kind {
                    slots,
                    dof,
                    spectrum,
                    friction,
                };
                // SAFETY: `CpuReal::run_blocks` chose `I` after detecting it on this CPU.
                unsafe { advance_kind::<V, G, I>(kind, block, (table, ftable), span) };
                ctl.tick((end - k) as u64 * idx.len() as u64);
                k = end;
            }
            Ok(idx
                .iter()
                .enumerate()
                .map(|(l, &i)| (i, lanes[l].map(T::<V>::to_f64), sys[l]))
                .collect())
        })
        .collect();
    let mut out = vec![LaneState::<f64>::default(); batch.lanes.len()];
    let mut out_sys = vec![SystemState::<f64>::default(); batch.systems.len()];
    for r in results {
        for (i, s, y) in r? {
            out[i] = s;
            if let Some(o) = out_sys.get_mut(i) {
                *o = y.map(T::<V>::to_f64);
            }
        }
    }
    Ok((out, out_sys))
}

/// One block's lanes, parameters and system state/parameters.
struct Block<'a, V: Vector, const G: usize> {
    lanes: &'a mut [LaneState<V::T>],
    params: &'a [LaneParams<V::T>],
    sys: &'a mut [SystemState<V::T>],
    sp: &'a BlockSystem<V, G>,
}

/// What a block's kernel is compiled for: slot count, coordinate count, accumulator groups.
#[derive(Clone, Copy)]
struct Kind {
    slots: u32,
    dof: u32,
    spectrum: bool,
    /// Tooth friction (issue 23; SDOF lanes, spectrum always on).
    friction: bool,
}

/// The steps a call advances: global steps `k0..k1` with M = `m` and the window at `rb`.
#[derive(Clone, Copy)]
struct Span {
    m: u32,
    rb: u32,
    k0: u32,
    k1: u32,
    /// The spectrum orders (nvh, issue 25).
    orders: crate::model::layout::SpectrumOrders,
}

/// Runs the kernel instantiation for a block's slot count (1..=3), coordinate count (1..=5)
/// and accumulator groups.
///
/// # Safety
/// The CPU must support `I`.
unsafe fn advance_kind<V: Vector, const G: usize, I: Isa>(
    Kind {
        slots,
        dof,
        spectrum,
        friction,
    }: Kind,
    b: Block<'_, V, G>,
    tables: (&[V::T], &[V::T]),
    span: Span,
) {
    macro_rules! go {
        ($s:literal, $d:literal, $spec:literal) => {
            I::advance::<V, $s, $d, G, $spec, false>(b, tables, span)
        };
        ($s:literal, fric) => {
            I::advance::<V, $s, 1, G, true, true>(b, tables, span)
        };
    }
    macro_rules! by_dof {
        ($s:literal) => {
            // Lumped-system lanes always integrate the spectrum sums (a small part of their
            // step; one instantiation instead of two per coordinate count).
            match (dof, spectrum) {
                _ if friction => go!($s, fric),
                (1, true) => go!($s, 1, true),
                (1, false) => go!($s, 1, false),
                (2, _) => go!($s, 2, true),
                (3, _) => go!($s, 3, true),
                (4, _) => go!($s, 4, true),
                _ => go!($s, 5, true),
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
/// `sys`: the lane's lumped system (`[system]`), integrated with the same coordinates as the
/// engines (x_d is coordinate 0). A lane with friction (`p.friction_table` set, issue 23) takes
/// its stiffness table followed by its friction table in `table` (`Case::trajectory_table`).
pub fn trajectory(
    p: &LaneParams<f64>,
    sys: Option<&SystemParams<f64>>,
    table: &[f64],
    steps_per_mesh: u32,
    total_steps: u32,
    every: u32,
    f: impl FnMut(Sample),
) {
    let t = Trajectory {
        p,
        table,
        steps_per_mesh,
        total_steps,
        every,
    };
    match sys.map_or(1, |s| s.dof) {
        0 | 1 => t.run::<1>(&SystemParams::default(), f),
        2 => t.run::<2>(sys.unwrap(), f),
        3 => t.run::<3>(sys.unwrap(), f),
        4 => t.run::<4>(sys.unwrap(), f),
        _ => t.run::<5>(sys.unwrap(), f),
    }
}

struct Trajectory<'a> {
    p: &'a LaneParams<f64>,
    table: &'a [f64],
    steps_per_mesh: u32,
    total_steps: u32,
    every: u32,
}

impl Trajectory<'_> {
    fn run<const D: usize>(&self, sys: &SystemParams<f64>, mut f: impl FnMut(Sample)) {
        let p = self.p;
        let bp = BlockParams::<f64, 1>::new(std::slice::from_ref(p));
        let sp = BlockSystem::<f64, 1>::new(std::slice::from_ref(sys));
        let (mut q, mut v) = ([p.dte0_um], [p.velocity0]);
        let mut xs = [[0.0]; crate::model::layout::MAX_DOF];
        let mut us = xs;
        for e in 1..D {
            (xs[e][0], us[e][0]) = (sys.coord0[e], sys.rate0[e]);
        }
        let (h, sixth) = kernel::step_sizes::<f64>(self.steps_per_mesh);
        // The kernel table: 2M + 1 nodes (node 2M repeats node 0); friction (issue 23): the
        // friction table follows the stiffness table.
        let len = 2 * self.steps_per_mesh as usize * NODE_STRIDE;
        let kernel_table =
            |t: &[f64]| -> Vec<f64> { t.iter().chain(&t[..NODE_STRIDE]).copied().collect() };
        let table = kernel_table(&self.table[..len]);
        let friction = p.friction_table != crate::model::layout::NO_FRICTION
            && self.table.len() >= 2 * len
            && D == 1;
        let ftable = if friction {
            kernel_table(&self.table[len..2 * len])
        } else {
            Vec::new()
        };
        let emit = |k: u32, q: f64, v: f64, node: &[f64], f: &mut dyn FnMut(Sample)| {
            let (force, st) = kernel::observe::<f64, 3, 1>(&[q], node, &bp);
            f(Sample {
                step: k,
                q,
                v,
                force: force[0],
                stiffness: node[0] + node[1] + node[2],
                contact: st[0] as u32,
            });
        };
        emit(0, q[0], v[0], &table[0..NODE_STRIDE], &mut f);
        for k in 0..self.total_steps {
            let nodes = kernel::step_nodes(&table, k % self.steps_per_mesh);
            if friction {
                let fnodes = kernel::step_nodes(&ftable, k % self.steps_per_mesh);
                let f1 = kernel::tooth_force_fric::<f64, 3, 1>(&q, nodes[0], fnodes[0], &bp);
                kernel::rk4_step_from_fric::<f64, 3, 1>(
                    &mut q, &mut v, &f1, nodes, fnodes, &bp, h, sixth,
                );
            } else if D == 1 {
                kernel::rk4_step::<f64, 3, 1>(&mut q, &mut v, nodes, &bp, h, sixth);
            } else {
                (xs[0], us[0]) = (q, v);
                kernel::sys_rk4_step::<f64, 3, D, 1>(&mut xs, &mut us, nodes, &bp, &sp, h, sixth);
                (q, v) = (xs[0], us[0]);
            }
            if (k + 1) % self.every.max(1) == 0 {
                emit(k + 1, q[0], v[0], nodes[2], &mut f);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! The vector types carry the same arithmetic: the AVX2 intrinsics, the array vectors and
    //! the scalar give bit-identical lane states (SDOF and lumped-system lanes, both groups).
    use super::*;
    use crate::model::layout::MetricGroups;

    fn bits(s: &[LaneState<f64>]) -> Vec<u64> {
        s.iter()
            .flat_map(|l| {
                let mut v = vec![l.q, l.v, l.sum, l.sumsq, l.min_um, l.max_um, l.max_force];
                v.extend(l.fourier);
                v.extend(l.maxdiff);
                v.push(l.n_separated as f64 + 1e3 * l.n_back as f64 + 1e6 * l.n_impacts as f64);
                v.push(l.status as f64);
                v
            })
            .map(f64::to_bits)
            .collect()
    }

    fn batches() -> Vec<Batch> {
        // 37 lanes: a partial last block on every vector width; 3 000 steps: 6 transient and 6
        // recorded mesh cycles at M = 250, crossing chunk slices and cycle ends.
        let mut b = crate::bench::standard_workload(37, 3000, None);
        let mut core = b.clone();
        core.groups = MetricGroups::CORE;
        let sys = crate::bench::system_workload(37, 3000).expect("system workload");
        b.groups = MetricGroups::ALL;
        vec![b, core, sys]
    }

    /// A block runner under test.
    type Runner = fn(&Batch, &Control) -> Result<Finals>;

    fn check(reference: Runner, others: &[(&str, Runner)]) {
        for (i, batch) in batches().iter().enumerate() {
            let ctl = Control::default();
            let (want, want_sys) = reference(batch, &ctl).unwrap();
            for (name, run) in others {
                let (got, got_sys) = run(batch, &ctl).unwrap();
                assert_eq!(
                    bits(&got),
                    bits(&want),
                    "batch {i}: {name} vs the scalar kernel"
                );
                let sys_bits = |s: &[SystemState<f64>]| {
                    s.iter()
                        .flat_map(|y| y.coord.iter().chain(&y.rate).chain(&y.force_max).copied())
                        .map(f64::to_bits)
                        .collect::<Vec<_>>()
                };
                assert_eq!(
                    sys_bits(&got_sys),
                    sys_bits(&want_sys),
                    "batch {i}: {name} systems"
                );
            }
        }
    }

    #[test]
    fn vector_types_give_the_scalar_kernels_bits_f64() {
        // The engine's own shapes: the baseline's, AVX2's three F64x4 per block, and (in
        // release test builds) AVX-512's eight-lane arrays.
        #[allow(unused_mut)]
        let mut others: Vec<(&str, Runner)> =
            vec![("Lanes<f64, 2>", run_blocks::<Lanes<f64, 2>, 1, Baseline>)];
        #[cfg(not(debug_assertions))]
        others.push(("Lanes<f64, 8>", run_blocks::<Lanes<f64, 8>, 1, Baseline>));
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            others.push((
                "F64x4 x 3 (AVX2)",
                run_blocks::<super::super::simd::F64x4, 3, Avx2>,
            ));
        } else {
            eprintln!("SKIPPED the AVX2 vectors: this CPU has no AVX2");
        }
        check(run_blocks::<f64, 1, Baseline>, &others);
    }

    #[test]
    fn vector_types_give_the_scalar_kernels_bits_f32() {
        let mut others: Vec<(&str, Runner)> =
            vec![("Lanes<f32, 4>", run_blocks::<Lanes<f32, 4>, 1, Baseline>)];
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            others.push((
                "F32x8 x 3 (AVX2)",
                run_blocks::<super::super::simd::F32x8, 3, Avx2>,
            ));
        } else {
            eprintln!("SKIPPED the AVX2 vectors: this CPU has no AVX2");
        }
        check(run_blocks::<f32, 1, Baseline>, &others);
    }

    #[test]
    fn the_core_group_leaves_every_core_accumulator_unchanged() {
        let all = crate::bench::standard_workload(37, 3000, None);
        let mut core = all.clone();
        core.groups = MetricGroups::CORE;
        let ctl = Control::default();
        let (a, _) = run_batch_full::<f64>(&all, &ctl).unwrap();
        let (c, _) = run_batch_full::<f64>(&core, &ctl).unwrap();
        for (x, y) in a.iter().zip(&c) {
            let core_bits = |s: &LaneState<f64>| {
                [s.q, s.v, s.sum, s.sumsq, s.min_um, s.max_um, s.max_force]
                    .map(f64::to_bits)
                    .to_vec()
            };
            assert_eq!(core_bits(x), core_bits(y));
            assert_eq!(x.maxdiff.map(f64::to_bits), y.maxdiff.map(f64::to_bits));
            assert_eq!(
                (x.n_separated, x.n_back, x.n_impacts),
                (y.n_separated, y.n_back, y.n_impacts)
            );
            assert!(
                x.fourier.iter().any(|&f| f != 0.0),
                "the spectrum group integrated"
            );
            assert!(
                y.fourier.iter().all(|&f| f == 0.0),
                "the core group skips the spectrum"
            );
        }
    }
}
