//! The RK4 kernel of the seed paper's equation of motion, written once, generic over the
//! scalar (f32/f64), the number of tooth-pair slots `S` and the block width `W` (lanes that
//! step together and share the stiffness phase, so the inner lane loops vectorise).
//!
//! [`advance`] has the structure of `shaders/rk4.wgsl`'s `integrate` (W = 1 there): the same
//! 2M + 1-node tables, steps in segments that end at a mesh-cycle boundary (per-cycle work —
//! divergence test, cycle sums, Poincaré sample — outside the step loop), the tooth force at a
//! recorded step's start reused from the previous step's observation, the same divergence
//! rule ([`diverged`]) and the same member names. They are not bit-identical: on lavapipe one
//! lane in four differs by an ulp after one mesh cycle (the shader compiler rounds some
//! operations differently). The test `gpu::f32_cpu_engine_mirrors_the_shader` holds what is
//! measured: periodic lanes within 1e-5 of the DTE amplitude on every metric (8.4e-6 worst,
//! in the f32 RMS sums) and the same regime and period on every impacting lane.
//!
//! Equation (mesh-period time τ, q = x_d in µm, ' = d/dτ):
//!   q'' = a·(f − Σ_j κ_j(φ)·g(q + A·cos 2πφ + e_j(φ))) − b·q'
//!   g(u) = max(u, 0) + min(u + δ, 0)     (contact u > 0 / separation −δ ≤ u ≤ 0 / back flank u < −δ)
//! Step k (phase index ph = k mod M) runs from phase ph/M to (ph+1)/M; its RK4 stages read
//! table nodes 2ph, 2ph+1, 2ph+2.
//!
//! A lane with a lumped system (`[system]`, [`SystemParams`]) integrates D = 2..=MAX_DOF
//! coordinates (D is a generic constant here and a pipeline constant in the shader):
//!   ρ'' = Ĝ·(φ_s − φ),  φ_0 = Σ_j κ_j g(ρ_0 + A·cos 2πφ + e_j) + ĉ_0 ρ_0',
//!   φ_e = k̂_e g_h(ρ_e) + ĉ_e ρ_e',  g_h(u) = max(u − h, 0) + min(u + h, 0),
//! with ρ_0 = q = x_d; every metric of x_d is accumulated exactly as for D = 1 (the SDOF,
//! whose code path D = 1 keeps unchanged).

use super::real::Real;
use crate::model::layout::{
    contact, status, LaneParams, LaneState, SystemParams, SystemState, DIVERGED_FLOOR_UM,
    DIVERGED_SCALES, FOURIER_SUMS, MAX_DOF, MAX_PERIOD, NODE_COS, NODE_GAP, NODE_KAPPA,
    NODE_STRIDE, NODE_TRIG, POINCARE_RING,
};

/// The backlash law g(u) for total backlash δ ≥ 0, branch-free.
#[inline(always)]
pub fn backlash<T: Real>(u: T, delta: T) -> T {
    u.max2(T::ZERO) + (u + delta).min2(T::ZERO)
}

/// Lane parameters of a block in structure-of-arrays form.
#[derive(Clone, Copy)]
pub struct BlockParams<T, const W: usize> {
    a: [T; W],
    b: [T; W],
    f: [T; W],
    d: [T; W],
    ste: [T; W],
}

impl<T: Real, const W: usize> BlockParams<T, W> {
    /// Gathers W lanes' parameters.
    #[inline(always)]
    pub fn new(p: &[LaneParams<T>]) -> Self {
        Self {
            a: std::array::from_fn(|l| p[l].stiffness_gain),
            b: std::array::from_fn(|l| p[l].damping_gain),
            f: std::array::from_fn(|l| p[l].load_um),
            d: std::array::from_fn(|l| p[l].backlash_um),
            ste: std::array::from_fn(|l| p[l].ste_amplitude_um),
        }
    }
}

/// The clearance law g_h(u) = max(u − h, 0) + min(u + h, 0) (h ≥ 0 half the clearance; h = 0
/// gives u exactly), branch-free.
#[inline(always)]
pub fn dead_zone<T: Real>(u: T, h: T) -> T {
    (u - h).max2(T::ZERO) + (u + h).min2(T::ZERO)
}

