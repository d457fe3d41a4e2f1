// GENERATED from src/model/layout.rs by `wgsl_prelude` — do not edit.
// The host prepends it to shaders/rk4.wgsl; `cargo test` checks shaders/layout.wgsl
// against it (regenerate: GEARSWEEP_BLESS=1 cargo test layout_wgsl).

// Periods 1..=MAX_PERIOD are detected from the Poincaré ring.
const MAX_PERIOD: u32 = 16u;
// Poincaré samples kept per lane (ring length).
const POINCARE_RING: u32 = 64u;
// Contact code: drive-flank contact (case i).
const DRIVE: u32 = 0u;
// Contact code: separation (case ii).
const SEPARATED: u32 = 1u;
// Contact code: back-flank contact (case iii).
const BACK: u32 = 2u;
// Lane status: diverged.
const STATUS_DIVERGED: u32 = 1u;
// Floats per table node.
const NODE_STRIDE: u32 = 8u;
// Most spectrum orders of a run (Fourier sums: twice this).
const MAX_SPECTRUM_ORDERS: u32 = 16u;
// Coordinates of the largest lumped system (mesh, 2 shafts, 2 bearings).
const MAX_DOF: u32 = 5u;
// vec4s per table node.
const NODE_VEC4S: u32 = 2u;
// vec4s of the uniform table copy (binding 4) on this adapter.
const UNIFORM_TABLE_VEC4S: u32 = 4096u;
// |x_d| above DIVERGED_SCALES × max(load, backlash, STE, DIVERGED_FLOOR_UM) [µm] (or
// |dx_d/dτ| above 1e3 times that) is divergence.
const DIVERGED_SCALES: f32 = 10000.0;
const DIVERGED_FLOOR_UM: f32 = 1.0;

struct ChunkUniform {
    step_begin: u32,
    step_end: u32,
    steps_per_mesh: u32,
    record_begin: u32,
    lane_count: u32,
    row_lanes: u32,
    step_size: f32,
    step_sixth: f32,
}

struct LaneParams {
    stiffness_gain: f32,
    damping_gain: f32,
    load_um: f32,
    backlash_um: f32,
    ste_amplitude_um: f32,
    dte0_um: f32,
    velocity0: f32,
    friction_sign_gain: f32,
    friction_slide_gain: f32,
    table: u32,
    slots: u32,
    friction_table: u32,
    friction_pad: u32,
}

struct LaneState {
    q: f32,
    v: f32,
    shift: f32,
    sum: f32,
    sum_c: f32,
    sumsq: f32,
    sumsq_c: f32,
    cyc_sum: f32,
    cyc_sumsq: f32,
    min_um: f32,
    max_um: f32,
    max_force: f32,
    ring: array<f32, 64>,
    maxdiff: array<f32, 16>,
    fourier: array<f32, 32>,
    fourier_c: array<f32, 32>,
    cyc_fourier: array<f32, 32>,
    friction: array<f32, 3>,
    cyc_friction: array<f32, 3>,
    n_separated: u32,
    n_back: u32,
    n_impacts: u32,
    contact: u32,
    poincare: u32,
    status: u32,
}

struct SystemParams {
    gain: array<f32, 25>,
    stiffness: array<f32, 5>,
    damping: array<f32, 5>,
    static_force: array<f32, 5>,
    clearance: array<f32, 5>,
    coord0: array<f32, 5>,
    rate0: array<f32, 5>,
    dof: u32,
    pad: u32,
}

struct SystemState {
    coord: array<f32, 5>,
    rate: array<f32, 5>,
    force_min: array<f32, 5>,
    force_max: array<f32, 5>,
}

// One table node: κ_j of the slots, their unloaded gaps e_j [µm], cos 2πφ, and t: the
// half-order phasor of step ends (node 2j: cos(πj/M), node 2j − 1: sin(πj/M)).
struct Node {
    k: vec3<f32>,
    e: vec3<f32>,
    c: f32,
    t: f32,
}

// A node from its two vec4s (layout.rs NODE_KAPPA, NODE_GAP, NODE_COS).
fn unpack_node(lo: vec4<f32>, hi: vec4<f32>) -> Node {
    return Node(vec3<f32>(lo[0], lo[1], lo[2]), vec3<f32>(lo[3], hi[0], hi[1]), hi[2], hi[3]);
}

// A node whose float i is `f(i)` (subgroup loads: float i lives in invocation i).
fn node_from_floats(f: array<f32, 8>) -> Node {
    return Node(vec3<f32>(f[0], f[1], f[2]), vec3<f32>(f[3], f[4], f[5]), f[6], f[7]);
}
