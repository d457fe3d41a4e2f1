//! The kernel contract: the host-shareable structs (per-lane parameters, state/accumulators,
//! per-dispatch uniforms), the node-table packing and the constants that both engines use —
//! defined once, here. The WGSL side does not declare them: [`wgsl_prelude`] generates their
//! WGSL form (structs with every member in Rust's order, constants, the node unpacking) and the
//! host prepends it to `shaders/rk4.wgsl`; `shaders/layout.wgsl` is the generated text checked
//! in for readers (a test keeps it equal to the generator's output, and a naga reflection test
//! checks every member's offset and size against Rust's `offset_of!`).
//! The f64 instantiations drive the CPU reference.
//!
//! Units: the integrators work in mesh-period time τ = t·f_mesh (one mesh cycle = 1) and
//! displacements in µm, so every state is O(1..100) and the stiffness phase is exact.

use bytemuck::{Pod, Zeroable};

/// Number of Poincaré samples kept per lane for period detection (periods 1..=16).
pub const MAX_PERIOD: usize = 16;

/// Poincaré samples x_d (at mesh phase 0) kept per lane: the ring that period detection reads
/// (its last [`MAX_PERIOD`] + 1 entries) and that `integration.poincare_samples` (≤ this) reports.
pub const POINCARE_RING: usize = 64;
const _: () = assert!(POINCARE_RING > MAX_PERIOD);

// --- nvh (issue 25): configurable spectrum orders ---
pub use super::spectrum::{SpectrumOrders, MAX_SPECTRUM_ORDERS};
/// Fourier sums a lane holds: (Σ x cos 2πkτ, Σ x sin 2πkτ) for up to [`MAX_SPECTRUM_ORDERS`]
/// orders (the run's [`SpectrumOrders`] use the first 2 × its length). The arrays cost every
/// lane 3 × 32 scalars (384 bytes in f32, 768 in f64) whatever the list: a GPU lane state is
/// 776 bytes (512 with 5 orders), touched at chunk ends and once per mesh cycle per order.
pub const FOURIER_SUMS: usize = 2 * MAX_SPECTRUM_ORDERS;
// --- end nvh ---

/// Floats per stiffness-table node: `[κ0, κ1, κ2, e0, e1, e2, cos 2πφ, t]` (two vec4 on the GPU),
/// where the pad float `t` carries the exact half-order phasor of step ends: node 2j holds
/// cos(πj/M) and node 2j − 1 holds sin(πj/M) (written by the kernel-table builder, so the
/// step ending at phase j/M reads both from the nodes it loads anyway).
pub const NODE_STRIDE: usize = 8;

/// Index in a node of slot 0's relative stiffness κ_0 (slots 1, 2 follow).
pub const NODE_KAPPA: usize = 0;
/// Index in a node of slot 0's unloaded gap e_0 \[µm\] (slots 1, 2 follow).
pub const NODE_GAP: usize = 3;
/// Index in a node of cos 2πφ (the harmonic STE's phase factor).
pub const NODE_COS: usize = 6;
/// Index in a node of the half-order phasor value (cos(πj/M) in node 2j, sin(πj/M) in 2j − 1).
pub const NODE_TRIG: usize = 7;
/// Tooth-pair slots a node holds.
pub const MAX_SLOTS: usize = 3;
const _: () = assert!(NODE_GAP >= NODE_KAPPA + MAX_SLOTS && NODE_COS >= NODE_GAP + MAX_SLOTS);
const _: () = assert!(NODE_COS < NODE_TRIG && NODE_TRIG < NODE_STRIDE && NODE_STRIDE % 4 == 0);

/// Nodes the kernels read per table: 2M + 1 (node 2M repeats node 0, so a step's end node
/// never wraps inside the step loop).
pub fn kernel_table_nodes(steps_per_mesh: u32) -> usize {
    2 * steps_per_mesh as usize + 1
}

/// vec4s of the shader's uniform table copy by default (64 KiB, WebGPU's default uniform
/// binding limit); the host lowers it to the adapter's limit when that is smaller.
pub const UNIFORM_TABLE_VEC4S: u32 = 4096;

