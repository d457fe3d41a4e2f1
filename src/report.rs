//! The reports of the single-case commands, shared by the CLI and the Python binding: the
//! `stiffness --json` object ([`stiffness`], [`stiffness_of`], [`stiffness_json`]) and the
//! `simulate --json` object with its time series and spectrum ([`simulate_report`],
//! [`timeseries`], [`spectrum`]).

use crate::error::{Error, Result};
use crate::geometry::{validate_material, PairGeometry};
use crate::integrators::cpu::{trajectory, Sample};
use crate::model::layout::{contact, LaneState};
use crate::model::{poincare_samples, resolve_mass, Case, CaseFile, MassResolution, Metrics};
use crate::stiffness::{
    analytical_table, iso6336_method_b, AnalyticalModel, Iso6336Stiffness, LoadedTe,
    MeshStiffnessTable, ReliefProfile,
};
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
    /// The profile modifications (none: all zero).
    pub relief: ReliefProfile,
    /// Whether the file has a `[modification]` table.
    pub modified: bool,
    /// The loaded TE at `--load` (with the load \[N/mm\]).
    pub lte: Option<(LoadedTe, f64)>,
}

/// Loads a pair (or case) file with `--set` overrides and computes its report.
pub fn stiffness(
    file: &Path,
    sets: &[String],
    samples: usize,
    load_n_per_mm: Option<f64>,
) -> Result<StiffnessReport> {
    check_samples(samples)?;
    let case = CaseFile::load_with(file, sets, &crate::sweep::keys::bare_set_key)?;
    stiffness_of(case, samples, load_n_per_mm)
}

/// The quasi-static friction figures of `stiffness --load W --friction μ` (issue 23).
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct QuasiStaticFriction {
    /// μ.
    pub coefficient: f64,
    /// F_n/b \[N/mm\].
    pub load_n_per_mm: f64,
    /// η with the pair's (stiffness-weighted) load sharing (`PairModel::quasi_static_efficiency`).
    pub mesh_efficiency: f64,
    /// η with equal load sharing among the pairs in contact (Ohlendorf's assumption).
    pub mesh_efficiency_equal_sharing: f64,
    /// Ohlendorf's H_V (1 − η ≈ μ H_V).
    pub ohlendorf_loss_factor: f64,
}

/// The quasi-static mesh efficiency of a pair (or case) file at `load_n_per_mm` with constant
/// `mu`, over `samples` phases, and Ohlendorf's gear loss factor (issue 23).
pub fn quasi_static_friction(
    file: &Path,
    sets: &[String],
    load_n_per_mm: f64,
    mu: f64,
    samples: usize,
) -> Result<QuasiStaticFriction> {
    check_samples(samples)?;
    crate::model::friction::FrictionPoint::constant(mu)
        .validate()
        .map_err(|e| match e {
            Error::Input { value, rule, .. } => Error::input("--friction", value, rule),
            other => other,
        })?;
    let case = CaseFile::load_with(file, sets, &crate::sweep::keys::bare_set_key)?;
    let pair = crate::model::PairModel::from_case(&case)?;
    let mut constant = case.clone();
    constant.spec.stiffness = crate::model::StiffnessSpec {
        model: crate::model::StiffnessModel::Constant,
        mean_n_per_um: Some(pair.mean_stiffness_n_per_m * 1e-6),
        table: None,
    };
    let equal = crate::model::PairModel::from_case(&constant)?;
    Ok(QuasiStaticFriction {
        coefficient: mu,
        load_n_per_mm,
        mesh_efficiency: pair.quasi_static_efficiency(load_n_per_mm, mu, samples)?,
        mesh_efficiency_equal_sharing: equal.quasi_static_efficiency(load_n_per_mm, mu, samples)?,
        ohlendorf_loss_factor: crate::model::friction::ohlendorf_loss_factor(&pair),
    })
}

fn check_samples(samples: usize) -> Result<()> {
    if !(2..=MAX_SAMPLES).contains(&samples) {
        return Err(Error::input(
            "--samples",
            samples,
            format!("must be between 2 and {MAX_SAMPLES}"),
        ));
    }
    Ok(())
}

