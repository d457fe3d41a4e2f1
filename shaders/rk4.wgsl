// gearsweep RK4 lane kernel: one invocation integrates one lane (one gear pair operating point)
// for the steps [chunk.step_begin, chunk.step_end) of the global schedule, keeping its state and
// metric accumulators in `states` (and a lumped system's extra coordinates in `sys_states`)
// between dispatches.
//
// The host appends one entry-point file: shaders/rk4_entry.wgsl (portable) or
// shaders/rk4_entry_subgroup.wgsl (table reads shared through subgroup broadcasts).
//
// `src/integrators/kernel.rs::advance` has this file's structure (with W lanes per block): the
// same node indexing and stage nodes, backlash law, observe, segmented stepping to cycle ends,
// force reuse on recorded steps, record window, blocked + Kahan sums, running Fourier sums
// (the run's orders, phasors from the nodes' pad floats), Poincaré ring and divergence rule; a test compares the f32 CPU engine with this kernel on lavapipe.
// Struct layouts come from `src/model/layout.rs` through the generated prelude.
//
// Equation (mesh-period time τ, q = x_d in µm, ' = d/dτ):
//   q'' = a·(f − Σ_j κ_j(φ)·g(q + A·cos 2πφ + e_j(φ))) − b·q'
//   g(u) = max(u, 0) + min(u + δ, 0)
// Step k (phase index ph = k mod M) runs from phase ph/M to (ph+1)/M; its RK4 stages read
// table nodes 2ph, 2ph+1, 2ph+2 of a table of 2M + 1 nodes.
//
// A lane with a lumped system (`[system]`: shafts, drive inertias, bearings; pipeline constant
// DOF = D > 1, parameters in binding 5, state in binding 6) integrates D coordinates with row 0
// = x_d = q (kernel.rs `sys_rk4_step`, `sys_accel`):
//   ρ'' = Ĝ·(φ_s − φ),  φ_0 = Σ_j κ_j g(ρ_0 + A·cos 2πφ + e_j) + ĉ_0 ρ_0',
//   φ_e = k̂_e g_h(ρ_e) + ĉ_e ρ_e',  g_h(u) = max(u − h, 0) + min(u + h, 0),
// and tracks the extremes of the element forces φ_e (e ≥ 1) over the record window; every
// metric of x_d is accumulated as for the SDOF. DOF = 1 (the SDOF) compiles the SDOF code alone.
//
// Performance notes (datacentre GPUs as well as lavapipe):
// - The host pads every table's lane group to a multiple of the workgroup size, so all lanes of
//   a workgroup share one table. The table index is read from the workgroup's first lane (a
//   workgroup-uniform address), and all lanes step k together, so every table read is uniform
//   across the workgroup: broadcast from cache, no divergence.
// - The slot count is a pipeline constant (SLOTS): the host compiles one pipeline per slot count
//   and never mixes slot counts in a dispatch, so unused slots cost nothing. The coordinate count
//   (DOF) likewise: the `DOF > 1u` branches are constant, so an SDOF pipeline has the SDOF code
//   only, and the loops over coordinates (`e < DOF`) have constant trip counts, which the
//   compiler unrolls (the coordinates then live in registers, and the loops cost nothing of
//   lavapipe's loop budget below).
// - q, v and the per-step accumulators live in registers for the whole chunk; global memory is
//   touched once per mesh cycle (Poincaré sample, cycle sums) and once per chunk.
// - Per-cycle work (divergence test, cycle sums, Poincaré sample) sits *outside* the per-step
//   loop: the steps run in segments that end at a mesh-cycle boundary. On SIMD-on-CPU drivers
//   (llvmpipe/lavapipe) a branch inside the step loop is executed masked on every step, so this
//   matters (it made the kernel 10x faster there); on GPUs it removes a per-step branch.
// - Each table carries one extra node (node 2M = node 0), so the step's end node 2k+2 never
//   wraps inside the loop.
// - No loops other than the step loops: slot sums are unrolled and the Poincaré and coordinate
//   loops have constant trip counts (unrolled by the compiler). Mesa's llvmpipe/lavapipe stops any shader
//   after 65 535 loop iterations in total (one counter per invocation, shared by all loops, every
//   loop entry costing one more); the host bounds the steps per dispatch accordingly. The
//   coordinate loops of DOF > 1 (trip counts ≤ MAX_DOF, fixed by the pipeline constant) are
//   unrolled too, so system pipelines get the same bound (tests/it/gpu.rs
//   `system_lanes_match_the_f64_cpu` runs 47 k-step dispatches and checks them against
//   1 000-step ones and the CPU).

