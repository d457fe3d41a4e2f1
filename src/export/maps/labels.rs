//! Column labels: how a `results.csv` column is shown in a plot (its label with units, and
//! whether it is drawn as numbers or as categories), read from the column registry
//! ([`crate::sweep::columns::lookup`]: run columns, swept keys, metrics).

/// How a column's values are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drawn {
    /// A continuous number: the viridis colour bar.
    Number,
    /// Named or counted states (`regime`; `period`, an integer, 0 = none/chaotic): fixed colours
    /// and a legend. Any text column is drawn this way too.
    Categorical,
}

/// What a plot shows for a column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotColumn {
    /// Axis/colour-bar label with units: `backlash_um` → `"backlash δ [µm]"`.
    pub label: String,
    /// How its values are drawn.
    pub kind: Drawn,
}

/// The label and kind of a column (a dotted name such as `operating.load_n_per_mm` is known by
/// its last segment), from the column registry: categorical, text and boolean columns, and
/// integer response metrics (`period`, 0 = none), are drawn as categories. Names the registry
/// does not know (foreign CSV files) get a label derived from the unit suffix
/// (`tip_relief_um` → `"tip relief [µm]"`) and the numeric kind.
pub fn plot_column(name: &str) -> PlotColumn {
    use crate::model::columns::ColumnKind as Data;
    let base = name.rsplit('.').next().unwrap_or(name);
    match crate::sweep::columns::lookup(base) {
        Some(c) => PlotColumn {
            label: c.label.to_string(),
            kind: match c.kind {
                Data::Categorical(_) | Data::Text | Data::Boolean => Drawn::Categorical,
                Data::Integer if crate::model::is_response_metric(base) => Drawn::Categorical,
                Data::Integer | Data::Number => Drawn::Number,
            },
        },
        None => PlotColumn {
            label: label_from_suffix(base),
            kind: Drawn::Number,
        },
    }
}

/// Axis/colour-bar label of a column, with units: `backlash_um` → `"backlash δ [µm]"`.
pub fn column_label(name: &str) -> String {
    plot_column(name).label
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
        assert_eq!(plot_column("regime").kind, Drawn::Categorical);
        assert_eq!(plot_column("period").kind, Drawn::Categorical);
        assert_eq!(plot_column("dte_pp_um").kind, Drawn::Number);
        assert_eq!(plot_column("new_metric_hz").kind, Drawn::Number);
    }
}