/// Lane status codes written by the integrators (GPU and CPU alike).
pub mod status {
    /// Integrated normally.
    pub const OK: u32 = 0;
    /// |x_d| exceeded [`super::DIVERGED_SCALES`] lane scales or became NaN: the lane's
    /// metrics are not numbers.
    pub const DIVERGED: u32 = 1;
}

/// Divergence is relative to the lane's own scales: a lane whose |x_d| exceeds
/// `DIVERGED_SCALES` × its scale s = max(F_n/k_m, δ, A, [`DIVERGED_FLOOR_UM`]) (static
/// deflection, backlash, STE amplitude, in µm), or |dx_d/dτ| 1e3 times that, or whose state is
/// not finite, is flagged as diverged (the kernels' `divergence_limit` and `diverged`). A
/// stable response stays within a few scales (the free flight across δ, the dynamic
/// amplification of F_n/k_m and A); 1e4 of them is growth no damped lane reaches.
pub const DIVERGED_SCALES: f64 = 1.0e4;
/// Least lane scale for the divergence test \[µm\]: 1 µm, so a lane with tiny load, backlash
/// and STE is still called diverged only beyond 1 cm.
pub const DIVERGED_FLOOR_UM: f64 = 1.0;

/// Contact-state codes (the three cases of the seed paper §2).
pub mod contact {
    /// Case (i): drive-flank contact.
    pub const DRIVE: u32 = 0;
    /// Case (ii): separation inside the backlash.
    pub const SEPARATED: u32 = 1;
    /// Case (iii): back-flank impact.
    pub const BACK: u32 = 2;
}

/// One member of a host-shareable struct, as the shader sees it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WgslMember {
    /// Member name (the same in Rust and WGSL).
    pub name: &'static str,
    /// WGSL type (`f32`, `u32`, `array<f32, 16>`).
    pub ty: String,
    /// Byte offset in the f32 instantiation (`offset_of!`).
    pub offset: usize,
    /// Byte size.
    pub size: usize,
}

/// A scalar or array member type with a WGSL spelling.
pub trait WgslType {
    /// The WGSL type.
    fn wgsl() -> String;
}
impl WgslType for f32 {
    fn wgsl() -> String {
        "f32".into()
    }
}
impl WgslType for u32 {
    fn wgsl() -> String {
        "u32".into()
    }
}
impl<T: WgslType, const N: usize> WgslType for [T; N] {
    fn wgsl() -> String {
        format!("array<{}, {N}>", T::wgsl())
    }
}

/// A struct the shader shares (its f32 instantiation for the generic ones).
pub trait WgslStruct {
    /// The struct name (the same in Rust and WGSL).
    const NAME: &'static str;
    /// Every member, in declaration order.
    fn members() -> Vec<WgslMember>;
    /// The WGSL declaration.
    fn wgsl_struct() -> String {
        let mut s = format!("struct {} {{\n", Self::NAME);
        for m in Self::members() {
            s += &format!("    {}: {},\n", m.name, m.ty);
        }
        s + "}\n"
    }
}

