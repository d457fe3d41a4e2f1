//! The sweep file: a case file (the tables of `simulate`) plus a `[sweep]` table of axes and
//! optional `[[output.map]]` tables. This module parses and checks the file's *form* (known
//! keys, non-empty axes, value types, continuation); [`super::plan`] resolves the values
//! against the physics (non-physical values, geometry) before any work starts.
//!
//! ```toml
//! pair = "pairs/gp1.toml"
//! [stiffness]
//! model = "constant"
//! mean_n_per_um = 216.4
//! [sweep]
//! backlash_um = [10, 40, 160]                        # a list
//! speed_ratio = { from = 0.3, to = 1.5, steps = 121 } # a range (scale = "log" optional)
//! load_n_per_mm = 50                                  # a scalar: a one-value axis
//! continuation = "both"                               # "none" (default) | "up" | "down" | "both"
//! [[output.map]]
//! x = "speed_ratio"
//! y = "backlash_um"
//! metric = "dte_pp_um"
//! where = { direction = "up" }
//! ```
//!
//! Keys are named by their dotted path in the case file (`operating.backlash_um`) or by the
//! bare last segment when that is unique (`backlash_um`). Two-element inputs (`profile_shift`,
//! `teeth`, `bore_diameter_mm`, `inertia_kg_m2`) take `[pinion, wheel]` pairs as values, or one
//! gear at a time as `"pair.profile_shift[0]"`; a bare `profile_shift` with scalar values is
//! ambiguous and rejected.

use crate::error::{Error, Result};
use crate::model::{apply_overrides_in, blame_sets, read_command_file, CaseFile};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

use super::columns::SAMPLE_ID;
pub use super::keys::*;
use super::sampling::{
    is_distribution, parse_distribution, unit_design, DesignInfo, Distribution, Method,
    SampledKeyInfo, DEFAULT_SEED,
};
use crate::model::columns::ColumnInfo;

/// Continuation along the speed axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Continuation {
    /// Every point starts from the case's initial state.
    #[default]
    None,
    /// Each line marches up in speed from the previous point's final state.
    Up,
    /// Each line marches down in speed.
    Down,
    /// Both; rows carry a `direction` column.
    Both,
}

/// One value of an axis.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum AxisValue {
    /// A number.
    Num(f64),
    /// A `[pinion, wheel]` pair.
    Pair([f64; 2]),
    /// A path as written (relative to the sweep file).
    Path(String),
}

impl AxisValue {
    /// The number of a [`AxisValue::Num`].
    pub fn num(&self) -> f64 {
        match self {
            AxisValue::Num(x) => *x,
            _ => f64::NAN,
        }
    }

    /// The TOML value written into the case document.
    pub fn to_toml(&self, kind: ValueKind) -> toml::Value {
        match self {
            AxisValue::Num(x) => toml::Value::Float(*x),
            AxisValue::Pair(p) if kind == ValueKind::IntPair => {
                toml::Value::Array(p.iter().map(|x| toml::Value::Integer(*x as i64)).collect())
            }
            AxisValue::Pair(p) => {
                toml::Value::Array(p.iter().map(|x| toml::Value::Float(*x)).collect())
            }
            AxisValue::Path(s) => toml::Value::String(s.clone()),
        }
    }

    /// The CSV cell(s): shortest round-trip decimal; one cell per pair element.
    pub fn cells(&self) -> Vec<String> {
        match self {
            AxisValue::Num(x) => vec![format!("{x}")],
            AxisValue::Pair(p) => p.iter().map(|x| format!("{x}")).collect(),
            AxisValue::Path(s) => vec![s.clone()],
        }
    }
}

impl std::fmt::Display for AxisValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AxisValue::Num(x) => write!(f, "{x}"),
            AxisValue::Pair(p) => write!(f, "[{}, {}]", p[0], p[1]),
            AxisValue::Path(s) => write!(f, "{s:?}"),
        }
    }
}

fn column_names<S: serde::Serializer>(
    c: &&'static [ColumnInfo],
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.collect_seq(c.iter().map(|c| c.name))
}

