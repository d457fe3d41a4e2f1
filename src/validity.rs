//! Validity ranges of the numeric inputs: one table, one check.
//!
//! Each range is declared here, next to the others, with its key, unit and the reason for its
//! bounds; the layer that reads an input calls [`check`] with the key, and a value outside the
//! range (or NaN, or infinite) is refused naming the key, the value and the range. The README
//! table "Validity ranges" lists the same rows (a test keeps the two equal).
//!
//! The bounds are wide on purpose: they refuse values no gear pair can hold (a face width of
//! 1e-9 mm, E = 1e-300 GPa, a load of 1e300 N/mm) while every physically meaningful design,
//! and every shipped sweep, lies inside. Rules that depend on the geometry (a relief larger than
//! the tooth, overlapping relief zones, teeth, bores, tip thickness) are checked where the
//! geometry is known, with the same message form.

use crate::error::{num, Error, Result};

/// The validity range of one input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validity {
    /// The input's dotted key, as in the case file (`pair.face_width_mm`).
    pub key: &'static str,
    /// Smallest value accepted.
    pub min: f64,
    /// Whether `min` itself is refused (a range open at the bottom, e.g. `> 0`).
    pub min_exclusive: bool,
    /// Largest value accepted.
    pub max: f64,
    /// The unit, in words (`mm`, `GPa`, `1`).
    pub unit: &'static str,
    /// Why the bounds are where they are.
    pub why: &'static str,
}

const fn r(
    key: &'static str,
    min: f64,
    min_exclusive: bool,
    max: f64,
    unit: &'static str,
    why: &'static str,
) -> Validity {
    Validity {
        key,
        min,
        min_exclusive,
        max,
        unit,
        why,
    }
}

/// Every declared validity range.
pub const RANGES: &[Validity] = &[
    r("pair.module_mm", 0.05, false, 100.0, "mm", "gear modules in use (0.05 mm instrument gears to 100 mm mill gears)"),
    r("pair.face_width_mm", 0.1, false, 5000.0, "mm", "a face from 0.1 mm to 5 m"),
    r("material.youngs_modulus_gpa", 1e-3, false, 1e4, "GPa", "no solid is stiffer than diamond (about 1.2e3 GPa); 1 MPa is softer than any gear polymer"),
    r("material.density_kg_m3", 10.0, false, 1e5, "kg/m³", "densest element osmium 22 590 kg/m³; gear polymers about 1 000"),
    r("stiffness.mean_n_per_um", 1e-3, false, 1e7, "N/µm", "mesh stiffness of real pairs, per mesh: from plastic micro gears to metre-wide steel faces"),
    r("stiffness.table.stiffness_n_per_um", 0.0, false, 1e7, "N/µm", "as stiffness.mean_n_per_um, for each row of a k table (0: no pair in contact)"),
    r("operating.load_n_per_mm", 0.0, true, 1e5, "N/mm", "a line load above 1e5 N/mm crushes any tooth"),
    r("excitation.ste_amplitude_um", 0.0, false, 1e4, "µm", "an STE above 10 mm is no transmission error"),
    r("initial.dte_um", -1e4, false, 1e4, "µm", "an initial DTE beyond 10 mm is outside any mesh"),
    r("iso6336.pitch_deviation_um", 0.0, false, 1000.0, "µm", "ISO 1328-1 class 11 of a 100 mm module is below 1 mm"),
    r("iso6336.profile_deviation_um", 0.0, false, 1000.0, "µm", "as pitch_deviation_um"),
    r("iso6336.tip_relief_um", 0.0, false, 1000.0, "µm", "ISO 6336-1 C_a, material removed: >= 0"),
    r("iso6336.application_factor", 0.5, false, 10.0, "1", "ISO 6336-1 K_A: 1 (uniform) to about 2.25 (heavy shocks)"),
    r("iso6336.sigma_hlim_mpa", 100.0, false, 3000.0, "N/mm²", "ISO 6336-5 σ_Hlim, from cast iron to case-hardened steel"),
    r("modification.tip_relief_um", 0.0, false, 1000.0, "µm", "material removed, and less than the tooth's whole depth (checked with the geometry)"),
    r("modification.root_relief_um", 0.0, false, 1000.0, "µm", "as tip_relief_um"),
];

/// The declared range of `key` (the part before any `[i]` index).
pub fn range_of(key: &str) -> Option<&'static Validity> {
    let base = key.split('[').next().unwrap_or(key);
    RANGES.iter().find(|v| v.key == base)
}

impl Validity {
    /// The range in words: `0.1 <= face_width_mm <= 5000 mm`.
    pub fn describe(&self) -> String {
        let name = self.key.rsplit('.').next().unwrap_or(self.key);
        let unit = if self.unit == "1" {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "{} {} {name} <= {}{unit}",
            num(self.min),
            if self.min_exclusive { "<" } else { "<=" },
            num(self.max)
        )
    }

    /// Whether `v` lies in the range (never for NaN or ±∞).
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && v <= self.max
            && if self.min_exclusive {
                v > self.min
            } else {
                v >= self.min
            }
    }
}

/// [`check`] of `value` against the range of `key`, naming `field` (e.g. a table's row).
pub fn check_as(field: &str, key: &str, value: f64) -> Result<()> {
    match check(key, value) {
        Err(Error::Input { value, rule, .. }) => Err(Error::Input {
            field: field.to_string(),
            value,
            rule,
        }),
        r => r,
    }
}

/// Checks `value` of input `key` (`field` is what the message names, e.g. `pair.face_width_mm`
/// or `iso6336.pitch_deviation_um`) against its declared range.
///
/// # Panics
/// In debug builds, when `key` has no declared range (a programming error).
pub fn check(field: &str, value: f64) -> Result<()> {
    let Some(v) = range_of(field) else {
        debug_assert!(false, "no validity range declared for {field}");
        return Ok(());
    };
    if v.contains(value) {
        Ok(())
    } else {
        Err(Error::input(
            field,
            num(value),
            format!("outside its validity range {} ({})", v.describe(), v.why),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_key_value_and_range() {
        let e = check("pair.face_width_mm", 1e-9).unwrap_err().to_string();
        assert!(e.contains("`pair.face_width_mm` = 0.000000001"), "{e}");
        assert!(e.contains("0.1 <= face_width_mm <= 5000 mm"), "{e}");
        assert!(check("pair.face_width_mm", 12.0).is_ok());
        assert!(check("pair.face_width_mm", f64::NAN).is_err());
        assert!(check("operating.load_n_per_mm", 0.0).is_err());
        assert!(check("operating.load_n_per_mm", 1e-6).is_ok());
        assert!(check("modification.tip_relief_um[1]", -1.0).is_err());
        let keys: std::collections::BTreeSet<_> = RANGES.iter().map(|v| v.key).collect();
        assert_eq!(keys.len(), RANGES.len(), "one range per key");
    }
}
