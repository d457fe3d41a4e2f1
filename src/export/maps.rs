//! Resonance maps: heatmaps of one metric of a sweep's `results.csv` over two swept columns,
//! written as PNG, SVG and as the matrix in CSV.
//!
//! # What a map is
//! A [`MapSpec`] names the x column, the y column and the metric column. The map has one cell per
//! distinct (x, y) pair of the selected rows; the cell spans from the midpoint to the previous value
//! to the midpoint to the next one, so non-uniform axes are drawn as they are. An axis whose values
//! are geometrically spaced over at least a decade is drawn on a log scale (geometric midpoints).
//!
//! # Selecting rows
//! `filters` (`COL=VALUE`, CLI `--where`) keep the rows whose column equals the value: numerically
//! with a relative tolerance of 1e-6 when both are numbers, by string equality otherwise. Maps do not
//! aggregate: when, after filtering, a cell still holds several rows that differ in some column (a
//! swept column other than x and y, or `direction`), drawing fails with an error that names the
//! varying columns and lists their values, so the user can add the missing filters. Rows that are
//! identical except for `point_id` count once.
//!
//! # Metrics
//! - Numeric columns are drawn with the viridis colour map and a colour bar with tick labels.
//! - `regime` (`no_impact`, `single_sided`, `double_sided`), `period` (0 = none/chaotic, 1, 2, …)
//!   and any text column are categorical: fixed colours and a legend.
//! - `hysteresis:<metric>` needs a `direction` column (continuation `"both"`) and draws, per cell,
//!   |up − down| of the numeric `<metric>`; for a categorical metric the cell says whether the two
//!   branches agree (`same` / `differs`). Both directions are used, so `direction` must not be filtered.
//! - Cells without a row ("no data") and cells whose row did not converge (`converged = false`, or an
//!   empty metric) are drawn in two neutral greys, listed in the legend; in the CSV they are empty.
//!
//! # Resonance lines
//! When x or y is a speed axis (`speed_ratio`, `mesh_frequency_hz`, `pinion_speed_rad_s`,
//! `pinion_speed_rpm`), dashed lines mark mesh frequency = f_n, f_n/2 and f_n/3 (speed ratio 1, 1/2,
//! 1/3), labelled `f_n`, `f_n/2`, `f_n/3`. For a speed axis other than `speed_ratio` the position
//! comes from the `speed_ratio` column (speed / Ω per row of the other axis), else from the
//! `mesh_frequency_hz` and `natural_frequency_hz` columns, else from [`ResonanceInfo`]. Where f_n
//! varies along the other axis (e.g. several pairs), the line is a staircase.

use super::fonts;
use crate::error::{Error, Result};
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Prefix of the up/down difference metric: `hysteresis:dte_pp_um`.
pub const HYSTERESIS_PREFIX: &str = "hysteresis:";

/// Columns that are speed axes (resonance lines are drawn on them).
pub const SPEED_COLUMNS: [&str; 4] = [
    "speed_ratio",
    "mesh_frequency_hz",
    "pinion_speed_rad_s",
    "pinion_speed_rpm",
];

/// Columns that are pure outputs of a simulation: they never count as an unfixed swept column
/// (unless nothing else explains why a cell holds several rows).
fn is_output_column(name: &str) -> bool {
    crate::sweep::columns::is_output_column(name)
}

/// Relative tolerance for numeric equality (filters, grouping of axis values).
const REL_TOL: f64 = 1e-6;

/// Picture size in pixels (PNG and SVG).
const SIZE: (u32, u32) = (1100, 760);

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
    /// File stem for [`draw_maps_from_csv`]; default [`MapSpec::file_stem`]'s `x_y_metric`.
    pub name: Option<String>,
}

impl MapSpec {
    /// A map of `metric` over `x` × `y` without filters.
    pub fn new(x: impl Into<String>, y: impl Into<String>, metric: impl Into<String>) -> Self {
        MapSpec {
            x: x.into(),
            y: y.into(),
            metric: metric.into(),
            filters: Vec::new(),
            name: None,
        }
    }

    /// Adds the filter `column = value`.
    pub fn filter(mut self, column: impl Into<String>, value: impl Into<String>) -> Self {
        self.filters.push((column.into(), value.into()));
        self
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

/// What the resonance lines need when the results do not carry it (no `speed_ratio`,
/// `mesh_frequency_hz` or `natural_frequency_hz` values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResonanceInfo {
    /// Natural frequency of the mesh f_n, Hz.
    pub natural_frequency_hz: f64,
    /// Pinion tooth count z1 (mesh frequency = z1 · pinion speed / 2π).
    pub pinion_teeth: u32,
}

/// One column of a [`ResultsTable`].
#[derive(Debug, Clone)]
enum ColumnData {
    /// Every non-empty cell parses as a number; empty cells are NaN.
    Num(Vec<f64>),
    /// Text cells, dictionary-coded.
    Text { dict: Vec<String>, codes: Vec<u32> },
}

/// A `results.csv` held column by column (numbers as `f64`, text dictionary-coded), so that maps of
/// million-row sweeps fit in memory.
#[derive(Debug, Clone)]
pub struct ResultsTable {
    names: Vec<String>,
    cols: Vec<ColumnData>,
    rows: usize,
    source: PathBuf,
}

impl ResultsTable {
    /// Reads `path` (header row of column names, one row per grid point).
    pub fn read(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        Self::from_reader(std::io::BufReader::new(file), path)
    }

