//! What a map is asked to draw ([`MapSpec`]) and its TOML form, the `[[output.map]]` tables of a
//! sweep file, defined and parsed here in one place:
//!
//! ```toml
//! [[output.map]]
//! x = "speed_ratio"                            # results.csv columns
//! y = "backlash_um"
//! metric = "dte_pp_um"                         # or "hysteresis:dte_pp_um", "regime", ...
//! where = { load_n_per_mm = 50, direction = "up" }
//! name = "pp_up"                               # file stem (default x_y_metric_COL-VALUE...)
//! color_min = 0.0                              # fix the colour scale (numeric metrics),
//! color_max = 30.0                             # in the metric's unit; either end alone too
//! mode_energy_threshold = 0.10                 # [system] modes with ≥ 10 % mesh energy get
//!                                              # resonance lines (0..1, default 0.10)
//! ```

use crate::error::{Error, Result};
use crate::model::system::DEFAULT_MESH_ENERGY_THRESHOLD;
use serde::Deserialize;

/// A fixed colour scale for a numeric map, in the metric's unit. An end left `None` follows the
/// data. Values beyond a fixed end are drawn in the end's colour (the subtitle says how many).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ColorRange {
    /// The value drawn in the lowest colour.
    pub min: Option<f64>,
    /// The value drawn in the highest colour.
    pub max: Option<f64>,
}

impl ColorRange {
    /// Both ends fixed.
    pub fn fixed(min: f64, max: f64) -> Self {
        ColorRange {
            min: Some(min),
            max: Some(max),
        }
    }

    /// True when neither end is fixed.
    pub fn is_free(&self) -> bool {
        self.min.is_none() && self.max.is_none()
    }

    /// Both ends finite, min < max when both are given; `field` names the input in errors.
    pub fn check(&self, field: &str) -> Result<()> {
        for (end, v) in [("color_min", self.min), ("color_max", self.max)] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(Error::input(
                    format!("{field}.{end}"),
                    v,
                    "must be a finite number",
                ));
            }
        }
        if let (Some(lo), Some(hi)) = (self.min, self.max) {
            if lo >= hi {
                return Err(Error::input(
                    format!("{field}.color_max"),
                    hi,
                    format!("must be greater than color_min = {lo}"),
                ));
            }
        }
        Ok(())
    }
}

/// One map to draw: `metric` over `x` × `y`, with the other swept columns fixed by `filters`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MapSpec {
    /// Column on the horizontal axis (numeric).
    pub x: String,
    /// Column on the vertical axis (numeric).
    pub y: String,
    /// Column drawn as colour, or `hysteresis:<column>` for the up/down difference.
    pub metric: String,
    /// `(column, value)` pairs that select rows (all must hold).
    pub filters: Vec<(String, String)>,
    /// File stem for [`super::draw_maps_from_csv`]; default [`MapSpec::file_stem`]'s `x_y_metric`.
    pub name: Option<String>,
    /// The colour scale of a numeric metric (default: the data's range).
    pub color_range: ColorRange,
    /// How the rows of one cell are combined (default: a cell must hold one row).
    pub reduce: Option<super::views_spec::Reduce>,
    /// Mesh energy fraction (0..=1) from which a `[system]` mode other than the mesh-dominant
    /// one gets a resonance line (default [`DEFAULT_MESH_ENERGY_THRESHOLD`]).
    pub mode_energy_threshold: Option<f64>,
}

impl MapSpec {
    /// A map of `metric` over `x` × `y` without filters.
    pub fn new(x: impl Into<String>, y: impl Into<String>, metric: impl Into<String>) -> Self {
        MapSpec {
            x: x.into(),
            y: y.into(),
            metric: metric.into(),
            ..MapSpec::default()
        }
    }

    /// Adds the filter `column = value`.
    pub fn filter(mut self, column: impl Into<String>, value: impl Into<String>) -> Self {
        self.filters.push((column.into(), value.into()));
        self
    }

    /// Fixes the colour scale to `min..max` (numeric metrics).
    pub fn color_range(mut self, min: f64, max: f64) -> Self {
        self.color_range = ColorRange::fixed(min, max);
        self
    }

