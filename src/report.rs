//! The reports of the single-case commands, shared by the CLI and the Python binding: the
//! `stiffness --json` object ([`stiffness`], [`stiffness_json`]) and the `simulate --json`
//! object with its time series ([`simulate_report`], [`timeseries`]).

use crate::error::{Error, Result};
use crate::geometry::{validate_material, PairGeometry};
use crate::integrators::cpu::{trajectory, Sample};
use crate::model::layout::contact;
use crate::model::{resolve_mass, Case, CaseFile, MassResolution, Metrics};
use crate::stiffness::{analytical_table, iso6336_method_b, Iso6336Stiffness, MeshStiffnessTable};
use serde_json::json;
use std::path::Path;

/// Largest `--samples` accepted (a cycle table of 16 MiB of f64).
pub const MAX_SAMPLES: usize = 1 << 20;

/// Everything the command computes.
#[derive(Debug, Clone)]
pub struct StiffnessReport {
    /// The pair geometry.
    pub geometry: PairGeometry,
    /// The sampled cycle.
    pub table: MeshStiffnessTable,
    /// ISO 6336-1 Method B cross-check.
    pub iso: Iso6336Stiffness,
    /// m_e and f_n.
    pub mass: MassResolution,
}

/// Computes geometry, table, ISO values and m_e/f_n of a pair (or case) file with `--set`
/// overrides, `samples` per mesh cycle (no output).
pub fn stiffness(file: &Path, sets: &[String], samples: usize) -> Result<StiffnessReport> {
    stiffness_of(CaseFile::load(file, sets)?, samples)
}

/// [`stiffness`] of an already-parsed case (the Python binding passes a dict's document).
pub fn stiffness_of(case: CaseFile, samples: usize) -> Result<StiffnessReport> {
    if !(2..=MAX_SAMPLES).contains(&samples) {
        return Err(Error::input(
            "--samples",
            samples,
            format!("must be between 2 and {MAX_SAMPLES}"),
        ));
    }
    let (pair, material) = case.pair_and_material()?;
    validate_material(&material)?;
    let geometry = PairGeometry::new(&pair)?;
    let table = analytical_table(&geometry, &material, samples)?;
    let iso = iso6336_method_b(&geometry, &material);
    let mass = resolve_mass(
        &case.spec.dynamics,
        table.mean(),
        geometry.base_radius_m,
        || geometry.solid_blank_inertia_kg_m2(&material),
    )?;
    Ok(StiffnessReport {
        geometry,
        table,
        iso,
        mass,
    })
}

/// The `stiffness --json` object.
pub fn stiffness_json(r: &StiffnessReport) -> serde_json::Value {
    let g = &r.geometry;
    let l = g.line_of_action;
    let mm = |v: f64| v * 1e3;
    let pair2 = |v: [f64; 2]| [mm(v[0]), mm(v[1])];
    json!({
        "teeth": g.spec.teeth,
        "module_mm": g.spec.module_mm,
        "profile_shift": g.spec.profile_shift,
        "face_width_mm": g.spec.face_width_mm,
        "contact_ratio": g.contact_ratio,
        "working_pressure_angle_deg": g.working_pressure_angle_rad.to_degrees(),
        "center_distance_mm": mm(g.center_distance_m),
        "zero_backlash_center_distance_mm": mm(g.zero_backlash_center_distance_m),
        "backlash_um": g.backlash_m * 1e6,
        "base_pitch_mm": mm(g.base_pitch_m),
        "base_radius_mm": pair2(g.base_radius_m),
        "tip_radius_mm": pair2(g.tip_radius_m),
        "root_radius_mm": pair2(g.root_radius_m),
        "form_radius_mm": pair2(g.form_radius_m),
        "bore_radius_mm": pair2(g.bore_radius_m),
        "tip_thickness_mm": pair2(g.tip_thickness_m),
        "tip_shortening_coeff": g.tip_shortening_coeff,
        "tip_shortening_applied": g.tip_shortening_applied,
        "line_of_action_mm": { "A": mm(l.a), "B": mm(l.b), "C": mm(l.c), "D": mm(l.d), "E": mm(l.e) },
        "samples": r.table.len(),
        "mesh_stiffness_n_per_um": {
            "mean": r.table.mean() * 1e-6,
            "max": r.table.max() * 1e-6,
            "min": r.table.min() * 1e-6,
        },
        "iso6336": {
            "theoretical_single_n_per_mm_um": r.iso.theoretical_single_n_per_mm_um,
            "single_stiffness_n_per_mm_um": r.iso.single_stiffness_n_per_mm_um,
            "mesh_stiffness_n_per_mm_um": r.iso.mesh_stiffness_n_per_mm_um,
            "mesh_stiffness_n_per_um": r.iso.mesh_stiffness_n_per_um,
            "within_fit_range": r.iso.within_fit_range,
        },
        "equivalent_mass_kg": r.mass.equivalent_mass_kg,
        "natural_frequency_hz": r.mass.natural_frequency_hz,
        "mass_source": r.mass.source,
    })
}