    /// Parses CSV text from `reader`; `source` names it in errors.
    pub fn from_reader(reader: impl std::io::Read, source: &Path) -> Result<Self> {
        let perr = |m: String| Error::Parse {
            path: source.to_path_buf(),
            message: m,
        };
        let mut rd = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(reader);
        let names: Vec<String> = rd
            .headers()
            .map_err(|e| perr(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        if names.is_empty() || names.iter().all(String::is_empty) {
            return Err(perr("no header row".into()));
        }
        let mut builders: Vec<ColBuilder> = names.iter().map(|_| ColBuilder::default()).collect();
        let mut rec = csv::StringRecord::new();
        let mut rows = 0usize;
        while rd.read_record(&mut rec).map_err(|e| perr(e.to_string()))? {
            for (b, cell) in builders.iter_mut().zip(rec.iter()) {
                b.push(cell);
            }
            rows += 1;
        }
        Ok(ResultsTable {
            names,
            cols: builders.into_iter().map(ColBuilder::finish).collect(),
            rows,
            source: source.to_path_buf(),
        })
    }

    /// The column names in file order.
    pub fn columns(&self) -> &[String] {
        &self.names
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// True when there are no data rows.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// The file the table was read from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    fn require(&self, field: &str, name: &str) -> Result<usize> {
        self.index(name).ok_or_else(|| {
            Error::input(
                field,
                name,
                format!(
                    "no such column in {}; available columns: {}",
                    self.source.display(),
                    self.names.join(", ")
                ),
            )
        })
    }

    fn num(&self, col: usize, row: usize) -> Option<f64> {
        match &self.cols[col] {
            ColumnData::Num(v) => Some(v[row]),
            ColumnData::Text { .. } => None,
        }
    }

    fn text(&self, col: usize, row: usize) -> String {
        match &self.cols[col] {
            ColumnData::Num(v) => fmt_num(v[row]),
            ColumnData::Text { dict, codes } => dict[codes[row] as usize].clone(),
        }
    }

    fn is_numeric(&self, col: usize) -> bool {
        matches!(self.cols[col], ColumnData::Num(_))
    }

    /// Whether two rows hold the same value in `col` (numbers within the tolerance).
    fn same(&self, col: usize, a: usize, b: usize) -> bool {
        match &self.cols[col] {
            ColumnData::Num(v) => (v[a].is_nan() && v[b].is_nan()) || close(v[a], v[b]),
            ColumnData::Text { codes, .. } => codes[a] == codes[b],
        }
    }

    /// Distinct values of `col` over `rows`, as text, sorted (numerically for numbers).
    fn distinct(&self, col: usize, rows: impl Iterator<Item = usize>) -> Vec<String> {
        match &self.cols[col] {
            ColumnData::Num(v) => group_values(rows.map(|r| v[r]).filter(|x| !x.is_nan()))
                .into_iter()
                .map(fmt_num)
                .collect(),
            ColumnData::Text { dict, codes } => {
                let mut seen = vec![false; dict.len()];
                for r in rows {
                    seen[codes[r] as usize] = true;
                }
                let mut out: Vec<String> = dict
                    .iter()
                    .zip(seen)
                    .filter(|(_, s)| *s)
                    .map(|(d, _)| d.clone())
                    .collect();
                out.sort();
                out
            }
        }
    }
}

/// Accumulates one column while reading: numeric until a cell fails to parse.
#[derive(Default)]
struct ColBuilder {
    nums: Vec<f64>,
    text: Option<TextBuilder>,
}

/// A dictionary-coded text column being read.
#[derive(Default)]
struct TextBuilder {
    dict: Vec<String>,
    index: HashMap<String, u32>,
    codes: Vec<u32>,
}

impl TextBuilder {
    fn push(&mut self, s: String) {
        let code = match self.index.get(&s) {
            Some(&c) => c,
            None => {
                let c = self.dict.len() as u32;
                self.index.insert(s.clone(), c);
                self.dict.push(s);
                c
            }
        };
        self.codes.push(code);
    }
}

impl ColBuilder {
    fn push(&mut self, cell: &str) {
        if self.text.is_none() {
            if cell.is_empty() {
                self.nums.push(f64::NAN);
                return;
            }
            if let Ok(v) = cell.parse::<f64>() {
                self.nums.push(v);
                return;
            }
            // Switch to text: re-encode what was read so far (NaN was an empty cell).
            let mut t = TextBuilder::default();
            for v in std::mem::take(&mut self.nums) {
                t.push(fmt_num(v));
            }
            self.text = Some(t);
        }
        self.text
            .as_mut()
            .expect("text column")
            .push(cell.to_string());
    }

    fn finish(self) -> ColumnData {
        match self.text {
            None => ColumnData::Num(self.nums),
            Some(t) => ColumnData::Text {
                dict: t.dict,
                codes: t.codes,
            },
        }
    }
}

fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= REL_TOL * a.abs().max(b.abs())
}

/// Shortest text that reads back to the same number; empty for NaN.
fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        format!("{v}")
    }
}

/// Sorted distinct values, merging values within the relative tolerance.
fn group_values(vals: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = vals.filter(|x| x.is_finite()).collect();
    v.sort_by(|a, b| a.total_cmp(b));
    let mut out: Vec<f64> = Vec::new();
    for x in v {
        if out.last().is_none_or(|&l| !close(l, x)) {
            out.push(x);
        }
    }
    out
}

/// Index of `v` in the sorted, grouped `reps`.
fn find_value(reps: &[f64], v: f64) -> Option<usize> {
    let i = reps.partition_point(|&r| r < v);
    [i.wrapping_sub(1), i]
        .into_iter()
        .find(|&j| j < reps.len() && close(reps[j], v))
}

/// Reads the table and draws every spec into `out_dir` (created if needed) as
/// `<file_stem>.png`, `.svg` and `.csv`. Every spec is checked before any file is written; files are
/// written atomically. Returns the paths written, three per spec, in spec order.
pub fn draw_maps_from_csv(
    results_csv: &Path,
    maps: &[MapSpec],
    out_dir: &Path,
    resonance: Option<&ResonanceInfo>,
) -> Result<Vec<PathBuf>> {
    let table = ResultsTable::read(results_csv)?;
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut data = Vec::with_capacity(maps.len());
    for (i, spec) in maps.iter().enumerate() {
        let stem = spec.file_stem();
        if let Some(j) = seen.insert(stem.clone(), i) {
            return Err(Error::input(
                format!("map[{i}].name"),
                &stem,
                format!("map {j} writes the same file name; give one of them a distinct `name`"),
            ));
        }
        data.push((stem, MapData::build(&table, spec, resonance)?));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let mut paths = Vec::with_capacity(3 * maps.len());
    for (stem, d) in &data {
        for ext in ["png", "svg", "csv"] {
            let p = out_dir.join(format!("{stem}.{ext}"));
            d.write(&p, ext)?;
            paths.push(p);
        }
    }
    Ok(paths)
}

/// Draws one map to `out`: a PNG or SVG picture, or the matrix as CSV (first column the y values,
/// header the x values, cells the metric, empty where missing), chosen by the extension. The file
/// is written atomically; on any error nothing is written.
pub fn draw_map(
    table: &ResultsTable,
    spec: &MapSpec,
    out: &Path,
    resonance: Option<&ResonanceInfo>,
) -> Result<()> {
    let ext = output_kind(out)?;
    MapData::build(table, spec, resonance)?.write(out, ext)
}

/// The output format of `out` (`png`, `svg` or `csv`), or an input error.
pub fn output_kind(out: &Path) -> Result<&'static str> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok("png"),
        Some("svg") => Ok("svg"),
        Some("csv") => Ok("csv"),
        _ => Err(Error::input(
            "map.out",
            out.display(),
            "unsupported file type; the map is written as .png, .svg or .csv",
        )),
    }
}

// ---------------------------------------------------------------------------------------------
// The map as data.

/// One axis: sorted distinct values and the cell edges between them.
#[derive(Debug, Clone)]
struct Axis {
    name: String,
    values: Vec<f64>,
    edges: Vec<f64>,
    log: bool,
}