/// Geometry, the sampled cycle, ISO values, m_e/f_n and, with a load, the loaded TE of a
/// resolved case document (the `stiffness` command's report).
pub fn stiffness_of(
    case: CaseFile,
    samples: usize,
    load_n_per_mm: Option<f64>,
) -> Result<StiffnessReport> {
    check_samples(samples)?;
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
    let modification = case.modification_spec()?;
    let relief = match &modification {
        Some(m) => ReliefProfile::resolve(m, &geometry)?,
        None => ReliefProfile::none(&geometry),
    };
    let lte = match load_n_per_mm {
        None => None,
        Some(w) => {
            if !w.is_finite() || w < 0.0 {
                return Err(Error::input(
                    "--load",
                    w,
                    "must be a finite number >= 0 [N/mm]",
                ));
            }
            let n = table.len();
            let model = AnalyticalModel::new(&geometry, &material)?;
            // The table's samples where it has them (bit for bit), the model elsewhere (the
            // continuity test looks just before E).
            let k = |phase: f64| {
                let p = phase * n as f64;
                if (p - p.round()).abs() < 1e-9 {
                    table.pair_n_per_m[(p.round() as usize) % n]
                } else {
                    model.slot_stiffness(phase)
                }
            };
            let e = |phase: f64| relief.slot_gaps_um(phase);
            let force = w * geometry.spec.face_width_mm;
            Some((LoadedTe::solve(&k, &e, force, n, geometry.contact_ratio), w))
        }
    };
    Ok(StiffnessReport {
        geometry,
        table,
        iso,
        mass,
        relief,
        modified: modification.is_some(),
        lte,
    })
}

/// The `--json` object.
pub fn stiffness_json(r: &StiffnessReport) -> serde_json::Value {
    let g = &r.geometry;
    let l = g.line_of_action;
    let mm = |v: f64| v * 1e3;
    let pair2 = |v: [f64; 2]| [mm(v[0]), mm(v[1])];
    let mut o = json!({
        "teeth": g.spec.teeth,
        "module_mm": g.spec.module_mm,
        "profile_shift": g.spec.profile_shift,
        "face_width_mm": g.spec.face_width_mm,
        "contact_ratio": g.contact_ratio,
        "helix_angle_deg": g.spec.helix_angle_deg,
        "base_helix_angle_deg": g.base_helix_angle_rad.to_degrees(),
        "transverse_module_mm": mm(g.transverse_module_m),
        "transverse_pressure_angle_deg": g.transverse_pressure_angle_rad.to_degrees(),
        "overlap_ratio": g.overlap_ratio,
        "total_contact_ratio": g.total_contact_ratio,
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
            "ripple": r.table.ripple(),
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
    });
    if r.modified || r.lte.is_some() {
        let relief = |x: &[crate::stiffness::modification::Relief; 2]| {
            json!({
                "amount_um": [x[0].amount_um, x[1].amount_um],
                "length_mm": [mm(x[0].length_m), mm(x[1].length_m)],
                "exponent": x[0].exponent,
            })
        };
        o["modification"] = json!({
            "tip_relief": relief(&r.relief.tip),
            "root_relief": relief(&r.relief.root),
        });
    }
    if let Some((lte, load)) = &r.lte {
        let s = lte.summary();
        o["load_n_per_mm"] = json!(load);
        o["loaded_transmission_error_um"] = json!({
            "mean": s.mean, "min": s.min, "max": s.max, "pp": s.pp,
        });
        o["effective_contact_ratio"] = json!(lte.effective_contact_ratio());
        o["loaded_transmission_error_continuous"] = json!(lte.continuous);
    }
    o
}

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

/// Most samples the spectrum transforms at once (64 MiB of complex f64); a longer record window
/// is sampled every d-th step, d the smallest divisor of `steps_per_mesh` that fits.
pub const SPECTRUM_MAX_SAMPLES: u64 = 1 << 22;
/// Highest mesh order written to spectrum.csv (or the Nyquist order, if lower).
pub const SPECTRUM_MAX_ORDER: f64 = 64.0;

/// The single-sided amplitude spectrum of x_d over the record window (`simulate --out`'s
/// spectrum.csv): bin k at mesh order k / `record_mesh_cycles`, so the integer orders fall on
/// bins.
#[derive(Debug, Clone, Default)]
pub struct Spectrum {
    /// Mesh order f / f_mesh of each bin.
    pub order: Vec<f64>,
    /// Frequency \[Hz\].
    pub frequency_hz: Vec<f64>,
    /// Amplitude \[µm\]: 2|X_k|/N (|X_k|/N at DC and at the Nyquist bin).
    pub amplitude_um: Vec<f64>,
    /// Record cycles (bins per mesh order).
    pub record_mesh_cycles: u32,
    /// Sampling: every `decimation`-th step (1: every step).
    pub decimation: u32,
}

impl Spectrum {
    /// The amplitude at mesh order `order` (nearest bin), if the spectrum reaches it.
    pub fn at_order(&self, order: f64) -> Option<f64> {
        let k = (order * self.record_mesh_cycles as f64).round();
        (k >= 0.0)
            .then(|| self.amplitude_um.get(k as usize).copied())
            .flatten()
    }
}