/// Declares a host-shareable struct once: the Rust struct (generic over the scalar `T` or
/// concrete) and its [`WgslStruct`] description, member by member.
macro_rules! shared_struct {
    ($(#[$m:meta])* pub struct $name:ident<T> { $($(#[$fm:meta])* pub $f:ident : $t:ty,)* }) => {
        $(#[$m])*
        pub struct $name<T> { $($(#[$fm])* pub $f: $t,)* }
        impl WgslStruct for $name<f32> {
            const NAME: &'static str = stringify!($name);
            fn members() -> Vec<WgslMember> {
                type T = f32;
                vec![$(WgslMember {
                    name: stringify!($f),
                    ty: <$t as WgslType>::wgsl(),
                    offset: std::mem::offset_of!($name<f32>, $f),
                    size: std::mem::size_of::<$t>(),
                },)*]
            }
        }
    };
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* pub $f:ident : $t:ty,)* }) => {
        $(#[$m])*
        pub struct $name { $($(#[$fm])* pub $f: $t,)* }
        impl WgslStruct for $name {
            const NAME: &'static str = stringify!($name);
            fn members() -> Vec<WgslMember> {
                vec![$(WgslMember {
                    name: stringify!($f),
                    ty: <$t as WgslType>::wgsl(),
                    offset: std::mem::offset_of!($name, $f),
                    size: std::mem::size_of::<$t>(),
                },)*]
            }
        }
    };
}

shared_struct! {
/// Per-lane parameters of the non-dimensional equation of motion
/// q'' = a·(f − Σ_j κ_j(φ)·g(q + A·cos 2πφ + e_j(φ))) − b·q'   (q in µm, ' = d/dτ).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaneParams<T> {
    /// a = (2π/Ω)², Ω = f_mesh/f_n: stiffness gain in mesh-period time.
    pub stiffness_gain: T,
    /// b = 2ξ·(2π/Ω): damping gain in mesh-period time.
    pub damping_gain: T,
    /// f = F_n/k_m \[µm\]: the mean static deflection.
    pub load_um: T,
    /// δ, total backlash along the line of action \[µm\].
    pub backlash_um: T,
    /// A, amplitude of the harmonic STE \[µm\].
    pub ste_amplitude_um: T,
    /// Initial x_d \[µm\].
    pub dte0_um: T,
    /// Initial dx_d/dτ \[µm per mesh period\].
    pub velocity0: T,
    /// Friction (issue 23): μ tan α_wt, the gain of the friction table's Σ|g_j|·A_j.
    pub friction_sign_gain: T,
    /// Friction (issue 23): μ (w1 − w2/u), the gain of the friction table's Σ|g_j|·B_j.
    pub friction_slide_gain: T,
    /// Index of the stiffness table (pair) this lane uses.
    pub table: u32,
    /// Number of tooth-pair slots of that table (1..=3).
    pub slots: u32,
    /// Friction (issue 23): index of the lane's friction table, [`NO_FRICTION`] without
    /// friction (the lane then runs the frictionless kernel).
    pub friction_table: u32,
    /// Unused (keeps the f64 instantiation unpadded).
    pub friction_pad: u32,
}
}

/// `LaneParams::friction_table` of a lane without friction.
pub const NO_FRICTION: u32 = u32::MAX;
/// Friction sums per lane (issue 23): Σ κ_j g_j (the normal force), Σ |κ_j g_j| σ_j and
/// Σ |κ_j g_j| |s_j|/r_b1, over the record window's step ends.
pub const FRICTION_SUMS: usize = 3;

shared_struct! {
/// Per-lane integration state and on-the-fly metric accumulators (kept between chunks).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneState<T> {
    /// x_d \[µm\].
    pub q: T,
    /// dx_d/dτ \[µm per mesh period\].
    pub v: T,
    /// x_d at the start of the record window; sums are of (x_d − shift) for accuracy.
    pub shift: T,
    /// Σ (x_d − shift) over completed mesh cycles (Kahan-compensated with `sum_c`).
    pub sum: T,
    /// Kahan compensation of `sum`.
    pub sum_c: T,
    /// Σ (x_d − shift)² over completed mesh cycles.
    pub sumsq: T,
    /// Kahan compensation of `sumsq`.
    pub sumsq_c: T,
    /// Σ (x_d − shift) in the current mesh cycle (blocked summation).
    pub cyc_sum: T,
    /// Σ (x_d − shift)² in the current mesh cycle.
    pub cyc_sumsq: T,
    /// Minimum x_d in the window \[µm\].
    pub min_um: T,
    /// Maximum x_d in the window \[µm\].
    pub max_um: T,
    /// Maximum elastic tooth force Σ κ_j g(·) in the window \[µm of k_m deflection\].
    pub max_force: T,
    /// Last Poincaré samples x_d (ring buffer, index `poincare % POINCARE_RING`).
    pub ring: [T; POINCARE_RING],
    /// max_n |P_n − P_{n−p}| for p = 1..=16.
    pub maxdiff: [T; MAX_PERIOD],
    /// Σ (x_d − shift)·(cos, sin)(2πkτ) over completed mesh cycles, k = the run's orders
    /// (pairs; τ in mesh cycles from the record start), Kahan-compensated with `fourier_c`.
    pub fourier: [T; FOURIER_SUMS],
    /// Kahan compensation of `fourier`.
    pub fourier_c: [T; FOURIER_SUMS],
    /// The same sums in the current mesh cycle, with the half order's cycle sign (−1)^n left
    /// out (applied when the cycle is folded).
    pub cyc_fourier: [T; FOURIER_SUMS],
    /// Friction (issue 23): the [`FRICTION_SUMS`] over completed mesh cycles (friction lanes).
    pub friction: [T; FRICTION_SUMS],
    /// Friction (issue 23): the same sums in the current mesh cycle.
    pub cyc_friction: [T; FRICTION_SUMS],
    /// Steps in separation (case ii) in the window.
    pub n_separated: u32,
    /// Steps in back-flank contact (case iii) in the window.
    pub n_back: u32,
    /// Entries into contact (either flank) from separation in the window.
    pub n_impacts: u32,
    /// Contact state after the last step (a [`contact`] code).
    pub contact: u32,
    /// Poincaré samples taken so far.
    pub poincare: u32,
    /// A [`status`] code.
    pub status: u32,
}
}

/// The optional accumulator groups of a run, compiled into both engines per run (const generics
/// on the CPU, pipeline constants on the GPU), so a run that reports none of a group's metrics
/// does not pay for its accumulation. The core group — mean, RMS and extremes of x_d, contact
/// counters and regime, the largest tooth force (dynamic factor), the Poincaré samples and the
/// period, a lumped system's element-force extremes — always runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MetricGroups {
    /// The running Fourier sums behind `dte_amp_order*_um` (two multiply-adds per order and
    /// lane-step).
    pub spectrum: bool,
    /// Their mesh orders (`[output] spectrum_orders`; the spectrum group runs only when the
    /// list is not empty).
    pub orders: SpectrumOrders,
}

impl MetricGroups {
    /// Every group (today's columns).
    pub const ALL: Self = Self {
        spectrum: true,
        orders: SpectrumOrders::DEFAULT,
    };
    /// The core group only.
    pub const CORE: Self = Self {
        spectrum: false,
        orders: SpectrumOrders::DEFAULT,
    };

    /// True when the lanes integrate the spectrum sums.
    pub fn integrates_spectrum(&self) -> bool {
        self.spectrum && !self.orders.is_empty()
    }
}

impl Default for MetricGroups {
    fn default() -> Self {
        Self::ALL
    }
}

/// Coordinates of the largest lumped system a lane integrates (`[system]`): the mesh x_d, two
/// shaft twists and two bearing displacements (see [`crate::model::system`]).
pub const MAX_DOF: usize = 5;
/// Entries of a lane's coordinate coupling matrix Ĝ (row-major MAX_DOF × MAX_DOF).
pub const GAIN_ENTRIES: usize = MAX_DOF * MAX_DOF;

shared_struct! {
/// Per-lane parameters of a multi-coordinate lane (`[system]`), beside its [`LaneParams`]:
/// ρ'' = Ĝ·(φ_s − φ(ρ, ρ')) over coordinates ρ_0 = x_d and the shaft/bearing deformations
/// ρ_1.. \[µm at the base circle\], forces in µm of k_m deflection: φ_0 = Σκ_j g(·) + ĉ_0 ρ_0'
/// (the mesh, as the SDOF), φ_e = k̂_e g_h(ρ_e) + ĉ_e ρ_e' with g_h(u) = max(u − h, 0) +
/// min(u + h, 0) (h = half the clearance; h = 0 is linear). Entries past `dof` are 0.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SystemParams<T> {
    /// Ĝ, row-major MAX_DOF × MAX_DOF.
    pub gain: [T; GAIN_ENTRIES],
    /// k̂_e (entry 0, the mesh, is 1: its stiffness comes from the table).
    pub stiffness: [T; MAX_DOF],
    /// ĉ_e (entry 0: the mesh damping).
    pub damping: [T; MAX_DOF],
    /// φ_s,e: static element forces under the mean load (entry 0 = `load_um`).
    pub static_force: [T; MAX_DOF],
    /// Half clearance h_e \[µm\] (entry 0 unused: the mesh has the backlash).
    pub clearance: [T; MAX_DOF],
    /// Initial ρ_e (entry 0 unused: `LaneParams::dte0_um`).
    pub coord0: [T; MAX_DOF],
    /// Initial ρ_e' (entry 0 unused: `LaneParams::velocity0`).
    pub rate0: [T; MAX_DOF],
    /// Coordinates in use (2..=MAX_DOF; 1 is the SDOF, which has no system parameters).
    pub dof: u32,
    /// Unused (keeps the f64 instantiation unpadded).
    pub pad: u32,
}
}

shared_struct! {
/// Per-lane state of a multi-coordinate lane beyond x_d (which stays in [`LaneState`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SystemState<T> {
    /// ρ_e (entry 0 unused).
    pub coord: [T; MAX_DOF],
    /// ρ_e' (entry 0 unused).
    pub rate: [T; MAX_DOF],
    /// Least elastic element force k̂_e g_h(ρ_e) in the record window \[µm of k_m deflection\]
    /// (exactly 0 while a bearing is inside its clearance).
    pub force_min: [T; MAX_DOF],
    /// Largest elastic element force in the record window.
    pub force_max: [T; MAX_DOF],
}
}

impl<T: Copy> SystemParams<T> {
    /// The same parameters in another scalar type.
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> SystemParams<U> {
        SystemParams {
            gain: self.gain.map(&f),
            stiffness: self.stiffness.map(&f),
            damping: self.damping.map(&f),
            static_force: self.static_force.map(&f),
            clearance: self.clearance.map(&f),
            coord0: self.coord0.map(&f),
            rate0: self.rate0.map(&f),
            dof: self.dof,
            pad: self.pad,
        }
    }
}

impl<T: Copy> SystemState<T> {
    /// The same state in another scalar type.
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> SystemState<U> {
        SystemState {
            coord: self.coord.map(&f),
            rate: self.rate.map(&f),
            force_min: self.force_min.map(&f),
            force_max: self.force_max.map(&f),
        }
    }
}

shared_struct! {
/// Per-dispatch uniforms: which steps to take.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable)]
pub struct ChunkUniform {
    /// First global step index of this chunk.
    pub step_begin: u32,
    /// One past the last global step index of this chunk.
    pub step_end: u32,
    /// RK4 steps per mesh period M (table nodes: 2M).
    pub steps_per_mesh: u32,
    /// Global step index at which the record window starts (transient cycles × M).
    pub record_begin: u32,
    /// Number of lanes in this batch.
    pub lane_count: u32,
    /// Lanes per row of the 2-D dispatch grid (workgroups in x × workgroup size).
    pub row_lanes: u32,
    /// RK4 step h = 1/M, rounded in f32 on the host exactly as the CPU kernel computes it
    /// (WGSL division is only accurate to 2.5 ulp).
    pub step_size: f32,
    /// h/6, rounded on the host like `step_size`.
    pub step_sixth: f32,
}
}

impl ChunkUniform {
    /// The uniform for steps `[step_begin, step_end)` of a batch of `lane_count` lanes.
    pub fn new(
        steps_per_mesh: u32,
        record_begin: u32,
        step_begin: u32,
        step_end: u32,
        lane_count: u32,
        row_lanes: u32,
    ) -> Self {
        let h = 1.0f32 / steps_per_mesh as f32;
        Self {
            step_begin,
            step_end,
            steps_per_mesh,
            record_begin,
            lane_count,
            row_lanes,
            step_size: h,
            step_sixth: h / 6.0,
        }
    }
}

// SAFETY: all fields are f32/u32 (or f64/u32 with an even number of u32s after the f64s), so
// the structs have no padding; the size asserts below check it.
unsafe impl Zeroable for LaneParams<f32> {}
unsafe impl Pod for LaneParams<f32> {}
unsafe impl Zeroable for LaneParams<f64> {}
unsafe impl Pod for LaneParams<f64> {}
unsafe impl Zeroable for LaneState<f32> {}
unsafe impl Pod for LaneState<f32> {}
unsafe impl Zeroable for LaneState<f64> {}
unsafe impl Pod for LaneState<f64> {}
unsafe impl Zeroable for SystemParams<f32> {}
unsafe impl Pod for SystemParams<f32> {}
unsafe impl Zeroable for SystemParams<f64> {}
unsafe impl Pod for SystemParams<f64> {}
unsafe impl Zeroable for SystemState<f32> {}
unsafe impl Pod for SystemState<f32> {}
unsafe impl Zeroable for SystemState<f64> {}
unsafe impl Pod for SystemState<f64> {}

/// Size of the WGSL `LaneParams` struct \[bytes\] (the f32 instantiation's size).
pub const LANE_PARAMS_F32_BYTES: usize = std::mem::size_of::<LaneParams<f32>>();
/// Size of the WGSL `LaneState` struct \[bytes\] (the f32 instantiation's size).
pub const LANE_STATE_F32_BYTES: usize = std::mem::size_of::<LaneState<f32>>();

// No padding anywhere (the Pod impls above rely on it): the sizes are the sums of the members'
// sizes, which the reflection test compares member by member with the shader's.
const _: () = assert!(LANE_PARAMS_F32_BYTES % 4 == 0 && LANE_STATE_F32_BYTES % 4 == 0);
const _: () = assert!(std::mem::size_of::<ChunkUniform>() % 16 == 0);
const _: () = assert!(
    std::mem::size_of::<SystemParams<f64>>() == (GAIN_ENTRIES + 6 * MAX_DOF) * 8 + 8
        && std::mem::size_of::<SystemState<f64>>() == 4 * MAX_DOF * 8
);

/// The WGSL prelude the host prepends to `shaders/rk4.wgsl`: the shared structs, the constants
/// and the node unpacking, generated from this module (`uniform_table_vec4s`: the size of the
/// uniform table copy on this adapter).
pub fn wgsl_prelude(uniform_table_vec4s: u32) -> String {
    let mut s = String::from(
        "// GENERATED from src/model/layout.rs by `wgsl_prelude` — do not edit.\n\
         // The host prepends it to shaders/rk4.wgsl; `cargo test` checks shaders/layout.wgsl\n\
         // against it (regenerate: GEARSWEEP_BLESS=1 cargo test layout_wgsl).\n\n",
    );
    let u = |name: &str, v: u64, doc: &str| format!("// {doc}\nconst {name}: u32 = {v}u;\n");
    s += &u(
        "MAX_PERIOD",
        MAX_PERIOD as u64,
        "Periods 1..=MAX_PERIOD are detected from the Poincaré ring.",
    );
    s += &u(
        "POINCARE_RING",
        POINCARE_RING as u64,
        "Poincaré samples kept per lane (ring length).",
    );
    s += &u(
        "DRIVE",
        contact::DRIVE as u64,
        "Contact code: drive-flank contact (case i).",
    );
    s += &u(
        "SEPARATED",
        contact::SEPARATED as u64,
        "Contact code: separation (case ii).",
    );
    s += &u(
        "BACK",
        contact::BACK as u64,
        "Contact code: back-flank contact (case iii).",
    );
    s += &u(
        "STATUS_DIVERGED",
        status::DIVERGED as u64,
        "Lane status: diverged.",
    );
    s += &u("NODE_STRIDE", NODE_STRIDE as u64, "Floats per table node.");
    s += &u(
        "MAX_SPECTRUM_ORDERS",
        MAX_SPECTRUM_ORDERS as u64,
        "Most spectrum orders of a run (Fourier sums: twice this).",
    );
    s += &u(
        "MAX_DOF",
        MAX_DOF as u64,
        "Coordinates of the largest lumped system (mesh, 2 shafts, 2 bearings).",
    );
    s += &u(
        "NODE_VEC4S",
        (NODE_STRIDE / 4) as u64,
        "vec4s per table node.",
    );
    s += &u(
        "UNIFORM_TABLE_VEC4S",
        uniform_table_vec4s as u64,
        "vec4s of the uniform table copy (binding 4) on this adapter.",
    );
    s += &format!(
        "// |x_d| above DIVERGED_SCALES × max(load, backlash, STE, DIVERGED_FLOOR_UM) [µm] (or\n\
         // |dx_d/dτ| above 1e3 times that) is divergence.\n\
         const DIVERGED_SCALES: f32 = {:?};\n\
         const DIVERGED_FLOOR_UM: f32 = {:?};\n\n",
        DIVERGED_SCALES as f32, DIVERGED_FLOOR_UM as f32
    );
    for decl in [
        ChunkUniform::wgsl_struct(),
        LaneParams::<f32>::wgsl_struct(),
        LaneState::<f32>::wgsl_struct(),
        SystemParams::<f32>::wgsl_struct(),
        SystemState::<f32>::wgsl_struct(),
    ] {
        s += &decl;
        s += "\n";
    }
    // The node unpacking: component i of a node is float i of its two vec4s.
    let c = |i: usize| format!("{}[{}]", if i < 4 { "lo" } else { "hi" }, i % 4);
    s += "// One table node: κ_j of the slots, their unloaded gaps e_j [µm], cos 2πφ, and t: the\n\
          // half-order phasor of step ends (node 2j: cos(πj/M), node 2j − 1: sin(πj/M)).\n\
          struct Node {\n    k: vec3<f32>,\n    e: vec3<f32>,\n    c: f32,\n    t: f32,\n}\n\n";
    s += &format!(
        "// A node from its two vec4s (layout.rs NODE_KAPPA, NODE_GAP, NODE_COS).\n\
         fn unpack_node(lo: vec4<f32>, hi: vec4<f32>) -> Node {{\n    \
         return Node(vec3<f32>({}, {}, {}), vec3<f32>({}, {}, {}), {}, {});\n}}\n\n",
        c(NODE_KAPPA),
        c(NODE_KAPPA + 1),
        c(NODE_KAPPA + 2),
        c(NODE_GAP),
        c(NODE_GAP + 1),
        c(NODE_GAP + 2),
        c(NODE_COS),
        c(NODE_TRIG)
    );
    s += &format!(
        "// A node whose float i is `f(i)` (subgroup loads: float i lives in invocation i).\n\
         fn node_from_floats(f: array<f32, {NODE_STRIDE}>) -> Node {{\n    \
         return Node(vec3<f32>(f[{}], f[{}], f[{}]), vec3<f32>(f[{}], f[{}], f[{}]), f[{}], f[{}]);\n}}\n",
        NODE_KAPPA,
        NODE_KAPPA + 1,
        NODE_KAPPA + 2,
        NODE_GAP,
        NODE_GAP + 1,
        NODE_GAP + 2,
        NODE_COS,
        NODE_TRIG
    );
    s
}

/// One lane's physical inputs in the units of the non-dimensional equation (µm, mesh periods),
/// from which [`LaneParams::new`] derives the gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneInputs {
    /// Ω = f_mesh / f_n.
    pub speed_ratio: f64,
    /// ξ.
    pub damping_ratio: f64,
    /// f = F_n/k_m \[µm\].
    pub load_um: f64,
    /// δ \[µm\].
    pub backlash_um: f64,
    /// A \[µm\].
    pub ste_amplitude_um: f64,
    /// Initial x_d \[µm\].
    pub dte0_um: f64,
    /// Initial dx_d/dτ \[µm per mesh period\].
    pub velocity0: f64,
}

