//! What a frequency-response curve or a bifurcation diagram is asked to draw ([`CurveSpec`],
//! [`BifurcationSpec`]), the reduction shared with maps ([`Reduce`]), the speed-axis choice
//! ([`SpeedAxis`]), and their TOML forms, the `[[output.curve]]` and `[[output.bifurcation]]`
//! tables of a sweep file:
//!
//! ```toml
//! [[output.curve]]
//! x = "speed_ratio"              # a swept column (a speed axis may be shown another way:)
//! speed_axis = "rpm"             # "ratio" | "rad_s" | "rpm" (speed axes only)
//! metric = "dynamic_factor"      # any results.csv column; with kv_iso6336 present, ISO is drawn beside it
//! series = "damping_ratio"       # one line per value (optional)
//! where = { load_n_per_mm = 50 }
//! reduce = "max"                 # over every other swept column that varies (optional)
//! name = "df"                    # DIR/curves/df.{png,svg,csv}
//! log_y = false
//! mode_energy_threshold = 0.10   # [system] modes with ≥ 10 % mesh energy get resonance lines
//!
//! [[output.bifurcation]]
//! x = "speed_ratio"
//! where = { damping_ratio = 0.02 }
//! name = "bifurcation"           # DIR/curves/bifurcation.{png,svg,csv}
//! ```

use crate::error::{Error, Result};

/// How several rows that fall on one map cell or one curve point are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reduce {
    /// The largest value.
    Max,
    /// The smallest value.
    Min,
    /// The arithmetic mean.
    Mean,
}

impl Reduce {
    /// `max`, `min` or `mean`; `field` names the input in errors.
    pub fn parse(field: &str, s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "max" => Ok(Reduce::Max),
            "min" => Ok(Reduce::Min),
            "mean" => Ok(Reduce::Mean),
            _ => Err(Error::input(
                field,
                s,
                "must be \"max\", \"min\" or \"mean\"",
            )),
        }
    }

    /// The name as written.
    pub fn as_str(self) -> &'static str {
        match self {
            Reduce::Max => "max",
            Reduce::Min => "min",
            Reduce::Mean => "mean",
        }
    }

    /// The reduction of finite `values` (`None` when there are none).
    pub fn apply(self, values: impl Iterator<Item = f64>) -> Option<f64> {
        let mut n = 0usize;
        let mut acc = match self {
            Reduce::Max => f64::NEG_INFINITY,
            Reduce::Min => f64::INFINITY,
            Reduce::Mean => 0.0,
        };
        for v in values {
            n += 1;
            acc = match self {
                Reduce::Max => acc.max(v),
                Reduce::Min => acc.min(v),
                Reduce::Mean => acc + v,
            };
        }
        match (n, self) {
            (0, _) => None,
            (_, Reduce::Mean) => Some(acc / n as f64),
            _ => Some(acc),
        }
    }
}

/// How a speed axis is shown: the column a curve or bifurcation diagram puts on x instead of
/// the named speed column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedAxis {
    /// `speed_ratio` (Ω = f_mesh / f_n).
    Ratio,
    /// `pinion_speed_rad_s`.
    RadS,
    /// `pinion_speed_rpm`.
    Rpm,
}

impl SpeedAxis {
    /// `ratio`, `rad_s` or `rpm`.
    pub fn parse(field: &str, s: &str) -> Result<Self> {
        match s.trim() {
            "ratio" | "speed_ratio" => Ok(SpeedAxis::Ratio),
            "rad_s" | "rad/s" => Ok(SpeedAxis::RadS),
            "rpm" => Ok(SpeedAxis::Rpm),
            _ => Err(Error::input(
                field,
                s,
                "must be \"ratio\", \"rad_s\" or \"rpm\"",
            )),
        }
    }

    /// The name `speed_axis` takes for it.
    pub fn name(self) -> &'static str {
        match self {
            SpeedAxis::Ratio => "ratio",
            SpeedAxis::RadS => "rad_s",
            SpeedAxis::Rpm => "rpm",
        }
    }

    /// The column shown.
    pub fn column(self) -> &'static str {
        match self {
            SpeedAxis::Ratio => "speed_ratio",
            SpeedAxis::RadS => "pinion_speed_rad_s",
            SpeedAxis::Rpm => "pinion_speed_rpm",
        }
    }
}

