//! The RK4 kernel of the seed paper's equation of motion, written once, generic over the vector
//! type `V` ([`Vector`]: f64 or f32 lanes in an AVX2 register, an array, or one scalar), the
//! number of tooth-pair slots `S`, the coordinate count `D` and the vectors per block `G`: a
//! block of G × `V::LANES` lanes shares the stiffness phase and steps together; each stage is
//! computed for the block's G vectors side by side, so G independent dependency chains cover
//! the arithmetic latency.
//!
//! [`advance`] has the structure of `shaders/rk4.wgsl`'s `integrate` (one lane there): the same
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
//! whose code path D = 1 keeps unchanged). The drive chain's Ĝ is an arrowhead (the mesh row
//! and column and the diagonal: elements other than the mesh share no physical coordinate), and
//! a block whose lanes all have that pattern skips the exact zeros (13 of 25 products at D = 5);
//! adding an exact zero to a sum that starts at +0 changes no bit, so both paths give the same
//! numbers.
//!
//! The spectrum sums are a compile-time group (`SPEC`): a run that reports no order
//! amplitudes does not integrate them (see `MetricGroups`).

use super::real::Real;
use super::simd::Vector;
use crate::model::layout::{
    contact, status, LaneParams, LaneState, SystemParams, SystemState, DIVERGED_FLOOR_UM,
    DIVERGED_SCALES, FOURIER_SUMS, FRICTION_SUMS, MAX_DOF, MAX_PERIOD, NODE_COS, NODE_GAP,
    NODE_KAPPA, NODE_STRIDE, NODE_TRIG, POINCARE_RING,
};
use crate::model::spectrum::{phasor_power, SpectrumOrders, PHASOR_POWERS};

/// The backlash law g(u) for total backlash δ ≥ 0, branch-free.
#[inline(always)]
pub fn backlash<V: Vector>(u: V, delta: V) -> V {
    let zero = V::splat(V::T::ZERO);
    u.max(zero) + (u + delta).min(zero)
}

/// The clearance law g_h(u) = max(u − h, 0) + min(u + h, 0) (h ≥ 0 half the clearance; h = 0
/// gives u exactly), branch-free.
#[inline(always)]
pub fn dead_zone<V: Vector>(u: V, h: V) -> V {
    let zero = V::splat(V::T::ZERO);
    (u - h).max(zero) + (u + h).min(zero)
}

/// Lane parameters of a block of G vectors (lane `g · V::LANES + i` is lane i of vector g).
#[derive(Clone, Copy)]
pub struct BlockParams<V, const G: usize> {
    a: [V; G],
    b: [V; G],
    f: [V; G],
    d: [V; G],
    neg_d: [V; G],
    ste: [V; G],
    /// Friction (issue 23): μ tan α_wt and μ (w1 − w2/u).
    fr_sign: [V; G],
    fr_slide: [V; G],
}

/// Gathers field `f` of G × `V::LANES` lanes into vectors.
#[inline(always)]
fn gather<V: Vector, P, const G: usize>(p: &[P], f: impl Fn(&P) -> V::T) -> [V; G] {
    std::array::from_fn(|g| V::from_fn(|i| f(&p[g * V::LANES + i])))
}

impl<V: Vector, const G: usize> BlockParams<V, G> {
    /// Gathers G × `V::LANES` lanes' parameters.
    #[inline(always)]
    pub fn new(p: &[LaneParams<V::T>]) -> Self {
        debug_assert!(p.len() == G * V::LANES);
        Self {
            a: gather(p, |l| l.stiffness_gain),
            b: gather(p, |l| l.damping_gain),
            f: gather(p, |l| l.load_um),
            d: gather(p, |l| l.backlash_um),
            neg_d: gather(p, |l| -l.backlash_um),
            ste: gather(p, |l| l.ste_amplitude_um),
            fr_sign: gather(p, |l| l.friction_sign_gain),
            fr_slide: gather(p, |l| l.friction_slide_gain),
        }
    }
}

/// A block's system parameters (coordinates past D unused).
#[derive(Clone, Copy)]
pub struct BlockSystem<V, const G: usize> {
    g: [[[V; G]; MAX_DOF]; MAX_DOF],
    k: [[V; G]; MAX_DOF],
    c: [[V; G]; MAX_DOF],
    fs: [[V; G]; MAX_DOF],
    h: [[V; G]; MAX_DOF],
    /// Every lane's Ĝ is zero off the first row, the first column and the diagonal.
    arrow: bool,
}

impl<V: Vector, const G: usize> BlockSystem<V, G> {
    /// Gathers G × `V::LANES` lanes' system parameters.
    pub fn new(p: &[SystemParams<V::T>]) -> Self {
        let f = |a: fn(&SystemParams<V::T>) -> &[V::T; MAX_DOF]| -> [[V; G]; MAX_DOF] {
            std::array::from_fn(|e| gather(p, |s| a(s)[e]))
        };
        let arrow = p.iter().all(|s| {
            (1..MAX_DOF)
                .all(|i| (1..MAX_DOF).all(|j| i == j || s.gain[i * MAX_DOF + j] == V::T::ZERO))
        });
        Self {
            g: std::array::from_fn(|i| {
                std::array::from_fn(|j| gather(p, |s| s.gain[i * MAX_DOF + j]))
            }),
            k: f(|p| &p.stiffness),
            c: f(|p| &p.damping),
            fs: f(|p| &p.static_force),
            h: f(|p| &p.clearance),
            arrow,
        }
    }