/// One axis of the grid, as written and as resolved to a key.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Axis {
    /// The key as written in `[sweep]` (bare or dotted).
    pub written: String,
    /// The resolved dotted path.
    pub path: &'static str,
    /// Result columns (serialised by name).
    #[serde(serialize_with = "column_names")]
    pub columns: &'static [ColumnInfo],
    /// The key's role.
    pub role: Role,
    #[serde(skip)]
    /// The key's value type.
    pub kind: ValueKind,
    /// The values, in grid order (the speed axis is sorted ascending); for a sampled key the
    /// value of each sample, in sample order.
    pub values: Vec<AxisValue>,
    /// A sampled key (or the `sample_id` axis) of a sampled design: the sampled axes are
    /// zipped, one grid dimension indexed by the sample (see [`super::sampling`]).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub sampled: bool,
}

/// A parsed sweep file.
#[derive(Debug, Clone)]
pub struct SweepFile {
    /// The sweep file.
    pub path: PathBuf,
    /// The case part of the document (without `[sweep]` and `[output]`), after `--set`.
    pub case_doc: toml::Value,
    /// The axes, in `[sweep]` key order (sorted by the TOML reader).
    pub axes: Vec<Axis>,
    /// Continuation along the speed axis.
    pub continuation: Continuation,
    /// Lanes (continuation: lines) per chunk, when given.
    pub chunk_lanes: Option<usize>,
    /// The `[output]` table as written (after `--set`): its figure tables (`[[output.map]]`,
    /// `[[output.curve]]`, `[[output.bifurcation]]`) are the export layer's to parse
    /// (`export::outputs::OutputSpecs`); the sweep reads only `metrics` and `report`.
    pub output: Option<toml::Value>,
    /// The accumulator groups the lanes integrate (`[output] metrics`: default all).
    pub metrics: crate::model::layout::MetricGroups,
    /// SHA-256 of the file's bytes (hex).
    pub input_sha256: String,
    /// The `--set` overrides applied.
    pub sets: Vec<String>,
    /// The sampled design (`method` other than `grid`), when there is one.
    pub design: Option<DesignInfo>,
    /// Adaptive refinement of a map (`[sweep.refine]`), when asked.
    pub refine: Option<super::refine::RefineSpec>,
    /// Write `DIR/report.html` at the end of the run (`[output] report`, default true).
    pub report: bool,
}

fn bad(key: &str, value: impl std::fmt::Display, rule: impl Into<String>) -> Error {
    Error::input(format!("sweep.{key}"), value, rule)
}

/// Flattens nested tables of `[sweep]` into dotted keys; a table with `from`/`to`/`steps`
/// is a range value, not a nesting level.
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) if !is_range(inner) && !is_distribution(inner) => {
                flatten(&key, inner, out)
            }
            _ => out.push((key, v.clone())),
        }
    }
}

fn is_range(t: &toml::Table) -> bool {
    ["from", "to", "steps", "scale"]
        .iter()
        .any(|k| t.contains_key(*k))
}

fn number(key: &str, v: &toml::Value) -> Result<f64> {
    match v {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(bad(key, other, "must be a number")),
    }
}

fn parse_value(key: &str, info: &KeyInfo, v: &toml::Value) -> Result<AxisValue> {
    match info.kind {
        ValueKind::Number => {
            let x = number(key, v)?;
            if !x.is_finite() {
                return Err(bad(key, v, "must be a finite number"));
            }
            Ok(AxisValue::Num(x))
        }
        ValueKind::Pair | ValueKind::IntPair => {
            let a = v
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or_else(|| bad(key, v, "each value must be a [pinion, wheel] pair"))?;
            let p = [number(key, &a[0])?, number(key, &a[1])?];
            if info.kind == ValueKind::IntPair && !a.iter().all(|x| x.is_integer()) {
                return Err(bad(key, v, "tooth numbers must be integers"));
            }
            if !p.iter().all(|x| x.is_finite()) {
                return Err(bad(key, v, "must be finite numbers"));
            }
            Ok(AxisValue::Pair(p))
        }
        ValueKind::Path => match v {
            toml::Value::String(s) if !s.is_empty() => Ok(AxisValue::Path(s.clone())),
            other => Err(bad(
                key,
                other,
                "each value must be a pair file path (a string)",
            )),
        },
    }
}

