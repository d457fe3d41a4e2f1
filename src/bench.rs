//! The standard benchmark workload: GP1's node table, backlash, and a spread of speeds, loads
//! and backlashes over the lanes (so lanes take different branches of the backlash law).

use crate::integrators::Batch;
use crate::model::layout::{LaneInputs, LaneParams};
use crate::model::{NodeTable, Schedule};

/// The paper's pair GP1 (`sweeps/pairs/gp1.toml`, embedded).
pub const GP1_TOML: &str = include_str!("../sweeps/pairs/gp1.toml");

/// GP1's analytical node table at `steps_per_mesh`.
pub fn gp1_node_table(steps_per_mesh: u32) -> crate::Result<NodeTable> {
    let doc: toml::Value =
        toml::from_str(GP1_TOML).map_err(|e| crate::Error::Other(e.to_string()))?;
    let case = crate::model::CaseFile::from_value(doc, std::path::Path::new("gp1.toml"))?;
    crate::model::PairModel::from_case(&case)?.node_table(steps_per_mesh)
}

/// Steps per mesh period of the standard workload.
pub const WORKLOAD_STEPS_PER_MESH: u32 = 250;

/// Most lanes `bench` runs (2²², about 1.3 GB of lane parameters and states in f64).
pub const MAX_LANES: usize = 1 << 22;
/// Most RK4 steps per lane `bench` runs.
pub const MAX_STEPS: u32 = 100_000_000;
/// Most repetitions `bench` runs.
pub const MAX_REPEAT: usize = 1000;

/// Checks `bench`'s `--lanes`, `--steps` and `--repeat` against the workload's rules (nothing
/// is rounded or clamped silently).
pub fn check_args(lanes: usize, steps: u32, repeat: usize) -> crate::Result<()> {
    use crate::Error;
    let m = WORKLOAD_STEPS_PER_MESH;
    if !(1..=MAX_LANES).contains(&lanes) {
        return Err(Error::input(
            "--lanes",
            lanes,
            format!(
                "must be between 1 and {MAX_LANES} (2^22; each lane holds about 320 bytes in f64)"
            ),
        ));
    }
    if steps < m || steps > MAX_STEPS || steps % m != 0 {
        return Err(Error::input(
            "--steps",
            steps,
            format!(
                "must be a multiple of {m} (the workload's steps per mesh period) between {m} and {MAX_STEPS}; e.g. {}",
                (steps.clamp(m, MAX_STEPS) / m * m).max(m)
            ),
        ));
    }
    if !(1..=MAX_REPEAT).contains(&repeat) {
        return Err(Error::input(
            "--repeat",
            repeat,
            format!("must be between 1 and {MAX_REPEAT} (the median of the runs is reported)"),
        ));
    }
    Ok(())
}

/// The standard workload: `lanes` lanes × `steps` RK4 steps (M = 250; half transient, half
/// recorded) on GP1's tabulated analytical stiffness (or `table`), with backlash, STE, and
/// speed ratios 0.3–1.5 spread over the lanes so that they take every branch of the backlash law.
pub fn standard_workload(lanes: usize, steps: u32, table: Option<NodeTable>) -> Batch {
    let m = WORKLOAD_STEPS_PER_MESH;
    let table = table
        .or_else(|| gp1_node_table(m).ok())
        .unwrap_or_else(|| synthetic_table(m, 1.54));
    let cycles = steps.div_ceil(m);
    let schedule = Schedule {
        steps_per_mesh: m,
        transient_mesh_cycles: cycles / 2,
        record_mesh_cycles: cycles - cycles / 2,
    };
    let lanes = (0..lanes)
        .map(|i| {
            let u = (i as f64 + 0.5) / lanes as f64;
            let omega = 0.3 + 1.2 * u; // speed ratio 0.3 .. 1.5
            let inputs = LaneInputs {
                speed_ratio: omega,
                damping_ratio: 0.05,
                load_um: 1.0,
                backlash_um: 0.5 + 4.0 * ((i * 7919) % 97) as f64 / 97.0,
                ste_amplitude_um: 0.2,
                dte0_um: 1.0,
                velocity0: 0.0,
            };
            LaneParams::new(&inputs, 0, table.slots)
        })
        .collect();
    Batch {
        schedule,
        tables: vec![table],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    }
}

