//! `gearsweep modes`: the linearised system of a case and its modes.

use super::Case;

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