    /// The mode-energy threshold in effect: the spec's, else the default 0.10.
    pub fn mode_energy_threshold(&self) -> f64 {
        self.mode_energy_threshold
            .unwrap_or(DEFAULT_MESH_ENERGY_THRESHOLD)
    }

    /// The file stem: `name` if set, else `x_y_metric` (`:` of `hysteresis:` becomes `_`), followed
    /// by `_COL-VALUE` for each filter; characters other than letters, digits, `-`, `_` and `.` are
    /// replaced by `_`.
    pub fn file_stem(&self) -> String {
        let raw = match &self.name {
            Some(n) => n.clone(),
            None => {
                let mut s = format!("{}_{}_{}", self.x, self.y, self.metric);
                for (c, v) in &self.filters {
                    s.push_str(&format!("_{c}-{v}"));
                }
                s
            }
        };
        raw.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    }
}

/// Parses a filter written `COL=VALUE` (the CLI's `--where`); `field` names the input in errors.
pub fn parse_filter(field: &str, text: &str) -> Result<(String, String)> {
    match text.split_once('=') {
        Some((c, v)) if !c.trim().is_empty() && !v.trim().is_empty() => {
            Ok((c.trim().to_string(), v.trim().to_string()))
        }
        _ => Err(Error::input(
            field,
            text,
            "expected COL=VALUE, e.g. load_n_per_mm=100 or direction=up",
        )),
    }
}

// ---------------------------------------------------------------------------------------------
// The TOML form.

/// One `[[output.map]]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapToml {
    x: Column,
    y: Column,
    metric: Column,
    #[serde(rename = "where", default)]
    filters: Where,
    name: Option<Column>,
    color_min: Option<Number>,
    color_max: Option<Number>,
    reduce: Option<Column>,
    mode_energy_threshold: Option<Number>,
}

/// Each form type's own rule, so that errors say what the key takes.
macro_rules! form_type {
    ($(#[$doc:meta])* $name:ident($inner:ty), $rule:literal, $ok:expr) => {
        $(#[$doc])*
        #[derive(Debug, Default)]
        struct $name($inner);

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                let rule = || serde::de::Error::custom($rule);
                let v = <$inner>::deserialize(d).map_err(|_| rule())?;
                let ok: fn(&$inner) -> bool = $ok;
                if ok(&v) {
                    Ok($name(v))
                } else {
                    Err(rule())
                }
            }
        }
    };
}

form_type!(
    /// A results.csv column name: a non-empty string.
    Column(String),
    "must be a column name (string)",
    |s| !s.is_empty()
);
form_type!(
    /// `where = { column = value, ... }`.
    Where(toml::Table),
    "must be a table { column = value }",
    |_| true
);
form_type!(
    /// A number (integer or float).
    Number(f64),
    "must be a number",
    |_| true
);

/// The keys of `[[output.map]]`, for messages.
const MAP_KEYS: &str =
    "x, y, metric, where, name, color_min, color_max, reduce, mode_energy_threshold";

/// Parses the `[output]` table of a sweep file (absent: no maps) into the maps it asks for.
/// Errors name the key: `output.map[1].colour`, `output.map[0].where.load_n_per_mm`.
pub fn parse_output(output: Option<toml::Value>) -> Result<Vec<MapSpec>> {
    let Some(output) = output else {
        return Ok(vec![]);
    };
    let Some(table) = output.as_table() else {
        return Err(Error::input("output", &output, "must be a table"));
    };
    if let Some((k, v)) = table
        .iter()
        .find(|(k, _)| !crate::export::outputs::is_output_key(k))
    {
        return Err(Error::input(
            format!("output.{k}"),
            v,
            crate::export::outputs::unknown_key_rule(),
        ));
    }
    if let Some(v) = table.get("map").filter(|v| !v.is_array()) {
        return Err(Error::input(
            "output.map",
            v,
            "write each map as an [[output.map]] table",
        ));
    }
    table
        .get("map")
        .and_then(|m| m.as_array())
        .map_or(&[][..], |a| a.as_slice())
        .iter()
        .enumerate()
        .map(|(i, m)| map_from_toml(&format!("output.map[{i}]"), m.clone()))
        .collect()
}