/// A block's system parameters in structure-of-arrays form (coordinates past D unused).
#[derive(Clone, Copy)]
pub struct BlockSystem<T, const W: usize> {
    g: [[[T; W]; MAX_DOF]; MAX_DOF],
    k: [[T; W]; MAX_DOF],
    c: [[T; W]; MAX_DOF],
    fs: [[T; W]; MAX_DOF],
    h: [[T; W]; MAX_DOF],
}

impl<T: Real, const W: usize> BlockSystem<T, W> {
    /// Gathers W lanes' system parameters.
    pub fn new(p: &[SystemParams<T>]) -> Self {
        let f = |a: fn(&SystemParams<T>) -> &[T; MAX_DOF]| -> [[T; W]; MAX_DOF] {
            std::array::from_fn(|e| std::array::from_fn(|l| a(&p[l])[e]))
        };
        Self {
            g: std::array::from_fn(|i| {
                std::array::from_fn(|j| std::array::from_fn(|l| p[l].gain[i * MAX_DOF + j]))
            }),
            k: f(|p| &p.stiffness),
            c: f(|p| &p.damping),
            fs: f(|p| &p.static_force),
            h: f(|p| &p.clearance),
        }
    }

    /// Elastic element forces k̂_e g_h(ρ_e) of coordinates 1..D (entry 0 untouched): what the
    /// record window's extremes track (a bearing's contact state is its sign, exactly 0 in the
    /// clearance).
    #[inline(always)]
    fn elastic_forces<const D: usize>(&self, x: &[[T; W]; MAX_DOF], out: &mut [[T; W]; MAX_DOF]) {
        for e in 1..D {
            for l in 0..W {
                out[e][l] = self.k[e][l] * dead_zone(x[e][l], self.h[e][l]);
            }
        }
    }

    /// Element forces φ_e = k̂_e g_h(ρ_e) + ĉ_e ρ_e' of coordinates 1..D (entry 0 untouched).
    #[inline(always)]
    fn element_forces<const D: usize>(
        &self,
        x: &[[T; W]; MAX_DOF],
        u: &[[T; W]; MAX_DOF],
        out: &mut [[T; W]; MAX_DOF],
    ) {
        self.elastic_forces::<D>(x, out);
        for e in 1..D {
            for l in 0..W {
                out[e][l] += self.c[e][l] * u[e][l];
            }
        }
    }
}

/// Accelerations ρ'' of every coordinate of every lane at one table node (shader
/// `sys_accel`).
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn sys_accel<T: Real, const S: usize, const D: usize, const W: usize>(
    x: &[[T; W]; MAX_DOF],
    u: &[[T; W]; MAX_DOF],
    node: &[T],
    p: &BlockParams<T, W>,
    sp: &BlockSystem<T, W>,
) -> [[T; W]; MAX_DOF] {
    let mut phi = [[T::ZERO; W]; MAX_DOF];
    let f = tooth_force::<T, S, W>(&x[0], node, p);
    for l in 0..W {
        phi[0][l] = f[l] + sp.c[0][l] * u[0][l];
    }
    sp.element_forces::<D>(x, u, &mut phi);
    let mut a = [[T::ZERO; W]; MAX_DOF];
    for j in 0..D {
        for l in 0..W {
            phi[j][l] = sp.fs[j][l] - phi[j][l];
        }
    }
    for i in 0..D {
        for j in 0..D {
            for l in 0..W {
                a[i][l] += sp.g[i][j][l] * phi[j][l];
            }
        }
    }
    a
}

