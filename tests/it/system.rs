//! The lumped gear-rotor-bearing model (`[system]`): its modes against closed forms and an
//! independent eigen-solution, energy conservation of the integrated system, the reduction to
//! the SDOF, and the input rules.

use gearsweep::case::Case;
use gearsweep::integrators::cpu::CpuEngine;
use gearsweep::integrators::kernel::{self, BlockParams, BlockSystem};
use gearsweep::integrators::{Control, Engine};
use gearsweep::model::layout::{SystemParams, MAX_DOF};
use gearsweep::model::modes::modal_analysis;
use gearsweep::model::system::{Dof, Element, ElementModel, SystemModel};
use gearsweep::model::CaseFile;
use std::f64::consts::PI;

fn case(text: &str) -> gearsweep::Result<Case> {
    let doc: toml::Value = toml::from_str(text).expect("test TOML parses");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/case.toml");
    Case::resolve(CaseFile::from_value(doc, &path)?)
}

const GP1: &str = "pair = \"pairs/gp1.toml\"\n";

fn element(element: Element, stiffness: f64) -> ElementModel {
    ElementModel {
        element,
        stiffness,
        damping_ratio: 0.0,
        clearance_um: 0.0,
        static_force_per_n: 1.0,
        to_um: 1e6,
    }
}

/// Two inertias on one spring: ω² = k (1/J_1 + 1/J_2), for a shaft (θ coordinates) and for the
/// mesh (r_b θ coordinates: ω² = k (r_1²/J_1 + r_2²/J_2)), plus one rigid-body mode each.
#[test]
fn two_inertia_chains_match_the_closed_form() {
    let (jm, j1, ks) = (0.02, 1.3e-4, 4.0e5);
    let shaft = SystemModel {
        dofs: vec![Dof::MotorRotation, Dof::PinionRotation],
        masses: vec![jm, j1],
        elements: vec![element(Element::InputShaft, ks)],
        b: vec![vec![1.0, -1.0]],
        mesh_damping_mass_kg: 1.0,
    };
    let m = modal_analysis(&shaft);
    let want = (ks * (1.0 / jm + 1.0 / j1)).sqrt() / (2.0 * PI);
    assert_eq!((m.modes.len(), m.rigid_body_modes), (1, 1));
    let rel = (m.modes[0].frequency_hz - want).abs() / want;
    assert!(
        rel < 1e-12,
        "shaft: {} vs {want} ({rel:e})",
        m.modes[0].frequency_hz
    );

    let (r1, r2, j2, km) = (0.025, 0.04, 5.5e-4, 2.1e8);
    let mesh = SystemModel {
        dofs: vec![Dof::PinionRotation, Dof::WheelRotation],
        masses: vec![j1, j2],
        elements: vec![element(Element::Mesh, km)],
        b: vec![vec![r1, -r2]],
        mesh_damping_mass_kg: 1.0,
    };
    let m = modal_analysis(&mesh);
    let want = (km * (r1 * r1 / j1 + r2 * r2 / j2)).sqrt() / (2.0 * PI);
    let rel = (m.modes[0].frequency_hz - want).abs() / want;
    assert!(
        rel < 1e-12,
        "mesh: {} vs {want} ({rel:e})",
        m.modes[0].frequency_hz
    );
    assert!((m.modes[0].mesh_energy_fraction - 1.0).abs() < 1e-12);
}