/// The JSON object printed by `--json` and written to metrics.json.
#[derive(serde::Serialize)]
pub struct SimulateReport<'a> {
    /// The metrics (`Metrics::to_json`).
    #[serde(flatten)]
    pub metrics: serde_json::Value,
    /// `backend`.
    pub backend: &'a str,
    /// `steps_per_mesh`.
    pub steps_per_mesh: u32,
    /// `transient_mesh_cycles`.
    pub transient_mesh_cycles: u32,
    /// `record_mesh_cycles`.
    pub record_mesh_cycles: u32,
    /// `mean_mesh_stiffness_n_per_um`.
    pub mean_mesh_stiffness_n_per_um: f64,
    /// `equivalent_mass_kg`.
    pub equivalent_mass_kg: f64,
    /// `backlash_um`.
    pub backlash_um: f64,
    /// `load_n_per_mm`.
    pub load_n_per_mm: f64,
    /// `damping_ratio`.
    pub damping_ratio: f64,
}

/// The `simulate --json` object of a case whose lane gave `m`, computed by the engine `note`.
pub fn simulate_report<'a>(case: &Case, m: &Metrics, note: &'a str) -> SimulateReport<'a> {
    SimulateReport {
        metrics: m.to_json(),
        backend: note,
        steps_per_mesh: case.schedule.steps_per_mesh,
        transient_mesh_cycles: case.schedule.transient_mesh_cycles,
        record_mesh_cycles: case.schedule.record_mesh_cycles,
        mean_mesh_stiffness_n_per_um: case.pair.mean_stiffness_n_per_m * 1e-6,
        equivalent_mass_kg: case.pair.mass.equivalent_mass_kg,
        backlash_um: case.point.backlash_um,
        load_n_per_mm: case.point.load_n_per_mm,
        damping_ratio: case.point.damping_ratio,
    }
}

/// The name of a contact state code in `timeseries.csv`.
pub fn state_name(c: u32) -> &'static str {
    match c {
        contact::DRIVE => "contact",
        contact::SEPARATED => "separated",
        _ => "back_contact",
    }
}

/// The f64 CPU kernel's trajectory from t = 0 in physical units (`simulate --out`'s
/// timeseries.csv, before formatting).
#[derive(Debug, Clone, Default)]
pub struct TimeSeries {
    /// t \[s\].
    pub time_s: Vec<f64>,
    /// Mesh phase in [0, 1).
    pub mesh_phase: Vec<f64>,
    /// x_d \[µm\].
    pub dte_um: Vec<f64>,
    /// dx_d/dt \[mm/s\].
    pub dte_velocity_mm_s: Vec<f64>,
    /// Elastic tooth force \[N\].
    pub tooth_force_n: Vec<f64>,
    /// Mesh stiffness \[N/µm\].
    pub mesh_stiffness_n_per_um: Vec<f64>,
    /// Contact state code (see [`state_name`]).
    pub contact: Vec<u32>,
}

/// The first `cycles` mesh cycles (0: the whole run), every `every`-th step (default: ≥ 16
/// samples per natural period).
pub fn timeseries(case: &Case, every: Option<u32>, cycles: u32) -> TimeSeries {
    let sched = case.schedule;
    let f_mesh = case.point.mesh_frequency_hz(&case.pair);
    let omega = case.point.speed_ratio(&case.pair);
    let every = every
        .unwrap_or_else(|| ((sched.steps_per_mesh as f64 * omega / 16.0).floor() as u32).max(1));
    let mut samples: Vec<Sample> = Vec::new();
    let steps = match cycles {
        0 => sched.total_steps(),
        c => sched
            .total_steps()
            .min(c as u64 * sched.steps_per_mesh as u64),
    };
    trajectory(
        &case.lane(),
        &case.nodes.data,
        sched.steps_per_mesh,
        steps as u32,
        every,
        |s| samples.push(s),
    );
    let km = case.pair.mean_stiffness_n_per_m;
    let mut ts = TimeSeries::default();
    for s in &samples {
        ts.time_s
            .push(s.step as f64 / (sched.steps_per_mesh as f64 * f_mesh));
        ts.mesh_phase
            .push((s.step % sched.steps_per_mesh) as f64 / sched.steps_per_mesh as f64);
        ts.dte_um.push(s.q);
        ts.dte_velocity_mm_s.push(s.v * f_mesh * 1e-3);
        ts.tooth_force_n.push(s.force * km * 1e-6);
        ts.mesh_stiffness_n_per_um.push(s.stiffness * km * 1e-6);
        ts.contact.push(s.contact);
    }
    ts
}