/// The speed columns a [`SpeedAxis`] may replace.
pub const SPEED_AXIS_COLUMNS: [&str; 4] = [
    "speed_ratio",
    "pinion_speed_rad_s",
    "pinion_speed_rpm",
    "mesh_frequency_hz",
];

/// The column put on x: `x`, or the speed column `speed_axis` asks for when `x` is a speed.
pub fn x_column(x: &str, speed_axis: Option<SpeedAxis>) -> String {
    match speed_axis {
        Some(s) if SPEED_AXIS_COLUMNS.contains(&x) => s.column().to_string(),
        _ => x.to_string(),
    }
}

/// One frequency-response curve (or a family of them).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CurveSpec {
    /// Column on the horizontal axis (numeric).
    pub x: String,
    /// Column on the vertical axis.
    pub metric: String,
    /// One line per value of this column.
    pub series: Option<String>,
    /// `(column, value)` pairs that select rows.
    pub filters: Vec<(String, String)>,
    /// How rows on one point are combined (default: they must not differ).
    pub reduce: Option<Reduce>,
    /// File stem (default `x_metric`).
    pub name: Option<String>,
    /// Log scale on y.
    pub log_y: bool,
    /// How a speed x axis is shown.
    pub speed_axis: Option<SpeedAxis>,
    /// Mesh energy fraction (0..=1) from which a `[system]` mode other than the mesh-dominant
    /// one gets a resonance line (default 0.10).
    pub mode_energy_threshold: Option<f64>,
}

impl CurveSpec {
    /// A curve of `metric` over `x`.
    pub fn new(x: impl Into<String>, metric: impl Into<String>) -> Self {
        CurveSpec {
            x: x.into(),
            metric: metric.into(),
            ..CurveSpec::default()
        }
    }

    /// The mode-energy threshold in effect: the spec's, else the default 0.10.
    pub fn mode_energy_threshold(&self) -> f64 {
        self.mode_energy_threshold
            .unwrap_or(crate::model::system::DEFAULT_MESH_ENERGY_THRESHOLD)
    }

    /// The file stem: `name`, else `x_metric` (+ `_by_series`), sanitized.
    pub fn file_stem(&self) -> String {
        let raw = self.name.clone().unwrap_or_else(|| {
            let mut s = format!("{}_{}", self.x, self.metric);
            if let Some(c) = &self.series {
                s.push_str(&format!("_by_{c}"));
            }
            for (c, v) in &self.filters {
                s.push_str(&format!("_{c}-{v}"));
            }
            s
        });
        sanitize(&raw)
    }
}

/// One bifurcation diagram: the Poincaré samples of poincare.csv against `x`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BifurcationSpec {
    /// Column of results.csv on the horizontal axis (numeric).
    pub x: String,
    /// `(column, value)` pairs of results.csv that select points.
    pub filters: Vec<(String, String)>,
    /// File stem (default `bifurcation_x`).
    pub name: Option<String>,
    /// How a speed x axis is shown.
    pub speed_axis: Option<SpeedAxis>,
}

impl BifurcationSpec {
    /// The file stem: `name`, else `bifurcation_x` (+ filters), sanitized.
    pub fn file_stem(&self) -> String {
        let raw = self.name.clone().unwrap_or_else(|| {
            let mut s = format!("bifurcation_{}", self.x);
            for (c, v) in &self.filters {
                s.push_str(&format!("_{c}-{v}"));
            }
            s
        });
        sanitize(&raw)
    }
}

fn sanitize(raw: &str) -> String {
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

/// The curves and bifurcation diagrams of an `[output]` table (absent: none).
pub fn parse_views(output: Option<&toml::Value>) -> Result<(Vec<CurveSpec>, Vec<BifurcationSpec>)> {
    let Some(t) = output.and_then(|o| o.as_table()) else {
        return Ok((vec![], vec![]));
    };
    Ok((parse_curves(t)?, parse_bifurcations(t)?))
}

/// The `[[output.KEY]]` tables of an `[output]` table, each with its field name.
fn tables(t: &toml::Table, key: &str) -> Result<Vec<(String, toml::Table)>> {
    match t.get(key) {
        None => Ok(vec![]),
        Some(toml::Value::Array(a)) => a
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let f = format!("output.{key}[{i}]");
                v.as_table()
                    .cloned()
                    .map(|t| (f.clone(), t))
                    .ok_or_else(|| Error::input(f, v, "must be a table"))
            })
            .collect(),
        Some(v) => Err(Error::input(
            format!("output.{key}"),
            v,
            format!("write each as an [[output.{key}]] table"),
        )),
    }
}