impl Axis {
    fn new(name: &str, values: Vec<f64>) -> Self {
        let log = is_log_spaced(&values);
        let n = values.len();
        let mut edges = Vec::with_capacity(n + 1);
        if n == 1 {
            let v = values[0];
            let d = if v != 0.0 { 0.05 * v.abs() } else { 0.5 };
            edges.extend([v - d, v + d]);
        } else if log {
            edges.push(values[0] * (values[0] / values[1]).sqrt());
            edges.extend(values.windows(2).map(|w| (w[0] * w[1]).sqrt()));
            edges.push(values[n - 1] * (values[n - 1] / values[n - 2]).sqrt());
        } else {
            edges.push(values[0] - 0.5 * (values[1] - values[0]));
            edges.extend(values.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            edges.push(values[n - 1] + 0.5 * (values[n - 1] - values[n - 2]));
        }
        Axis {
            name: name.to_string(),
            values,
            edges,
            log,
        }
    }

    fn range(&self) -> Range<f64> {
        self.edges[0]..self.edges[self.edges.len() - 1]
    }

    fn coord(&self) -> MapAxis {
        MapAxis {
            lo: self.edges[0],
            hi: self.edges[self.edges.len() - 1],
            log: self.log,
        }
    }
}

/// Geometric spacing over at least a decade, not also (nearly) arithmetic.
fn is_log_spaced(v: &[f64]) -> bool {
    if v.len() < 3 || v[0] <= 0.0 || v[v.len() - 1] / v[0] < 10.0 {
        return false;
    }
    let lr: Vec<f64> = v.windows(2).map(|w| (w[1] / w[0]).ln()).collect();
    let (lo, hi) = lr
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    hi <= lo * 1.05 + 1e-12
}

/// What a cell holds.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Cell {
    /// No row for this (x, y).
    NoData,
    /// The row did not converge, or its metric is empty.
    Diverged,
    /// A number.
    Num(f64),
    /// A category index.
    Cat(usize),
}

/// A legend entry of a categorical map.
#[derive(Debug, Clone)]
struct Category {
    /// The value as written to the CSV.
    key: String,
    /// The legend text.
    label: String,
    color: RGBColor,
}

/// A resonance line in data coordinates (one polyline per connected run).
#[derive(Debug, Clone)]
struct ResLine {
    /// True: the speed axis is x (the line is vertical).
    on_x: bool,
    segments: Vec<Vec<(f64, f64)>>,
    label: String,
}

const NO_DATA_COLOR: RGBColor = RGBColor(205, 205, 205);
const DIVERGED_COLOR: RGBColor = RGBColor(128, 128, 128);

/// Everything needed to write one map in any format.
#[derive(Debug, Clone)]
struct MapData {
    x: Axis,
    y: Axis,
    /// Row-major: `cells[j * nx + i]` is (x_i, y_j).
    cells: Vec<Cell>,
    /// Empty for a continuous metric.
    categories: Vec<Category>,
    metric_label: String,
    title: String,
    subtitle: String,
    lines: Vec<ResLine>,
}

impl MapData {
    fn build(t: &ResultsTable, spec: &MapSpec, resonance: Option<&ResonanceInfo>) -> Result<Self> {
        let (hysteresis, metric_name) = match spec.metric.strip_prefix(HYSTERESIS_PREFIX) {
            Some(m) => (true, m.trim()),
            None => (false, spec.metric.trim()),
        };
        let xc = t.require("map.x", &spec.x)?;
        let yc = t.require("map.y", &spec.y)?;
        let mc = t.require("map.metric", metric_name)?;
        if xc == yc {
            return Err(Error::input(
                "map.y",
                &spec.y,
                "must differ from the x column",
            ));
        }
        for (field, c, name) in [("map.x", xc, &spec.x), ("map.y", yc, &spec.y)] {
            if !t.is_numeric(c) {
                let sample = t
                    .distinct(c, 0..t.len())
                    .into_iter()
                    .find(|s| !s.is_empty())
                    .unwrap_or_default();
                return Err(Error::input(
                    field,
                    name,
                    format!("an axis must be a numeric column; it holds text such as `{sample}`"),
                ));
            }
        }
        let dir_col = t.index("direction");
        let mut filters = Vec::with_capacity(spec.filters.len());
        for (c, v) in &spec.filters {
            let ci = t.require("map.where", c)?;
            if hysteresis && Some(ci) == dir_col {
                return Err(Error::input(
                    "map.where",
                    format!("{c}={v}"),
                    "a hysteresis map compares both directions; do not filter `direction`",
                ));
            }
            filters.push((ci, c.as_str(), v.as_str(), v.parse::<f64>().ok()));
        }

        // Rows that pass every filter.
        let mut selected: Vec<usize> = Vec::new();
        'rows: for r in 0..t.len() {
            for &(ci, _, v, vn) in &filters {
                let ok = match (t.num(ci, r), vn) {
                    (Some(x), Some(target)) => close(x, target),
                    _ => t.text(ci, r) == v,
                };
                if !ok {
                    continue 'rows;
                }
            }
            selected.push(r);
        }
        if selected.is_empty() && !filters.is_empty() {
            // Name the filter that matches nothing on its own, else all of them.
            let matches = |&(ci, _, v, vn): &(usize, &str, &str, Option<f64>), r: usize| match (
                t.num(ci, r),
                vn,
            ) {
                (Some(x), Some(target)) => close(x, target),
                _ => t.text(ci, r) == v,
            };
            let alone = filters
                .iter()
                .find(|f| !(0..t.len()).any(|r| matches(f, r)));
            let shown: &[_] = match alone {
                Some(f) => std::slice::from_ref(f),
                None => &filters,
            };
            let values: Vec<String> = shown
                .iter()
                .map(|&(ci, c, _, _)| {
                    format!(
                        "`{c}` takes the values {}",
                        list_values(&t.distinct(ci, 0..t.len()))
                    )
                })
                .collect();
            let what = if alone.is_some() {
                "no row matches this filter"
            } else {
                "no row matches all the filters together"
            };
            let value = shown
                .iter()
                .map(|(_, c, v, _)| format!("{c}={v}"))
                .collect::<Vec<_>>()
                .join(" ");
            return Err(Error::input(
                "map.where",
                value,
                format!("{what}; {}", values.join("; ")),
            ));
        }
        if selected.is_empty() {
            return Err(Error::input(
                "map",
                t.source.display(),
                "the results table has no rows",
            ));
        }