fn parse_range(key: &str, info: &KeyInfo, t: &toml::Table) -> Result<Vec<AxisValue>> {
    let whole = toml::Value::Table(t.clone());
    if info.kind != ValueKind::Number {
        return Err(bad(
            key,
            &whole,
            "a range { from, to, steps } needs a numeric key; give a list",
        ));
    }
    for k in t.keys() {
        if !["from", "to", "steps", "scale"].contains(&k.as_str()) {
            return Err(bad(
                key,
                &whole,
                format!("unknown range field `{k}` (expected from, to, steps, scale)"),
            ));
        }
    }
    let get = |f: &str| {
        t.get(f)
            .ok_or_else(|| bad(key, &whole, format!("a range needs `{f}`")))
    };
    let from = number(key, get("from")?)?;
    let to = number(key, get("to")?)?;
    let steps = get("steps")?
        .as_integer()
        .ok_or_else(|| bad(key, &whole, "`steps` must be an integer"))?;
    if steps < 1 {
        return Err(bad(key, &whole, "empty axis: `steps` must be >= 1"));
    }
    if steps > 100_000_000 {
        return Err(bad(key, &whole, "`steps` must be <= 1e8"));
    }
    if !(from.is_finite() && to.is_finite()) {
        return Err(bad(key, &whole, "`from` and `to` must be finite"));
    }
    let log = match t.get("scale") {
        None => false,
        Some(toml::Value::String(s)) if s == "linear" => false,
        Some(toml::Value::String(s)) if s == "log" => true,
        Some(other) => return Err(bad(key, other, "`scale` must be \"linear\" or \"log\"")),
    };
    if log && !(from > 0.0 && to > 0.0) {
        return Err(bad(
            key,
            &whole,
            "scale = \"log\" needs from > 0 and to > 0",
        ));
    }
    if steps > 1 && from == to {
        return Err(bad(
            key,
            &whole,
            "from == to with steps > 1 repeats one value",
        ));
    }
    let n = steps as usize;
    Ok((0..n)
        .map(|i| {
            let u = if n == 1 {
                0.0
            } else {
                i as f64 / (n - 1) as f64
            };
            let x = if i == n - 1 {
                to
            } else if log {
                (from.ln() + u * (to.ln() - from.ln())).exp()
            } else {
                from + u * (to - from)
            };
            // 12 significant digits: 0.66, not 0.6599999999999999 (exact ends kept).
            AxisValue::Num(if i == 0 {
                from
            } else {
                format!("{x:.11e}").parse().unwrap_or(x)
            })
        })
        .collect())
}

fn parse_axis(written: &str, v: &toml::Value) -> Result<Axis> {
    let info = resolve_key(written, v)?;
    let values = match v {
        toml::Value::Table(t) => parse_range(written, info, t)?,
        toml::Value::Array(a)
            if info.kind != ValueKind::Number
                && a.first().is_some_and(|x| !x.is_array())
                && info.kind != ValueKind::Path =>
        {
            // A single [pinion, wheel] pair given without the outer list.
            vec![parse_value(written, info, v)?]
        }
        toml::Value::Array(a) => a
            .iter()
            .map(|x| parse_value(written, info, x))
            .collect::<Result<_>>()?,
        scalar => vec![parse_value(written, info, scalar)?],
    };
    if values.is_empty() {
        return Err(bad(written, v, "empty axis: give at least one value"));
    }
    for (i, a) in values.iter().enumerate() {
        if values[..i].contains(a) {
            return Err(bad(
                written,
                a,
                "the axis repeats this value (values must be distinct)",
            ));
        }
    }
    let mut axis = Axis {
        written: written.to_string(),
        path: info.path,
        columns: info.columns,
        role: info.role,
        kind: info.kind,
        values,
        sampled: false,
    };
    if matches!(axis.role, Role::Speed(_)) {
        axis.values.sort_by(|a, b| a.num().total_cmp(&b.num()));
    }
    Ok(axis)
}