/// The `[[output.curve]]` tables of an `[output]` table.
pub fn parse_curves(output: &toml::Table) -> Result<Vec<CurveSpec>> {
    let mut curves = vec![];
    for (f, t) in tables(output, "curve")? {
        known(
            &f,
            &t,
            &[
                "x",
                "metric",
                "series",
                "where",
                "reduce",
                "name",
                "log_y",
                "speed_axis",
                "mode_energy_threshold",
            ],
        )?;
        let x = string(&f, &t, "x")?.ok_or_else(|| missing(&f, "x"))?;
        curves.push(CurveSpec {
            speed_axis: speed_axis_for(&f, &t, &x)?,
            x,
            metric: string(&f, &t, "metric")?.ok_or_else(|| missing(&f, "metric"))?,
            series: string(&f, &t, "series")?,
            filters: filters(&f, &t)?,
            reduce: string(&f, &t, "reduce")?
                .map(|s| Reduce::parse(&format!("{f}.reduce"), &s))
                .transpose()?,
            name: string(&f, &t, "name")?,
            log_y: match t.get("log_y") {
                None => false,
                Some(toml::Value::Boolean(b)) => *b,
                Some(v) => {
                    return Err(Error::input(
                        format!("{f}.log_y"),
                        v,
                        "must be true or false",
                    ))
                }
            },
            mode_energy_threshold: match t.get("mode_energy_threshold") {
                None => None,
                Some(toml::Value::Float(x)) => Some(*x),
                Some(toml::Value::Integer(i)) => Some(*i as f64),
                Some(v) => {
                    return Err(Error::input(
                        format!("{f}.mode_energy_threshold"),
                        v,
                        "must be a number (a fraction from 0 to 1)",
                    ))
                }
            }
            .map(|v| super::check_mode_energy_threshold(&format!("{f}.mode_energy_threshold"), v))
            .transpose()?,
        });
    }
    Ok(curves)
}

/// The `[[output.bifurcation]]` tables of an `[output]` table.
pub fn parse_bifurcations(output: &toml::Table) -> Result<Vec<BifurcationSpec>> {
    let mut bifs = vec![];
    for (f, t) in tables(output, "bifurcation")? {
        known(&f, &t, &["x", "where", "name", "speed_axis"])?;
        let x = string(&f, &t, "x")?.ok_or_else(|| missing(&f, "x"))?;
        bifs.push(BifurcationSpec {
            speed_axis: speed_axis_for(&f, &t, &x)?,
            x,
            filters: filters(&f, &t)?,
            name: string(&f, &t, "name")?,
        });
    }
    Ok(bifs)
}

/// `speed_axis`, refused unless `x` is a speed column (it would be ignored).
fn speed_axis_for(field: &str, t: &toml::Table, x: &str) -> Result<Option<SpeedAxis>> {
    check_speed_axis(&format!("{field}.speed_axis"), speed_axis(field, t)?, x)
}

/// Refuses a speed axis for an `x` that is not a speed column ([`SPEED_AXIS_COLUMNS`]): it
/// would be ignored. `field` names the option or key in the message.
pub fn check_speed_axis(field: &str, s: Option<SpeedAxis>, x: &str) -> Result<Option<SpeedAxis>> {
    match s {
        Some(a) if !SPEED_AXIS_COLUMNS.contains(&x) => Err(Error::input(
            field,
            format!("\"{}\"", a.name()),
            format!(
                "applies only to a speed on x ({}); x = \"{x}\" is not one: drop it",
                SPEED_AXIS_COLUMNS.join(", ")
            ),
        )),
        _ => Ok(s),
    }
}

fn known(field: &str, t: &toml::Table, keys: &[&str]) -> Result<()> {
    match t.iter().find(|(k, _)| !keys.contains(&k.as_str())) {
        Some((k, v)) => Err(Error::input(
            format!("{field}.{k}"),
            v,
            format!("unknown key (expected {})", keys.join(", ")),
        )),
        None => Ok(()),
    }
}

fn missing(field: &str, key: &str) -> Error {
    Error::input(
        format!("{field}.{key}"),
        "(missing)",
        "required: a results.csv column name",
    )
}