        // Direction slots: one for a plain map, up and down for a hysteresis map.
        let slot_of = |r: usize| -> Option<usize> {
            if !hysteresis {
                return Some(0);
            }
            match t.text(dir_col.expect("checked"), r).as_str() {
                "up" => Some(0),
                "down" => Some(1),
                _ => None,
            }
        };
        let nslots = if hysteresis { 2 } else { 1 };
        if hysteresis {
            let Some(dc) = dir_col else {
                return Err(Error::input(
                    "map.metric",
                    &spec.metric,
                    "hysteresis maps need a `direction` column (a sweep with continuation = \"both\")",
                ));
            };
            let dirs = t.distinct(dc, selected.iter().copied());
            if !(dirs.iter().any(|d| d == "up") && dirs.iter().any(|d| d == "down")) {
                return Err(Error::input(
                    "map.metric",
                    &spec.metric,
                    format!(
                        "hysteresis maps need rows with direction up and down; found {}",
                        list_values(&dirs)
                    ),
                ));
            }
        }

        let xs = group_values(selected.iter().map(|&r| t.num(xc, r).expect("numeric")));
        let ys = group_values(selected.iter().map(|&r| t.num(yc, r).expect("numeric")));
        if xs.is_empty() || ys.is_empty() {
            return Err(Error::input(
                "map",
                &spec.metric,
                "the selected rows have no numeric x or y values",
            ));
        }
        let (nx, ny) = (xs.len(), ys.len());
        let mut first = vec![usize::MAX; nx * ny * nslots];
        let mut conflicts: Vec<(usize, usize)> = Vec::new();
        for &r in &selected {
            let (Some(s), Some(i), Some(j)) = (
                slot_of(r),
                find_value(&xs, t.num(xc, r).expect("numeric")),
                find_value(&ys, t.num(yc, r).expect("numeric")),
            ) else {
                continue;
            };
            let k = (j * nx + i) * nslots + s;
            if first[k] == usize::MAX {
                first[k] = r;
            } else if conflicts.len() < 10_000 {
                conflicts.push((first[k], r));
            }
        }
        check_conflicts(t, spec, &conflicts, &selected, [xc, yc], hysteresis)?;

        // Cell values.
        let conv_col = t.index("converged");
        let diverged =
            |r: usize| conv_col.is_some_and(|c| t.text(c, r).eq_ignore_ascii_case("false"));
        let categorical = metric_name == "regime" || metric_name == "period" || !t.is_numeric(mc);
        let raw = |r: usize| -> Raw {
            if r == usize::MAX {
                Raw::NoData
            } else if diverged(r) {
                Raw::Diverged
            } else if categorical {
                let s = t.text(mc, r);
                if s.is_empty() {
                    Raw::Diverged
                } else {
                    Raw::Text(category_key(metric_name, &s))
                }
            } else {
                match t.num(mc, r).expect("numeric") {
                    v if v.is_finite() => Raw::Num(v),
                    _ => Raw::Diverged,
                }
            }
        };
        let combined: Vec<Raw> = (0..nx * ny)
            .map(|k| {
                let v: Vec<Raw> = (0..nslots).map(|s| raw(first[k * nslots + s])).collect();
                if v.contains(&Raw::NoData) {
                    Raw::NoData
                } else if v.contains(&Raw::Diverged) {
                    Raw::Diverged
                } else {
                    match &v[..] {
                        [Raw::Num(a), Raw::Num(b)] => Raw::Num((a - b).abs()),
                        [Raw::Text(a), Raw::Text(b)] => {
                            Raw::Text(if a == b { "same" } else { "differs" }.into())
                        }
                        _ => v[0].clone(),
                    }
                }
            })
            .collect();
        let categories: Vec<Category> = if !categorical {
            Vec::new()
        } else if hysteresis {
            vec![
                Category {
                    key: "same".into(),
                    label: "same on both branches".into(),
                    color: RGBColor(166, 206, 227),
                },
                Category {
                    key: "differs".into(),
                    label: "differs (hysteresis)".into(),
                    color: RGBColor(227, 26, 28),
                },
            ]
        } else {
            let mut cats = base_categories(metric_name);
            let mut extra: Vec<String> = Vec::new();
            for c in &combined {
                if let Raw::Text(k) = c {
                    if !cats.iter().any(|c| &c.key == k) && !extra.contains(k) {
                        extra.push(k.clone());
                    }
                }
            }
            sort_keys(metric_name, &mut extra);
            for key in extra {
                let i = cats.len();
                cats.push(Category {
                    label: category_label(metric_name, &key),
                    color: category_color(metric_name, &key, i),
                    key,
                });
            }
            cats
        };
        let cells: Vec<Cell> = combined
            .into_iter()
            .map(|c| match c {
                Raw::NoData => Cell::NoData,
                Raw::Diverged => Cell::Diverged,
                Raw::Num(v) => Cell::Num(v),
                Raw::Text(k) => Cell::Cat(
                    categories
                        .iter()
                        .position(|c| c.key == k)
                        .expect("category"),
                ),
            })
            .collect();
        let x = Axis::new(&spec.x, xs);
        let y = Axis::new(&spec.y, ys);
        let metric_label = if hysteresis {
            if categorical {
                format!("up vs down branch: {}", column_label(metric_name))
            } else {
                format!("|up − down| of {}", column_label(metric_name))
            }
        } else {
            column_label(metric_name)
        };
        let title = format!(
            "{metric_label} over {} × {}",
            short_label(&spec.x),
            short_label(&spec.y)
        );
        let mut sub = vec![format!("{nx} × {ny} cells")];
        sub.extend(spec.filters.iter().map(|(c, v)| format!("{c} = {v}")));
        if hysteresis {
            sub.push("continuation up and down".into());
        }
        let mut map = MapData {
            x,
            y,
            cells,
            categories,
            metric_label,
            title,
            subtitle: sub.join(",  "),
            lines: Vec::new(),
        };
        map.lines = resonance_lines(t, &map, &first, nslots, resonance);
        Ok(map)
    }

    fn nx(&self) -> usize {
        self.x.values.len()
    }

    fn write(&self, out: &Path, ext: &str) -> Result<()> {
        match ext {
            "csv" => crate::io::write_atomic(out, &self.matrix_csv()?),
            _ => {
                fonts::register();
                crate::io::write_atomic_with(out, |tmp| {
                    let r = if ext == "svg" {
                        render(SVGBackend::new(tmp, SIZE).into_drawing_area(), self)
                    } else {
                        render(BitMapBackend::new(tmp, SIZE).into_drawing_area(), self)
                    };
                    r.map_err(|e| Error::Other(format!("map {}: {e}", out.display())))
                })
            }
        }
    }

    fn matrix_csv(&self) -> Result<Vec<u8>> {
        let err = |e: csv::Error| Error::Other(format!("map CSV: {e}"));
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut head = vec![format!("{}\\{}", self.y.name, self.x.name)];
        head.extend(self.x.values.iter().map(|&v| fmt_num(v)));
        w.write_record(&head).map_err(err)?;
        let nx = self.nx();
        for (j, &yv) in self.y.values.iter().enumerate() {
            let mut rec = vec![fmt_num(yv)];
            rec.extend(self.cells[j * nx..(j + 1) * nx].iter().map(|c| match c {
                Cell::Num(v) => fmt_num(*v),
                Cell::Cat(i) => self.categories[*i].key.clone(),
                Cell::NoData | Cell::Diverged => String::new(),
            }));
            w.write_record(&rec).map_err(err)?;
        }
        w.into_inner()
            .map_err(|e| Error::Other(format!("map CSV: {e}")))
    }

    /// Finite numeric range of the cells.
    fn value_range(&self) -> Option<(f64, f64)> {
        let (lo, hi) = self
            .cells
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| match c {
                Cell::Num(v) => (lo.min(*v), hi.max(*v)),
                _ => (lo, hi),
            });
        (lo <= hi).then_some((lo, hi))
    }
}