/// One classical RK4 step of size h = 1/M of a multi-coordinate block (shader
/// `sys_rk4_step`): coordinates `x`, rates `u` (row 0 is x_d).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn sys_rk4_step<T: Real, const S: usize, const D: usize, const W: usize>(
    x: &mut [[T; W]; MAX_DOF],
    u: &mut [[T; W]; MAX_DOF],
    nodes: [&[T]; 3],
    p: &BlockParams<T, W>,
    sp: &BlockSystem<T, W>,
    h: T,
    sixth: T,
) {
    let two = T::from_f64(2.0);
    let half = h * T::from_f64(0.5);
    let stage = |x0: &[[T; W]; MAX_DOF], dx: &[[T; W]; MAX_DOF], du: &[[T; W]; MAX_DOF], c: T| {
        let mut xs = [[T::ZERO; W]; MAX_DOF];
        let mut us = [[T::ZERO; W]; MAX_DOF];
        for e in 0..D {
            for l in 0..W {
                xs[e][l] = x0[e][l] + c * dx[e][l];
                us[e][l] = u[e][l] + c * du[e][l];
            }
        }
        (xs, us)
    };
    let a1 = sys_accel::<T, S, D, W>(x, u, nodes[0], p, sp);
    let (x2, u2) = stage(x, u, &a1, half);
    let a2 = sys_accel::<T, S, D, W>(&x2, &u2, nodes[1], p, sp);
    let (x3, u3) = stage(x, &u2, &a2, half);
    let a3 = sys_accel::<T, S, D, W>(&x3, &u3, nodes[1], p, sp);
    let (x4, u4) = stage(x, &u3, &a3, h);
    let a4 = sys_accel::<T, S, D, W>(&x4, &u4, nodes[2], p, sp);
    for e in 0..D {
        for l in 0..W {
            x[e][l] += sixth * (u[e][l] + two * (u2[e][l] + u3[e][l]) + u4[e][l]);
            u[e][l] += sixth * (a1[e][l] + two * (a2[e][l] + a3[e][l]) + a4[e][l]);
        }
    }
}

/// Initial state of a multi-coordinate lane's extra coordinates.
pub fn initial_system_state<T: Real>(p: &SystemParams<T>) -> SystemState<T> {
    SystemState {
        coord: p.coord0,
        rate: p.rate0,
        ..Default::default()
    }
}

/// Elastic tooth force Σ κ_j g(u_j) of every lane at one table node (shader `tooth_force`).
#[inline(always)]
pub fn tooth_force<T: Real, const S: usize, const W: usize>(
    q: &[T; W],
    node: &[T],
    p: &BlockParams<T, W>,
) -> [T; W] {
    let c = node[NODE_COS];
    let mut out = [T::ZERO; W];
    for l in 0..W {
        let base = q[l] + p.ste[l] * c;
        let mut f = T::ZERO;
        for j in 0..S {
            f += node[NODE_KAPPA + j] * backlash(base + node[NODE_GAP + j], p.d[l]);
        }
        out[l] = f;
    }
    out
}

/// Acceleration q'' of every lane at one table node (shader `accel`).
#[inline(always)]
fn accel<T: Real, const S: usize, const W: usize>(
    q: &[T; W],
    v: &[T; W],
    node: &[T],
    p: &BlockParams<T, W>,
) -> [T; W] {
    // The force sum and the acceleration in one loop over the lanes (vectorises best).
    let c = node[NODE_COS];
    let mut out = [T::ZERO; W];
    for l in 0..W {
        let base = q[l] + p.ste[l] * c;
        let mut f = T::ZERO;
        for j in 0..S {
            f += node[NODE_KAPPA + j] * backlash(base + node[NODE_GAP + j], p.d[l]);
        }
        out[l] = p.a[l] * (p.f[l] - f) - p.b[l] * v[l];
    }
    out
}

/// Elastic tooth force Σ κ_j g(u_j) \[µm of k_m deflection\] and contact state at one node
/// (shader `observe`).
#[inline(always)]
pub fn observe<T: Real, const S: usize, const W: usize>(
    q: &[T; W],
    node: &[T],
    p: &BlockParams<T, W>,
) -> ([T; W], [u32; W]) {
    let c = node[NODE_COS];
    let mut force = [T::ZERO; W];
    let mut state = [0u32; W];
    for l in 0..W {
        let base = q[l] + p.ste[l] * c;
        let mut f = T::ZERO;
        let mut drive = false;
        let mut back = false;
        for j in 0..S {
            let u = base + node[NODE_GAP + j];
            f += node[NODE_KAPPA + j] * backlash(u, p.d[l]);
            let on = node[NODE_KAPPA + j] > T::ZERO;
            drive |= on & (u > T::ZERO);
            back |= on & (u < -p.d[l]);
        }
        force[l] = f;
        state[l] = if drive {
            contact::DRIVE
        } else if back {
            contact::BACK
        } else {
            contact::SEPARATED
        };
    }
    (force, state)
}

