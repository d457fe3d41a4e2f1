//! Equivalent mass m_e and meshing resonance frequency f_n (seed paper eq. 9).

use super::spec::DynamicsSpec;
use crate::error::{require_positive, Error, Result};
use serde::Serialize;

/// Where m_e came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MassSource {
    /// Derived from `[dynamics] natural_frequency_hz` and k_m.
    NaturalFrequency,
    /// Given as `[dynamics] equivalent_mass_kg`.
    EquivalentMass,
    /// From `[dynamics] inertia_kg_m2`.
    Inertia,
    /// From solid blanks of the pair's geometry and bores.
    SolidBlanks,
    /// From the `[system]` model: f_n is its mesh-dominant mode, m_e = k_m/(2π f_n)².
    System,
}

/// The resolved equivalent mass and natural frequency.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MassResolution {
    /// m_e along the line of action \[kg\].
    pub equivalent_mass_kg: f64,
    /// f_n = sqrt(k_m/m_e)/(2π) \[Hz\].
    pub natural_frequency_hz: f64,
    /// How m_e was obtained.
    pub source: MassSource,
}

/// m_e = J1·J2 / (J1·r_b2² + J2·r_b1²).
pub fn equivalent_mass(inertia_kg_m2: [f64; 2], base_radius_m: [f64; 2]) -> f64 {
    let [j1, j2] = inertia_kg_m2;
    let [r1, r2] = base_radius_m;
    j1 * j2 / (j1 * r2 * r2 + j2 * r1 * r1)
}

/// Resolves m_e and f_n from `[dynamics]`, the mean mesh stiffness `k_m` \[N/m\] and the base
/// radii; `blanks` gives solid-blank inertias when nothing else is specified.
pub fn resolve_mass(
    d: &DynamicsSpec,
    k_m: f64,
    base_radius_m: [f64; 2],
    blanks: impl FnOnce() -> [f64; 2],
) -> Result<MassResolution> {
    let given = [
        d.natural_frequency_hz.is_some(),
        d.equivalent_mass_kg.is_some(),
        d.inertia_kg_m2.is_some(),
    ];
    if given.iter().filter(|g| **g).count() > 1 {
        return Err(Error::input(
            "dynamics",
            "natural_frequency_hz / equivalent_mass_kg / inertia_kg_m2",
            "give at most one of these",
        ));
    }
    let (m, source) = if let Some(f) = d.natural_frequency_hz {
        require_positive("dynamics.natural_frequency_hz", f)?;
        let w = 2.0 * std::f64::consts::PI * f;
        (k_m / (w * w), MassSource::NaturalFrequency)
    } else if let Some(m) = d.equivalent_mass_kg {
        require_positive("dynamics.equivalent_mass_kg", m)?;
        (m, MassSource::EquivalentMass)
    } else if let Some(j) = d.inertia_kg_m2 {
        require_positive("dynamics.inertia_kg_m2[0]", j[0])?;
        require_positive("dynamics.inertia_kg_m2[1]", j[1])?;
        (equivalent_mass(j, base_radius_m), MassSource::Inertia)
    } else {
        let j = blanks();
        (equivalent_mass(j, base_radius_m), MassSource::SolidBlanks)
    };
    if !(m.is_finite() && m > 0.0) {
        return Err(Error::input(
            "dynamics",
            m,
            "the equivalent mass must be finite and > 0",
        ));
    }
    Ok(MassResolution {
        equivalent_mass_kg: m,
        natural_frequency_hz: (k_m / m).sqrt() / (2.0 * std::f64::consts::PI),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_frequency_round_trip() {
        let d = DynamicsSpec {
            natural_frequency_hz: Some(4419.0),
            ..Default::default()
        };
        let r = resolve_mass(&d, 216.4e6, [0.025, 0.04], || unreachable!()).unwrap();
        assert!((r.natural_frequency_hz - 4419.0).abs() < 1e-9);
        let d2 = DynamicsSpec {
            equivalent_mass_kg: Some(r.equivalent_mass_kg),
            ..Default::default()
        };
        let r2 = resolve_mass(&d2, 216.4e6, [0.025, 0.04], || unreachable!()).unwrap();
        assert!((r2.natural_frequency_hz - 4419.0).abs() < 1e-9);
    }

    #[test]
    fn equivalent_mass_of_equal_gears_is_half() {
        // J = m r² per gear with r = r_b: m_e = m/2.
        let m = equivalent_mass([2.0 * 0.01, 2.0 * 0.01], [0.1, 0.1]);
        assert!((m - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_two_sources() {
        let d = DynamicsSpec {
            natural_frequency_hz: Some(1.0),
            equivalent_mass_kg: Some(1.0),
            ..Default::default()
        };
        let e = resolve_mass(&d, 1.0, [1.0, 1.0], || [1.0, 1.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most one"), "{e}");
    }
}