/// A cell before categories are indexed.
#[derive(Debug, Clone, PartialEq)]
enum Raw {
    NoData,
    Diverged,
    Num(f64),
    Text(String),
}

/// Errors out when a cell holds several rows that differ in some column.
fn check_conflicts(
    t: &ResultsTable,
    spec: &MapSpec,
    conflicts: &[(usize, usize)],
    selected: &[usize],
    axes: [usize; 2],
    hysteresis: bool,
) -> Result<()> {
    let point_id = t.index("point_id");
    let mut differ = vec![false; t.names.len()];
    for &(a, b) in conflicts {
        for (c, d) in differ.iter_mut().enumerate() {
            if !*d && !axes.contains(&c) && Some(c) != point_id && !t.same(c, a, b) {
                *d = true;
            }
        }
    }
    let inputs: Vec<usize> = (0..t.names.len())
        .filter(|&c| differ[c] && !is_output_column(&t.names[c]))
        .collect();
    let culprits: Vec<usize> = if inputs.is_empty() {
        (0..t.names.len()).filter(|&c| differ[c]).collect()
    } else {
        inputs
    };
    if culprits.is_empty() {
        return Ok(()); // exact duplicates (e.g. a row written twice): one counts
    }
    let detail: Vec<String> = culprits
        .iter()
        .map(|&c| {
            format!(
                "`{}` ({})",
                t.names[c],
                list_values(&t.distinct(c, selected.iter().copied()))
            )
        })
        .collect();
    let example = &t.names[culprits[0]];
    let example_value = t
        .distinct(culprits[0], selected.iter().copied())
        .into_iter()
        .next()
        .unwrap_or_default();
    let mut rule = format!(
        "{} over {} × {}: column{} {} var{} within the map's cells; maps do not aggregate, so fix each with a filter COL=VALUE (CLI: --where {example}={example_value})",
        spec.metric,
        spec.x,
        spec.y,
        if culprits.len() > 1 { "s" } else { "" },
        detail.join(", "),
        if culprits.len() > 1 { "y" } else { "ies" },
    );
    if !hysteresis && culprits.iter().any(|&c| t.names[c] == "direction") {
        rule.push_str(&format!(
            ", or draw the up/down difference with metric {HYSTERESIS_PREFIX}{}",
            spec.metric
        ));
    }
    let filters = if spec.filters.is_empty() {
        "(no filters)".to_string()
    } else {
        spec.filters
            .iter()
            .map(|(c, v)| format!("{c}={v}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    Err(Error::input("map.where", filters, rule))
}

fn list_values(v: &[String]) -> String {
    const MAX: usize = 12;
    let shown: Vec<&str> = v
        .iter()
        .take(MAX)
        .map(|s| if s.is_empty() { "<empty>" } else { s.as_str() })
        .collect();
    let mut s = shown.join(", ");
    if v.len() > MAX {
        s.push_str(&format!(", … ({} values)", v.len()));
    }
    s
}

// ---------------------------------------------------------------------------------------------
// Categories.

/// Categories known before reading the cells (their legend is complete even when absent).
fn base_categories(metric: &str) -> Vec<Category> {
    match metric {
        "regime" => ["no_impact", "single_sided", "double_sided"]
            .iter()
            .enumerate()
            .map(|(i, k)| Category {
                key: k.to_string(),
                label: category_label(metric, k),
                color: category_color(metric, k, i),
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// The CSV key of a categorical value (periods as integers).
fn category_key(metric: &str, s: &str) -> String {
    if metric == "period" {
        if let Ok(v) = s.parse::<f64>() {
            return format!("{}", v.round() as i64);
        }
    }
    s.to_string()
}

fn sort_keys(metric: &str, keys: &mut [String]) {
    if metric == "period" {
        keys.sort_by_key(|k| k.parse::<i64>().unwrap_or(i64::MAX));
    } else {
        keys.sort();
    }
}

fn category_label(metric: &str, key: &str) -> String {
    match (metric, key) {
        ("regime", "no_impact") => "no impact (always in contact)".into(),
        ("regime", "single_sided") => "single-sided impacts".into(),
        ("regime", "double_sided") => "double-sided impacts".into(),
        ("period", "0") => "none/chaotic".into(),
        ("period", k) => format!("period {k}"),
        (_, k) => k.to_string(),
    }
}

/// tab20 without its greys (grey is reserved for missing cells).
const PALETTE: [RGBColor; 18] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(174, 199, 232),
    RGBColor(255, 187, 120),
    RGBColor(152, 223, 138),
    RGBColor(255, 152, 150),
    RGBColor(197, 176, 213),
    RGBColor(196, 156, 148),
    RGBColor(247, 182, 210),
    RGBColor(219, 219, 141),
    RGBColor(158, 218, 229),
];

fn category_color(metric: &str, key: &str, index: usize) -> RGBColor {
    match (metric, key) {
        // The contact-state colours of the DTE plot: contact, separation, back-side impact.
        ("regime", "no_impact") => RGBColor(31, 119, 180),
        ("regime", "single_sided") => RGBColor(255, 127, 14),
        ("regime", "double_sided") => RGBColor(214, 39, 40),
        ("period", "0") => RGBColor(25, 25, 25),
        ("period", k) => PALETTE[(k.parse::<usize>().unwrap_or(1).max(1) - 1) % PALETTE.len()],
        _ => PALETTE[index % PALETTE.len()],
    }
}

// ---------------------------------------------------------------------------------------------
// Labels.

/// Axis/colour-bar label of a column, with units: `backlash_um` → `"backlash δ [µm]"`.
pub fn column_label(name: &str) -> String {
    let base = name.rsplit('.').next().unwrap_or(name);
    let known = match base {
        "speed_ratio" => "speed ratio Ω = f_mesh/f_n",
        "pinion_speed_rad_s" => "pinion speed ω₁ [rad/s]",
        "pinion_speed_rpm" => "pinion speed n₁ [rpm]",
        "mesh_frequency_hz" => "mesh frequency f_mesh [Hz]",
        "natural_frequency_hz" => "natural frequency f_n [Hz]",
        "backlash_um" => "backlash δ [µm]",
        "load_n_per_mm" => "load F_n/b [N/mm]",
        "damping_ratio" => "damping ratio ξ",
        "ste_amplitude_um" => "STE amplitude [µm]",
        "dte_mean_um" => "mean DTE x_d [µm]",
        "dte_rms_um" => "RMS of DTE x_d [µm]",
        "dte_pp_um" => "peak-to-peak DTE x_d [µm]",
        "dte_min_um" => "minimum DTE x_d [µm]",
        "dte_max_um" => "maximum DTE x_d [µm]",
        "dynamic_factor" => "dynamic factor F_dyn/F_stat",
        "separation_fraction" => "separation fraction (share of time)",
        "backside_fraction" => "back-side contact fraction (share of time)",
        "impacts_per_cycle" => "impacts per mesh cycle",
        "regime" => "contact regime",
        "period" => "period [mesh cycles]",
        "profile_shift" => "profile shift x",
        _ => "",
    };
    if !known.is_empty() {
        return known.to_string();
    }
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

/// The label without units, for titles.
fn short_label(name: &str) -> String {
    let l = column_label(name);
    match l.find(" [") {
        Some(i) => l[..i].to_string(),
        None => l.split(" = ").next().unwrap_or(&l).to_string(),
    }
}

// ---------------------------------------------------------------------------------------------
// Resonance lines.

fn resonance_lines(
    t: &ResultsTable,
    m: &MapData,
    first: &[usize],
    nslots: usize,
    info: Option<&ResonanceInfo>,
) -> Vec<ResLine> {
    let mut out = Vec::new();
    for on_x in [true, false] {
        let (speed, other) = if on_x { (&m.x, &m.y) } else { (&m.y, &m.x) };
        let Some(sc) = t.index(&speed.name) else {
            continue;
        };
        if !SPEED_COLUMNS.contains(&speed.name.as_str()) {
            continue;
        }
        // c[j]: the speed value where Ω = 1, for each value j of the other axis.
        let nx = m.nx();
        let mut c: Vec<Option<f64>> = vec![None; other.values.len()];
        if speed.name == "speed_ratio" {
            c.iter_mut().for_each(|v| *v = Some(1.0));
        } else {
            let omega = t.index("speed_ratio");
            let (fm, fnat) = (
                t.index("mesh_frequency_hz"),
                t.index("natural_frequency_hz"),
            );
            let fixed_fn = info
                .map(|i| i.natural_frequency_hz)
                .filter(|f| f.is_finite() && *f > 0.0);
            for (j, cj) in c.iter_mut().enumerate() {
                let mut acc = (0.0, 0usize);
                for s in 0..speed.values.len() {
                    let k = if on_x { j * nx + s } else { s * nx + j };
                    for slot in 0..nslots {
                        let r = first[k * nslots + slot];
                        if r == usize::MAX {
                            continue;
                        }
                        let sp = t.num(sc, r).unwrap_or(f64::NAN);
                        let get = |c: Option<usize>| {
                            c.and_then(|c| t.num(c, r))
                                .filter(|v| v.is_finite() && *v > 0.0)
                        };
                        let est = match (get(omega), get(fm), get(fnat).or(fixed_fn)) {
                            (Some(o), _, _) if speed.name != "mesh_frequency_hz" => Some(sp / o),
                            (_, Some(f), Some(n)) => Some(sp / f * n),
                            (Some(o), _, _) => Some(sp / o),
                            _ => None,
                        };
                        if let Some(e) = est.filter(|e| e.is_finite() && *e > 0.0) {
                            acc = (acc.0 + e, acc.1 + 1);
                        }
                    }
                }
                if acc.1 > 0 {
                    *cj = Some(acc.0 / acc.1 as f64);
                }
            }
            if c.iter().all(Option::is_none) {
                if let Some(i) = info.filter(|i| i.natural_frequency_hz > 0.0) {
                    let f = i.natural_frequency_hz;
                    let z = f64::from(i.pinion_teeth);
                    let v = match speed.name.as_str() {
                        "mesh_frequency_hz" => Some(f),
                        "pinion_speed_rad_s" if z > 0.0 => Some(2.0 * std::f64::consts::PI * f / z),
                        "pinion_speed_rpm" if z > 0.0 => Some(60.0 * f / z),
                        _ => None,
                    };
                    c.iter_mut().for_each(|x| *x = v);
                }
            }
        }
        if c.iter().all(Option::is_none) {
            log::warn!(
                "map {}: no resonance lines (no speed_ratio, f_n or pinion teeth known)",
                speed.name
            );
            continue;
        }
        let constant = {
            let known: Vec<f64> = c.iter().flatten().copied().collect();
            known
                .iter()
                .all(|&v| close(v, known[0]) || (v - known[0]).abs() <= 1e-4 * known[0])
        };
        let r = speed.range();
        for (k, label) in [(1.0, "f_n"), (2.0, "f_n/2"), (3.0, "f_n/3")] {
            let mut segments: Vec<Vec<(f64, f64)>> = Vec::new();
            let mut cur: Vec<(f64, f64)> = Vec::new();
            let o = other.range();
            let steps: Vec<(Option<f64>, f64, f64)> = if constant {
                let v = c.iter().flatten().next().copied();
                vec![(v, o.start, o.end)]
            } else {
                c.iter()
                    .enumerate()
                    .map(|(j, v)| (*v, other.edges[j], other.edges[j + 1]))
                    .collect()
            };
            for (v, a, b) in steps {
                match v
                    .map(|v| v / k)
                    .filter(|s| *s >= r.start.min(r.end) && *s <= r.end.max(r.start))
                {
                    Some(s) => {
                        cur.push((s, a));
                        cur.push((s, b));
                    }
                    None => {
                        if !cur.is_empty() {
                            segments.push(std::mem::take(&mut cur));
                        }
                    }
                }
            }
            if !cur.is_empty() {
                segments.push(cur);
            }
            if segments.is_empty() {
                continue;
            }
            let segments = segments
                .into_iter()
                .map(|s| {
                    s.into_iter()
                        .map(|(sp, o)| if on_x { (sp, o) } else { (o, sp) })
                        .collect()
                })
                .collect();
            out.push(ResLine {
                on_x,
                segments,
                label: label.to_string(),
            });
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Drawing.

/// A linear or log axis with readable ticks (1-2-5 per decade on log axes).
#[derive(Debug, Clone, Copy)]
struct MapAxis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Ranged for MapAxis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = if self.log {
            (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        let t = if t.is_finite() {
            t.clamp(-10.0, 10.0)
        } else {
            0.0
        };
        limit.0 + (f64::from(limit.1 - limit.0) * t).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if self.log {
            let ticks = log_ticks(self.lo, self.hi, hint.max_num_points());
            if ticks.len() >= 2 {
                return ticks;
            }
        }
        RangedCoordf64::from(self.lo..self.hi).key_points(hint)
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for MapAxis {
    fn format(v: &f64) -> String {
        fmt_tick(*v)
    }
}

fn log_ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let sets: [&[f64]; 3] = [
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
        &[1.0, 2.0, 5.0],
        &[1.0],
    ];
    let mut best = Vec::new();
    for set in sets {
        let ticks: Vec<f64> = (d0..=d1)
            .flat_map(|d| set.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .collect();
        if ticks.len() <= max.max(2) {
            return ticks;
        }
        best = ticks;
    }
    best
}

/// Tick text: up to 6 significant digits, trailing zeros trimmed, scientific for extremes.
fn fmt_tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e6).contains(&a) {
        let s = format!("{v:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        return format!("{m}e{e}");
    }
    let prec = (5 - a.log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{v:.prec$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn viridis(t: f64) -> RGBColor {
    // 256 levels: adjacent equal cells merge into one rectangle (smaller SVGs).
    let level = (t.clamp(0.0, 1.0) * 255.0).round() / 255.0;
    ViridisRGB::get_color(level)
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn render<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, m: &MapData) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let (head, body) = root.split_vertically(78);
    let center = Pos::new(HPos::Center, VPos::Top);
    head.draw(&Text::new(
        m.title.clone(),
        (w as i32 / 2, 12),
        ("sans-serif", 24).into_font().color(&BLACK).pos(center),
    ))?;
    head.draw(&Text::new(
        m.subtitle.clone(),
        (w as i32 / 2, 46),
        ("sans-serif", 16)
            .into_font()
            .color(&BLACK.mix(0.75))
            .pos(center),
    ))?;

    let side_w = 270;
    let (plot, side) = body.split_horizontally(w - side_w);
    let has_y_lines = m.lines.iter().any(|l| !l.on_x);
    let (top, bottom, x_area) = (30, 10, 60);
    let mut chart = ChartBuilder::on(&plot)
        .margin_top(top)
        .margin_bottom(bottom)
        .margin_left(10)
        .margin_right(if has_y_lines { 60 } else { 20 })
        .x_label_area_size(x_area)
        .y_label_area_size(80)
        .build_cartesian_2d(m.x.coord(), m.y.coord())?;

    // Cells, merging horizontal runs of one colour.
    let nx = m.nx();
    let (vlo, vhi) = m
        .value_range()
        .map(|(lo, hi)| pad_range(lo, hi))
        .unwrap_or((0.0, 1.0));
    let color_of = |c: &Cell| -> RGBColor {
        match c {
            Cell::NoData => NO_DATA_COLOR,
            Cell::Diverged => DIVERGED_COLOR,
            Cell::Num(v) => viridis((v - vlo) / (vhi - vlo)),
            Cell::Cat(i) => m.categories[*i].color,
        }
    };
    let mut rects = Vec::new();
    for j in 0..m.y.values.len() {
        let row = &m.cells[j * nx..(j + 1) * nx];
        let mut i0 = 0;
        while i0 < nx {
            let col = color_of(&row[i0]);
            let mut i1 = i0 + 1;
            while i1 < nx && color_of(&row[i1]) == col {
                i1 += 1;
            }
            rects.push(Rectangle::new(
                [
                    (m.x.edges[i0], m.y.edges[j]),
                    (m.x.edges[i1], m.y.edges[j + 1]),
                ],
                col.filled(),
            ));
            i0 = i1;
        }
    }
    chart.draw_series(rects)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(column_label(&m.x.name))
        .y_desc(column_label(&m.y.name))
        .x_labels(10)
        .y_labels(10)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 18))
        .draw()?;
    let (xr, yr) = (m.x.range(), m.y.range());
    chart.draw_series(std::iter::once(Rectangle::new(
        [(xr.start, yr.start), (xr.end, yr.end)],
        BLACK.stroke_width(1),
    )))?;

    // Resonance lines: a black dash under a white dash reads on every colour.
    for l in &m.lines {
        for seg in &l.segments {
            chart.draw_series(DashedLineSeries::new(
                seg.clone(),
                9,
                6,
                BLACK.stroke_width(4),
            ))?;
            chart.draw_series(DashedLineSeries::new(
                seg.clone(),
                9,
                6,
                WHITE.stroke_width(2),
            ))?;
        }
        let font = ("sans-serif", 16).into_font().color(&BLACK);
        let (pt, pos) = if l.on_x {
            let p = l
                .segments
                .iter()
                .flatten()
                .copied()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .expect("segment");
            let (px, py) = chart.backend_coord(&p);
            ((px, py - 4), Pos::new(HPos::Center, VPos::Bottom))
        } else {
            let p = l
                .segments
                .iter()
                .flatten()
                .copied()
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .expect("segment");
            let (px, py) = chart.backend_coord(&p);
            ((px + 6, py), Pos::new(HPos::Left, VPos::Center))
        };
        // backend_coord is in root pixels; `plot` is at the root's left edge below `head`.
        let (ox, oy) = plot.get_base_pixel();
        plot.draw(&Text::new(
            l.label.clone(),
            (pt.0 - ox, pt.1 - oy),
            font.pos(pos),
        ))?;
    }

    // Side panel: colour bar or category legend, then the grey cells and the line legend.
    let mut extra: Vec<(RGBColor, String)> = Vec::new();
    if m.cells.contains(&Cell::NoData) {
        extra.push((NO_DATA_COLOR, "no data".into()));
    }
    if m.cells.contains(&Cell::Diverged) {
        extra.push((DIVERGED_COLOR, "diverged (not converged)".into()));
    }
    let (_, side_h) = side.dim_in_pixel();
    let extra_h = 28 * extra.len() as u32 + if m.lines.is_empty() { 0 } else { 50 } + 10;
    let (upper, lower) = side.split_vertically(side_h.saturating_sub(extra_h.max(bottom + x_area)));
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    if m.categories.is_empty() {
        let mut bar = ChartBuilder::on(&upper)
            .margin_top(top)
            .margin_bottom(10)
            .margin_left(30)
            .margin_right(side_w.saturating_sub(30 + 36 + 100))
            .set_label_area_size(LabelAreaPosition::Right, 100)
            .build_cartesian_2d(
                0.0..1.0,
                MapAxis {
                    lo: vlo,
                    hi: vhi,
                    log: false,
                },
            )?;
        let n = 256;
        bar.draw_series((0..n).map(|i| {
            let (a, b) = (
                vlo + (vhi - vlo) * i as f64 / n as f64,
                vlo + (vhi - vlo) * (i + 1) as f64 / n as f64,
            );
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                viridis((i as f64 + 0.5) / n as f64).filled(),
            )
        }))?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .set_all_tick_mark_size(8)
            .y_labels(10)
            .y_desc(m.metric_label.clone())
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        bar.draw_series(std::iter::once(Rectangle::new(
            [(0.0, vlo), (1.0, vhi)],
            BLACK.stroke_width(1),
        )))?;
    } else {
        upper.draw(&Text::new(
            m.metric_label.clone(),
            (20, top),
            ("sans-serif", 16, FontStyle::Bold)
                .into_font()
                .color(&BLACK),
        ))?;
        for (i, c) in m.categories.iter().enumerate() {
            swatch(&upper, 20, top + 30 + 28 * i as i32, c.color, &c.label)?;
        }
    }
    let mut yy = 5;
    for (col, label) in &extra {
        swatch(&lower, 20, yy, *col, label)?;
        yy += 28;
    }
    if !m.lines.is_empty() {
        for (a, b) in [(20, 25), (29, 34), (38, 43)] {
            lower.draw(&PathElement::new(
                [(a, yy + 9), (b, yy + 9)],
                BLACK.stroke_width(4),
            ))?;
            lower.draw(&PathElement::new(
                [(a, yy + 9), (b, yy + 9)],
                WHITE.stroke_width(2),
            ))?;
        }
        lower.draw(&Text::new("resonance lines:", (52, yy), font.clone()))?;
        lower.draw(&Text::new(
            "f_mesh = f_n, f_n/2, f_n/3",
            (52, yy + 20),
            font.clone(),
        ))?;
    }
    root.present()?;
    Ok(())
}

fn swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x: i32,
    y: i32,
    color: RGBColor,
    label: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    area.draw(&Rectangle::new([(x, y), (x + 18, y + 18)], color.filled()))?;
    area.draw(&Rectangle::new(
        [(x, y), (x + 18, y + 18)],
        BLACK.stroke_width(1),
    ))?;
    area.draw(&Text::new(
        label.to_string(),
        (x + 26, y + 1),
        ("sans-serif", 15).into_font().color(&BLACK),
    ))?;
    Ok(())
}

/// A non-empty colour range.
fn pad_range(lo: f64, hi: f64) -> (f64, f64) {
    if hi - lo > 1e-12 * hi.abs().max(lo.abs()) {
        (lo, hi)
    } else {
        let d = if lo != 0.0 { 0.01 * lo.abs() } else { 0.5 };
        (lo - d, hi + d)
    }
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
    fn log_axis_detection_and_edges() {
        let v: Vec<f64> = (0..5).map(|i| 10f64.powf(i as f64 * 0.5)).collect();
        let a = Axis::new("x", v);
        assert!(a.log);
        assert!((a.edges[1] - 10f64.powf(0.25)).abs() < 1e-12);
        let b = Axis::new("x", vec![1.0, 2.0, 4.0, 5.0]);
        assert!(!b.log);
        assert_eq!(b.edges, vec![0.5, 1.5, 3.0, 4.5, 5.5]);
        assert_eq!(
            log_ticks(50.0, 3000.0, 10),
            vec![50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0]
        );
    }

    #[test]
    fn ticks_read_well() {
        assert_eq!(fmt_tick(0.25), "0.25");
        assert_eq!(fmt_tick(1500.0), "1500");
        assert_eq!(fmt_tick(2e-6), "2e-6");
    }

    fn table(text: &str) -> ResultsTable {
        ResultsTable::from_reader(text.as_bytes(), Path::new("t.csv")).unwrap()
    }

    #[test]
    fn resonance_lines_sit_where_mesh_frequency_is_f_n_over_k() {
        // f_n grows with y: the f_n line is a staircase through x = f_n(y).
        let mut s = String::from(
            "mesh_frequency_hz,load_n_per_mm,natural_frequency_hz,dte_rms_um,converged\n",
        );
        for y in [1.0, 2.0, 3.0] {
            for x in [100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0] {
                s.push_str(&format!("{x},{y},{},1,true\n", 400.0 + 100.0 * y));
            }
        }
        let m = MapData::build(
            &table(&s),
            &MapSpec::new("mesh_frequency_hz", "load_n_per_mm", "dte_rms_um"),
            None,
        )
        .unwrap();
        let f_n = m.lines.iter().find(|l| l.label == "f_n").unwrap();
        assert!(f_n.on_x);
        assert_eq!(
            f_n.segments,
            vec![vec![
                (500.0, 0.5),
                (500.0, 1.5),
                (600.0, 1.5),
                (600.0, 2.5),
                (700.0, 2.5),
                (700.0, 3.5)
            ]]
        );
        let half = m.lines.iter().find(|l| l.label == "f_n/2").unwrap();
        assert_eq!(half.segments[0][0], (250.0, 0.5));

        // Pinion speed from ResonanceInfo only: ω1 = 2π f_n / (k z1), on the y axis.
        let mut s = String::from("backlash_um,pinion_speed_rad_s,dte_rms_um\n");
        for x in [10.0, 20.0] {
            for y in [50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0] {
                s.push_str(&format!("{x},{y},1\n"));
            }
        }
        let info = ResonanceInfo {
            natural_frequency_hz: 1000.0,
            pinion_teeth: 20,
        };
        let m = MapData::build(
            &table(&s),
            &MapSpec::new("backlash_um", "pinion_speed_rad_s", "dte_rms_um"),
            Some(&info),
        )
        .unwrap();
        let w = 2.0 * std::f64::consts::PI * 1000.0 / 20.0;
        let got: Vec<(String, f64)> = m
            .lines
            .iter()
            .map(|l| (l.label.clone(), l.segments[0][0].1))
            .collect();
        assert!(m.lines.iter().all(|l| !l.on_x));
        assert_eq!(got.len(), 3);
        for ((label, y), k) in got.iter().zip([1.0, 2.0, 3.0]) {
            assert!((y - w / k).abs() < 1e-9, "{label}: {y}");
        }
    }

    #[test]
    fn numeric_converged_and_single_value_axes() {
        let m = MapData::build(
            &table("speed_ratio,backlash_um,dte_pp_um,converged\n0.5,10,1,1\n1.0,10,,0\n"),
            &MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um"),
            None,
        )
        .unwrap();
        assert_eq!(m.cells, vec![Cell::Num(1.0), Cell::Diverged]);
        assert_eq!(m.y.edges, vec![9.5, 10.5]);
        assert_eq!(
            String::from_utf8(m.matrix_csv().unwrap()).unwrap(),
            "backlash_um\\speed_ratio,0.5,1\n10,1,\n"
        );
    }
}
