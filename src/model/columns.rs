//! The types of the column registry: a column's description ([`ColumnInfo`]: name with unit
//! suffix, plot label with unit, kind, documentation line) and a typed cell ([`Cell`]).
//!
//! The registry itself is three tables, each next to what it describes: the response metrics
//! in [`super::METRICS`] (`model/metrics.rs`), the swept inputs with their keys in
//! `sweep::keys::SWEEPABLE`, and the run's own columns (`point_id`, `direction`, …) in
//! `sweep::columns`, which joins the three into the `results.csv` layout.

/// How a column's values are typed (CSV readers, Parquet-style schemas and plots use it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// A real number (shortest round-trip decimal in CSV).
    Number,
    /// A non-negative integer.
    Integer,
    /// One of a fixed set of names (drawn with categorical colours).
    Categorical(&'static [&'static str]),
    /// `true` / `false`.
    Boolean,
    /// Free text (a file path).
    Text,
}

/// The description of one column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColumnInfo {
    /// Name in `results.csv` and JSON, with the unit suffix (`dte_pp_um`).
    pub name: &'static str,
    /// Plot label with the unit (`peak-to-peak DTE x_d [µm]`).
    pub label: &'static str,
    /// Value type.
    pub kind: ColumnKind,
    /// One line of documentation (the README's metric list).
    pub doc: &'static str,
}

impl ColumnInfo {
    /// The label without its unit or defining formula, for titles.
    pub fn short_label(&self) -> &'static str {
        let l = self.label;
        match l.find(" [") {
            Some(i) => &l[..i],
            None => l.split(" = ").next().unwrap_or(l),
        }
    }
}

/// One typed cell value.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A real number (empty in CSV / null in JSON when not finite).
    Num(f64),
    /// An integer.
    Int(u64),
    /// A categorical or text value.
    Text(String),
    /// A boolean.
    Bool(bool),
    /// No value (a diverged lane's response metric, a column that does not apply).
    Empty,
}

impl Cell {
    /// The CSV cell: shortest round-trip decimal for numbers, empty for [`Cell::Empty`] and
    /// non-finite numbers.
    pub fn csv(&self) -> String {
        match self {
            Cell::Num(x) if x.is_finite() => format!("{x}"),
            Cell::Num(_) | Cell::Empty => String::new(),
            Cell::Int(i) => i.to_string(),
            Cell::Text(s) => s.clone(),
            Cell::Bool(b) => b.to_string(),
        }
    }

    /// The JSON value: null for [`Cell::Empty`] and non-finite numbers.
    pub fn json(&self) -> serde_json::Value {
        match self {
            Cell::Num(x) => serde_json::Number::from_f64(*x)
                .map(serde_json::Value::Number)
                .unwrap_or(serde_json::Value::Null),
            Cell::Int(i) => (*i).into(),
            Cell::Text(s) => s.clone().into(),
            Cell::Bool(b) => (*b).into(),
            Cell::Empty => serde_json::Value::Null,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_labels_drop_units_and_formulas() {
        let c = |label| ColumnInfo {
            name: "x",
            label,
            kind: ColumnKind::Number,
            doc: "",
        };
        assert_eq!(
            c("peak-to-peak DTE x_d [µm]").short_label(),
            "peak-to-peak DTE x_d"
        );
        assert_eq!(
            c("speed ratio Ω = f_mesh/f_n").short_label(),
            "speed ratio Ω"
        );
        assert_eq!(Cell::Num(f64::NAN).csv(), "");
        assert_eq!(Cell::Num(0.1).csv(), "0.1");
        assert_eq!(Cell::Empty.json(), serde_json::Value::Null);
    }
}