/// The `[system]` of the 6-degree-of-freedom benchmark lanes (`bench --system`): GP1 with a
/// motor and a load on torsional shafts and both gears on bearings (5 integrated coordinates).
pub const SYSTEM_TOML: &str = "
[system]
motor_inertia_kg_m2 = 0.02
input_shaft_stiffness_nm_per_rad = 3.0e5
load_inertia_kg_m2 = 0.08
output_shaft_stiffness_nm_per_rad = 6.0e5
bearing_stiffness_n_per_um = [400, 500]
";

/// [`standard_workload`] with every lane carrying the 6-DOF system of [`SYSTEM_TOML`]: each
/// lane's Ω (0.3–1.5 of the mesh-dominant mode), load (F_n/k_m = 1 µm) and start become its
/// system parameters; the mesh and its table are the standard workload's.
pub fn system_workload(lanes: usize, steps: u32) -> crate::Result<Batch> {
    let text = format!("{GP1_TOML}\n[operating]\nspeed_ratio = 1.0\n{SYSTEM_TOML}");
    let doc: toml::Value = toml::from_str(&text).map_err(|e| crate::Error::Other(e.to_string()))?;
    let case = crate::model::CaseFile::from_value(doc, std::path::Path::new("gp1.toml"))?;
    let pair = crate::model::PairModel::from_case(&case)?;
    let sys = pair
        .system
        .as_ref()
        .ok_or_else(|| crate::Error::Other("the benchmark system adds no coordinate".into()))?;
    let mut b = standard_workload(
        lanes,
        steps,
        Some(pair.node_table(WORKLOAD_STEPS_PER_MESH)?),
    );
    let (f_n, k_m) = (pair.natural_frequency_hz(), pair.mean_stiffness_n_per_m);
    let n = b.lanes.len();
    b.systems = b
        .lanes
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let omega = 0.3 + 1.2 * (i as f64 + 0.5) / n as f64;
            sys.model.lane(
                omega * f_n,
                l.load_um * 1e-6 * k_m,
                0.05,
                l.dte0_um,
                l.velocity0,
            )
        })
        .collect();
    Ok(b)
}

/// A synthetic two-slot node table for contact ratio `eps` (between 1 and 2): each pair's
/// stiffness along the path of contact is a parabola 0.75..1.0, normalised to mean 1.
pub fn synthetic_table(steps_per_mesh: u32, eps: f64) -> NodeTable {
    let pair = |s: f64| {
        let x = s / eps;
        0.75 + x * (1.0 - x)
    };
    let slot = move |phase: f64| {
        let phi = phase.rem_euclid(1.0);
        [
            pair(phi),
            if phi + 1.0 < eps {
                pair(phi + 1.0)
            } else {
                0.0
            },
            0.0,
        ]
    };
    // Mean of the exact curve: ∫ over the path of contact / 1 cycle.
    let mean = (0..100_000)
        .map(|i| {
            let k = slot(i as f64 / 1e5);
            k[0] + k[1]
        })
        .sum::<f64>()
        / 1e5;
    NodeTable::build(steps_per_mesh, mean, &slot, &|_| [0.0; 3])
}