// Workgroup size (lanes per workgroup), set by the host as a pipeline-overridable constant.
override WG: u32 = 64u;
// Tooth-pair slots of every lane of the dispatch (1..=3), set by the host per pipeline.
override SLOTS: u32 = 3u;
// Read the tables from the uniform-buffer copy (binding 4) instead of storage (binding 2).
// Set by the host per pipeline: on SIMD-on-CPU drivers (lavapipe) a uniform-buffer gather is
// several times cheaper than a storage-buffer one; on GPUs both are uniform broadcasts.
override TABLES_IN_UNIFORM: bool = false;
// Coordinates of every lane of the dispatch: 1 (the SDOF) or 2..=MAX_DOF (a lumped system, with
// bindings 5 and 6), set by the host per pipeline; a dispatch never mixes coordinate counts.
override DOF: u32 = 1u;
// Integrate the running Fourier sums (the spectrum group of `MetricGroups`), set by the host per
// pipeline: a run that reports no order amplitudes compiles them out.
override SPECTRUM: bool = true;
// Tooth friction (issue 23): the lanes of the dispatch carry a friction table (params.friction_table,
// same node layout: A_j in k, B_j in e) and the friction sums; set by the host per pipeline. false
// compiles the frictionless kernel alone.
override FRICTION: bool = false;
// --- nvh (issue 25): the run's spectrum orders (layout.rs SpectrumOrders, set per pipeline) ---
// SPEC_N orders; half-order index h_r = 2k_r in byte r % 4 of SPEC_H{r / 4}; SPEC_POWERS
// squarings of the half-order phasor (1 + the highest binary digit of the largest h).
override SPEC_N: u32 = 5u;
override SPEC_H0: u32 = 0x06040201u;
override SPEC_H1: u32 = 8u;
override SPEC_H2: u32 = 0u;
override SPEC_H3: u32 = 0u;
override SPEC_POWERS: u32 = 4u;
// --- end nvh ---
// The shared structs (ChunkUniform, LaneParams, LaneState, SystemParams, SystemState, Node), the
// constants (MAX_PERIOD, contact and status codes, DIVERGED_SCALES, DIVERGED_FLOOR_UM, MAX_DOF,
// NODE_VEC4S, UNIFORM_TABLE_VEC4S) and `unpack_node` are not declared here: the host prepends
// the prelude generated from src/model/layout.rs (`wgsl_prelude`; shaders/layout.wgsl is a
// checked-in copy for readers).

// Binding 0: which steps this dispatch takes, and the 2-D grid's row width.
@group(0) @binding(0) var<uniform> chunk: ChunkUniform;
// Binding 1: per-lane parameters (read-only), one per lane of the batch.
@group(0) @binding(1) var<storage, read> params: array<LaneParams>;
// Binding 2: the batch's stiffness tables, 2M + 1 nodes each (node 2M repeats node 0); node n
// of table t is the two vec4s at (t·(2M + 1) + n)·2: (κ0, κ1, κ2, e0) and (e1, e2, cos 2πφ, 0).
@group(0) @binding(2) var<storage, read> tables: array<vec4<f32>>;
// Binding 3: per-lane state and accumulators, read and written by every chunk.
@group(0) @binding(3) var<storage, read_write> states: array<LaneState>;
// Binding 4: the same tables in a uniform buffer when they fit (TABLES_IN_UNIFORM), else unused.
@group(0) @binding(4) var<uniform> utables: array<vec4<f32>, UNIFORM_TABLE_VEC4S>;
// Binding 5: per-lane system parameters (read-only), one per lane when DOF > 1, else a dummy.
@group(0) @binding(5) var<storage, read> sys_params: array<SystemParams>;
// Binding 6: per-lane system state beyond x_d (coordinates 1..DOF, their rates and element-force
// extremes), read and written by every chunk when DOF > 1, else a dummy.
@group(0) @binding(6) var<storage, read_write> sys_states: array<SystemState>;

struct Lane {
    a: f32,
    b: f32,
    f: f32,
    d: f32,
    ste: f32,
}

fn load_node(table_base: u32, n: u32) -> Node {
    var lo: vec4<f32>;
    var hi: vec4<f32>;
    if (TABLES_IN_UNIFORM) {
        lo = utables[table_base + NODE_VEC4S * n];
        hi = utables[table_base + NODE_VEC4S * n + 1u];
    } else {
        lo = tables[table_base + NODE_VEC4S * n];
        hi = tables[table_base + NODE_VEC4S * n + 1u];
    }
    return unpack_node(lo, hi);
}

// The backlash law g(u) for total backlash δ ≥ 0, branch-free.
fn backlash(u: f32, delta: f32) -> f32 {
    return max(u, 0.0) + min(u + delta, 0.0);
}

