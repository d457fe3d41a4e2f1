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