/// The sampling step of the spectrum: the smallest divisor d of `steps_per_mesh` with
/// `record_steps / d` ≤ [`SPECTRUM_MAX_SAMPLES`] (1 for every ordinary case).
pub fn spectrum_decimation(steps_per_mesh: u32, record_mesh_cycles: u32) -> u32 {
    let n = steps_per_mesh as u64 * record_mesh_cycles as u64;
    (1..=steps_per_mesh)
        .find(|&d| steps_per_mesh % d == 0 && n / d as u64 <= SPECTRUM_MAX_SAMPLES)
        .unwrap_or(steps_per_mesh)
}

/// The spectrum of x_d over the record window of the f64 CPU trajectory (x_d at every step's
/// end after the transient, like the kernels' Fourier sums), by FFT.
pub fn spectrum(case: &Case) -> Spectrum {
    let sched = case.schedule;
    let m = sched.steps_per_mesh;
    let r = sched.record_mesh_cycles;
    let d = spectrum_decimation(m, r);
    let begin = sched.record_begin();
    let n = (sched.record_steps() / d as u64) as usize;
    let mut buf: Vec<rustfft::num_complex::Complex<f64>> = Vec::with_capacity(n);
    trajectory(
        &case.lane(),
        case.system_lane().as_ref(),
        &case.trajectory_table(),
        m,
        sched.total_steps() as u32,
        d,
        |s| {
            if s.step > begin {
                buf.push(rustfft::num_complex::Complex::new(s.q, 0.0));
            }
        },
    );
    spectrum_of(&mut buf, r, case.point.mesh_frequency_hz(&case.pair), d)
}

/// The single-sided amplitude spectrum of `samples` (a whole number `record_mesh_cycles` of
/// mesh cycles), up to [`SPECTRUM_MAX_ORDER`]; transforms `samples` in place.
pub fn spectrum_of(
    samples: &mut [rustfft::num_complex::Complex<f64>],
    record_mesh_cycles: u32,
    mesh_frequency_hz: f64,
    decimation: u32,
) -> Spectrum {
    let n = samples.len();
    let mut sp = Spectrum {
        record_mesh_cycles,
        decimation,
        ..Spectrum::default()
    };
    if n == 0 || record_mesh_cycles == 0 {
        return sp;
    }
    rustfft::FftPlanner::<f64>::new()
        .plan_fft_forward(n)
        .process(samples);
    let last = (n / 2).min((SPECTRUM_MAX_ORDER * record_mesh_cycles as f64) as usize);
    for (k, x) in samples.iter().enumerate().take(last + 1) {
        let scale = if k == 0 || 2 * k == n { 1.0 } else { 2.0 };
        let order = k as f64 / record_mesh_cycles as f64;
        sp.order.push(order);
        sp.frequency_hz.push(order * mesh_frequency_hz);
        sp.amplitude_um.push(scale * x.norm() / n as f64);
    }
    sp
}

/// `gearsweep modes`: the linearised system of a case at the mean mesh stiffness — its mass
/// and stiffness matrices and natural modes with their mesh strain-energy fractions — as one
/// JSON object. A case without a `[system]` (or whose `[system]` adds no coordinate) is the
/// SDOF: one mode at f_n, all of its strain energy in the mesh.
pub fn modes(case: &Case) -> serde_json::Value {
    use serde_json::json;
    let pair = &case.pair;
    let Some(sys) = &pair.system else {
        return json!({
            "model": "sdof",
            "mean_mesh_stiffness_n_per_um": pair.mean_stiffness_n_per_m * 1e-6,
            "equivalent_mass_kg": pair.mass.equivalent_mass_kg,
            "mesh_dominant_frequency_hz": pair.natural_frequency_hz(),
            "modes": [{
                "frequency_hz": pair.natural_frequency_hz(),
                "mesh_energy_fraction": 1.0,
                "damping_ratio": case.point.damping_ratio,
                "energy_fractions": {"mesh": 1.0},
            }],
        });
    };
    let m = &sys.modes;
    let matrix = |a: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..a.nrows())
            .map(|i| (0..a.ncols()).map(|j| a[(i, j)]).collect())
            .collect()
    };
    let modes: Vec<serde_json::Value> = m
        .modes
        .iter()
        .map(|md| {
            json!({
                "frequency_hz": md.frequency_hz,
                "mesh_energy_fraction": md.mesh_energy_fraction,
                "damping_ratio": md.damping_ratio,
                "energy_fractions": md.energy_fractions.iter()
                    .map(|(e, f)| (e.name().to_string(), json!(f)))
                    .collect::<serde_json::Map<_, _>>(),
                "shape": md.shape.iter()
                    .map(|(d, v)| (d.name().to_string(), json!(v)))
                    .collect::<serde_json::Map<_, _>>(),
            })
        })
        .collect();
    json!({
        "model": "system",
        "mean_mesh_stiffness_n_per_um": pair.mean_stiffness_n_per_m * 1e-6,
        "dofs": m.dofs.iter().map(|d| d.name()).collect::<Vec<_>>(),
        "fixed_dofs": sys.model.dofs.iter().zip(&sys.model.masses)
            .filter(|(_, m)| !m.is_finite()).map(|(d, _)| d.name()).collect::<Vec<_>>(),
        "elements": sys.model.elements.iter().map(|e| json!({
            "element": e.element.name(),
            "stiffness": e.stiffness,
            "damping_ratio": e.damping_ratio,
            "clearance_um": e.clearance_um,
        })).collect::<Vec<_>>(),
        "mass_matrix": matrix(&m.mass),
        "stiffness_matrix": matrix(&m.stiffness),
        "rigid_body_modes": m.rigid_body_modes,
        "mesh_dominant_frequency_hz": m.mesh_dominant().frequency_hz,
        "modes": modes,
    })
}