/// One classical RK4 step of size h = 1/M for every lane of the block, given the tooth force
/// at the step's start `f1` (shader `rk4_step_from`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_step_from<T: Real, const S: usize, const W: usize>(
    q: &mut [T; W],
    v: &mut [T; W],
    f1: &[T; W],
    nodes: [&[T]; 3],
    p: &BlockParams<T, W>,
    h: T,
    sixth: T,
) {
    let two = T::from_f64(2.0);
    let half = h * T::from_f64(0.5);
    let a1: [T; W] = std::array::from_fn(|l| p.a[l] * (p.f[l] - f1[l]) - p.b[l] * v[l]);
    let q2: [T; W] = std::array::from_fn(|l| q[l] + half * v[l]);
    let v2: [T; W] = std::array::from_fn(|l| v[l] + half * a1[l]);
    let a2 = accel::<T, S, W>(&q2, &v2, nodes[1], p);
    let q3: [T; W] = std::array::from_fn(|l| q[l] + half * v2[l]);
    let v3: [T; W] = std::array::from_fn(|l| v[l] + half * a2[l]);
    let a3 = accel::<T, S, W>(&q3, &v3, nodes[1], p);
    let q4: [T; W] = std::array::from_fn(|l| q[l] + h * v3[l]);
    let v4: [T; W] = std::array::from_fn(|l| v[l] + h * a3[l]);
    let a4 = accel::<T, S, W>(&q4, &v4, nodes[2], p);
    for l in 0..W {
        q[l] += sixth * (v[l] + two * (v2[l] + v3[l]) + v4[l]);
        v[l] += sixth * (a1[l] + two * (a2[l] + a3[l]) + a4[l]);
    }
}

/// One classical RK4 step of size h = 1/M for every lane of the block (shader `rk4_step`).
#[inline(always)]
pub fn rk4_step<T: Real, const S: usize, const W: usize>(
    q: &mut [T; W],
    v: &mut [T; W],
    nodes: [&[T]; 3],
    p: &BlockParams<T, W>,
    h: T,
    sixth: T,
) {
    let f1 = tooth_force::<T, S, W>(q, nodes[0], p);
    rk4_step_from::<T, S, W>(q, v, &f1, nodes, p, h, sixth);
}

/// The RK4 step h = 1/M and h/6 in `T`, rounded as the host rounds the shader's uniforms.
#[inline(always)]
pub fn step_sizes<T: Real>(steps_per_mesh: u32) -> (T, T) {
    let h = T::ONE / T::from_f64(steps_per_mesh as f64);
    (h, h / T::from_f64(6.0))
}

/// Node `n` of a kernel table (2M + 1 nodes).
#[inline(always)]
pub fn node<T>(table: &[T], n: usize) -> &[T] {
    &table[n * NODE_STRIDE..(n + 1) * NODE_STRIDE]
}

/// The three nodes read by a step at phase index `ph` (phases ph/M, (ph+½)/M, (ph+1)/M) of a
/// kernel table of 2M + 1 nodes: 2ph, 2ph + 1, 2ph + 2, never wrapping.
#[inline(always)]
pub fn step_nodes<T>(table: &[T], ph: u32) -> [&[T]; 3] {
    let n0 = 2 * ph as usize;
    [node(table, n0), node(table, n0 + 1), node(table, n0 + 2)]
}

/// Kahan-compensated `sum += x`.
#[inline(always)]
pub fn kahan_add<T: Real>(sum: &mut T, comp: &mut T, x: T) {
    let y = x - *comp;
    let t = *sum + y;
    *comp = (t - *sum) - y;
    *sum = t;
}

