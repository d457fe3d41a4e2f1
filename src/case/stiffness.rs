//! The `stiffness` command's report, shared by the CLI and the Python binding:
//! [`stiffness`], [`stiffness_of`], [`stiffness_json`].

use crate::error::{Error, Result};
use crate::geometry::{validate_material, PairGeometry};
use crate::model::{resolve_mass, CaseFile, MassResolution};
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
    let case = CaseFile::load_command(file, sets, &crate::sweep::keys::bare_set_key)?;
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
    let case = CaseFile::load_command(file, sets, &crate::sweep::keys::bare_set_key)?;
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
            if !w.is_finite() || w <= 0.0 {
                return Err(Error::input(
                    "--load",
                    w,
                    "must be a finite number > 0 [N/mm] (no load shares nothing: the loaded TE \
                     and the effective contact ratio need a load)",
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