impl SweepFile {
    /// Reads a sweep file and applies `--set` overrides (which may also address `sweep.*`).
    pub fn load(path: &Path, sets: &[String]) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let doc0 = read_command_file(path)?;
        let mut doc = doc0.clone();
        let set_paths = apply_overrides_in(&mut doc, sets, Some(path), &bare_set_key)?;
        // A form error that only the overrides cause is blamed on `--set` (the case part is
        // deserialised here only as a check; the plan resolves it).
        blame_sets(
            &doc0,
            sets,
            |d, s| apply_overrides_in(d, s, Some(path), &bare_set_key).map(|_| ()),
            |d| {
                let s = Self::from_value(d, path)?;
                CaseFile::from_value(s.case_doc, path).map(|_| ())
            },
        )?;
        let mut s = Self::from_value(doc, path)?;
        if let Some(a) = s.axes.iter().find(|a| a.role == Role::PairFile) {
            if let Some((set, _)) = sets
                .iter()
                .zip(&set_paths)
                .find(|(_, p)| p.starts_with("pair."))
            {
                return Err(Error::input(
                    "--set",
                    set,
                    format!(
                        "the sweep's `{}` axis names the pair files, whose [pair] tables replace the document's: a pair.* override would not apply; sweep the key instead (--set sweep.{}=[...])",
                        a.written,
                        set.split('=').next().unwrap_or("").trim().trim_start_matches("pair.")
                    ),
                ));
            }
        }
        s.input_sha256 = hex(&Sha256::digest(&bytes));
        s.sets = sets.to_vec();
        Ok(s)
    }

    /// Parses an already-read document that came from `path`.
    pub fn from_value(mut doc: toml::Value, path: &Path) -> Result<Self> {
        let table = doc.as_table_mut().ok_or_else(|| Error::Parse {
            path: path.into(),
            message: "not a TOML table".into(),
        })?;
        let sweep = table.remove("sweep").ok_or_else(|| {
            Error::input(
                "sweep",
                "(missing)",
                "a sweep file needs a [sweep] table of axes",
            )
        })?;
        let mut output = table.remove("output");
        let mut metrics: crate::model::layout::MetricGroups =
            match output.as_mut().and_then(|o| o.as_table_mut()) {
                Some(t) => t.remove("metrics").map_or(Ok(Default::default()), |v| {
                    metric_groups("output.metrics", &v)
                })?,
                None => Default::default(),
            };
        // nvh (issue 25): `[output] spectrum_orders`.
        if let Some(v) = output
            .as_mut()
            .and_then(|o| o.as_table_mut())
            .and_then(|t| t.remove("spectrum_orders"))
        {
            metrics.orders = spectrum_orders("output.spectrum_orders", &v)?;
        }
        let mut sweep = match sweep {
            toml::Value::Table(t) => t,
            other => return Err(Error::input("sweep", other, "must be a table")),
        };
        let refine = sweep
            .remove("refine")
            .map(|v| super::refine::parse(&v))
            .transpose()?;
        let mut raw: Vec<(String, toml::Value)> = Vec::new();
        let mut continuation = Continuation::None;
        let mut chunk_lanes = None;
        let mut flat = Vec::new();
        flatten("", &sweep, &mut flat);
        let mut axes: Vec<Axis> = Vec::new();
        let mut method = None;
        let mut samples = None;
        let mut seed = None;
        let mut sampled: Vec<(String, toml::Table)> = Vec::new();
        for (k, v) in flat {
            match k.as_str() {
                "method" => {
                    method = Some(v.as_str().and_then(Method::parse).ok_or_else(|| {
                        bad(
                            "method",
                            &v,
                            "must be \"grid\", \"random\", \"sobol\", \"lhs\" or \"saltelli\"",
                        )
                    })?);
                }
                "samples" => {
                    let n = v
                        .as_integer()
                        .filter(|n| (1..=1 << 40).contains(n))
                        .ok_or_else(|| bad("samples", &v, "must be an integer >= 1"))?;
                    samples = Some(n as usize);
                }
                "seed" => {
                    let n = v
                        .as_integer()
                        .filter(|n| *n >= 0)
                        .ok_or_else(|| bad("seed", &v, "must be an integer >= 0"))?;
                    seed = Some(n as u64);
                }
                _ if matches!(&v, toml::Value::Table(t) if is_distribution(t)) => {
                    let toml::Value::Table(t) = v else {
                        unreachable!()
                    };
                    sampled.push((k, t));
                }
                "continuation" => {
                    continuation = match v.as_str() {
                        Some("none") => Continuation::None,
                        Some("up") => Continuation::Up,
                        Some("down") => Continuation::Down,
                        Some("both") => Continuation::Both,
                        _ => {
                            return Err(bad(
                                "continuation",
                                &v,
                                "must be \"none\", \"up\", \"down\" or \"both\"",
                            ))
                        }
                    }
                }
                "chunk_lanes" => {
                    let n = v
                        .as_integer()
                        .filter(|n| *n >= 1)
                        .ok_or_else(|| bad("chunk_lanes", &v, "must be an integer >= 1"))?;
                    chunk_lanes = Some(n as usize);
                }
                _ => {
                    let axis = parse_axis(&k, &v)?;
                    raw.push((k.clone(), v.clone()));
                    if let Some(prev) = axes
                        .iter()
                        .find(|a| a.path == axis.path || overlaps(a.path, axis.path))
                    {
                        return Err(bad(
                            &k,
                            &v,
                            format!("names the same input as `{}`", prev.written),
                        ));
                    }
                    if matches!(axis.role, Role::Speed(_)) {
                        if let Some(prev) = axes.iter().find(|a| matches!(a.role, Role::Speed(_))) {
                            return Err(bad(
                                &k,
                                &v,
                                format!(
                                    "only one speed axis is allowed (already `{}`)",
                                    prev.written
                                ),
                            ));
                        }
                    }
                    axes.push(axis);
                }
            }
        }
        let design = build_design(method, samples, seed, sampled, &mut axes)?;
        let refine = match refine {
            None => None,
            Some((spec, levels)) => Some(refine_axes(
                spec,
                levels,
                &raw,
                &mut axes,
                continuation,
                design.is_some(),
            )?),
        };
        if axes.is_empty() {
            return Err(Error::input("sweep", "{}", "name at least one axis"));
        }
        if continuation != Continuation::None {
            let speed = axes.iter().find(|a| matches!(a.role, Role::Speed(_)));
            if speed.is_none_or(|a| a.values.len() < 2) {
                return Err(bad(
                    "continuation",
                    format!("{continuation:?}").to_lowercase(),
                    "continuation marches along the speed axis: sweep pinion_speed_rad_s, pinion_speed_rpm or speed_ratio with >= 2 values",
                ));
            }
        }
        let report = match output.as_ref().and_then(|o| o.get("report")) {
            None => true,
            Some(toml::Value::Boolean(b)) => *b,
            Some(v) => {
                return Err(Error::input(
                    "output.report",
                    v,
                    "must be true or false (write DIR/report.html at the end of the run)",
                ))
            }
        };
        Ok(Self {
            output,
            path: path.into(),
            case_doc: doc,
            axes,
            continuation,
            chunk_lanes,
            metrics,
            input_sha256: String::new(),
            sets: vec![],
            design,
            refine,
            report,
        })
    }
}