impl LaneParams<f64> {
    /// The lane parameters of `inp` on table `table` with `slots` slots:
    /// a = (2π/Ω)², b = 2ξ·(2π/Ω) (the one place these gains are formed).
    pub fn new(inp: &LaneInputs, table: u32, slots: u32) -> Self {
        let w = 2.0 * std::f64::consts::PI / inp.speed_ratio;
        LaneParams {
            stiffness_gain: w * w,
            damping_gain: 2.0 * inp.damping_ratio * w,
            load_um: inp.load_um,
            backlash_um: inp.backlash_um,
            ste_amplitude_um: inp.ste_amplitude_um,
            dte0_um: inp.dte0_um,
            velocity0: inp.velocity0,
            friction_sign_gain: 0.0,
            friction_slide_gain: 0.0,
            table,
            slots,
            friction_table: NO_FRICTION,
            friction_pad: 0,
        }
    }
}

impl<T: Copy> LaneParams<T> {
    /// The same parameters in another scalar type (`f` converts each scalar field).
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> LaneParams<U> {
        LaneParams {
            stiffness_gain: f(self.stiffness_gain),
            damping_gain: f(self.damping_gain),
            load_um: f(self.load_um),
            backlash_um: f(self.backlash_um),
            ste_amplitude_um: f(self.ste_amplitude_um),
            dte0_um: f(self.dte0_um),
            velocity0: f(self.velocity0),
            friction_sign_gain: f(self.friction_sign_gain),
            friction_slide_gain: f(self.friction_slide_gain),
            table: self.table,
            slots: self.slots,
            friction_table: self.friction_table,
            friction_pad: self.friction_pad,
        }
    }
}