/// The text form of [`modes`] (`gearsweep modes` without `--json`).
pub fn modes_text(case: &Case, threshold: f64) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let pair = &case.pair;
    let _ = writeln!(s, "case: {}", case.file.path.display());
    let Some(sys) = &pair.system else {
        let _ = writeln!(
            s,
            "model: SDOF (no [system] degrees of freedom): one mode, f_n = {:.1} Hz, all of its strain energy in the mesh (k_m = {:.2} N/µm, m_e = {:.4} kg)",
            pair.natural_frequency_hz(),
            pair.mean_stiffness_n_per_m * 1e-6,
            pair.mass.equivalent_mass_kg
        );
        return s;
    };
    let m = &sys.modes;
    let names: Vec<&str> = m.dofs.iter().map(|d| d.name()).collect();
    let _ = writeln!(
        s,
        "model: {} coordinates ({}); {} rigid-body mode(s) removed",
        names.len(),
        names.join(", "),
        m.rigid_body_modes
    );
    for (title, a) in [
        ("mass matrix M [kg·m², kg]", &m.mass),
        ("stiffness matrix K at k_m [N·m/rad, N, N/m]", &m.stiffness),
    ] {
        let _ = writeln!(s, "{title}:");
        for i in 0..a.nrows() {
            let row: Vec<String> = (0..a.ncols())
                .map(|j| format!("{:>11.4e}", a[(i, j)]))
                .collect();
            let _ = writeln!(s, "  {}", row.join(" "));
        }
    }
    let els: Vec<&str> = sys
        .model
        .elements
        .iter()
        .map(|e| e.element.name())
        .collect();
    let _ = writeln!(
        s,
        "modes (strain-energy share per element: {}):",
        els.join(", ")
    );
    let dominant = m.mesh_dominant().frequency_hz;
    for md in &m.modes {
        let shares: Vec<String> = md
            .energy_fractions
            .iter()
            .map(|(_, f)| format!("{:5.1} %", 100.0 * f))
            .collect();
        let tag = if md.frequency_hz == dominant {
            "  ← mesh-dominant (f_n)"
        } else if md.mesh_energy_fraction >= threshold {
            "  ← mesh mode"
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "  {:>10.1} Hz  ξ = {:.4}  [{}]{tag}",
            md.frequency_hz,
            md.damping_ratio,
            shares.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "mesh modes (≥ {:.0} % mesh energy) are drawn as resonance lines on maps and curves",
        100.0 * threshold
    );
    s
}

#[cfg(test)]
mod spectrum_tests {
    use super::*;
    use rustfft::num_complex::Complex;

    #[test]
    fn a_cosine_on_a_bin_has_its_amplitude_and_dc_its_mean() {
        let (r, m) = (4u32, 32u32);
        let n = (r * m) as usize;
        let mut x: Vec<Complex<f64>> = (0..n)
            .map(|j| {
                let tau = j as f64 / m as f64;
                Complex::new(
                    1.5 + 0.7 * (std::f64::consts::TAU * 3.0 * tau + 0.4).cos(),
                    0.0,
                )
            })
            .collect();
        let sp = spectrum_of(&mut x, r, 100.0, 1);
        assert!((sp.at_order(0.0).unwrap() - 1.5).abs() < 1e-12);
        assert!((sp.at_order(3.0).unwrap() - 0.7).abs() < 1e-12);
        assert!(sp.at_order(1.0).unwrap() < 1e-12);
        assert_eq!(sp.order.len(), n / 2 + 1);
        assert_eq!(sp.frequency_hz[(3 * r) as usize], 300.0);
    }

    #[test]
    fn decimation_is_one_unless_the_window_is_huge() {
        assert_eq!(spectrum_decimation(512, 100), 1);
        assert_eq!(spectrum_decimation(1 << 20, 100), 32);
    }
}