/// Writes the SDOF benchmark workload for the peers in `benches/peers/` (the same equations
/// in another framework) into `dir`: `schedule.json` (steps per mesh, transient and record
/// cycles, h, h/6), `table.csv` (the f64 kernel table, 2M + 1 nodes: κ0 κ1 κ2 e0 e1 e2 cos
/// trig), `lanes.csv` (per lane: stiffness and damping gains, load, backlash, STE, x_d and its
/// rate at the start) and `expected.csv` (this engine's f64 record-window figures of every
/// lane: x_d min, max, mean and RMS, the largest tooth force, the separated and back-flank step
/// counts and the impact count), so a peer can check it integrated
/// the same loop before its time is compared.
pub fn export_workload(batch: &Batch, dir: &std::path::Path) -> crate::Result<()> {
    use crate::integrators::cpu::run_batch;
    use crate::integrators::kernel::step_sizes;
    use crate::integrators::Control;
    use std::fmt::Write as _;
    let io = |e: std::io::Error| crate::Error::Other(format!("{}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(io)?;
    let s = &batch.schedule;
    let (h, sixth) = step_sizes::<f64>(s.steps_per_mesh);
    let schedule = serde_json::json!({
        "steps_per_mesh": s.steps_per_mesh,
        "transient_mesh_cycles": s.transient_mesh_cycles,
        "record_mesh_cycles": s.record_mesh_cycles,
        "slots": batch.lanes.first().map_or(3, |l| l.slots),
        "h": h,
        "sixth": sixth,
    });
    let mut table = String::from("k0,k1,k2,e0,e1,e2,cos,trig\n");
    for node in batch
        .kernel_tables::<f64>(0..1)
        .chunks(crate::model::layout::NODE_STRIDE)
    {
        let row: Vec<String> = node.iter().map(|x| format!("{x:e}")).collect();
        let _ = writeln!(table, "{}", row.join(","));
    }
    let mut lanes = String::from("a,b,f,d,ste,q0,v0\n");
    for l in &batch.lanes {
        let _ = writeln!(
            lanes,
            "{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            l.stiffness_gain,
            l.damping_gain,
            l.load_um,
            l.backlash_um,
            l.ste_amplitude_um,
            l.dte0_um,
            l.velocity0
        );
    }
    let finals = run_batch::<f64>(batch, &Control::default())?;
    let mut expected = String::from("min,max,max_force,mean,rms,n_separated,n_back,n_impacts\n");
    let n = s.record_steps() as f64;
    for f in &finals {
        let mean = f.sum / n;
        let var = (f.sumsq / n - mean * mean).max(0.0);
        let _ = writeln!(
            expected,
            "{:e},{:e},{:e},{:e},{:e},{},{},{}",
            f.min_um,
            f.max_um,
            f.max_force,
            f.shift + mean,
            var.sqrt(),
            f.n_separated,
            f.n_back,
            f.n_impacts
        );
    }
    for (name, text) in [
        ("schedule.json", schedule.to_string()),
        ("table.csv", table),
        ("lanes.csv", lanes),
        ("expected.csv", expected),
    ] {
        std::fs::write(dir.join(name), text).map_err(io)?;
    }
    Ok(())
}

/// Work of one lane-step, counted from `integrators/kernel.rs` (docs/performance.md derives
/// each figure): vector operations per lane, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepCost {
    /// Additions, subtractions and multiplications (the flops of the FMA-peak fraction).
    pub arith: u32,
    /// max / min (the backlash and clearance laws, the running extremes).
    pub minmax: u32,
    /// Comparisons, mask logic and selects (contact state and counters).
    pub logic: u32,
}

impl StepCost {
    /// Every vector operation.
    pub fn ops(self) -> u32 {
        self.arith + self.minmax + self.logic
    }
}

/// The cost of one SDOF lane-step with `slots` tooth-pair slots: a transient step (RK4 with the
/// start-of-step force evaluated) or a recorded one (RK4 reusing the previous observation, the
/// observation, the core metrics, and the ten spectrum sums with `spectrum`).
pub fn sdof_step_cost(slots: u32, recorded: bool, spectrum: bool) -> StepCost {
    let s = slots;
    // One force evaluation: base = q + A cos (2), per slot u, u + δ, sum, κ·g, f + (5) and
    // max, min (2).
    let force = StepCost {
        arith: 2 + 5 * s,
        minmax: 2 * s,
        logic: 0,
    };
    // a1 (4), three accelerations (force + 4 each), the stage states (12), the update (12).
    let rk4 = StepCost {
        arith: 4 + 3 * (force.arith + 4) + 12 + 12,
        minmax: 3 * force.minmax,
        logic: 0,
    };
    if !recorded {
        return StepCost {
            arith: rk4.arith + force.arith,
            minmax: rk4.minmax + force.minmax,
            logic: 0,
        };
    }
    // Observation: the force plus two comparisons and two ors per slot and two selects; the
    // core metrics: x, Σx, x², Σx² (4), min, max, max force (3), the three counters (11).
    StepCost {
        arith: rk4.arith + force.arith + 4 + if spectrum { 21 } else { 0 },
        minmax: rk4.minmax + force.minmax + 3,
        logic: 4 * s + 2 + 11,
    }
}

/// The cost of one lane-step of a lumped system with `dof` coordinates (D ≥ 2): four stage
/// evaluations (the tooth force and mesh damping, D − 1 element forces k̂ g_h(ρ) + ĉ ρ',
/// φ_s − φ, and the Ĝ product: 2D + 4(D − 1) operations for the arrowhead, 2D² for a full Ĝ),
/// three stage states and the update (24 D); a recorded step adds the element-force extremes
/// and the SDOF's observation and core metrics (and the spectrum sums with `spectrum`).
pub fn system_step_cost(
    slots: u32,
    dof: u32,
    arrow: bool,
    recorded: bool,
    spectrum: bool,
) -> StepCost {
    let (s, d) = (slots, dof);
    let force = 2 + 5 * s;
    let product = if arrow {
        2 * d + 4 * (d - 1)
    } else {
        2 * d * d
    };
    let stage = force + 2 + 6 * (d - 1) + d + product;
    let step = StepCost {
        arith: 4 * stage + 24 * d,
        minmax: 4 * (2 * s + 2 * (d - 1)),
        logic: 0,
    };
    if !recorded {
        return step;
    }
    StepCost {
        arith: step.arith + 4 * (d - 1) + force + 4 + if spectrum { 21 } else { 0 },
        minmax: step.minmax + 4 * (d - 1) + 2 * s + 3,
        logic: 4 * s + 2 + 11,
    }
}

/// The mean cost of one lane-step of a benchmark batch (its transient and recorded steps in
/// proportion; every lane of the batch has the first lane's slots and coordinates).
pub fn batch_step_cost(batch: &Batch) -> StepCost {
    let sched = &batch.schedule;
    let slots = batch.lanes.first().map_or(3, |l| l.slots);
    let dof = batch.dof(0);
    let spectrum = batch.groups.spectrum;
    let cost = |recorded: bool| {
        if dof > 1 {
            system_step_cost(slots, dof, true, recorded, spectrum || dof > 1)
        } else {
            sdof_step_cost(slots, recorded, spectrum)
        }
    };
    let (t, r) = (cost(false), cost(true));
    let total = sched.total_steps() as f64;
    let rec = sched.record_steps() as f64 / total;
    let mix = |a: u32, b: u32| ((1.0 - rec) * a as f64 + rec * b as f64).round() as u32;
    StepCost {
        arith: mix(t.arith, r.arith),
        minmax: mix(t.minmax, r.minmax),
        logic: mix(t.logic, r.logic),
    }
}

/// The nominal FMA peak in FLOP/s of this machine from /proc/cpuinfo: cores × 2 FMA pipes ×
/// vector lanes (AVX-512: 8 f64, AVX2: 4) × 2 flops × the clock `cpu MHz` reports (the base
/// clock a VM is given; a core may boost above it). None where /proc/cpuinfo has no clock.
pub fn nominal_fma_peak(f32: bool) -> Option<f64> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let mhz: f64 = info
        .lines()
        .find(|l| l.starts_with("cpu MHz"))?
        .split(':')
        .nth(1)?
        .trim()
        .parse()
        .ok()?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    let lanes = match crate::integrators::cpu::simd_level() {
        "avx512f" => 8.0,
        "avx2" => 4.0,
        _ => 2.0,
    } * if f32 { 2.0 } else { 1.0 };
    Some(cores * 2.0 * lanes * 2.0 * mhz * 1e6)
}

