//! Column labels: the one place that says how a `results.csv` column is shown in a plot (its
//! label with units, and whether it is drawn as numbers or as categories). A column registry can
//! later drive [`column_info`] without changing its callers.

/// How a column's values are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// A continuous number: the viridis colour bar.
    Number,
    /// Named or counted states (`regime`; `period`, an integer, 0 = none/chaotic): fixed colours
    /// and a legend. Any text column is drawn this way too.
    Categorical,
}

/// What a plot shows for a column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColumnInfo {
    /// Axis/colour-bar label with units: `backlash_um` → `"backlash δ [µm]"`.
    pub label: String,
    /// How its values are drawn.
    pub kind: ColumnKind,
}

/// The label and kind of a column (a dotted name such as `operating.load_n_per_mm` is known by
/// its last segment). Unknown names get a label derived from the unit suffix
/// (`tip_relief_um` → `"tip relief [µm]"`) and the numeric kind.
pub fn column_info(name: &str) -> ColumnInfo {
    let base = name.rsplit('.').next().unwrap_or(name);
    let (label, kind) = match base {
        "speed_ratio" => ("speed ratio Ω = f_mesh/f_n", ColumnKind::Number),
        "pinion_speed_rad_s" => ("pinion speed ω₁ [rad/s]", ColumnKind::Number),
        "pinion_speed_rpm" => ("pinion speed n₁ [rpm]", ColumnKind::Number),
        "mesh_frequency_hz" => ("mesh frequency f_mesh [Hz]", ColumnKind::Number),
        "natural_frequency_hz" => ("natural frequency f_n [Hz]", ColumnKind::Number),
        "backlash_um" => ("backlash δ [µm]", ColumnKind::Number),
        "load_n_per_mm" => ("load F_n/b [N/mm]", ColumnKind::Number),
        "damping_ratio" => ("damping ratio ξ", ColumnKind::Number),
        "ste_amplitude_um" => ("STE amplitude [µm]", ColumnKind::Number),
        "dte_mean_um" => ("mean DTE x_d [µm]", ColumnKind::Number),
        "dte_rms_um" => ("RMS of DTE x_d [µm]", ColumnKind::Number),
        "dte_pp_um" => ("peak-to-peak DTE x_d [µm]", ColumnKind::Number),
        "dte_min_um" => ("minimum DTE x_d [µm]", ColumnKind::Number),
        "dte_max_um" => ("maximum DTE x_d [µm]", ColumnKind::Number),
        "dynamic_factor" => ("dynamic factor F_dyn/F_stat", ColumnKind::Number),
        "separation_fraction" => ("separation fraction (share of time)", ColumnKind::Number),
        "backside_fraction" => (
            "back-side contact fraction (share of time)",
            ColumnKind::Number,
        ),
        "impacts_per_cycle" => ("impacts per mesh cycle", ColumnKind::Number),
        "regime" => ("contact regime", ColumnKind::Categorical),
        "period" => ("period [mesh cycles]", ColumnKind::Categorical),
        "profile_shift" => ("profile shift x", ColumnKind::Number),
        _ => {
            return ColumnInfo {
                label: label_from_suffix(base),
                kind: ColumnKind::Number,
            }
        }
    };
    ColumnInfo {
        label: label.to_string(),
        kind,
    }
}

/// Axis/colour-bar label of a column, with units: `backlash_um` → `"backlash δ [µm]"`.
pub fn column_label(name: &str) -> String {
    column_info(name).label
}

/// The label without units, for titles: `"speed ratio Ω"`, `"backlash δ"`.
pub(super) fn short_label(name: &str) -> String {
    let l = column_label(name);
    match l.find(" [") {
        Some(i) => l[..i].to_string(),
        None => l.split(" = ").next().unwrap_or(&l).to_string(),
    }
}

/// `tip_relief_um` → `"tip relief [µm]"`; no known suffix: underscores become spaces.
fn label_from_suffix(base: &str) -> String {
    const UNITS: [(&str, &str); 12] = [
        ("_n_per_mm", "N/mm"),
        ("_rad_s", "rad/s"),
        ("_rpm", "rpm"),
        ("_um", "µm"),
        ("_mm", "mm"),
        ("_hz", "Hz"),
        ("_deg", "°"),
        ("_kg", "kg"),
        ("_nm", "N·m"),
        ("_ms", "ms"),
        ("_s", "s"),
        ("_n", "N"),
    ];
    for (suffix, unit) in UNITS {
        if let Some(stem) = base.strip_suffix(suffix).filter(|s| !s.is_empty()) {
            return format!("{} [{unit}]", stem.replace('_', " "));
        }
    }
    base.replace('_', " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_carry_units() {
        assert_eq!(column_label("backlash_um"), "backlash δ [µm]");
        assert_eq!(column_label("operating.load_n_per_mm"), "load F_n/b [N/mm]");
        assert_eq!(column_label("tip_relief_um"), "tip relief [µm]");
        assert_eq!(short_label("speed_ratio"), "speed ratio Ω");
    }

    #[test]
    fn regime_and_period_are_categorical() {
        assert_eq!(column_info("regime").kind, ColumnKind::Categorical);
        assert_eq!(column_info("period").kind, ColumnKind::Categorical);
        assert_eq!(column_info("dte_pp_um").kind, ColumnKind::Number);
        assert_eq!(column_info("new_metric_hz").kind, ColumnKind::Number);
    }
}