    /// Elastic element forces k̂_e g_h(ρ_e) of coordinates 1..D (entry 0 untouched): what the
    /// record window's extremes track (a bearing's contact state is its sign, exactly 0 in the
    /// clearance).
    #[inline(always)]
    fn elastic_forces<const D: usize>(&self, x: &[[V; G]; MAX_DOF], out: &mut [[V; G]; MAX_DOF]) {
        for e in 1..D {
            for g in 0..G {
                out[e][g] = self.k[e][g] * dead_zone(x[e][g], self.h[e][g]);
            }
        }
    }
}

/// Accelerations ρ'' of every coordinate of every lane at one table node (shader
/// `sys_accel`).
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn sys_accel<V: Vector, const S: usize, const D: usize, const G: usize>(
    x: &[[V; G]; MAX_DOF],
    u: &[[V; G]; MAX_DOF],
    node: &[V::T],
    p: &BlockParams<V, G>,
    sp: &BlockSystem<V, G>,
) -> [[V; G]; MAX_DOF] {
    let zero = V::splat(V::T::ZERO);
    let mut phi = [[zero; G]; MAX_DOF];
    let f = tooth_force::<V, S, G>(&x[0], node, p);
    for g in 0..G {
        phi[0][g] = f[g] + sp.c[0][g] * u[0][g];
    }
    sp.elastic_forces::<D>(x, &mut phi);
    for e in 1..D {
        for g in 0..G {
            phi[e][g] = phi[e][g] + sp.c[e][g] * u[e][g];
        }
    }
    for j in 0..D {
        for g in 0..G {
            phi[j][g] = sp.fs[j][g] - phi[j][g];
        }
    }
    let mut a = [[zero; G]; MAX_DOF];
    if sp.arrow {
        for j in 0..D {
            for g in 0..G {
                a[0][g] = a[0][g] + sp.g[0][j][g] * phi[j][g];
            }
        }
        for i in 1..D {
            for g in 0..G {
                a[i][g] = (zero + sp.g[i][0][g] * phi[0][g]) + sp.g[i][i][g] * phi[i][g];
            }
        }
    } else {
        for i in 0..D {
            for j in 0..D {
                for g in 0..G {
                    a[i][g] = a[i][g] + sp.g[i][j][g] * phi[j][g];
                }
            }
        }
    }
    a
}

/// An RK4 stage state of a multi-coordinate block: x0 + c·dx, u0 + c·du.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn sys_stage<V: Vector, const D: usize, const G: usize>(
    x0: &[[V; G]; MAX_DOF],
    u0: &[[V; G]; MAX_DOF],
    dx: &[[V; G]; MAX_DOF],
    du: &[[V; G]; MAX_DOF],
    c: V,
) -> ([[V; G]; MAX_DOF], [[V; G]; MAX_DOF]) {
    let (mut xs, mut us) = (*x0, *u0);
    for e in 0..D {
        for g in 0..G {
            xs[e][g] = x0[e][g] + c * dx[e][g];
            us[e][g] = u0[e][g] + c * du[e][g];
        }
    }
    (xs, us)
}