/// One `[[output.map]]` table as a [`MapSpec`]; `field` is `output.map[i]`.
fn map_from_toml(field: &str, value: toml::Value) -> Result<MapSpec> {
    let Some(table) = value.as_table() else {
        return Err(Error::input(field, &value, "must be a table"));
    };
    let m = MapToml::deserialize(value.clone()).map_err(|e| toml_error(field, table, &e))?;
    let mut filters = Vec::with_capacity(m.filters.0.len());
    for (c, v) in m.filters.0 {
        filters.push((c.clone(), filter_cell(&format!("{field}.where.{c}"), v)?));
    }
    let spec = MapSpec {
        x: m.x.0,
        y: m.y.0,
        metric: m.metric.0,
        filters,
        name: m.name.map(|n| n.0),
        color_range: ColorRange {
            min: m.color_min.map(|n| n.0),
            max: m.color_max.map(|n| n.0),
        },
        reduce: m
            .reduce
            .map(|r| super::views_spec::Reduce::parse(&format!("{field}.reduce"), &r.0))
            .transpose()?,
        mode_energy_threshold: m
            .mode_energy_threshold
            .map(|n| {
                super::check_mode_energy_threshold(&format!("{field}.mode_energy_threshold"), n.0)
            })
            .transpose()?,
    };
    spec.color_range.check(field)?;
    Ok(spec)
}

/// A `where` value as the filter text: numbers as `f64` display (`50` → `"50"`), strings as
/// written, booleans as `true`/`false`.
fn filter_cell(field: &str, v: toml::Value) -> Result<String> {
    match v {
        toml::Value::String(s) => Ok(s),
        toml::Value::Integer(i) => Ok(format!("{}", i as f64)),
        toml::Value::Float(x) => Ok(format!("{x}")),
        toml::Value::Boolean(b) => Ok(b.to_string()),
        other => Err(Error::input(field, other, "must be a number or string")),
    }
}