fn string(field: &str, t: &toml::Table, key: &str) -> Result<Option<String>> {
    match t.get(key) {
        None => Ok(None),
        Some(toml::Value::String(s)) if !s.is_empty() => Ok(Some(s.clone())),
        Some(v) => Err(Error::input(
            format!("{field}.{key}"),
            v,
            "must be a non-empty string",
        )),
    }
}

fn speed_axis(field: &str, t: &toml::Table) -> Result<Option<SpeedAxis>> {
    string(field, t, "speed_axis")?
        .map(|s| SpeedAxis::parse(&format!("{field}.speed_axis"), &s))
        .transpose()
}

fn filters(field: &str, t: &toml::Table) -> Result<Vec<(String, String)>> {
    let Some(w) = t.get("where") else {
        return Ok(vec![]);
    };
    let Some(w) = w.as_table() else {
        return Err(Error::input(
            format!("{field}.where"),
            w,
            "must be a table { column = value }",
        ));
    };
    w.iter()
        .map(|(c, v)| {
            let f = format!("{field}.where.{c}");
            let s = match v {
                toml::Value::String(s) => s.clone(),
                toml::Value::Integer(i) => format!("{}", *i as f64),
                toml::Value::Float(x) => format!("{x}"),
                toml::Value::Boolean(b) => b.to_string(),
                other => return Err(Error::input(f, other, "must be a number or string")),
            };
            Ok((c.clone(), s))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_and_bifurcations_parse() {
        let doc: toml::Table = toml::from_str(
            "[[output.curve]]\nx = \"speed_ratio\"\nmetric = \"dynamic_factor\"\nseries = \"damping_ratio\"\nreduce = \"max\"\nlog_y = true\nspeed_axis = \"rpm\"\nwhere = { load_n_per_mm = 50 }\n[[output.bifurcation]]\nx = \"speed_ratio\"\n",
        )
        .unwrap();
        let (c, b) = parse_views(doc.get("output")).unwrap();
        assert_eq!(c[0].reduce, Some(Reduce::Max));
        assert!(c[0].log_y);
        assert_eq!(c[0].filters, vec![("load_n_per_mm".into(), "50".into())]);
        assert_eq!(x_column(&c[0].x, c[0].speed_axis), "pinion_speed_rpm");
        assert_eq!(b[0].file_stem(), "bifurcation_speed_ratio");
        let bad: toml::Table =
            toml::from_str("[[output.curve]]\nx = \"a\"\nmetric = \"b\"\nreduce = \"sum\"\n")
                .unwrap();
        let e = parse_views(bad.get("output")).unwrap_err().to_string();
        assert!(e.contains("output.curve[0].reduce"), "{e}");
    }

    #[test]
    fn reductions() {
        let v = [3.0, 1.0, 2.0];
        assert_eq!(Reduce::Max.apply(v.into_iter()), Some(3.0));
        assert_eq!(Reduce::Min.apply(v.into_iter()), Some(1.0));
        assert_eq!(Reduce::Mean.apply(v.into_iter()), Some(2.0));
        assert_eq!(Reduce::Mean.apply(std::iter::empty()), None);
    }

    #[test]
    fn curve_mode_energy_threshold_is_a_fraction() {
        let head = "[[output.curve]]\nx = \"speed_ratio\"\nmetric = \"dte_pp_um\"\n";
        let parse = |s: &str| {
            let doc: toml::Table = toml::from_str(s).unwrap();
            parse_views(doc.get("output")).map(|v| v.0)
        };
        let c = parse(&format!("{head}mode_energy_threshold = 0.25\n")).unwrap();
        assert_eq!(c[0].mode_energy_threshold(), 0.25);
        assert_eq!(parse(head).unwrap()[0].mode_energy_threshold(), 0.10);
        assert_eq!(
            parse(&format!("{head}mode_energy_threshold = 0\n")).unwrap()[0].mode_energy_threshold,
            Some(0.0)
        );
        for (v, want) in [
            ("2", "from 0 to 1"),
            ("-0.5", "from 0 to 1"),
            ("\"10 %\"", "must be a number"),
        ] {
            let e = parse(&format!("{head}mode_energy_threshold = {v}\n"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("output.curve[0].mode_energy_threshold") && e.contains(want),
                "{v}: {e}"
            );
        }
    }
}