/// This machine's measured FMA throughput in FLOP/s (an FMA counts 2) with every rayon thread
/// running independent multiply-add chains on the widest vectors the CPU has, for f64 and f32,
/// over about `seconds`: the attainable peak the kernel's fraction is quoted against.
pub fn measured_fma_peak(seconds: f64) -> (f64, f64) {
    use rayon::prelude::*;
    let threads = rayon::current_num_threads();
    let run = |f32: bool| -> f64 {
        let start = std::time::Instant::now();
        let flops: f64 = (0..threads)
            .into_par_iter()
            .map(|_| {
                let mut total = 0.0;
                while start.elapsed().as_secs_f64() < seconds {
                    total += if f32 {
                        fma_burst_f32()
                    } else {
                        fma_burst_f64()
                    };
                }
                total
            })
            .sum();
        flops / start.elapsed().as_secs_f64()
    };
    (run(false), run(true))
}

/// Iterations of one FMA burst.
const FMA_BURST: usize = 1 << 20;

fn fma_burst_f64() -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: AVX-512F detected.
        return unsafe { fma_chains::<8>() };
    } else if std::is_x86_feature_detected!("fma") {
        // SAFETY: AVX2 + FMA detected.
        return unsafe { fma_chains_avx2::<4>() };
    }
    fma_chains_portable::<f64, 2>()
}