/// Starts the record window of one lane at its current state (the shader's inline block).
#[inline(always)]
pub fn begin_window<T: Real>(s: &mut LaneState<T>, q: T, force: T, state: u32) {
    s.shift = q;
    s.min_um = q;
    s.max_um = q;
    s.max_force = force;
    s.contact = state;
    s.cyc_sum = T::ZERO;
    s.cyc_sumsq = T::ZERO;
    s.n_separated = 0;
    s.n_back = 0;
    s.n_impacts = 0;
    // The ring is not cleared: only its last `poincare` entries are ever read.
    s.maxdiff = [T::ZERO; MAX_PERIOD];
    s.fourier = [T::ZERO; FOURIER_SUMS];
    s.fourier_c = [T::ZERO; FOURIER_SUMS];
    s.cyc_fourier = [T::ZERO; FOURIER_SUMS];
    s.ring[0] = q;
    s.poincare = 1;
}

/// The phasors (cos, sin)(2πkτ) of the step ending at phase j/M, for the orders
/// k = 0.5, 1, 2, 3, 4 (`SPECTRUM_ORDERS`), without the half order's cycle sign, from the
/// exact half-order phasor (c, s) = (cos πj/M, sin πj/M) read from the step's end and mid
/// nodes: the integer orders are its powers (shader `order_phasors`).
#[inline(always)]
pub fn order_phasors<T: Real>(c: T, s: T) -> [T; FOURIER_SUMS] {
    let two = T::from_f64(2.0);
    let (c1, s1) = (c * c - s * s, two * c * s);
    let (c2, s2) = (c1 * c1 - s1 * s1, two * c1 * s1);
    let (c3, s3) = (c1 * c2 - s1 * s2, c1 * s2 + s1 * c2);
    let (c4, s4) = (c2 * c2 - s2 * s2, two * c2 * s2);
    [c, s, c1, s1, c2, s2, c3, s3, c4, s4]
}

/// Steps buffered between two folds of the Fourier sums on the CPU.
const FOURIER_BATCH: usize = 32;

/// Adds the buffered steps' x_d − shift times the order phasors to the cycle's Fourier sums,
/// step by step in order (the same additions, in the same order, as one step at a time).
#[inline(always)]
fn fourier_flush<T: Real, const W: usize>(
    cyc_f: &mut [[T; W]; FOURIER_SUMS],
    x: &[[T; W]; FOURIER_BATCH],
    cs: &[[T; 2]; FOURIER_BATCH],
    n: usize,
) {
    for s in 0..n {
        let z = order_phasors(cs[s][0], cs[s][1]);
        for i in 0..FOURIER_SUMS {
            for l in 0..W {
                cyc_f[i][l] += x[s][l] * z[i];
            }
        }
    }
}

/// End of a mesh cycle inside the record window (shader `end_cycle`): fold the cycle sums into
/// the totals and take a Poincaré sample.
#[inline(always)]
pub fn end_cycle<T: Real>(
    s: &mut LaneState<T>,
    q: T,
    cyc_sum: T,
    cyc_sumsq: T,
    cyc_fourier: &[T; FOURIER_SUMS],
) {
    kahan_add(&mut s.sum, &mut s.sum_c, cyc_sum);
    kahan_add(&mut s.sumsq, &mut s.sumsq_c, cyc_sumsq);
    let pc = s.poincare as usize;
    // Cycle n = pc − 1 of the window: the half order's phasor carries (−1)^n.
    let sign = if pc % 2 == 0 { -T::ONE } else { T::ONE };
    for (i, &c) in cyc_fourier.iter().enumerate() {
        let x = if i < 2 { sign * c } else { c };
        kahan_add(&mut s.fourier[i], &mut s.fourier_c[i], x);
    }
    for p in 1..=MAX_PERIOD {
        if pc >= p {
            let d = (q - s.ring[(pc - p) % POINCARE_RING]).abs2();
            s.maxdiff[p - 1] = s.maxdiff[p - 1].max2(d);
        }
    }
    s.ring[pc % POINCARE_RING] = q;
    s.poincare += 1;
}