impl LaneParams<f64> {
    /// The f32 mirror uploaded to the GPU.
    pub fn to_f32(&self) -> LaneParams<f32> {
        self.map(|x| x as f32)
    }
}

impl<T: Copy + Default> Default for LaneState<T> {
    fn default() -> Self {
        let z = T::default();
        LaneState {
            q: z,
            v: z,
            shift: z,
            sum: z,
            sum_c: z,
            sumsq: z,
            sumsq_c: z,
            cyc_sum: z,
            cyc_sumsq: z,
            min_um: z,
            max_um: z,
            max_force: z,
            ring: [z; POINCARE_RING],
            maxdiff: [z; MAX_PERIOD],
            fourier: [z; FOURIER_SUMS],
            fourier_c: [z; FOURIER_SUMS],
            cyc_fourier: [z; FOURIER_SUMS],
            friction: [z; FRICTION_SUMS],
            cyc_friction: [z; FRICTION_SUMS],
            n_separated: 0,
            n_back: 0,
            n_impacts: 0,
            contact: 0,
            poincare: 0,
            status: 0,
        }
    }
}

impl<T: Copy> LaneState<T> {
    /// The same state in another scalar type (`f` converts each scalar field).
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> LaneState<U> {
        LaneState {
            q: f(self.q),
            v: f(self.v),
            shift: f(self.shift),
            sum: f(self.sum),
            sum_c: f(self.sum_c),
            sumsq: f(self.sumsq),
            sumsq_c: f(self.sumsq_c),
            cyc_sum: f(self.cyc_sum),
            cyc_sumsq: f(self.cyc_sumsq),
            min_um: f(self.min_um),
            max_um: f(self.max_um),
            max_force: f(self.max_force),
            ring: self.ring.map(&f),
            maxdiff: self.maxdiff.map(&f),
            fourier: self.fourier.map(&f),
            fourier_c: self.fourier_c.map(&f),
            cyc_fourier: self.cyc_fourier.map(&f),
            friction: self.friction.map(&f),
            cyc_friction: self.cyc_friction.map(&f),
            n_separated: self.n_separated,
            n_back: self.n_back,
            n_impacts: self.n_impacts,
            contact: self.contact,
            poincare: self.poincare,
            status: self.status,
        }
    }
}