fn fma_burst_f32() -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: AVX-512F detected.
        return unsafe { fma_chains_f32::<16>() };
    } else if std::is_x86_feature_detected!("fma") {
        // SAFETY: AVX2 + FMA detected.
        return unsafe { fma_chains_avx2_f32::<8>() };
    }
    fma_chains_portable::<f32, 4>()
}

macro_rules! fma_chains_fn {
    ($name:ident, $t:ty, $feature:literal) => {
        /// Twelve independent chains of `acc = acc · a + b` on N-lane arrays (the compiler's
        /// vector FMA under the target feature); returns the flops done.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        unsafe fn $name<const N: usize>() -> f64 {
            fma_chains_portable_inner::<$t, N>(true)
        }
    };
}
fma_chains_fn!(fma_chains, f64, "avx512f,fma");
fma_chains_fn!(fma_chains_f32, f32, "avx512f,fma");

/// Twelve independent chains of AVX2 FMAs (`vfmadd` on 4 f64 / 8 f32 lanes); returns the
/// flops done.
macro_rules! fma_chains_avx2_fn {
    ($name:ident, $reg:ty, $set1:ident, $fmadd:ident, $store:ident, $t:ty, $n:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        unsafe fn $name<const N: usize>() -> f64 {
            use std::arch::x86_64::*;
            let (a, b) = ($set1(0.999_999), $set1(1e-7));
            let mut acc: [$reg; 12] = [$set1(1.0); 12];
            for _ in 0..FMA_BURST {
                for c in acc.iter_mut() {
                    *c = $fmadd(*c, a, b);
                }
            }
            let mut out = [0.0 as $t; $n];
            for c in acc {
                $store(out.as_mut_ptr(), c);
                std::hint::black_box(out);
            }
            (FMA_BURST * 12 * $n * 2) as f64
        }
    };
}
fma_chains_avx2_fn!(
    fma_chains_avx2,
    __m256d,
    _mm256_set1_pd,
    _mm256_fmadd_pd,
    _mm256_storeu_pd,
    f64,
    4
);
fma_chains_avx2_fn!(
    fma_chains_avx2_f32,
    __m256,
    _mm256_set1_ps,
    _mm256_fmadd_ps,
    _mm256_storeu_ps,
    f32,
    8
);

fn fma_chains_portable<T: num_traits::Float + std::iter::Sum, const N: usize>() -> f64 {
    fma_chains_portable_inner::<T, N>(false)
}

#[inline(always)]
fn fma_chains_portable_inner<T: num_traits::Float + std::iter::Sum, const N: usize>(
    fused: bool,
) -> f64 {
    let a = T::from(0.999_999).unwrap_or(T::one());
    let b = T::from(1e-7).unwrap_or(T::zero());
    let mut acc = [[T::one(); N]; 12];
    for _ in 0..FMA_BURST {
        for c in acc.iter_mut() {
            for x in c.iter_mut() {
                *x = if fused { x.mul_add(a, b) } else { *x * a + b };
            }
        }
    }
    std::hint::black_box(acc.iter().flatten().copied().sum::<T>());
    (FMA_BURST * 12 * N * 2) as f64
}

/// This process's user + system CPU time in seconds (/proc/self/stat, in clock ticks of
/// 10 ms), or None where there is no /proc.
pub fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may hold spaces) start at state (field 3).
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let (utime, stime): (f64, f64) = (f.get(11)?.parse().ok()?, f.get(12)?.parse().ok()?);
    Some((utime + stime) / 100.0)
}