/// The mesh orders of an `[output] spectrum_orders` value (`field` names it in errors): a list
/// of up to 16 positive multiples of 0.5 (nvh, issue 25).
pub fn spectrum_orders(
    field: &str,
    v: &toml::Value,
) -> Result<crate::model::layout::SpectrumOrders> {
    let toml::Value::Array(items) = v else {
        return Err(Error::input(
            field,
            v,
            "must be a list of mesh orders (positive multiples of 0.5), e.g. [0.5, 1, 2, 3, 4]",
        ));
    };
    let mut orders = Vec::with_capacity(items.len());
    for (i, x) in items.iter().enumerate() {
        match x {
            toml::Value::Integer(n) => orders.push(*n as f64),
            toml::Value::Float(f) => orders.push(*f),
            other => {
                return Err(Error::input(
                    format!("{field}[{i}]"),
                    other,
                    "must be a number (a mesh order)",
                ))
            }
        }
    }
    crate::model::layout::SpectrumOrders::new(field, &orders)
}

/// The accumulator groups of an `[output] metrics` value (`field` names it in errors): `"all"`
/// (every group: today's columns), `"core"` (no spectrum sums), or a list of metric names (the
/// groups those metrics need). Metrics of a group not integrated are left empty.
pub fn metric_groups(field: &str, v: &toml::Value) -> Result<crate::model::layout::MetricGroups> {
    use crate::model::layout::MetricGroups;
    match v {
        toml::Value::String(s) if s == "all" => Ok(MetricGroups::ALL),
        toml::Value::String(s) if s == "core" => Ok(MetricGroups::CORE),
        toml::Value::Array(names) => {
            let mut groups = MetricGroups::CORE;
            for (i, n) in names.iter().enumerate() {
                let Some(name) = n.as_str() else {
                    return Err(Error::input(
                        format!("{field}[{i}]"),
                        n,
                        "must be a metric name (string)",
                    ));
                };
                let Some(m) = crate::model::metric(name) else {
                    return Err(Error::input(
                        format!("{field}[{i}]"),
                        name,
                        "must be a metric column name (see the README's metric list)",
                    ));
                };
                groups.spectrum |= crate::model::needs_spectrum(m.info.name);
            }
            Ok(groups)
        }
        other => Err(Error::input(
            field,
            other,
            "must be \"all\" (every metric), \"core\" (no spectrum sums) or a list of metric names",
        )),
    }
}