/// An input error for a `[[output.map]]` table that did not deserialize, naming the key: an
/// unknown key (the first not in [`MAP_KEYS`]), a missing one, or the key whose value is wrong.
fn toml_error(field: &str, table: &toml::Table, e: &toml::de::Error) -> Error {
    let known: Vec<&str> = MAP_KEYS.split(", ").collect();
    if let Some((k, v)) = table.iter().find(|(k, _)| !known.contains(&k.as_str())) {
        return Error::input(
            format!("{field}.{k}"),
            v,
            format!("unknown map key (expected {MAP_KEYS})"),
        );
    }
    if let Some(k) = ["x", "y", "metric"]
        .iter()
        .find(|k| !table.contains_key(**k))
    {
        return Error::input(
            format!("{field}.{k}"),
            "(missing)",
            "required: a results.csv column name",
        );
    }
    // A wrong value: the key is the one whose value alone does not deserialize.
    for (k, v) in table {
        let mut one = toml::Table::new();
        for req in ["x", "y", "metric"] {
            one.insert(req.into(), toml::Value::String("c".into()));
        }
        one.insert(k.clone(), v.clone());
        if let Err(err) = MapToml::deserialize(toml::Value::Table(one)) {
            return Error::input(format!("{field}.{k}"), v, err.message().trim().to_string());
        }
    }
    Error::input(
        field,
        toml::Value::Table(table.clone()),
        e.message().trim().to_string(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Vec<MapSpec>> {
        let mut doc: toml::Table = toml::from_str(s).unwrap();
        parse_output(doc.remove("output"))
    }

    #[test]
    fn maps_parse_with_filters_and_colour_range() {
        let m = parse(
            "[[output.map]]\nx = \"speed_ratio\"\ny = \"backlash_um\"\nmetric = \"dte_pp_um\"\nwhere = { load_n_per_mm = 50, direction = \"up\", backlash_um = 0.5 }\ncolor_min = 0\ncolor_max = 30.5\n[[output.map]]\nx = \"a\"\ny = \"b\"\nmetric = \"c\"\nname = \"n\"\n",
        )
        .unwrap();
        assert_eq!(
            m[0].filters,
            vec![
                ("backlash_um".into(), "0.5".into()),
                ("direction".into(), "up".into()),
                ("load_n_per_mm".into(), "50".into())
            ]
        );
        assert_eq!(m[0].color_range, ColorRange::fixed(0.0, 30.5));
        assert_eq!(m[1].name.as_deref(), Some("n"));
        assert!(m[1].color_range.is_free());
        assert!(parse("x = 1\n").unwrap().is_empty());
    }

    #[test]
    fn every_listed_key_is_a_field() {
        let all: String = MAP_KEYS
            .split(", ")
            .map(|k| match k {
                "where" => "where = { a = 1 }\n".to_string(),
                "color_min" => "color_min = 0\n".to_string(),
                "color_max" => "color_max = 1\n".to_string(),
                "reduce" => "reduce = \"max\"\n".to_string(),
                "mode_energy_threshold" => "mode_energy_threshold = 0.2\n".to_string(),
                k => format!("{k} = \"c\"\n"),
            })
            .collect();
        let m = parse(&format!("[[output.map]]\n{all}")).unwrap();
        assert_eq!(m[0].name.as_deref(), Some("c"));
    }

    #[test]
    fn errors_name_the_key() {
        let head = "[[output.map]]\nx = \"a\"\ny = \"b\"\nmetric = \"c\"\n";
        for (tail, field, want) in [
            ("colour = 1\n", "output.map[0].colour", "unknown map key"),
            ("name = 3\n", "output.map[0].name", "column name"),
            (
                "color_max = \"high\"\n",
                "output.map[0].color_max",
                "must be a number",
            ),
            (
                "color_min = 2\ncolor_max = 1\n",
                "output.map[0].color_max",
                "greater",
            ),
            ("where = 3\n", "output.map[0].where", "table"),
            (
                "where = { a = [1] }\n",
                "output.map[0].where.a",
                "number or string",
            ),
        ] {
            let e = parse(&format!("{head}{tail}")).unwrap_err().to_string();
            assert!(e.contains(field) && e.contains(want), "{tail:?}: {e}");
        }
        let e = parse("[[output.map]]\nx = \"a\"\ny = \"b\"\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("output.map[0].metric") && e.contains("required"),
            "{e}"
        );
        let e = parse("[output]\nplot = 1\n").unwrap_err().to_string();
        assert!(e.contains("output.plot"), "{e}");
        let e = parse("[output]\nmap = 1\n").unwrap_err().to_string();
        assert!(e.contains("[[output.map]]"), "{e}");
    }

    #[test]
    fn mode_energy_threshold_is_a_fraction() {
        let head = "[[output.map]]\nx = \"a\"\ny = \"b\"\nmetric = \"c\"\n";
        let m = parse(&format!("{head}mode_energy_threshold = 0.05\n")).unwrap();
        assert_eq!(m[0].mode_energy_threshold, Some(0.05));
        assert_eq!(m[0].mode_energy_threshold(), 0.05);
        let m = parse(&format!("{head}mode_energy_threshold = 1\n")).unwrap();
        assert_eq!(m[0].mode_energy_threshold(), 1.0);
        let m = parse(head).unwrap();
        assert_eq!(
            (m[0].mode_energy_threshold, m[0].mode_energy_threshold()),
            (None, 0.10)
        );
        for (v, want) in [
            ("1.5", "from 0 to 1"),
            ("-0.1", "from 0 to 1"),
            ("\"high\"", "must be a number"),
        ] {
            let e = parse(&format!("{head}mode_energy_threshold = {v}\n"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("output.map[0].mode_energy_threshold") && e.contains(want),
                "{v}: {e}"
            );
            if want != "must be a number" {
                assert!(e.contains(v), "the value: {e}");
            }
        }
    }
}
