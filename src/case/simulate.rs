//! The `simulate --json` object ([`simulate_report`]) and the f64 CPU trajectory of one case
//! ([`timeseries`], [`timeseries_window`]).

use super::Case;
use crate::error::Result;
use crate::integrators::cpu::{trajectory, Sample};
use crate::model::layout::{contact, LaneState};
use crate::model::{poincare_samples, Metrics};

/// The JSON object printed by `--json` and written to metrics.json.
#[derive(serde::Serialize)]
pub struct SimulateReport<'a> {
    /// The metrics (`Metrics::to_json`), flattened into the object.
    #[serde(flatten)]
    pub metrics: serde_json::Value,
    /// `backend` in the JSON object.
    pub backend: &'a str,
    /// `steps_per_mesh` in the JSON object.
    pub steps_per_mesh: u32,
    /// `transient_mesh_cycles` in the JSON object.
    pub transient_mesh_cycles: u32,
    /// `record_mesh_cycles` in the JSON object.
    pub record_mesh_cycles: u32,
    /// `mean_mesh_stiffness_n_per_um` in the JSON object.
    pub mean_mesh_stiffness_n_per_um: f64,
    /// `equivalent_mass_kg` in the JSON object.
    pub equivalent_mass_kg: f64,
    /// `backlash_um` in the JSON object.
    pub backlash_um: f64,
    /// `load_n_per_mm` in the JSON object.
    pub load_n_per_mm: f64,
    /// Helical pairs only: the normal force per face width F_bn/b = (F_bt/b)/cos β_b.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal_load_n_per_mm: Option<f64>,
    /// `damping_ratio` in the JSON object.
    pub damping_ratio: f64,
    /// Issue 23: `pinion_torque_nm`, `power_kw`, `friction_coefficient`, `mesh_efficiency`,
    /// `friction_power_loss_w` (cases with `[friction]` or a torque/power load).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub friction: Option<crate::model::FrictionMetrics>,
    /// The last `integration.poincare_samples` Poincaré samples x_d \[µm\], oldest first.
    pub poincare_um: Vec<f64>,
    /// Warnings about the run (a transient too short for the free response to decay).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// The `simulate --json` object of a case whose lane ended in `state` with metrics `m`,
/// computed by the engine `note`.
pub fn simulate_report<'a>(
    case: &Case,
    state: &LaneState<f64>,
    m: &Metrics,
    note: &'a str,
) -> Result<SimulateReport<'a>> {
    Ok(SimulateReport {
        metrics: m.to_json(),
        backend: note,
        steps_per_mesh: case.schedule.steps_per_mesh,
        transient_mesh_cycles: case.schedule.transient_mesh_cycles,
        record_mesh_cycles: case.schedule.record_mesh_cycles,
        mean_mesh_stiffness_n_per_um: case.pair.mean_stiffness_n_per_m * 1e-6,
        equivalent_mass_kg: case.pair.mass.equivalent_mass_kg,
        backlash_um: case.point.backlash_um,
        load_n_per_mm: case.point.load_n_per_mm,
        normal_load_n_per_mm: normal_load(case),
        damping_ratio: case.point.damping_ratio,
        friction: m.friction.filter(|_| {
            case.point.friction.is_some()
                || !matches!(case.point.load, crate::model::LoadInput::LinePerMm)
        }),
        poincare_um: if m.converged {
            poincare_samples(state, case.file.spec.integration.poincare_count()?)
        } else {
            Vec::new()
        },
        warnings: case.warnings(),
    })
}

/// F_bn/b of a helical pair (`load_n_per_mm` is the transverse F_bt/b); None for spur.
pub fn normal_load(case: &Case) -> Option<f64> {
    let g = &case.pair.geometry;
    g.is_helical()
        .then(|| case.point.load_n_per_mm * g.normal_force_factor())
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

/// The part of the run a time series covers (`simulate --window`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Window {
    /// The record window (the metrics' steps).
    Record,
    /// The transient, from t = 0 to the record start.
    Transient,
    /// The whole run.
    #[default]
    All,
}

impl Window {
    /// The window's \[first, last\] global step indices.
    pub fn steps(self, sched: &crate::model::Schedule) -> (u64, u64) {
        let (begin, total) = (sched.record_begin() as u64, sched.total_steps());
        match self {
            Window::Record => (begin, total),
            Window::Transient => (0, begin),
            Window::All => (0, total),
        }
    }
}

fn default_every(case: &Case) -> u32 {
    let omega = case.point.speed_ratio(&case.pair);
    ((case.schedule.steps_per_mesh as f64 * omega / 16.0).floor() as u32).max(1)
}

/// The first `cycles` mesh cycles (0: the whole run), every `every`-th step (default: ≥ 16
/// samples per natural period). The Python binding's series; `simulate --out` uses
/// [`timeseries_window`].
pub fn timeseries(case: &Case, every: Option<u32>, cycles: u32) -> TimeSeries {
    let total = case.schedule.total_steps();
    let last = match cycles {
        0 => total,
        c => total.min(c as u64 * case.schedule.steps_per_mesh as u64),
    };
    timeseries_steps(case, every.unwrap_or_else(|| default_every(case)), 0, last)
}

/// The last `cycles` mesh cycles of `window` (0: all of it), every `every`-th step from its
/// first (default: ≥ 16 samples per natural period); the first sample is the window's (or the
/// last `cycles`') start, e.g. the record start for [`Window::Record`].
pub fn timeseries_window(
    case: &Case,
    every: Option<u32>,
    window: Window,
    cycles: u32,
) -> TimeSeries {
    let (a, b) = window.steps(&case.schedule);
    let first = match cycles {
        0 => a,
        c => a.max(b.saturating_sub(c as u64 * case.schedule.steps_per_mesh as u64)),
    };
    timeseries_steps(case, every.unwrap_or_else(|| default_every(case)), first, b)
}

/// The samples at global steps first, first + every, … ≤ last.
fn timeseries_steps(case: &Case, every: u32, first: u64, last: u64) -> TimeSeries {
    let sched = case.schedule;
    let f_mesh = case.point.mesh_frequency_hz(&case.pair);
    let every = every.max(1) as u64;
    let mut samples: Vec<Sample> = Vec::new();
    trajectory(
        &case.lane(),
        case.system_lane().as_ref(),
        &case.trajectory_table(),
        sched.steps_per_mesh,
        last as u32,
        1,
        |s| {
            let k = s.step as u64;
            if k >= first && (k - first) % every == 0 {
                samples.push(s);
            }
        },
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