// Elastic tooth force Σ κ_j g(u_j) at one node (SLOTS ≤ 3, unrolled, constant-folded).
fn tooth_force(q: f32, nd: Node, p: Lane) -> f32 {
    let base = q + p.ste * nd.c;
    var f = 0.0;
    f += nd.k.x * backlash(base + nd.e.x, p.d);
    if (SLOTS > 1u) {
        f += nd.k.y * backlash(base + nd.e.y, p.d);
    }
    if (SLOTS > 2u) {
        f += nd.k.z * backlash(base + nd.e.z, p.d);
    }
    return f;
}

// Acceleration q'' at one table node.
fn accel(q: f32, v: f32, nd: Node, p: Lane) -> f32 {
    return p.a * (p.f - tooth_force(q, nd, p)) - p.b * v;
}

struct Observation {
    force: f32,
    state: u32,
}

// Elastic tooth force and contact state at one node (kernel.rs `observe`).
fn observe(q: f32, nd: Node, p: Lane) -> Observation {
    let base = q + p.ste * nd.c;
    var f = 0.0;
    var drive = false;
    var back = false;
    let u0 = base + nd.e.x;
    f += nd.k.x * backlash(u0, p.d);
    drive = drive | ((nd.k.x > 0.0) & (u0 > 0.0));
    back = back | ((nd.k.x > 0.0) & (u0 < -p.d));
    if (SLOTS > 1u) {
        let u1 = base + nd.e.y;
        f += nd.k.y * backlash(u1, p.d);
        drive = drive | ((nd.k.y > 0.0) & (u1 > 0.0));
        back = back | ((nd.k.y > 0.0) & (u1 < -p.d));
    }
    if (SLOTS > 2u) {
        let u2 = base + nd.e.z;
        f += nd.k.z * backlash(u2, p.d);
        drive = drive | ((nd.k.z > 0.0) & (u2 > 0.0));
        back = back | ((nd.k.z > 0.0) & (u2 < -p.d));
    }
    let st = select(select(SEPARATED, BACK, back), DRIVE, drive);
    return Observation(f, st);
}

struct Qv {
    q: f32,
    v: f32,
}

// One classical RK4 step of size h = 1/M (kernel.rs `rk4_step`), given the tooth force at the
// step's start `f1` = tooth_force(s.q, n0) (the record loop has it from the previous step's
// observation, so each recorded step evaluates the force four times, not five).
fn rk4_step_from(s: Qv, f1: f32, n0: Node, n1: Node, n2: Node, p: Lane) -> Qv {
    let h = chunk.step_size;
    let half = h * 0.5;
    let sixth = chunk.step_sixth;
    let a1 = p.a * (p.f - f1) - p.b * s.v;
    let q2 = s.q + half * s.v;
    let v2 = s.v + half * a1;
    let a2 = accel(q2, v2, n1, p);
    let q3 = s.q + half * v2;
    let v3 = s.v + half * a2;
    let a3 = accel(q3, v3, n1, p);
    let q4 = s.q + h * v3;
    let v4 = s.v + h * a3;
    let a4 = accel(q4, v4, n2, p);
    return Qv(
        s.q + sixth * (s.v + 2.0 * (v2 + v3) + v4),
        s.v + sixth * (a1 + 2.0 * (a2 + a3) + a4),
    );
}

// One classical RK4 step of size h = 1/M (kernel.rs `rk4_step`).
fn rk4_step(s: Qv, n0: Node, n1: Node, n2: Node, p: Lane) -> Qv {
    return rk4_step_from(s, tooth_force(s.q, n0, p), n0, n1, n2, p);
}

// The clearance law g_h(u) = max(u − h, 0) + min(u + h, 0) (h ≥ 0 half the clearance; h = 0 gives
// u), branch-free (kernel.rs `dead_zone`).
fn dead_zone(u: f32, h: f32) -> f32 {
    return max(u - h, 0.0) + min(u + h, 0.0);
}

// Coordinates ρ and rates ρ' of a lumped system (DOF > 1); row 0 is x_d.
struct Xu {
    x: array<f32, MAX_DOF>,
    u: array<f32, MAX_DOF>,
}

// Elastic element forces k̂_e g_h(ρ_e) of coordinates 1..DOF (entry 0 is 0): what the record
// window's extremes track (kernel.rs `BlockSystem::elastic_forces`).
fn elastic_forces(x: array<f32, MAX_DOF>, sp: SystemParams) -> array<f32, MAX_DOF> {
    var f: array<f32, MAX_DOF>;
    for (var e = 1u; e < DOF; e++) {
        f[e] = sp.stiffness[e] * dead_zone(x[e], sp.clearance[e]);
    }
    return f;
}