/// Eigenvalues λ of K x = λ M x for a symmetric tridiagonal K and diagonal M, by Sturm-sequence
/// bisection (the count of negative pivots of K − λM is the number of eigenvalues below λ):
/// independent of nalgebra's eigen-solver.
fn sturm_eigenvalues(diag: &[f64], off: &[f64], mass: &[f64]) -> Vec<f64> {
    let n = diag.len();
    let below = |lam: f64| {
        let mut count = 0;
        let mut d = 1.0;
        for i in 0..n {
            let b2 = if i == 0 { 0.0 } else { off[i - 1] * off[i - 1] };
            d = diag[i] - lam * mass[i] - if i == 0 { 0.0 } else { b2 / d };
            if d < 0.0 {
                count += 1;
            }
            if d == 0.0 {
                d = -1e-300;
            }
        }
        count
    };
    // Gershgorin bound on λ_max of M^-1 K.
    let hi0 = (0..n)
        .map(|i| {
            (diag[i].abs()
                + if i > 0 { off[i - 1].abs() } else { 0.0 }
                + if i + 1 < n { off[i].abs() } else { 0.0 })
                / mass[i]
        })
        .fold(0.0, f64::max);
    (0..n)
        .map(|k| {
            let (mut lo, mut hi) = (-1.0, 2.0 * hi0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if below(mid) > k {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            0.5 * (lo + hi)
        })
        .collect()
}

const CHAIN: &str = "
[dynamics]
inertia_kg_m2 = [1.2e-4, 4.5e-4]
[operating]
speed_ratio = 0.7
load_n_per_mm = 100
[system]
motor_inertia_kg_m2 = 0.02
input_shaft_stiffness_nm_per_rad = 3.0e5
load_inertia_kg_m2 = 0.08
output_shaft_stiffness_nm_per_rad = 6.0e5
";

/// The 4-DOF torsional chain motor–shaft–pinion–mesh–wheel–shaft–load (rigid bearings): its
/// natural frequencies from nalgebra's generalised symmetric eigen-solution agree with a
/// Sturm-bisection solution of the hand-built tridiagonal K and M to 1e-9 relative, and with
/// the eigenvalues of the kernel's own element-coordinate matrices Ĝ·K̂ (the equations both
/// engines integrate).
#[test]
fn four_dof_chain_matches_an_independent_eigen_solution() {
    let c = case(&format!("{GP1}{CHAIN}")).unwrap();
    let sys = c.pair.system.as_ref().expect("the chain adds coordinates");
    assert_eq!(sys.model.dofs.len(), 4);
    let [r1, r2] = c.pair.geometry.base_radius_m;
    let km = c.pair.mean_stiffness_n_per_m;
    let (jm, j1, j2, jl, k1, k2) = (0.02, 1.2e-4, 4.5e-4, 0.08, 3.0e5, 6.0e5);
    let diag = [k1, k1 + km * r1 * r1, km * r2 * r2 + k2, k2];
    let off = [-k1, -km * r1 * r2, -k2];
    let lam = sturm_eigenvalues(&diag, &off, &[jm, j1, j2, jl]);
    // λ_0 is the rigid-body rotation.
    assert!(lam[0].abs() < 1e-6 * lam[3], "rigid body λ = {}", lam[0]);
    let modes = &sys.modes;
    assert_eq!((modes.modes.len(), modes.rigid_body_modes), (3, 1));
    let mut worst = 0.0f64;
    for (m, l) in modes.modes.iter().zip(&lam[1..]) {
        let want = l.sqrt() / (2.0 * PI);
        worst = worst.max((m.frequency_hz - want).abs() / want);
    }
    assert!(worst < 1e-9, "nalgebra vs Sturm: {worst:e}");

    // The kernel's coordinates: ρ'' = −Ĝ K̂ ρ (linear, f_mesh = 1 Hz so Ĝ is in 1/s²).
    let p = sys.model.lane(1.0, 1.0, 0.0, 0.0, 0.0);
    let d = p.dof as usize;
    let gk = nalgebra::DMatrix::from_fn(d, d, |i, j| p.gain[i * MAX_DOF + j] * p.stiffness[j]);
    let mut ev: Vec<f64> = gk
        .complex_eigenvalues()
        .iter()
        .map(|z| z.re.sqrt() / (2.0 * PI))
        .collect();
    ev.sort_by(f64::total_cmp);
    for (m, e) in modes.modes.iter().zip(&ev) {
        let rel = (m.frequency_hz - e).abs() / e;
        assert!(
            rel < 1e-9,
            "kernel matrices {e} vs modes {}",
            m.frequency_hz
        );
    }
    // Energy shares of each mode add up to 1, and the mesh-dominant mode is f_n.
    for m in &modes.modes {
        let s: f64 = m.energy_fractions.iter().map(|(_, f)| f).sum();
        assert!((s - 1.0).abs() < 1e-12);
    }
    assert_eq!(
        c.pair.natural_frequency_hz(),
        modes.mesh_dominant().frequency_hz
    );
}

const FULL: &str = "
[stiffness]
model = \"constant\"
mean_n_per_um = 200
[dynamics]
damping_ratio = 0.0
[operating]
speed_ratio = 0.6
load_n_per_mm = 100
backlash_um = 10
[system]
motor_inertia_kg_m2 = 0.02
input_shaft_stiffness_nm_per_rad = 3.0e5
input_shaft_damping_ratio = 0.0
load_inertia_kg_m2 = 0.08
output_shaft_stiffness_nm_per_rad = 6.0e5
output_shaft_damping_ratio = 0.0
bearing_stiffness_n_per_um = [400, 500]
bearing_damping_ratio = 0.0
";

/// With every damping ratio 0 and a constant mesh stiffness (contact kept: the perturbation is
/// below the static deflection), the total energy ½ρ'ᵀĜ⁻¹ρ' + ½ρᵀK̂ρ − φ_sᵀρ of the 5-coordinate
/// system integrated by the kernel's RK4 step stays constant to the RK4 error level over 10⁴
/// steps. Measured: a drift of 3.9e-7 of the oscillation energy at M = 256 steps per mesh and
/// 6.1e-9 at M = 512 (64× less: RK4's (ωh)⁶ amplitude error per step on a linear
/// oscillation).
#[test]
#[allow(clippy::needless_range_loop)]
fn undamped_system_conserves_energy() {
    let mut drift = Vec::new();
    for m in [256u32, 512] {
        let c = case(&format!(
            "{GP1}{FULL}[integration]\nsteps_per_mesh = {m}\ntransient_mesh_cycles = 0\nrecord_mesh_cycles = 40\n"
        ))
        .unwrap();
        let mut lane = c.lane();
        let static_um = lane.dte0_um;
        lane.dte0_um = static_um + 0.4 * static_um;
        let sp: SystemParams<f64> = c.point.system_params(&c.pair, &lane).unwrap();
        assert_eq!(sp.dof, 5);
        let d = 5;
        let table = c.batch().kernel_tables::<f64>(0..1);
        let bp = BlockParams::<f64, 1>::new(std::slice::from_ref(&lane));
        let bs = BlockSystem::<f64, 1>::new(std::slice::from_ref(&sp));
        let mut x = [[0.0f64; 1]; MAX_DOF];
        let mut u = x;
        x[0][0] = lane.dte0_um;
        u[0][0] = lane.velocity0;
        for e in 1..d {
            (x[e][0], u[e][0]) = (sp.coord0[e], sp.rate0[e]);
        }
        let g = nalgebra::DMatrix::from_fn(d, d, |i, j| sp.gain[i * MAX_DOF + j]);
        let ginv = g.try_inverse().expect("Ĝ is positive definite");
        let kappa: f64 = table[0..3].iter().sum();
        let energy = |x: &[[f64; 1]; MAX_DOF], u: &[[f64; 1]; MAX_DOF]| {
            let mut t = 0.0;
            for i in 0..d {
                for j in 0..d {
                    t += 0.5 * u[i][0] * ginv[(i, j)] * u[j][0];
                }
            }
            let mut v = 0.5 * kappa * x[0][0] * x[0][0] - sp.static_force[0] * x[0][0];
            for e in 1..d {
                v += 0.5 * sp.stiffness[e] * x[e][0] * x[e][0] - sp.static_force[e] * x[e][0];
            }
            t + v
        };
        // The equilibrium's energy, to measure the drift against the oscillation energy.
        let mut xe = [[0.0f64; 1]; MAX_DOF];
        xe[0][0] = sp.static_force[0] / kappa;
        for e in 1..d {
            xe[e][0] = sp.static_force[e] / sp.stiffness[e];
        }
        let e_eq = energy(&xe, &[[0.0; 1]; MAX_DOF]);
        let h0 = energy(&x, &u);
        let (h, sixth) = kernel::step_sizes::<f64>(m);
        let mut worst = 0.0f64;
        for k in 0..10_000u32 {
            let nodes = kernel::step_nodes(&table, k % m);
            kernel::sys_rk4_step::<f64, 3, 5, 1>(&mut x, &mut u, nodes, &bp, &bs, h, sixth);
            assert!(x[0][0] > 0.0, "contact kept (linear mesh)");
            worst = worst.max((energy(&x, &u) - h0).abs());
        }
        drift.push(worst / (h0 - e_eq));
    }
    eprintln!(
        "energy drift / oscillation energy over 1e4 steps: M=256 {:.2e}, M=512 {:.2e}",
        drift[0], drift[1]
    );
    assert!(drift[0] < 1e-6, "drift {:e}", drift[0]);
    assert!(drift[1] < drift[0] / 32.0, "RK4 order: {drift:?}");
}

fn metrics(text: &str) -> serde_json::Value {
    let c = case(text).unwrap();
    let (states, sys) = CpuEngine::default()
        .run_systems(&c.batch(), &Control::default())
        .unwrap();
    c.metrics(&states[0], sys.first()).to_json()
}

const POINT: &str = "
[operating]
pinion_speed_rad_s = 2000
load_n_per_mm = 100
backlash_um = 20
[integration]
transient_mesh_cycles = 150
record_mesh_cycles = 50
";

/// A `[system]` that adds no coordinate is the SDOF, bit for bit: an empty table, and drive
/// inertias on rigid shafts (lumped with the gears) against `[dynamics] inertia_kg_m2` of the
/// lumped values.
#[test]
fn systems_without_extra_coordinates_are_the_sdof_bit_for_bit() {
    let sdof = metrics(&format!("{GP1}{POINT}"));
    let empty = metrics(&format!("{GP1}{POINT}[system]\n"));
    assert_eq!(sdof, empty);
    let c = case(&format!("{GP1}{POINT}")).unwrap();
    let j = c.pair.geometry.solid_blank_inertia_kg_m2(&c.pair.material);
    let lumped = metrics(&format!(
        "{GP1}{POINT}[system]\nmotor_inertia_kg_m2 = 0.001\nload_inertia_kg_m2 = 0.002\n"
    ));
    let given = metrics(&format!(
        "{GP1}{POINT}[dynamics]\ninertia_kg_m2 = [{:?}, {:?}]\n",
        j[0] + 0.001,
        j[1] + 0.002
    ));
    assert_eq!(lumped, given);
    assert_ne!(lumped, sdof);
}

/// Stiffer and stiffer bearings converge to the SDOF (the same pinion speed): the DTE's mean,
/// RMS and peak-to-peak approach the SDOF's as 1/k_b (measured: largest relative difference
/// 2.6e-1, 3.9e-2, 3.5e-3 at k_b = 1e3, 1e4, 1e5 N/µm, against k_m = 186 N/µm).
#[test]
fn stiff_bearings_converge_to_the_sdof() {
    let sdof = metrics(&format!("{GP1}{POINT}"));
    let mut last = f64::INFINITY;
    for kb in [1e3, 1e4, 1e5] {
        let m = metrics(&format!(
            "{GP1}{POINT}[system]\nbearing_stiffness_n_per_um = [{kb}, {kb}]\n"
        ));
        let err = ["dte_mean_um", "dte_pp_um", "dte_rms_um"]
            .iter()
            .map(|k| {
                let (a, b) = (m[k].as_f64().unwrap(), sdof[k].as_f64().unwrap());
                (a - b).abs() / b.abs()
            })
            .fold(0.0, f64::max);
        eprintln!("k_b = {kb} N/µm: largest relative difference to the SDOF {err:.3e}");
        assert!(err < 0.2 * last, "k_b = {kb}: {err} not below 0.2 × {last}");
        last = err;
        let fb = m["pinion_bearing_force_max_n"].as_f64().unwrap();
        // The bearing carries the mean load F_n = 100 N/mm × 12 mm, dynamically amplified.
        assert!(fb >= 0.99 * 1200.0, "bearing force {fb}");
    }
    assert!(last < 5e-3, "k_b = 1e5 N/µm: {last}");
}

/// Input rules of `[system]`, each error naming its key.
#[test]
fn system_inputs_are_checked_by_key() {
    let bad = [
        ("motor_inertia_kg_m2 = inf", "system.motor_inertia_kg_m2"),
        (
            "input_shaft_stiffness_nm_per_rad = 1e5",
            "system.motor_inertia_kg_m2",
        ),
        (
            "motor_inertia_kg_m2 = 0.01\ninput_shaft_stiffness_nm_per_rad = -1",
            "system.input_shaft_stiffness_nm_per_rad",
        ),
        (
            "bearing_clearance_um = [5, 5]",
            "system.bearing_clearance_um[0]",
        ),
        (
            "bearing_stiffness_n_per_um = [0, 300]",
            "system.bearing_stiffness_n_per_um[0]",
        ),
        (
            "bearing_stiffness_n_per_um = [300, 300]\nbearing_damping_ratio = 1.5",
            "system.bearing_damping_ratio",
        ),
        (
            "bearing_stiffnes_n_per_um = [300, 300]",
            "bearing_stiffnes_n_per_um",
        ),
    ];
    for (body, key) in bad {
        let e = case(&format!("{GP1}{POINT}[system]\n{body}\n"))
            .err()
            .unwrap_or_else(|| panic!("accepted: {body}"))
            .to_string();
        assert!(e.contains(key), "{body}: {e}");
    }
    let e = case(&format!(
        "{GP1}{POINT}[dynamics]\nnatural_frequency_hz = 4419\n[system]\nbearing_stiffness_n_per_um = [300, 300]\n"
    ))
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("dynamics.natural_frequency_hz"), "{e}");
}

/// A bearing clearance adds the three-state law to the bearing: at a load whose dynamic bearing
/// force swings through zero the pinion crosses the clearance (the bearing force range then
/// includes the free flight), while a clearance-free bearing stays linear; the mesh metrics of
/// the clearance case differ.
#[test]
fn bearing_clearance_changes_the_response() {
    let base = format!(
        "{GP1}
[operating]
speed_ratio = 1.0
load_n_per_mm = 20
backlash_um = 20
[excitation]
ste_amplitude_um = 2.0
[integration]
transient_mesh_cycles = 150
record_mesh_cycles = 50
[system]
bearing_stiffness_n_per_um = [300, 300]
"
    );
    let linear = metrics(&base);
    let loose = metrics(&format!("{base}bearing_clearance_um = [20, 20]\n"));
    for m in [&linear, &loose] {
        assert!(m["pinion_bearing_force_max_n"].as_f64().unwrap() > 0.0);
        assert!(m["input_shaft_torque_amp_nm"].is_null());
    }
    let a = linear["dte_pp_um"].as_f64().unwrap();
    let b = loose["dte_pp_um"].as_f64().unwrap();
    assert!(
        (a - b).abs() > 1e-3 * a,
        "clearance changed nothing: {a} vs {b}"
    );
}

/// A sweep over a structural `[system]` axis with continuation: the system columns are filled,
/// `natural_frequency_hz` is the mesh-dominant mode of `gearsweep modes`, and a resumed run
/// (stopped after one chunk) equals the uninterrupted one row for row.
#[test]
fn system_sweep_with_continuation_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let pair = crate::common::repo("sweeps/pairs/gp1.toml");
    let file = dir.path().join("sys.toml");
    std::fs::write(
        &file,
        format!(
            "pair = {:?}
[operating]
load_n_per_mm = 10
backlash_um = 20
[excitation]
ste_amplitude_um = 1.0
[system]
bearing_stiffness_n_per_um = [300, 300]
bearing_clearance_um = [1.0, 0.0]
[integration]
steps_per_mesh = 256
transient_mesh_cycles = 60
record_mesh_cycles = 20
[sweep]
speed_ratio = {{ from = 0.5, to = 1.2, steps = 5 }}
\"system.bearing_clearance_um[0]\" = [0.5, 5.0]
continuation = \"both\"
chunk_lanes = 2
",
            pair.display().to_string()
        ),
    )
    .unwrap();
    let whole = dir.path().join("whole");
    let f = file.to_str().unwrap();
    crate::common::run_ok(&[
        "sweep",
        f,
        "--out",
        whole.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    let cut = dir.path().join("cut");
    let c = cut.to_str().unwrap();
    let o = crate::common::gearsweep(&[
        "sweep",
        f,
        "--out",
        c,
        "--backend",
        "cpu",
        "--stop-after-chunks",
        "1",
    ]);
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    crate::common::run_ok(&["sweep", f, "--out", c, "--backend", "cpu", "--resume"]);
    let a = std::fs::read_to_string(whole.join("results.csv")).unwrap();
    let b = std::fs::read_to_string(cut.join("results.csv")).unwrap();
    assert_eq!(a, b, "resumed == uninterrupted");
    let mut rd = csv::Reader::from_reader(a.as_bytes());
    let head = rd.headers().unwrap().clone();
    let col = |n: &str| {
        head.iter()
            .position(|h| h == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 2 * 5 * 2);
    let modes = crate::common::run_ok(&["modes", f, "--json"]);
    let m: serde_json::Value = serde_json::from_slice(&modes.stdout).unwrap();
    let f_n = m["mesh_dominant_frequency_hz"].as_f64().unwrap();
    for r in &rows {
        let fnat: f64 = r[col("natural_frequency_hz")].parse().unwrap();
        assert!((fnat - f_n).abs() <= 1e-9 * f_n, "{fnat} vs {f_n}");
        assert!(["loaded", "lift_off", "double_sided"].contains(&&r[col("pinion_bearing_regime")]));
        assert_eq!(
            &r[col("wheel_bearing_regime")],
            "",
            "no clearance: no regime"
        );
        let fb: f64 = r[col("pinion_bearing_force_max_n")].parse().unwrap();
        assert!(fb > 0.0);
        assert_eq!(&r[col("input_shaft_torque_amp_nm")], "");
    }
}

/// `simulate --out` of a `[system]` case: its time series and spectrum come from the same
/// system coordinates as the engine's metrics (the spectrum's order 1 equals the device-side
/// `dte_amp_order1_um`), and the JSON carries the bearing metrics.
#[test]
fn simulate_writes_the_system_time_series_and_spectrum() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("case.toml");
    std::fs::write(
        &file,
        format!(
            "pair = {:?}
[operating]
speed_ratio = 0.5
load_n_per_mm = 10
backlash_um = 20
[excitation]
ste_amplitude_um = 1.0
[integration]
transient_mesh_cycles = 100
record_mesh_cycles = 40
[system]
bearing_stiffness_n_per_um = [300, 300]
bearing_clearance_um = [10, 0]
",
            crate::common::repo("sweeps/pairs/gp1.toml")
                .display()
                .to_string()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    crate::common::run_ok(&[
        "simulate",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let mut rd = csv::Reader::from_path(out.join("spectrum.csv")).unwrap();
    let order1: f64 = rd
        .records()
        .map(|r| r.unwrap())
        .find(|r| (r[0].parse::<f64>().unwrap() - 1.0).abs() < 1e-9)
        .unwrap()[2]
        .parse()
        .unwrap();
    let dev = m["dte_amp_order1_um"].as_f64().unwrap();
    assert!(
        (order1 - dev).abs() <= 1e-9 * dev,
        "spectrum {order1} vs device {dev}"
    );
    assert!(m["pinion_bearing_force_max_n"].as_f64().unwrap() > 0.0);
    assert!(m["pinion_bearing_regime"].is_string());
    assert!(m["mesh_mode_energy_fraction"].as_f64().unwrap() < 1.0);
}