/// The lane's divergence limit on |x_d| \[µm\] (shader `divergence_limit`):
/// [`DIVERGED_SCALES`] × max(|F_n/k_m|, |δ|, |A|, [`DIVERGED_FLOOR_UM`]).
#[inline(always)]
pub fn divergence_limit<T: Real>(p: &LaneParams<T>) -> T {
    let s = p.load_um.abs2().max2(p.backlash_um.abs2()).max2(
        p.ste_amplitude_um
            .abs2()
            .max2(T::from_f64(DIVERGED_FLOOR_UM)),
    );
    T::from_f64(DIVERGED_SCALES) * s
}

/// True unless q and v are finite and in the lane's range (shader `diverged`): |q| < `limit`
/// ([`divergence_limit`]) and |v| < 1e3·`limit`. The finiteness test is explicit, as in the
/// shader, where compilers may assume comparisons never see NaN.
#[inline(always)]
pub fn diverged<T: Real>(q: T, v: T, limit: T) -> bool {
    !(q.is_finite2() & v.is_finite2())
        | !((q.abs2() < limit) & (v.abs2() < limit * T::from_f64(1e3)))
}

/// Flags the lanes whose state left the physical range (per mesh cycle; kept out of line so
/// the step loops keep their registers).
#[inline(never)]
fn flag_diverged<T: Real, const W: usize>(
    lanes: &mut [LaneState<T>],
    q: &[T; W],
    v: &[T; W],
    limit: &[T; W],
) {
    for l in 0..W {
        if diverged(q[l], v[l], limit[l]) {
            lanes[l].status = status::DIVERGED;
        }
    }
}

/// [`end_cycle`] for every lane of a block, resetting the cycle sums (out of line, as above).
#[inline(never)]
fn end_cycles<T: Real, const W: usize>(
    lanes: &mut [LaneState<T>],
    q: &[T; W],
    cyc_sum: &mut [T; W],
    cyc_sumsq: &mut [T; W],
    cyc_f: &mut [[T; W]; FOURIER_SUMS],
) {
    for l in 0..W {
        let cf: [T; FOURIER_SUMS] = std::array::from_fn(|i| cyc_f[i][l]);
        end_cycle(&mut lanes[l], q[l], cyc_sum[l], cyc_sumsq[l], &cf);
        cyc_sum[l] = T::ZERO;
        cyc_sumsq[l] = T::ZERO;
        for c in cyc_f.iter_mut() {
            c[l] = T::ZERO;
        }
    }
}

/// Initial state of a lane (before any step).
pub fn initial_state<T: Real>(p: &LaneParams<T>) -> LaneState<T> {
    LaneState {
        q: p.dte0_um,
        v: p.velocity0,
        contact: contact::DRIVE,
        ..Default::default()
    }
}