// Element forces φ_e = k̂_e g_h(ρ_e) + ĉ_e ρ_e' of coordinates 1..DOF (entry 0 is 0)
// (kernel.rs `BlockSystem::element_forces`).
fn element_forces(x: array<f32, MAX_DOF>, u: array<f32, MAX_DOF>, sp: SystemParams) -> array<f32, MAX_DOF> {
    var f = elastic_forces(x, sp);
    for (var e = 1u; e < DOF; e++) {
        f[e] += sp.damping[e] * u[e];
    }
    return f;
}

// Accelerations ρ'' = Ĝ·(φ_s − φ) of every coordinate at one table node (kernel.rs `sys_accel`).
fn sys_accel(x: array<f32, MAX_DOF>, u: array<f32, MAX_DOF>, nd: Node, p: Lane, sp: SystemParams) -> array<f32, MAX_DOF> {
    var phi = element_forces(x, u, sp);
    phi[0] = tooth_force(x[0], nd, p) + sp.damping[0] * u[0];
    for (var j = 0u; j < DOF; j++) {
        phi[j] = sp.static_force[j] - phi[j];
    }
    var a: array<f32, MAX_DOF>;
    for (var r = 0u; r < DOF; r++) {
        for (var j = 0u; j < DOF; j++) {
            a[r] += sp.gain[r * MAX_DOF + j] * phi[j];
        }
    }
    return a;
}

// One classical RK4 step of size h = 1/M of a lumped system (kernel.rs `sys_rk4_step`): the same
// stages as `rk4_step_from` over coordinates 0..DOF (the tooth force is evaluated at every stage).
fn sys_rk4_step(s: Xu, n0: Node, n1: Node, n2: Node, p: Lane, sp: SystemParams) -> Xu {
    let h = chunk.step_size;
    let half = h * 0.5;
    let sixth = chunk.step_sixth;
    let a1 = sys_accel(s.x, s.u, n0, p, sp);
    var s2: Xu;
    for (var e = 0u; e < DOF; e++) {
        s2.x[e] = s.x[e] + half * s.u[e];
        s2.u[e] = s.u[e] + half * a1[e];
    }
    let a2 = sys_accel(s2.x, s2.u, n1, p, sp);
    var s3: Xu;
    for (var e = 0u; e < DOF; e++) {
        s3.x[e] = s.x[e] + half * s2.u[e];
        s3.u[e] = s.u[e] + half * a2[e];
    }
    let a3 = sys_accel(s3.x, s3.u, n1, p, sp);
    var s4: Xu;
    for (var e = 0u; e < DOF; e++) {
        s4.x[e] = s.x[e] + h * s3.u[e];
        s4.u[e] = s.u[e] + h * a3[e];
    }
    let a4 = sys_accel(s4.x, s4.u, n2, p, sp);
    var out = s;
    for (var e = 0u; e < DOF; e++) {
        out.x[e] = s.x[e] + sixth * (s.u[e] + 2.0 * (s2.u[e] + s3.u[e]) + s4.u[e]);
        out.u[e] = s.u[e] + sixth * (a1[e] + 2.0 * (a2[e] + a3[e]) + a4[e]);
    }
    return out;
}

// Kahan-compensated sum += x; returns (sum, comp).
fn kahan_add(sum: f32, comp: f32, x: f32) -> vec2<f32> {
    let y = x - comp;
    let t = sum + y;
    return vec2<f32>(t, (t - sum) - y);
}

// --- nvh (issue 25): Fourier sums at the run's orders ---
// The running Fourier sums of one mesh cycle at the run's orders: (Σ x cos, Σ x sin) of order r
// in element r (r < SPEC_N), the half orders without their cycle sign.
alias Fourier = array<vec2<f32>, MAX_SPECTRUM_ORDERS>;

// Half-order index h = 2k of order r.
fn spec_half(r: u32) -> u32 {
    var w = array<u32, 4>(SPEC_H0, SPEC_H1, SPEC_H2, SPEC_H3);
    return (w[r / 4u] >> (8u * (r % 4u))) & 0xffu;
}