/// Checks `[sweep.refine]` against the axes and replaces the two refined axes by their finest
/// grids ((steps − 1) · 2^levels + 1 values of the same range, so the coarse values are among them).
fn refine_axes(
    mut spec: super::refine::RefineSpec,
    levels: u32,
    raw: &[(String, toml::Value)],
    axes: &mut [Axis],
    continuation: Continuation,
    sampled: bool,
) -> Result<super::refine::RefineSpec> {
    let rb = |k: &str, v: &dyn std::fmt::Display, r: String| {
        Error::input(format!("sweep.refine.{k}"), v, r)
    };
    if sampled {
        return Err(rb(
            "axes",
            &spec.axes.join(", "),
            "a refined map needs method = \"grid\"".into(),
        ));
    }
    for (n, name) in spec.axes.clone().iter().enumerate() {
        let Some(pos) = axes
            .iter()
            .position(|a| a.written == *name || a.path == name)
        else {
            return Err(rb(
                "axes",
                name,
                format!(
                    "is not an axis of [sweep] (axes: {})",
                    axes.iter()
                        .map(|a| a.written.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        };
        let a = &axes[pos];
        if continuation != Continuation::None {
            let cont = format!("{continuation:?}").to_lowercase();
            return Err(rb(
                "axes",
                name,
                if matches!(a.role, Role::Speed(_)) {
                    format!("`{}` is the continuation axis (continuation = \"{}\"): a refined map evaluates new points between old ones, not along a march; set continuation = \"none\"", a.written, cont)
                } else {
                    format!("a refined map evaluates single points: continuation = \"{}\" is not supported with [sweep.refine]; set continuation = \"none\"", cont)
                },
            ));
        }
        let v = raw
            .iter()
            .find(|(k, _)| *k == a.written)
            .map(|(_, v)| v.clone());
        let Some(toml::Value::Table(mut t)) = v else {
            return Err(rb(
                "axes",
                name,
                format!(
                    "`{}` must be a range {{ from, to, steps }} (the coarse grid) to be refined",
                    a.written
                ),
            ));
        };
        let steps = t.get("steps").and_then(|s| s.as_integer()).unwrap_or(1);
        if steps < 2 {
            return Err(rb("axes", name, "a refined axis needs steps >= 2".into()));
        }
        let fine = (steps - 1) * (1i64 << levels) + 1;
        if fine > 1_000_000 {
            return Err(rb(
                "levels",
                &levels,
                format!("the finest grid of `{name}` would have {fine} values (> 1e6)"),
            ));
        }
        t.insert("steps".into(), toml::Value::Integer(fine));
        let written = a.written.clone();
        axes[pos] = parse_axis(&written, &toml::Value::Table(t))?;
        spec.axes[n] = written;
        spec.coarse_steps[n] = steps as usize;
    }
    Ok(spec)
}

/// The sampled design of a `[sweep]` table: checks the settings against the sampled keys and
/// appends the zipped axes (`sample_id`, then one per sampled key) to `axes`.
fn build_design(
    method: Option<Method>,
    samples: Option<usize>,
    seed: Option<u64>,
    sampled: Vec<(String, toml::Table)>,
    axes: &mut Vec<Axis>,
) -> Result<Option<DesignInfo>> {
    let method = method.unwrap_or_default();
    if method == Method::Grid {
        if let Some((k, t)) = sampled.first() {
            return Err(bad(
                k,
                toml::Value::Table(t.clone()),
                "a distribution needs a sampled design: set sweep.method = \"random\", \"sobol\", \"lhs\" or \"saltelli\" and sweep.samples",
            ));
        }
        if let Some(n) = samples {
            return Err(bad(
                "samples",
                n,
                "needs a sampled design (sweep.method other than \"grid\")",
            ));
        }
        if let Some(s) = seed {
            return Err(bad(
                "seed",
                s,
                "needs a sampled design (sweep.method other than \"grid\")",
            ));
        }
        return Ok(None);
    }
    let name = format!("{method:?}").to_lowercase();
    let n = samples.ok_or_else(|| {
        bad(
            "samples",
            "(missing)",
            format!("method = \"{name}\" needs samples = N"),
        )
    })?;
    if sampled.is_empty() {
        return Err(bad(
            "method",
            &name,
            "a sampled design needs at least one sampled key, e.g. backlash_um = { nominal = 40, tol = 10 }",
        ));
    }
    let seed = seed.unwrap_or(DEFAULT_SEED);
    let k = sampled.len();
    let unit = unit_design(method, n, k, seed)?;
    let mut keys = Vec::with_capacity(k);
    let mut new_axes = vec![Axis {
        written: SAMPLE_ID.name.into(),
        path: SAMPLE_ID.name,
        columns: std::slice::from_ref(&SAMPLE_ID),
        role: Role::Sample,
        kind: ValueKind::Number,
        values: (0..unit.rows).map(|r| AxisValue::Num(r as f64)).collect(),
        sampled: true,
    }];
    for (j, (written, t)) in sampled.into_iter().enumerate() {
        let (dist, choices) = parse_distribution(&written, &t)?;
        let whole = toml::Value::Table(t.clone());
        // The value type decides a `[pinion, wheel]` key: resolve with a value of the form.
        let probe = match choices.first() {
            Some(c) => toml::Value::Array(vec![c.clone()]),
            None => toml::Value::Float(0.0),
        };
        let info = resolve_key(&written, &probe)?;
        if matches!(info.role, Role::Speed(_)) {
            return Err(bad(
                &written,
                &whole,
                "the speed stays a grid axis (a list or a range): each sample runs at every speed",
            ));
        }
        let choice_values: Vec<AxisValue> = choices
            .iter()
            .map(|c| parse_value(&written, info, c))
            .collect::<Result<_>>()?;
        if info.kind != ValueKind::Number && !matches!(dist, Distribution::Choice { .. }) {
            return Err(bad(
                &written,
                &whole,
                "this key takes [pinion, wheel] pairs or file paths: sample it with { choice = [...] }",
            ));
        }
        let values = (0..unit.rows)
            .map(|r| {
                let x = dist.at(unit.get(r, j));
                match dist {
                    Distribution::Choice { .. } => choice_values[x as usize].clone(),
                    _ => AxisValue::Num(x),
                }
            })
            .collect();
        let axis = Axis {
            written: written.clone(),
            path: info.path,
            columns: info.columns,
            role: info.role,
            kind: info.kind,
            values,
            sampled: true,
        };
        if let Some(prev) = axes
            .iter()
            .chain(&new_axes)
            .find(|a| a.path == axis.path || overlaps(a.path, axis.path))
        {
            return Err(bad(
                &written,
                &whole,
                format!("names the same input as `{}`", prev.written),
            ));
        }
        keys.push(SampledKeyInfo {
            key: written,
            columns: info.columns.iter().map(|c| c.name.to_string()).collect(),
            distribution: dist,
        });
        new_axes.push(axis);
    }
    axes.extend(new_axes);
    Ok(Some(DesignInfo {
        method,
        samples: n,
        seed,
        rows: unit.rows,
        keys,
    }))
}

/// `pair.profile_shift` and `pair.profile_shift[0]` set the same input.
fn overlaps(a: &str, b: &str) -> bool {
    // Two different elements (`x[0]`, `x[1]`) are two inputs: a pinion × wheel grid.
    if a.contains('[') && b.contains('[') {
        return a == b;
    }
    let strip = |p: &str| p.split('[').next().unwrap_or(p).to_string();
    strip(a) == strip(b)
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<SweepFile> {
        SweepFile::from_value(toml::from_str(s).unwrap(), Path::new("t.toml"))
    }

    #[test]
    fn bare_and_dotted_keys_lists_ranges_scalars() {
        let f = parse(
            "[sweep]\nbacklash_um = [1, 2]\noperating.load_n_per_mm = 5\n\"excitation.ste_amplitude_um\" = { from = 0.1, to = 10, steps = 3, scale = \"log\" }\nspeed_ratio = [1.2, 0.5]\n",
        )
        .unwrap();
        let by = |p: &str| f.axes.iter().find(|a| a.path == p).unwrap();
        assert_eq!(by("operating.backlash_um").values.len(), 2);
        assert_eq!(
            by("operating.load_n_per_mm").values,
            vec![AxisValue::Num(5.0)]
        );
        let ste: Vec<f64> = by("excitation.ste_amplitude_um")
            .values
            .iter()
            .map(|v| v.num())
            .collect();
        assert_eq!(ste[0], 0.1);
        assert!((ste[1] - 1.0).abs() < 1e-12);
        assert_eq!(ste[2], 10.0);
        // The speed axis is sorted.
        assert_eq!(
            by("operating.speed_ratio").values,
            vec![AxisValue::Num(0.5), AxisValue::Num(1.2)]
        );
    }

    #[test]
    fn pairs_and_elements() {
        let f = parse("[sweep]\nprofile_shift = [[0.8, -0.66], [0.5, -0.3]]\n").unwrap();
        assert_eq!(f.axes[0].path, "pair.profile_shift");
        let f = parse("[sweep]\n\"pair.profile_shift[0]\" = [0.1, 0.2]\n").unwrap();
        assert_eq!(f.axes[0].path, "pair.profile_shift[0]");
        let e = parse("[sweep]\nprofile_shift = [0.1, 0.2]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("ambiguous") && e.contains("pair.profile_shift[0]"),
            "{e}"
        );
        let e = parse("[sweep]\nteeth = [[18.5, 29]]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("integers"), "{e}");
    }

    #[test]
    fn form_errors_name_key_and_value() {
        for (src, want) in [
            ("[sweep]\nbacklash = [1]\n", "sweep.backlash"),
            ("[sweep]\nbacklash_um = []\n", "empty axis"),
            (
                "[sweep]\nbacklash_um = { from = 1, to = 2, steps = 0 }\n",
                "empty axis",
            ),
            (
                "[sweep]\nbacklash_um = { from = 1, to = 2, steps = 3, scale = \"ln\" }\n",
                "scale",
            ),
            ("[sweep]\nbacklash_um = [1, 1]\n", "distinct"),
            (
                "[sweep]\nbacklash_um = [1]\ncontinuation = \"sideways\"\n",
                "sideways",
            ),
            (
                "[sweep]\nbacklash_um = [1, 2]\ncontinuation = \"up\"\n",
                "speed axis",
            ),
            (
                "[sweep]\nspeed_ratio = [1, 2]\npinion_speed_rpm = [1, 2]\n",
                "one speed axis",
            ),
            ("[sweep]\nsteps_per_mesh = [128, 256]\n", "[integration]"),
            ("[sweep]\nbacklash_um = [\"a\"]\n", "must be a number"),
            ("[sweep]\n", "at least one axis"),
        ] {
            let e = parse(src).unwrap_err().to_string();
            assert!(e.contains(want), "{src:?}: {e}");
        }
    }

    #[test]
    fn maps_parse_and_reject_unknown_keys() {
        // The sweep keeps [output] as written; the export layer parses its figure tables.
        let figures = |src: &str| {
            crate::export::outputs::OutputSpecs::parse(parse(src).unwrap().output.as_ref())
        };
        let f = figures(
            "[sweep]\nbacklash_um = [1]\n[[output.map]]\nx = \"speed_ratio\"\ny = \"backlash_um\"\nmetric = \"dte_pp_um\"\nwhere = { load_n_per_mm = 50, direction = \"up\" }\n",
        )
        .unwrap();
        assert_eq!(
            f.maps[0].filters,
            vec![
                ("direction".into(), "up".into()),
                ("load_n_per_mm".into(), "50".into())
            ]
        );
        let e = figures("[sweep]\nbacklash_um = [1]\n[[output.map]]\nx = \"a\"\ny = \"b\"\nmetric = \"c\"\ncolour = 1\n").unwrap_err();
        assert!(e.to_string().contains("output.map[0].colour"), "{e}");
    }
}