impl LaneState<f32> {
    /// Widens a state read back from the GPU.
    pub fn to_f64(&self) -> LaneState<f64> {
        self.map(f64::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `shaders/layout.wgsl` is the generator's output (regenerate with GEARSWEEP_BLESS=1).
    #[test]
    fn layout_wgsl_is_the_generated_prelude() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/layout.wgsl");
        let want = wgsl_prelude(UNIFORM_TABLE_VEC4S);
        if std::env::var_os("GEARSWEEP_BLESS").is_some() {
            std::fs::write(&path, &want).unwrap();
        }
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            have == want,
            "shaders/layout.wgsl is stale: run GEARSWEEP_BLESS=1 cargo test layout_wgsl"
        );
    }

    #[test]
    fn members_cover_the_structs_without_padding() {
        fn check<S: WgslStruct>(size: usize) {
            let m = S::members();
            let mut at = 0;
            for x in &m {
                assert_eq!(x.offset, at, "{}.{}", S::NAME, x.name);
                at += x.size;
            }
            assert_eq!(at, size, "{}", S::NAME);
        }
        check::<LaneParams<f32>>(LANE_PARAMS_F32_BYTES);
        check::<LaneState<f32>>(LANE_STATE_F32_BYTES);
        check::<ChunkUniform>(std::mem::size_of::<ChunkUniform>());
        check::<SystemParams<f32>>(std::mem::size_of::<SystemParams<f32>>());
        check::<SystemState<f32>>(std::mem::size_of::<SystemState<f32>>());
        // The f64 instantiations have the same members in the same order, also unpadded.
        assert_eq!(
            std::mem::size_of::<LaneState<f64>>(),
            (12 + POINCARE_RING + MAX_PERIOD + 3 * FOURIER_SUMS + 2 * FRICTION_SUMS) * 8 + 6 * 4
        );
        assert_eq!(std::mem::size_of::<LaneParams<f64>>(), 9 * 8 + 4 * 4);
    }
}