// Adds x times the phasors of the step ending at phase j/M (kernel.rs `order_phasors`), from the
// exact half-order phasor (c, s) = (cos πj/M, sin πj/M): order h/2 is (c + i s)^h, the product
// of the squarings pw[e] over h's binary digits, lowest first (spectrum.rs `phasor_power`).
fn fourier_add(f: Fourier, x: f32, c: f32, s: f32) -> Fourier {
    var pw: array<vec2<f32>, 7>;
    pw[0] = vec2<f32>(c, s);
    for (var e = 1u; e < SPEC_POWERS; e++) {
        let a = pw[e - 1u];
        pw[e] = vec2<f32>(a.x * a.x - a.y * a.y, 2.0 * a.x * a.y);
    }
    var out = f;
    for (var r = 0u; r < SPEC_N; r++) {
        let h = spec_half(r);
        var z = vec2<f32>(0.0);
        var first = true;
        for (var e = 0u; e < SPEC_POWERS; e++) {
            if (((h >> e) & 1u) == 1u) {
                if (first) {
                    z = pw[e];
                    first = false;
                } else {
                    z = vec2<f32>(z.x * pw[e].x - z.y * pw[e].y, z.x * pw[e].y + z.y * pw[e].x);
                }
            }
        }
        out[r] = out[r] + x * z;
    }
    return out;
}

fn fourier_zero() -> Fourier {
    return Fourier();
}

fn fourier_load(i: u32) -> Fourier {
    var f = Fourier();
    for (var r = 0u; r < SPEC_N; r++) {
        f[r] = vec2<f32>(states[i].cyc_fourier[2u * r], states[i].cyc_fourier[2u * r + 1u]);
    }
    return f;
}

fn fourier_store(i: u32, f: Fourier) {
    for (var r = 0u; r < SPEC_N; r++) {
        states[i].cyc_fourier[2u * r] = f[r].x;
        states[i].cyc_fourier[2u * r + 1u] = f[r].y;
    }
}
// --- end nvh ---

// Kahan-folds cycle sum x into Fourier total r of lane i.
fn fourier_fold(i: u32, r: u32, x: f32) {
    let t = kahan_add(states[i].fourier[r], states[i].fourier_c[r], x);
    states[i].fourier[r] = t.x;
    states[i].fourier_c[r] = t.y;
}

// End of a mesh cycle inside the record window (kernel.rs `end_cycle`): fold the cycle sums into
// the totals and take a Poincaré sample. Touches global memory once per mesh cycle.
fn end_cycle(i: u32, q: f32, cyc_sum: f32, cyc_sumsq: f32, cyc_f: Fourier) {
    var cf = cyc_f;
    let s1 = kahan_add(states[i].sum, states[i].sum_c, cyc_sum);
    states[i].sum = s1.x;
    states[i].sum_c = s1.y;
    let s2 = kahan_add(states[i].sumsq, states[i].sumsq_c, cyc_sumsq);
    states[i].sumsq = s2.x;
    states[i].sumsq_c = s2.y;
    let pc = states[i].poincare;
    // Cycle n = pc − 1 of the window: the half orders' phasors carry (−1)^n.
    let sign = select(1.0, -1.0, (pc % 2u) == 0u);
    if (SPECTRUM) {
        for (var r = 0u; r < SPEC_N; r++) {
            let sg = select(1.0, sign, (spec_half(r) & 1u) == 1u); // nvh: half orders
            fourier_fold(i, 2u * r, sg * cf[r].x);
            fourier_fold(i, 2u * r + 1u, sg * cf[r].y);
        }
    }
    for (var p = 1u; p <= MAX_PERIOD; p++) {
        if (pc >= p) {
            let d = abs(q - states[i].ring[(pc - p) % POINCARE_RING]);
            states[i].maxdiff[p - 1u] = max(states[i].maxdiff[p - 1u], d);
        }
    }
    states[i].ring[pc % POINCARE_RING] = q;
    states[i].poincare = pc + 1u;
}

// The lane's divergence limit on |x_d| [µm] (kernel.rs `divergence_limit`): DIVERGED_SCALES
// times max(|load|, |backlash|, |STE|, DIVERGED_FLOOR_UM).
fn divergence_limit(lp: LaneParams) -> f32 {
    let s = max(max(abs(lp.load_um), abs(lp.backlash_um)), max(abs(lp.ste_amplitude_um), DIVERGED_FLOOR_UM));
    return DIVERGED_SCALES * s;
}

// True unless |q| and |v| are finite and in the lane's range (kernel.rs `diverged`): |q| < limit
// and |v| < 1e3 limit. The exponent test catches Inf/NaN even where the compiler assumes
// comparisons see no NaN.
fn diverged(q: f32, v: f32, limit: f32) -> bool {
    let inf_or_nan = ((bitcast<u32>(q) & 0x7f800000u) == 0x7f800000u) | ((bitcast<u32>(v) & 0x7f800000u) == 0x7f800000u);
    return inf_or_nan | !((abs(q) < limit) & (abs(v) < limit * 1.0e3));
}

// Nodes n and n + 1 (one step's mid and end nodes) of the table at `table_base`.
struct NodePair {
    mid: Node,
    end: Node,
}