/// Advances a block of W lanes (same table, `table` = that pair's kernel table of 2M + 1
/// nodes) from global step `k_begin` to `k_end`, accumulating the record-window metrics on the
/// fly. No allocation. The structure of the shader's `integrate`. With D > 1 the lanes carry a
/// lumped system: `sys` holds their extra coordinates and `sp` their parameters (unused, and
/// `sys` may be empty, for D = 1).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn advance<T: Real, const S: usize, const D: usize, const W: usize>(
    lanes: &mut [LaneState<T>],
    params: &[LaneParams<T>],
    (sys, sp): (&mut [SystemState<T>], &BlockSystem<T, W>),
    table: &[T],
    steps_per_mesh: u32,
    record_begin: u32,
    k_begin: u32,
    k_end: u32,
) {
    debug_assert!(lanes.len() == W && params.len() == W);
    debug_assert!(D == 1 || sys.len() == W);
    debug_assert!(table.len() >= (2 * steps_per_mesh as usize + 1) * NODE_STRIDE);
    let m = steps_per_mesh;
    let p = BlockParams::<T, W>::new(params);
    let (h, sixth) = step_sizes::<T>(m);
    let mut q: [T; W] = std::array::from_fn(|l| lanes[l].q);
    let mut v: [T; W] = std::array::from_fn(|l| lanes[l].v);
    let limit: [T; W] = std::array::from_fn(|l| divergence_limit(&params[l]));
    // The system's coordinates (row 0 mirrors q, v) and element-force extremes (D > 1).
    let mut xs = [[T::ZERO; W]; MAX_DOF];
    let mut us = [[T::ZERO; W]; MAX_DOF];
    let mut fmin = [[T::ZERO; W]; MAX_DOF];
    let mut fmax = [[T::ZERO; W]; MAX_DOF];
    if D > 1 {
        for e in 1..D {
            for l in 0..W {
                (xs[e][l], us[e][l]) = (sys[l].coord[e], sys[l].rate[e]);
                (fmin[e][l], fmax[e][l]) = (sys[l].force_min[e], sys[l].force_max[e]);
            }
        }
    }
    // One step of every lane of the block (the SDOF's own code for D = 1).
    let step = |q: &mut [T; W],
                v: &mut [T; W],
                xs: &mut [[T; W]; MAX_DOF],
                us: &mut [[T; W]; MAX_DOF],
                nodes: [&[T]; 3]| {
        xs[0] = *q;
        us[0] = *v;
        sys_rk4_step::<T, S, D, W>(xs, us, nodes, &p, sp, h, sixth);
        *q = xs[0];
        *v = us[0];
    };
    let store = |sys: &mut [SystemState<T>],
                 xs: &[[T; W]; MAX_DOF],
                 us: &[[T; W]; MAX_DOF],
                 fmin: &[[T; W]; MAX_DOF],
                 fmax: &[[T; W]; MAX_DOF]| {
        if D > 1 {
            for e in 1..D {
                for l in 0..W {
                    (sys[l].coord[e], sys[l].rate[e]) = (xs[e][l], us[e][l]);
                    (sys[l].force_min[e], sys[l].force_max[e]) = (fmin[e][l], fmax[e][l]);
                }
            }
        }
    };

    let mut k = k_begin;
    let mut ph = k % m;

    // Transient steps of this call (before the record window): no observation.
    let k_mid = k_end.min(k.max(record_begin));
    while k < k_mid {
        let seg = (k_mid - k).min(m - ph); // up to the end of this mesh cycle
        for _ in 0..seg {
            if D == 1 {
                rk4_step::<T, S, W>(&mut q, &mut v, step_nodes(table, ph), &p, h, sixth);
            } else {
                step(&mut q, &mut v, &mut xs, &mut us, step_nodes(table, ph));
            }
            ph += 1;
        }
        k += seg;
        if ph == m {
            ph = 0;
            flag_diverged(lanes, &q, &v, &limit);
        }
    }

    // Start of the record window, observed at the step's first node.
    if record_begin >= k_begin && record_begin < k_end {
        let (f, st) = observe::<T, S, W>(&q, node(table, 2 * ph as usize), &p);
        for l in 0..W {
            begin_window(&mut lanes[l], q[l], f[l], st[l]);
        }
        if D > 1 {
            sp.elastic_forces::<D>(&xs, &mut fmin);
            fmax = fmin;
        }
    }
    if k >= k_end {
        for l in 0..W {
            (lanes[l].q, lanes[l].v) = (q[l], v[l]);
        }
        store(sys, &xs, &us, &fmin, &fmax);
        return;
    }

    // Recorded steps: accumulate the metrics on the fly; fold them at every cycle end.
    let mut cyc_sum: [T; W] = std::array::from_fn(|l| lanes[l].cyc_sum);
    let mut cyc_sumsq: [T; W] = std::array::from_fn(|l| lanes[l].cyc_sumsq);
    let mut mn: [T; W] = std::array::from_fn(|l| lanes[l].min_um);
    let mut mx: [T; W] = std::array::from_fn(|l| lanes[l].max_um);
    let mut mf: [T; W] = std::array::from_fn(|l| lanes[l].max_force);
    let mut n_sep: [u32; W] = std::array::from_fn(|l| lanes[l].n_separated);
    let mut n_back: [u32; W] = std::array::from_fn(|l| lanes[l].n_back);
    let mut n_imp: [u32; W] = std::array::from_fn(|l| lanes[l].n_impacts);
    let mut prev: [u32; W] = std::array::from_fn(|l| lanes[l].contact);
    let shift: [T; W] = std::array::from_fn(|l| lanes[l].shift);
    // Structure of arrays (sum i of every lane contiguous), so the per-step sums vectorise.
    let mut cyc_f: [[T; W]; FOURIER_SUMS] =
        std::array::from_fn(|i| std::array::from_fn(|l| lanes[l].cyc_fourier[i]));
    let mut fb_x = [[T::ZERO; W]; FOURIER_BATCH];
    let mut fb_cs = [[T::ZERO; 2]; FOURIER_BATCH];
    let mut nb = 0;
    let mut f_now = tooth_force::<T, S, W>(&q, node(table, 2 * ph as usize), &p);
    while k < k_end {
        let seg = (k_end - k).min(m - ph);
        for _ in 0..seg {
            let nodes = step_nodes(table, ph);
            if D == 1 {
                rk4_step_from::<T, S, W>(&mut q, &mut v, &f_now, nodes, &p, h, sixth);
            } else {
                step(&mut q, &mut v, &mut xs, &mut us, nodes);
                let mut fe = [[T::ZERO; W]; MAX_DOF];
                sp.elastic_forces::<D>(&xs, &mut fe);
                for e in 1..D {
                    for l in 0..W {
                        fmin[e][l] = fmin[e][l].min2(fe[e][l]);
                        fmax[e][l] = fmax[e][l].max2(fe[e][l]);
                    }
                }
            }
            ph += 1;
            let (f, st) = observe::<T, S, W>(&q, nodes[2], &p);
            f_now = f;
            // The Fourier sums are folded in batches (`fourier_flush`), outside this loop:
            // their 10·W accumulators would not fit the registers beside the RK4 state.
            fb_x[nb] = std::array::from_fn(|l| q[l] - shift[l]);
            fb_cs[nb] = [nodes[2][NODE_TRIG], nodes[1][NODE_TRIG]];
            nb += 1;
            if nb == FOURIER_BATCH {
                fourier_flush(&mut cyc_f, &fb_x, &fb_cs, nb);
                nb = 0;
            }
            for l in 0..W {
                let x = q[l] - shift[l];
                cyc_sum[l] += x;
                cyc_sumsq[l] += x * x;

                mn[l] = mn[l].min2(q[l]);
                mx[l] = mx[l].max2(q[l]);
                mf[l] = mf[l].max2(f[l]);
                n_sep[l] += (st[l] == contact::SEPARATED) as u32;
                n_back[l] += (st[l] == contact::BACK) as u32;
                // An impact is an entry into flank contact from another state: from separation,
                // or straight from the other flank when δ is crossed within one step.
                n_imp[l] += (st[l] != prev[l] && st[l] != contact::SEPARATED) as u32;
                prev[l] = st[l];
            }
        }
        k += seg;
        fourier_flush(&mut cyc_f, &fb_x, &fb_cs, nb);
        nb = 0;
        if ph == m {
            ph = 0;
            end_cycles(lanes, &q, &mut cyc_sum, &mut cyc_sumsq, &mut cyc_f);
            flag_diverged(lanes, &q, &v, &limit);
        }
    }
    for l in 0..W {
        let s = &mut lanes[l];
        (s.q, s.v) = (q[l], v[l]);
        (s.cyc_sum, s.cyc_sumsq) = (cyc_sum[l], cyc_sumsq[l]);
        s.cyc_fourier = std::array::from_fn(|i| cyc_f[i][l]);
        (s.min_um, s.max_um, s.max_force) = (mn[l], mx[l], mf[l]);
        (s.n_separated, s.n_back, s.n_impacts, s.contact) =
            (n_sep[l], n_back[l], n_imp[l], prev[l]);
    }
    store(sys, &xs, &us, &fmin, &fmax);
}