/// One classical RK4 step of size h = 1/M of a multi-coordinate block (shader
/// `sys_rk4_step`): coordinates `x`, rates `u` (row 0 is x_d).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn sys_rk4_step<V: Vector, const S: usize, const D: usize, const G: usize>(
    x: &mut [[V; G]; MAX_DOF],
    u: &mut [[V; G]; MAX_DOF],
    nodes: [&[V::T]; 3],
    p: &BlockParams<V, G>,
    sp: &BlockSystem<V, G>,
    h: V::T,
    sixth: V::T,
) {
    let two = V::splat(V::T::from_f64(2.0));
    let half = V::splat(h * V::T::from_f64(0.5));
    let (hv, sixth) = (V::splat(h), V::splat(sixth));
    let a1 = sys_accel::<V, S, D, G>(x, u, nodes[0], p, sp);
    let (x2, u2) = sys_stage::<V, D, G>(x, u, u, &a1, half);
    let a2 = sys_accel::<V, S, D, G>(&x2, &u2, nodes[1], p, sp);
    let (x3, u3) = sys_stage::<V, D, G>(x, u, &u2, &a2, half);
    let a3 = sys_accel::<V, S, D, G>(&x3, &u3, nodes[1], p, sp);
    let (x4, u4) = sys_stage::<V, D, G>(x, u, &u3, &a3, hv);
    let a4 = sys_accel::<V, S, D, G>(&x4, &u4, nodes[2], p, sp);
    for e in 0..D {
        for g in 0..G {
            x[e][g] = x[e][g] + sixth * (u[e][g] + two * (u2[e][g] + u3[e][g]) + u4[e][g]);
            u[e][g] = u[e][g] + sixth * (a1[e][g] + two * (a2[e][g] + a3[e][g]) + a4[e][g]);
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
pub fn tooth_force<V: Vector, const S: usize, const G: usize>(
    q: &[V; G],
    node: &[V::T],
    p: &BlockParams<V, G>,
) -> [V; G] {
    let zero = V::splat(V::T::ZERO);
    let c = V::splat(node[NODE_COS]);
    let mut out = [zero; G];
    for g in 0..G {
        let base = q[g] + p.ste[g] * c;
        let mut f = zero;
        for j in 0..S {
            f = f + V::splat(node[NODE_KAPPA + j])
                * backlash(base + V::splat(node[NODE_GAP + j]), p.d[g]);
        }
        out[g] = f;
    }
    out
}

/// Acceleration q'' of every lane at one table node (shader `accel`).
#[inline(always)]
fn accel<V: Vector, const S: usize, const G: usize>(
    q: &[V; G],
    v: &[V; G],
    node: &[V::T],
    p: &BlockParams<V, G>,
) -> [V; G] {
    let mut a = tooth_force::<V, S, G>(q, node, p);
    for g in 0..G {
        a[g] = p.a[g] * (p.f[g] - a[g]) - p.b[g] * v[g];
    }
    a
}

/// A contact code ([`contact`]) as a lane value.
#[inline(always)]
fn code<V: Vector>(c: u32) -> V {
    V::splat(V::T::from_f64(c as f64))
}

/// Elastic tooth force Σ κ_j g(u_j) \[µm of k_m deflection\] and contact state (a [`contact`]
/// code, as a lane value) at one node (shader `observe`).
#[inline(always)]
pub fn observe<V: Vector, const S: usize, const G: usize>(
    q: &[V; G],
    node: &[V::T],
    p: &BlockParams<V, G>,
) -> ([V; G], [V; G]) {
    let zero = V::splat(V::T::ZERO);
    let c = V::splat(node[NODE_COS]);
    let mut force = [zero; G];
    let mut state = [zero; G];
    for g in 0..G {
        let base = q[g] + p.ste[g] * c;
        let mut f = zero;
        let mut drive = V::none();
        let mut back = V::none();
        for j in 0..S {
            let u = base + V::splat(node[NODE_GAP + j]);
            f = f + V::splat(node[NODE_KAPPA + j]) * backlash(u, p.d[g]);
            // A slot without a tooth pair (κ = 0) touches nothing: a scalar test of the node.
            if node[NODE_KAPPA + j] > V::T::ZERO {
                drive = V::or(drive, u.gt(zero));
                back = V::or(back, u.lt(p.neg_d[g]));
            }
        }
        force[g] = f;
        state[g] = V::select(
            drive,
            code(contact::DRIVE),
            V::select(back, code(contact::BACK), code(contact::SEPARATED)),
        );
    }
    (force, state)
}

/// One classical RK4 step of size h = 1/M for every lane of the block, given the tooth force
/// at the step's start `f1` (shader `rk4_step_from`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_step_from<V: Vector, const S: usize, const G: usize>(
    q: &mut [V; G],
    v: &mut [V; G],
    f1: &[V; G],
    nodes: [&[V::T]; 3],
    p: &BlockParams<V, G>,
    h: V::T,
    sixth: V::T,
) {
    let two = V::splat(V::T::from_f64(2.0));
    let half = V::splat(h * V::T::from_f64(0.5));
    let (h, sixth) = (V::splat(h), V::splat(sixth));
    let (mut a1, mut q2, mut v2) = (*f1, *q, *v);
    for g in 0..G {
        a1[g] = p.a[g] * (p.f[g] - f1[g]) - p.b[g] * v[g];
        q2[g] = q[g] + half * v[g];
        v2[g] = v[g] + half * a1[g];
    }
    let a2 = accel::<V, S, G>(&q2, &v2, nodes[1], p);
    let (mut q3, mut v3) = (*q, *v);
    for g in 0..G {
        q3[g] = q[g] + half * v2[g];
        v3[g] = v[g] + half * a2[g];
    }
    let a3 = accel::<V, S, G>(&q3, &v3, nodes[1], p);
    let (mut q4, mut v4) = (*q, *v);
    for g in 0..G {
        q4[g] = q[g] + h * v3[g];
        v4[g] = v[g] + h * a3[g];
    }
    let a4 = accel::<V, S, G>(&q4, &v4, nodes[2], p);
    for g in 0..G {
        q[g] = q[g] + sixth * (v[g] + two * (v2[g] + v3[g]) + v4[g]);
        v[g] = v[g] + sixth * (a1[g] + two * (a2[g] + a3[g]) + a4[g]);
    }
}

/// One classical RK4 step of size h = 1/M for every lane of the block (shader `rk4_step`).
#[inline(always)]
pub fn rk4_step<V: Vector, const S: usize, const G: usize>(
    q: &mut [V; G],
    v: &mut [V; G],
    nodes: [&[V::T]; 3],
    p: &BlockParams<V, G>,
    h: V::T,
    sixth: V::T,
) {
    let f1 = tooth_force::<V, S, G>(q, nodes[0], p);
    rk4_step_from::<V, S, G>(q, v, &f1, nodes, p, h, sixth);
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
    s.friction = [T::ZERO; FRICTION_SUMS];
    s.cyc_friction = [T::ZERO; FRICTION_SUMS];
    s.ring[0] = q;
    s.poincare = 1;
}

// --- nvh (issue 25): the run's spectrum orders (`SpectrumOrders`) ---
/// The phasors (cos, sin)(2πkτ) of the step ending at phase j/M for the run's orders (in
/// list order, pairs), without the half orders' cycle sign, from the exact half-order phasor
/// (c, s) = (cos πj/M, sin πj/M) read from the step's end and mid nodes: order h/2 is
/// (c + i s)^h by [`phasor_power`] (shader `order_phasors`); for the default orders 0.5, 1, 2,
/// 3, 4 the same operations as before the orders were configurable.
#[inline(always)]
pub fn order_phasors<T: Real>(c: T, s: T, orders: &SpectrumOrders) -> [T; FOURIER_SUMS] {
    let two = T::from_f64(2.0);
    let mut pow = [(c, s); PHASOR_POWERS];
    for e in 1..orders.powers() {
        let (a, b) = pow[e - 1];
        pow[e] = (a * a - b * b, two * a * b);
    }
    let mut z = [T::ZERO; FOURIER_SUMS];
    for (r, &h) in orders.halves().iter().enumerate() {
        (z[2 * r], z[2 * r + 1]) = phasor_power(&pow, h);
    }
    z
}

/// Steps buffered between two folds of the Fourier sums on the CPU.
const FOURIER_BATCH: usize = 32;

/// The phasors of the default orders 0.5, 1, 2, 3, 4 (pairs): [`order_phasors`] for
/// [`SpectrumOrders::DEFAULT`], written out (the same operations; the constant count lets the
/// default path compile to the code it had before the orders were configurable).
#[inline(always)]
pub fn default_order_phasors<T: Real>(c: T, s: T) -> [T; 10] {
    let two = T::from_f64(2.0);
    let (c1, s1) = (c * c - s * s, two * c * s);
    let (c2, s2) = (c1 * c1 - s1 * s1, two * c1 * s1);
    let (c3, s3) = (c1 * c2 - s1 * s2, c1 * s2 + s1 * c2);
    let (c4, s4) = (c2 * c2 - s2 * s2, two * c2 * s2);
    [c, s, c1, s1, c2, s2, c3, s3, c4, s4]
}

/// Adds the buffered steps' x_d − shift times the order phasors to the cycle's Fourier sums,
/// step by step in order for each sum (the same additions, in the same order, as one step at a
/// time), one sum at a time so that its G accumulators stay in registers. The default orders
/// take a path with their count fixed at compile time.
#[inline(always)]
fn fourier_flush<V: Vector, const G: usize>(
    cyc_f: &mut [[V; G]; FOURIER_SUMS],
    x: &[[V; G]; FOURIER_BATCH],
    cs: &[[V::T; 2]; FOURIER_BATCH],
    n: usize,
    orders: &SpectrumOrders,
) {
    if *orders == SpectrumOrders::DEFAULT {
        let mut z = [[V::T::ZERO; 10]; FOURIER_BATCH];
        for s in 0..n {
            z[s] = default_order_phasors(cs[s][0], cs[s][1]);
        }
        fold_sums::<V, G, 10>(cyc_f, x, &z, n, 10);
    } else {
        let mut z = [[V::T::ZERO; FOURIER_SUMS]; FOURIER_BATCH];
        for s in 0..n {
            z[s] = order_phasors(cs[s][0], cs[s][1], orders);
        }
        fold_sums::<V, G, FOURIER_SUMS>(cyc_f, x, &z, n, orders.sums());
    }
}

/// Sums 0..`sums` (≤ N) of [`fourier_flush`] from the phasors `z` of its `n` steps.
#[inline(always)]
fn fold_sums<V: Vector, const G: usize, const N: usize>(
    cyc_f: &mut [[V; G]; FOURIER_SUMS],
    x: &[[V; G]; FOURIER_BATCH],
    z: &[[V::T; N]; FOURIER_BATCH],
    n: usize,
    sums: usize,
) {
    for i in 0..sums.min(N) {
        let mut acc = cyc_f[i];
        for s in 0..n {
            let zi = V::splat(z[s][i]);
            for g in 0..G {
                acc[g] = acc[g] + x[s][g] * zi;
            }
        }
        cyc_f[i] = acc;
    }
}
// --- end nvh ---

/// End of a mesh cycle inside the record window (shader `end_cycle`): fold the cycle sums into
/// the totals and take a Poincaré sample.
#[inline(always)]
pub fn end_cycle<T: Real>(
    s: &mut LaneState<T>,
    q: T,
    cyc_sum: T,
    cyc_sumsq: T,
    (cyc_fourier, orders): (&[T], &SpectrumOrders),
) {
    kahan_add(&mut s.sum, &mut s.sum_c, cyc_sum);
    kahan_add(&mut s.sumsq, &mut s.sumsq_c, cyc_sumsq);
    let pc = s.poincare as usize;
    // Cycle n = pc − 1 of the window: the half orders' phasors carry (−1)^n.
    let sign = if pc % 2 == 0 { -T::ONE } else { T::ONE };
    for (i, &c) in cyc_fourier.iter().enumerate().take(orders.sums()) {
        let x = if orders.halves()[i / 2] % 2 == 1 {
            sign * c
        } else {
            c
        };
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
fn flag_diverged<V: Vector, const G: usize>(
    lanes: &mut [LaneState<V::T>],
    params: &[LaneParams<V::T>],
    q: &[V; G],
    v: &[V; G],
) {
    for (l, s) in lanes.iter_mut().enumerate() {
        let (g, i) = (l / V::LANES, l % V::LANES);
        if diverged(q[g].lane(i), v[g].lane(i), divergence_limit(&params[l])) {
            s.status = status::DIVERGED;
        }
    }
}

/// [`end_cycle`] for every lane of a block, resetting the cycle sums (out of line, as above).
#[inline(never)]
fn end_cycles<V: Vector, const G: usize>(
    lanes: &mut [LaneState<V::T>],
    q: &[V; G],
    cyc_sum: &mut [V; G],
    cyc_sumsq: &mut [V; G],
    cyc_f: &mut [[V; G]; FOURIER_SUMS],
    orders: &SpectrumOrders,
) {
    let zero = V::splat(V::T::ZERO);
    let n = orders.sums();
    for (l, s) in lanes.iter_mut().enumerate() {
        let (g, i) = (l / V::LANES, l % V::LANES);
        let cf: [V::T; FOURIER_SUMS] = std::array::from_fn(|k| cyc_f[k][g].lane(i));
        end_cycle(
            s,
            q[g].lane(i),
            cyc_sum[g].lane(i),
            cyc_sumsq[g].lane(i),
            (&cf[..n], orders),
        );
    }
    *cyc_sum = [zero; G];
    *cyc_sumsq = [zero; G];
    for c in cyc_f.iter_mut().take(n) {
        *c = [zero; G];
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

/// A coordinate block: coordinate (or rate) e of vector g.
type Coords<V, const G: usize> = [[V; G]; MAX_DOF];

/// One step of a block with a lumped system: x_d and its rate in `q`, `v`, mirrored into row 0
/// of the coordinates `xs`, rates `us`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sys_step<V: Vector, const S: usize, const D: usize, const G: usize>(
    (q, v): (&mut [V; G], &mut [V; G]),
    (xs, us): (&mut Coords<V, G>, &mut Coords<V, G>),
    nodes: [&[V::T]; 3],
    p: &BlockParams<V, G>,
    sp: &BlockSystem<V, G>,
    h: V::T,
    sixth: V::T,
) {
    xs[0] = *q;
    us[0] = *v;
    sys_rk4_step::<V, S, D, G>(xs, us, nodes, p, sp, h, sixth);
    *q = xs[0];
    *v = us[0];
}

/// Stores a block's x_d, rate and (D > 1) system coordinates, rates and element-force
/// extremes into its lanes.
#[inline(never)]
fn store<V: Vector, const D: usize, const G: usize>(
    lanes: &mut [LaneState<V::T>],
    sys: &mut [SystemState<V::T>],
    (q, v): (&[V; G], &[V; G]),
    (xs, us): (&Coords<V, G>, &Coords<V, G>),
    (fmin, fmax): (&Coords<V, G>, &Coords<V, G>),
) {
    for (l, s) in lanes.iter_mut().enumerate() {
        let (g, i) = (l / V::LANES, l % V::LANES);
        (s.q, s.v) = (q[g].lane(i), v[g].lane(i));
    }
    if D > 1 {
        for (l, s) in sys.iter_mut().enumerate() {
            let (g, i) = (l / V::LANES, l % V::LANES);
            for e in 1..D {
                (s.coord[e], s.rate[e]) = (xs[e][g].lane(i), us[e][g].lane(i));
                (s.force_min[e], s.force_max[e]) = (fmin[e][g].lane(i), fmax[e][g].lane(i));
            }
        }
    }
}

/// Most steps one [`advance`] call may take: its step counters are lane values, exact in f32
/// up to 2²⁴.
pub const MAX_ADVANCE_STEPS: u32 = 1 << 24;

/// Advances a block of G × `V::LANES` lanes (same table, `table` = that pair's kernel table of
/// 2M + 1 nodes) from global step `k_begin` to `k_end` (at most [`MAX_ADVANCE_STEPS`] steps),
/// accumulating the record-window metrics on the fly — the spectrum sums (at `orders`) only
/// with `SPEC`. No
/// allocation. The structure of the shader's `integrate`. With D > 1 the lanes carry a lumped
/// system: `sys` holds their extra coordinates and `sp` their parameters (unused, and `sys` may
/// be empty, for D = 1). With `FRIC` (issue 23; D = 1 only) the lanes carry tooth friction:
/// `ftable` is their friction table (same node layout; empty without `FRIC`), the tooth force
/// gets its friction term ([`tooth_force_fric`]) and the friction sums are accumulated.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn advance<
    V: Vector,
    const S: usize,
    const D: usize,
    const G: usize,
    const SPEC: bool,
    const FRIC: bool,
>(
    lanes: &mut [LaneState<V::T>],
    params: &[LaneParams<V::T>],
    (sys, sp): (&mut [SystemState<V::T>], &BlockSystem<V, G>),
    (table, ftable, orders): (&[V::T], &[V::T], &SpectrumOrders),
    steps_per_mesh: u32,
    record_begin: u32,
    k_begin: u32,
    k_end: u32,
) {
    let w = G * V::LANES;
    debug_assert!(lanes.len() == w && params.len() == w);
    debug_assert!(D == 1 || sys.len() == w);
    debug_assert!(table.len() >= (2 * steps_per_mesh as usize + 1) * NODE_STRIDE);
    debug_assert!(k_end - k_begin <= MAX_ADVANCE_STEPS);
    let zero = V::splat(V::T::ZERO);
    let m = steps_per_mesh;
    let p = BlockParams::<V, G>::new(params);
    let (h, sixth) = step_sizes::<V::T>(m);
    let mut q: [V; G] = gather(lanes, |s| s.q);
    let mut v: [V; G] = gather(lanes, |s| s.v);
    // The system's coordinates (row 0 mirrors q, v) and element-force extremes (D > 1).
    let mut xs = [[zero; G]; MAX_DOF];
    let mut us = [[zero; G]; MAX_DOF];
    let mut fmin = [[zero; G]; MAX_DOF];
    let mut fmax = [[zero; G]; MAX_DOF];
    if D > 1 {
        for e in 1..D {
            xs[e] = gather(sys, |s| s.coord[e]);
            us[e] = gather(sys, |s| s.rate[e]);
            fmin[e] = gather(sys, |s| s.force_min[e]);
            fmax[e] = gather(sys, |s| s.force_max[e]);
        }
    }
    let mut k = k_begin;
    let mut ph = k % m;

    // Transient steps of this call (before the record window): no observation.
    let k_mid = k_end.min(k.max(record_begin));
    while k < k_mid {
        let seg = (k_mid - k).min(m - ph); // up to the end of this mesh cycle
        for _ in 0..seg {
            if D == 1 && FRIC {
                let (nodes, fnodes) = (step_nodes(table, ph), step_nodes(ftable, ph));
                let f1 = tooth_force_fric::<V, S, G>(&q, nodes[0], fnodes[0], &p);
                rk4_step_from_fric::<V, S, G>(&mut q, &mut v, &f1, nodes, fnodes, &p, h, sixth);
            } else if D == 1 {
                rk4_step::<V, S, G>(&mut q, &mut v, step_nodes(table, ph), &p, h, sixth);
            } else {
                sys_step::<V, S, D, G>(
                    (&mut q, &mut v),
                    (&mut xs, &mut us),
                    step_nodes(table, ph),
                    &p,
                    sp,
                    h,
                    sixth,
                );
            }
            ph += 1;
        }
        k += seg;
        if ph == m {
            ph = 0;
            flag_diverged(lanes, params, &q, &v);
        }
    }

    // Start of the record window, observed at the step's first node.
    if record_begin >= k_begin && record_begin < k_end {
        let (f, st) = observe::<V, S, G>(&q, node(table, 2 * ph as usize), &p);
        for (l, s) in lanes.iter_mut().enumerate() {
            let (g, i) = (l / V::LANES, l % V::LANES);
            let code = st[g].lane(i).to_f64() as u32;
            begin_window(s, q[g].lane(i), f[g].lane(i), code);
        }
        if D > 1 {
            sp.elastic_forces::<D>(&xs, &mut fmin);
            fmax = fmin;
        }
    }
    if k >= k_end {
        store::<V, D, G>(lanes, sys, (&q, &v), (&xs, &us), (&fmin, &fmax));
        return;
    }

    // Recorded steps: accumulate the metrics on the fly; fold them at every cycle end. The
    // step counters are lane values here, added to the lanes' at the end of the call.
    let mut cyc_sum: [V; G] = gather(lanes, |s| s.cyc_sum);
    let mut cyc_sumsq: [V; G] = gather(lanes, |s| s.cyc_sumsq);
    let mut mn: [V; G] = gather(lanes, |s| s.min_um);
    let mut mx: [V; G] = gather(lanes, |s| s.max_um);
    let mut mf: [V; G] = gather(lanes, |s| s.max_force);
    let mut prev: [V; G] = gather(lanes, |s| V::T::from_f64(s.contact as f64));
    let shift: [V; G] = gather(lanes, |s| s.shift);
    let mut n_sep = [zero; G];
    let mut n_back = [zero; G];
    let mut n_imp = [zero; G];
    let (c_sep, c_back) = (code::<V>(contact::SEPARATED), code::<V>(contact::BACK));
    let n_sums = if SPEC { orders.sums() } else { 0 };
    let mut cyc_f: [[V; G]; FOURIER_SUMS] = [[zero; G]; FOURIER_SUMS];
    for (i, c) in cyc_f.iter_mut().enumerate().take(n_sums) {
        *c = gather(lanes, |s| s.cyc_fourier[i]);
    }
    let mut fb_x = [[zero; G]; FOURIER_BATCH];
    let mut fb_cs = [[V::T::ZERO; 2]; FOURIER_BATCH];
    let mut nb = 0;
    let mut f_now = if FRIC {
        let n0 = 2 * ph as usize;
        tooth_force_fric::<V, S, G>(&q, node(table, n0), node(ftable, n0), &p)
    } else {
        tooth_force::<V, S, G>(&q, node(table, 2 * ph as usize), &p)
    };
    // Friction (issue 23): the cycle's friction sums.
    let mut cyc_fr: [[V; G]; FRICTION_SUMS] =
        std::array::from_fn(|i| gather(lanes, |s| s.cyc_friction[i]));
    while k < k_end {
        let seg = (k_end - k).min(m - ph);
        for _ in 0..seg {
            let nodes = step_nodes(table, ph);
            if D == 1 && FRIC {
                let fnodes = step_nodes(ftable, ph);
                rk4_step_from_fric::<V, S, G>(&mut q, &mut v, &f_now, nodes, fnodes, &p, h, sixth);
            } else if D == 1 {
                rk4_step_from::<V, S, G>(&mut q, &mut v, &f_now, nodes, &p, h, sixth);
            } else {
                sys_step::<V, S, D, G>(
                    (&mut q, &mut v),
                    (&mut xs, &mut us),
                    nodes,
                    &p,
                    sp,
                    h,
                    sixth,
                );
                let mut fe = [[zero; G]; MAX_DOF];
                sp.elastic_forces::<D>(&xs, &mut fe);
                for e in 1..D {
                    for g in 0..G {
                        fmin[e][g] = fmin[e][g].min(fe[e][g]);
                        fmax[e][g] = fmax[e][g].max(fe[e][g]);
                    }
                }
            }
            ph += 1;
            let (f, st) = observe::<V, S, G>(&q, nodes[2], &p);
            f_now = f;
            if FRIC {
                let (total, sums) =
                    friction_observe::<V, S, G>(&q, nodes[2], ftable_end(ftable, ph), &p);
                f_now = total;
                for (c, x) in cyc_fr.iter_mut().zip(sums) {
                    for g in 0..G {
                        c[g] = c[g] + x[g];
                    }
                }
            }
            if SPEC {
                // The Fourier sums are folded in batches (`fourier_flush`), outside this
                // loop: their 10·G accumulators would not fit the registers beside the state.
                for g in 0..G {
                    fb_x[nb][g] = q[g] - shift[g];
                }
                fb_cs[nb] = [nodes[2][NODE_TRIG], nodes[1][NODE_TRIG]];
                nb += 1;
                if nb == FOURIER_BATCH {
                    fourier_flush(&mut cyc_f, &fb_x, &fb_cs, nb, orders);
                    nb = 0;
                }
            }
            for g in 0..G {
                let x = q[g] - shift[g];
                cyc_sum[g] = cyc_sum[g] + x;
                cyc_sumsq[g] = cyc_sumsq[g] + x * x;
                mn[g] = mn[g].min(q[g]);
                mx[g] = mx[g].max(q[g]);
                mf[g] = mf[g].max(f[g]);
                n_sep[g] = n_sep[g] + V::ones(st[g].eq(c_sep));
                n_back[g] = n_back[g] + V::ones(st[g].eq(c_back));
                // An impact is an entry into flank contact from another state: from separation,
                // or straight from the other flank when δ is crossed within one step.
                n_imp[g] = n_imp[g] + V::ones(V::and(st[g].ne(prev[g]), st[g].ne(c_sep)));
                prev[g] = st[g];
            }
        }
        k += seg;
        if SPEC {
            fourier_flush(&mut cyc_f, &fb_x, &fb_cs, nb, orders);
            nb = 0;
        }
        if ph == m {
            ph = 0;
            if FRIC {
                fold_friction(lanes, &mut cyc_fr);
            }
            let spec = if SPEC { orders } else { &SpectrumOrders::NONE };
            end_cycles(lanes, &q, &mut cyc_sum, &mut cyc_sumsq, &mut cyc_f, spec);
            flag_diverged(lanes, params, &q, &v);
        }
    }
    for (l, s) in lanes.iter_mut().enumerate() {
        let (g, i) = (l / V::LANES, l % V::LANES);
        (s.cyc_sum, s.cyc_sumsq) = (cyc_sum[g].lane(i), cyc_sumsq[g].lane(i));
        for (k, c) in cyc_f.iter().enumerate().take(n_sums) {
            s.cyc_fourier[k] = c[g].lane(i);
        }
        s.cyc_friction = std::array::from_fn(|k| cyc_fr[k][g].lane(i));
        (s.min_um, s.max_um, s.max_force) = (mn[g].lane(i), mx[g].lane(i), mf[g].lane(i));
        s.n_separated += n_sep[g].lane(i).to_f64() as u32;
        s.n_back += n_back[g].lane(i).to_f64() as u32;
        s.n_impacts += n_imp[g].lane(i).to_f64() as u32;
        s.contact = prev[g].lane(i).to_f64() as u32;
    }
    store::<V, D, G>(lanes, sys, (&q, &v), (&xs, &us), (&fmin, &fmax));
}

// ---------------------------------------------------------------------------------------------
// Tooth friction (issue 23): the `FRIC` instantiation of `advance`. The friction table holds,
// per node and slot, A_j = κ_j σ_j (in the κ positions) and B_j = κ_j |s_j|/r_b1 (in the gap
// positions); a pair with elastic force κ_j g_j adds |g_j|·(a_s A_j + a_l B_j) to the tooth
// force of the x_d equation, a_s = μ tan α_wt, a_l = μ (w1 − w2/u) (docs/model.md, "Tooth
// friction"). Without `FRIC` none of this runs: the frictionless arithmetic is unchanged.
// ---------------------------------------------------------------------------------------------

/// The friction node that goes with the stiffness node a step ends at (the table is indexed
/// like the stiffness table: node 2·ph after `ph += 1`).
#[inline(always)]
fn ftable_end<T: Copy>(ftable: &[T], ph: u32) -> &[T] {
    node(ftable, 2 * ph as usize)
}

/// Tooth force with friction Σ κ_j g(u_j) + Σ |g(u_j)|·(a_s A_j + a_l B_j) of every lane at
/// one node (`fnode`: the friction table's node; shader `tooth_force_fric`).
#[inline(always)]
pub fn tooth_force_fric<V: Vector, const S: usize, const G: usize>(
    q: &[V; G],
    node: &[V::T],
    fnode: &[V::T],
    p: &BlockParams<V, G>,
) -> [V; G] {
    let zero = V::splat(V::T::ZERO);
    let c = V::splat(node[NODE_COS]);
    let mut out = [zero; G];
    for g in 0..G {
        let base = q[g] + p.ste[g] * c;
        let (mut f, mut fr) = (zero, zero);
        for j in 0..S {
            let u = backlash(base + V::splat(node[NODE_GAP + j]), p.d[g]);
            f = f + V::splat(node[NODE_KAPPA + j]) * u;
            let arm = p.fr_sign[g] * V::splat(fnode[NODE_KAPPA + j])
                + p.fr_slide[g] * V::splat(fnode[NODE_GAP + j]);
            fr = fr + u.max(zero - u) * arm;
        }
        out[g] = f + fr;
    }
    out
}

/// Acceleration q'' with friction (shader `accel_fric`).
#[inline(always)]
fn accel_fric<V: Vector, const S: usize, const G: usize>(
    q: &[V; G],
    v: &[V; G],
    node: &[V::T],
    fnode: &[V::T],
    p: &BlockParams<V, G>,
) -> [V; G] {
    let mut a = tooth_force_fric::<V, S, G>(q, node, fnode, p);
    for g in 0..G {
        a[g] = p.a[g] * (p.f[g] - a[g]) - p.b[g] * v[g];
    }
    a
}

/// [`rk4_step_from`] with friction: the same stages, the tooth force of
/// [`tooth_force_fric`] (shader `rk4_step_from_fric`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_step_from_fric<V: Vector, const S: usize, const G: usize>(
    q: &mut [V; G],
    v: &mut [V; G],
    f1: &[V; G],
    nodes: [&[V::T]; 3],
    fnodes: [&[V::T]; 3],
    p: &BlockParams<V, G>,
    h: V::T,
    sixth: V::T,
) {
    let two = V::splat(V::T::from_f64(2.0));
    let half = V::splat(h * V::T::from_f64(0.5));
    let (h, sixth) = (V::splat(h), V::splat(sixth));
    let (mut a1, mut q2, mut v2) = (*f1, *q, *v);
    for g in 0..G {
        a1[g] = p.a[g] * (p.f[g] - f1[g]) - p.b[g] * v[g];
        q2[g] = q[g] + half * v[g];
        v2[g] = v[g] + half * a1[g];
    }
    let a2 = accel_fric::<V, S, G>(&q2, &v2, nodes[1], fnodes[1], p);
    let (mut q3, mut v3) = (*q, *v);
    for g in 0..G {
        q3[g] = q[g] + half * v2[g];
        v3[g] = v[g] + half * a2[g];
    }
    let a3 = accel_fric::<V, S, G>(&q3, &v3, nodes[1], fnodes[1], p);
    let (mut q4, mut v4) = (*q, *v);
    for g in 0..G {
        q4[g] = q[g] + h * v3[g];
        v4[g] = v[g] + h * a3[g];
    }
    let a4 = accel_fric::<V, S, G>(&q4, &v4, nodes[2], fnodes[2], p);
    for g in 0..G {
        q[g] = q[g] + sixth * (v[g] + two * (v2[g] + v3[g]) + v4[g]);
        v[g] = v[g] + sixth * (a1[g] + two * (a2[g] + a3[g]) + a4[g]);
    }
}

/// The tooth force with friction and the step's friction sums (Σ κ_j g_j, Σ |κ_j g_j| σ_j,
/// Σ |κ_j g_j| |s_j|/r_b1, i.e. Σ κ_j g_j, Σ |g_j| A_j, Σ |g_j| B_j) at one node (shader
/// `friction_observe`).
#[inline(always)]
pub fn friction_observe<V: Vector, const S: usize, const G: usize>(
    q: &[V; G],
    node: &[V::T],
    fnode: &[V::T],
    p: &BlockParams<V, G>,
) -> ([V; G], [[V; G]; FRICTION_SUMS]) {
    let zero = V::splat(V::T::ZERO);
    let c = V::splat(node[NODE_COS]);
    let mut total = [zero; G];
    let mut sums = [[zero; G]; FRICTION_SUMS];
    for g in 0..G {
        let base = q[g] + p.ste[g] * c;
        let (mut f, mut fr, mut sa, mut sb) = (zero, zero, zero, zero);
        for j in 0..S {
            let u = backlash(base + V::splat(node[NODE_GAP + j]), p.d[g]);
            f = f + V::splat(node[NODE_KAPPA + j]) * u;
            let (aj, bj) = (
                V::splat(fnode[NODE_KAPPA + j]),
                V::splat(fnode[NODE_GAP + j]),
            );
            let au = u.max(zero - u);
            fr = fr + au * (p.fr_sign[g] * aj + p.fr_slide[g] * bj);
            sa = sa + au * aj;
            sb = sb + au * bj;
        }
        total[g] = f + fr;
        (sums[0][g], sums[1][g], sums[2][g]) = (f, sa, sb);
    }
    (total, sums)
}

/// Adds a block's cycle friction sums to its lanes' totals and clears them (out of line).
#[inline(never)]
fn fold_friction<V: Vector, const G: usize>(
    lanes: &mut [LaneState<V::T>],
    cyc: &mut [[V; G]; FRICTION_SUMS],
) {
    for (l, s) in lanes.iter_mut().enumerate() {
        let (g, i) = (l / V::LANES, l % V::LANES);
        for (f, c) in s.friction.iter_mut().zip(cyc.iter()) {
            *f += c[g].lane(i);
        }
    }
    *cyc = [[V::splat(V::T::ZERO); G]; FRICTION_SUMS];
}