// Integrates lane `i` of the workgroup whose first lane is `first` (the body of the entry point;
// the entry point and `load_step` come from rk4_entry.wgsl or rk4_entry_subgroup.wgsl, appended
// by the host). `lane` is the invocation's index in its subgroup (0 where unused). The host pads
// every workgroup with valid lanes, so every invocation that gets here is a lane of the batch.
// With DOF > 1 the lane's system coordinates 1..DOF, rates and element-force extremes are loaded
// from sys_states[i] and stored back at the end of the chunk, as kernel.rs `advance` does.
fn integrate(first: u32, i: u32, lane: u32) {
    let m = chunk.steps_per_mesh;
    let table_base = params[first].table * (2u * m + 1u) * NODE_VEC4S;
    let lp = params[i];
    let limit = divergence_limit(lp);
    let p = Lane(lp.stiffness_gain, lp.damping_gain, lp.load_um, lp.backlash_um, lp.ste_amplitude_um);

    var s = Qv(states[i].q, states[i].v);
    var shift = states[i].shift;
    var cyc_sum = states[i].cyc_sum;
    var cyc_sumsq = states[i].cyc_sumsq;
    var cyc_f = fourier_load(i);
    var mn = states[i].min_um;
    var mx = states[i].max_um;
    var mf = states[i].max_force;
    var n_sep = states[i].n_separated;
    var n_back = states[i].n_back;
    var n_imp = states[i].n_impacts;
    var prev = states[i].contact;
    var status = states[i].status;
    // Friction (issue 23): gains, friction table and the cycle's friction sums.
    var pf: LaneFr;
    var fric_base = 0u;
    var cyc_fr = vec3<f32>(0.0);
    var fd0: Node;
    if (FRICTION) {
        pf = LaneFr(lp.friction_sign_gain, lp.friction_slide_gain);
        fric_base = params[first].friction_table * (2u * m + 1u) * NODE_VEC4S;
        cyc_fr = vec3<f32>(states[i].cyc_friction[0], states[i].cyc_friction[1], states[i].cyc_friction[2]);
    }
    // The system's parameters, coordinates (row 0 mirrors s) and element-force extremes.
    var sp: SystemParams;
    var ys: Xu;
    var fmin: array<f32, MAX_DOF>;
    var fmax: array<f32, MAX_DOF>;
    if (DOF > 1u) {
        sp = sys_params[i];
        for (var e = 1u; e < DOF; e++) {
            ys.x[e] = sys_states[i].coord[e];
            ys.u[e] = sys_states[i].rate[e];
            fmin[e] = sys_states[i].force_min[e];
            fmax[e] = sys_states[i].force_max[e];
        }
    }

    let k_end = chunk.step_end;
    let rb = chunk.record_begin;
    var k = chunk.step_begin;
    // Phase index k mod M; step k reads nodes 2ph, 2ph + 1, 2ph + 2.
    var ph = k % m;
    var nd0 = load_node(table_base, 2u * ph);
    if (FRICTION) {
        fd0 = load_node(fric_base, 2u * ph);
    }

    // Transient steps of this chunk (before the record window): no observation. kernel.rs does
    // the same arithmetic with a per-step `k >= record_begin` test.
    let k_mid = min(k_end, max(k, rb));
    while (k < k_mid) {
        let seg = min(k_mid - k, m - ph); // up to the end of this mesh cycle
        for (var j = 0u; j < seg; j++) {
            let nds = load_step(table_base, 2u * ph + 1u, lane);
            let nd1 = nds.mid;
            let nd2 = nds.end;
            if (DOF > 1u) {
                ys.x[0] = s.q;
                ys.u[0] = s.v;
                ys = sys_rk4_step(ys, nd0, nd1, nd2, p, sp);
                s = Qv(ys.x[0], ys.u[0]);
            } else if (FRICTION) {
                let fds = load_step(fric_base, 2u * ph + 1u, lane);
                s = rk4_step_from_fric(s, tooth_force_fric(s.q, nd0, fd0, p, pf), nd0, nd1, nd2, fd0, fds.mid, fds.end, p, pf);
                fd0 = fds.end;
            } else {
                s = rk4_step(s, nd0, nd1, nd2, p);
            }
            nd0 = nd2;
            ph += 1u;
        }
        k += seg;
        if (ph == m) {
            ph = 0u;
            if (diverged(s.q, s.v, limit)) {
                status = STATUS_DIVERGED;
            }
        }
    }

    // Start of the record window (kernel.rs `begin_window`), observed at the step's first node.
    if (rb >= chunk.step_begin && rb < k_end) {
        let o = observe(s.q, nd0, p);
        shift = s.q;
        mn = s.q;
        mx = s.q;
        mf = o.force;
        prev = o.state;
        cyc_sum = 0.0;
        cyc_sumsq = 0.0;
        n_sep = 0u;
        n_back = 0u;
        n_imp = 0u;
        cyc_f = fourier_zero();
        if (FRICTION) {
            cyc_fr = vec3<f32>(0.0);
            for (var r = 0u; r < 3u; r++) {
                states[i].friction[r] = 0.0;
            }
        }
        // The ring is not cleared: only its last `poincare` entries are ever read.
        for (var r = 0u; r < MAX_PERIOD; r++) {
            states[i].maxdiff[r] = 0.0;
        }
        for (var r = 0u; r < 2u * SPEC_N; r++) {
            states[i].fourier[r] = 0.0;
            states[i].fourier_c[r] = 0.0;
        }
        states[i].ring[0] = s.q;
        states[i].poincare = 1u;
        if (DOF > 1u) {
            fmin = elastic_forces(ys.x, sp);
            fmax = fmin;
        }
    }

    // Recorded steps: accumulate the metrics on the fly; fold them at every cycle end.
    var f_now = tooth_force(s.q, nd0, p);
    if (FRICTION) {
        f_now = tooth_force_fric(s.q, nd0, fd0, p, pf);
    }
    while (k < k_end) {
        let seg = min(k_end - k, m - ph);
        for (var j = 0u; j < seg; j++) {
            let nds = load_step(table_base, 2u * ph + 1u, lane);
            let nd1 = nds.mid;
            let nd2 = nds.end;
            if (DOF > 1u) {
                // The system step evaluates the tooth force at all four stages (f_now unused).
                ys.x[0] = s.q;
                ys.u[0] = s.v;
                ys = sys_rk4_step(ys, nd0, nd1, nd2, p, sp);
                s = Qv(ys.x[0], ys.u[0]);
                let fe = elastic_forces(ys.x, sp);
                for (var e = 1u; e < DOF; e++) {
                    fmin[e] = min(fmin[e], fe[e]);
                    fmax[e] = max(fmax[e], fe[e]);
                }
            } else if (FRICTION) {
                let fds = load_step(fric_base, 2u * ph + 1u, lane);
                s = rk4_step_from_fric(s, f_now, nd0, nd1, nd2, fd0, fds.mid, fds.end, p, pf);
                fd0 = fds.end;
            } else {
                s = rk4_step_from(s, f_now, nd0, nd1, nd2, p);
            }
            nd0 = nd2;
            ph += 1u;
            let o = observe(s.q, nd2, p);
            f_now = o.force;
            if (FRICTION) {
                let fo = friction_observe(s.q, nd2, fd0, p, pf);
                f_now = fo.total;
                cyc_fr += fo.sums;
            }
            let x = s.q - shift;
            cyc_sum += x;
            cyc_sumsq += x * x;
            if (SPECTRUM) {
                cyc_f = fourier_add(cyc_f, x, nd2.t, nd1.t);
            }
            mn = min(mn, s.q);
            mx = max(mx, s.q);
            mf = max(mf, o.force);
            n_sep += select(0u, 1u, o.state == SEPARATED);
            n_back += select(0u, 1u, o.state == BACK);
            // Entry into flank contact from another state (separation, or the other flank
            // when δ is crossed within one step) — as in kernel.rs.
            n_imp += select(0u, 1u, (o.state != prev) & (o.state != SEPARATED));
            prev = o.state;
        }
        k += seg;
        if (ph == m) {
            ph = 0u;
            if (FRICTION) {
                states[i].friction[0] += cyc_fr.x;
                states[i].friction[1] += cyc_fr.y;
                states[i].friction[2] += cyc_fr.z;
                cyc_fr = vec3<f32>(0.0);
            }
            end_cycle(i, s.q, cyc_sum, cyc_sumsq, cyc_f);
            cyc_sum = 0.0;
            cyc_sumsq = 0.0;
            cyc_f = fourier_zero();
            if (diverged(s.q, s.v, limit)) {
                status = STATUS_DIVERGED;
            }
        }
    }

    states[i].q = s.q;
    states[i].v = s.v;
    states[i].shift = shift;
    states[i].cyc_sum = cyc_sum;
    states[i].cyc_sumsq = cyc_sumsq;
    fourier_store(i, cyc_f);
    if (FRICTION) {
        states[i].cyc_friction = array<f32, 3>(cyc_fr.x, cyc_fr.y, cyc_fr.z);
    }
    states[i].min_um = mn;
    states[i].max_um = mx;
    states[i].max_force = mf;
    states[i].n_separated = n_sep;
    states[i].n_back = n_back;
    states[i].n_impacts = n_imp;
    states[i].contact = prev;
    states[i].status = status;
    if (DOF > 1u) {
        for (var e = 1u; e < DOF; e++) {
            sys_states[i].coord[e] = ys.x[e];
            sys_states[i].rate[e] = ys.u[e];
            sys_states[i].force_min[e] = fmin[e];
            sys_states[i].force_max[e] = fmax[e];
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Tooth friction (issue 23; kernel.rs `tooth_force_fric`, `rk4_step_from_fric`,
// `friction_observe`): a pair with elastic force κ_j g_j adds |g_j|·(a_s A_j + a_l B_j) to the
// tooth force, A_j = κ_j σ_j and B_j = κ_j |s_j|/r_b1 from the friction table's node `fd`
// (A in fd.k, B in fd.e), a_s = μ tan α_wt, a_l = μ (w1 − w2/u). Compiled only with FRICTION.
// ---------------------------------------------------------------------------------------------

struct LaneFr {
    s: f32,
    l: f32,
}

// Tooth force with friction at one node.
fn tooth_force_fric(q: f32, nd: Node, fd: Node, p: Lane, pf: LaneFr) -> f32 {
    let base = q + p.ste * nd.c;
    let u0 = backlash(base + nd.e.x, p.d);
    var f = nd.k.x * u0;
    var fr = abs(u0) * (pf.s * fd.k.x + pf.l * fd.e.x);
    if (SLOTS > 1u) {
        let u1 = backlash(base + nd.e.y, p.d);
        f += nd.k.y * u1;
        fr += abs(u1) * (pf.s * fd.k.y + pf.l * fd.e.y);
    }
    if (SLOTS > 2u) {
        let u2 = backlash(base + nd.e.z, p.d);
        f += nd.k.z * u2;
        fr += abs(u2) * (pf.s * fd.k.z + pf.l * fd.e.z);
    }
    return f + fr;
}

fn accel_fric(q: f32, v: f32, nd: Node, fd: Node, p: Lane, pf: LaneFr) -> f32 {
    return p.a * (p.f - tooth_force_fric(q, nd, fd, p, pf)) - p.b * v;
}

// One RK4 step with friction, given the tooth force at the step's start `f1`.
fn rk4_step_from_fric(s: Qv, f1: f32, n0: Node, n1: Node, n2: Node, g0: Node, g1: Node, g2: Node, p: Lane, pf: LaneFr) -> Qv {
    let h = chunk.step_size;
    let half = h * 0.5;
    let sixth = chunk.step_sixth;
    let a1 = p.a * (p.f - f1) - p.b * s.v;
    let q2 = s.q + half * s.v;
    let v2 = s.v + half * a1;
    let a2 = accel_fric(q2, v2, n1, g1, p, pf);
    let q3 = s.q + half * v2;
    let v3 = s.v + half * a2;
    let a3 = accel_fric(q3, v3, n1, g1, p, pf);
    let q4 = s.q + h * v3;
    let v4 = s.v + h * a3;
    let a4 = accel_fric(q4, v4, n2, g2, p, pf);
    return Qv(
        s.q + sixth * (s.v + 2.0 * (v2 + v3) + v4),
        s.v + sixth * (a1 + 2.0 * (a2 + a3) + a4),
    );
}

struct FrObservation {
    total: f32,
    sums: vec3<f32>,
}

// The tooth force with friction and the step's friction sums (Σ κ_j g_j, Σ |g_j| A_j,
// Σ |g_j| B_j) at one node.
fn friction_observe(q: f32, nd: Node, fd: Node, p: Lane, pf: LaneFr) -> FrObservation {
    let base = q + p.ste * nd.c;
    let u0 = backlash(base + nd.e.x, p.d);
    var f = nd.k.x * u0;
    var fr = abs(u0) * (pf.s * fd.k.x + pf.l * fd.e.x);
    var sa = abs(u0) * fd.k.x;
    var sb = abs(u0) * fd.e.x;
    if (SLOTS > 1u) {
        let u1 = backlash(base + nd.e.y, p.d);
        f += nd.k.y * u1;
        fr += abs(u1) * (pf.s * fd.k.y + pf.l * fd.e.y);
        sa += abs(u1) * fd.k.y;
        sb += abs(u1) * fd.e.y;
    }
    if (SLOTS > 2u) {
        let u2 = backlash(base + nd.e.z, p.d);
        f += nd.k.z * u2;
        fr += abs(u2) * (pf.s * fd.k.z + pf.l * fd.e.z);
        sa += abs(u2) * fd.k.z;
        sb += abs(u2) * fd.e.z;
    }
    return FrObservation(f + fr, vec3<f32>(f, sa, sb));
}
