//! Resonance maps: heatmaps of one metric of a sweep's `results.csv` over two swept columns,
//! written as PNG, SVG and as the matrix in CSV.
//!
//! # What a map is
//! A [`MapSpec`] names the x column, the y column and the metric column. The map has one cell per
//! distinct (x, y) pair of the selected rows: values are distinct when the sweep wrote different
//! numbers (`0.1` and `0.100000000001` are two rows of cells). A cell spans from the midpoint to
//! the previous value to the midpoint to the next one, so non-uniform axes are drawn as they are.
//! Positive values over at least a decade that are not evenly spaced (a log range, or a list such
//! as `[0.1, 0.2, 0.5, 1, 2, 5, 20]`) are drawn on a log scale (geometric midpoints); values
//! spanning decades from zero or below, one equal cell each; both with ticks at the swept values
//! when there are few (module `axis`).
//!
//! # Selecting rows
//! `filters` (`COL=VALUE`, CLI `--where`) keep the rows whose column equals the value. A number on
//! a numeric column selects the column's nearest value if it is within a relative 1e-4
//! ([`grid::FILTER_REL_TOL`]), so a value copied as printed works; when that is not the value
//! written, the map reports which value it took; none near is an error listing the values. Other
//! values compare as text. Maps do not aggregate: when, after filtering, a cell still holds
//! several rows that differ in some column (a swept column other than x and y, or `direction`),
//! drawing fails with an error that names the varying columns and lists their values, so the user
//! can add the missing filters. Rows that are identical except for `point_id` count once.
//!
//! # Metrics
//! - Numeric columns are drawn with the viridis colour map and a colour bar with tick labels,
//!   over the data's range or the spec's fixed [`ColorRange`] (shared scales for maps that are
//!   compared; values beyond a fixed end take the end's colour).
//! - `regime` (`no_impact`, `single_sided`, `double_sided`), `period` (0 = none/chaotic, 1, 2, …)
//!   and any text column are categorical: fixed colours and a legend ([`labels::plot_column`]).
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
//!
//! For a `[system]` plan ([`Resonance`] with its modes), the f_n line is labelled with the
//! mesh-dominant mode (`f_n = f₃ 8239 Hz (70 % mesh)`), and every other mode whose mesh energy
//! fraction is at least the map's `mode_energy_threshold` (default 0.10) gets a dashed line
//! where f_mesh = f_i, at the f_n line's speed × f_i/f_n, labelled `f₂ 3127 Hz (18 % mesh)`;
//! labels that would overlap are moved up a row (right-hand labels of horizontal lines, down).
//! The modes are used only when every pair of the plan has the same mode ratios f_i/f_n and
//! mesh energy fractions (within 1e-6); otherwise only the f_n family is drawn and a warning is
//! logged. An SDOF plan draws exactly the f_n family as before. Redrawn from a results directory
//! (`gearsweep map`), the modes come from its run.json when it records them.
//!
//! # Stages
//! `table` reads the CSV column by column; [`grid`] filters the rows, places them in cells,
//! checks conflicts and computes the cell values; `categories` and [`labels`] name and colour
//! them; `resonance` places the lines; `axis` and `render` draw. [`spec`] is what a map is asked
//! to be, and its `[[output.map]]` TOML form.

mod axis;
pub mod campbell; // nvh (issue 25)
mod categories;
pub mod grid;
pub mod interactive;
pub mod labels;
pub mod order_map; // nvh (issue 25)
mod render;
mod resonance;
pub mod spec;
mod table;
pub mod views;
pub mod views_spec;

pub use labels::{column_label, plot_column, Drawn, PlotColumn};
pub use resonance::{
    check_mode_energy_threshold, shared_modes, CurveMark, ModeLine, Resonance, ResonanceInfo,
    SPEED_COLUMNS,
};
pub use spec::{parse_filter, parse_output, ColorRange, MapSpec};
pub use table::{ColumnView, ResultsTable};
pub use views_spec::{check_speed_axis, BifurcationSpec, CurveSpec, Reduce, SpeedAxis};

use crate::error::{Error, Result};
use crate::export::figure::{self, DrawResult, Figure, PlotFormat};
use axis::{fmt_tick, Axis};
use categories::Category;
use grid::{Columns, Grid, Metric, Raw};
use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend};
use resonance::ResLine;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use table::fmt_num;

/// Prefix of the up/down difference metric: `hysteresis:dte_pp_um`.
pub const HYSTERESIS_PREFIX: &str = "hysteresis:";

/// Reads the table and draws every spec into `out_dir` (created if needed) as
/// `<file_stem>.png`, `.svg` and `.csv`. Every spec is checked before any file is written; files are
/// written atomically. Returns the paths written, three per spec, in spec order. Notes about
/// filter values (which swept value a near value took) go to the log as warnings.
pub fn draw_maps_from_csv(
    results_csv: &Path,
    maps: &[MapSpec],
    out_dir: &Path,
    resonance: Option<&ResonanceInfo>,
) -> Result<Vec<PathBuf>> {
    draw_maps_from_csv_with(results_csv, maps, out_dir, &Resonance::new(resonance))
}

/// [`draw_maps_from_csv`] with a plan's [`Resonance`] (its modes too).
pub fn draw_maps_from_csv_with(
    results_csv: &Path,
    maps: &[MapSpec],
    out_dir: &Path,
    resonance: &Resonance,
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
        for note in &d.notes {
            log::warn!("map {stem}: {note}");
        }
        for ext in ["png", "svg", "csv"] {
            let p = out_dir.join(format!("{stem}.{ext}"));
            d.write(&p, ext)?;
            paths.push(p);
        }
    }
    Ok(paths)
}

/// Checks `maps` against `table` as [`draw_maps_from_csv_with`] does, drawing and writing
/// nothing: distinct file names, and every map buildable. Errors name `output.map[i]`.
pub fn check_maps_on(table: &ResultsTable, maps: &[MapSpec], resonance: &Resonance) -> Result<()> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    for (i, spec) in maps.iter().enumerate() {
        let stem = spec.file_stem();
        if let Some(j) = seen.insert(stem.clone(), i) {
            return Err(Error::input(
                format!("output.map[{i}].name"),
                &stem,
                format!(
                    "output.map[{j}] writes the same file name; give one of them a distinct `name`"
                ),
            ));
        }
        MapData::build(table, spec, resonance)
            .map_err(|e| relabel(e, |rest| format!("output.map[{i}]{rest}")))?;
    }
    Ok(())
}

/// Renames the field of a spec's input error: `map.where`, `curve.x`, `bifurcation.x` or
/// `map[3].name` becomes `to(rest)` with `rest` what follows the table's name (`.where`,
/// `.name`, or empty), e.g. `output.curve[1].where` or `--where`. Other errors pass unchanged.
pub fn relabel(e: Error, to: impl Fn(&str) -> String) -> Error {
    match e {
        Error::Input { field, value, rule } => {
            let rest = ["map", "curve", "bifurcation"]
                .iter()
                .find_map(|t| field.strip_prefix(t))
                .filter(|r| r.is_empty() || r.starts_with('.') || r.starts_with('['));
            let field = match rest {
                Some(r) => {
                    let r = if r.starts_with('[') {
                        r.find(']').map_or("", |k| &r[k + 1..])
                    } else {
                        r
                    };
                    to(r)
                }
                None => field,
            };
            Error::Input { field, value, rule }
        }
        e => e,
    }
}

/// [`relabel`] for a command's options: `map.where` → `--where`, `curve.x` → `--x`, `map` →
/// `--metric`.
pub fn relabel_cli(e: Error) -> Error {
    relabel(e, |rest| match rest.strip_prefix('.') {
        Some(opt) => format!("--{}", opt.replace('_', "-")),
        None => "--metric".to_string(),
    })
}

/// Draws one map to `out`: a PNG or SVG picture, or the matrix as CSV (first column the y values,
/// header the x values, cells the metric, empty where missing), chosen by the extension. The file
/// is written atomically; on any error nothing is written. Returns notes for the user: which
/// swept value a filter took when its value was near one but not exactly it.
pub fn draw_map(
    table: &ResultsTable,
    spec: &MapSpec,
    out: &Path,
    resonance: Option<&ResonanceInfo>,
) -> Result<Vec<String>> {
    draw_map_with(table, spec, out, &Resonance::new(resonance))
}

/// [`draw_map`] with a plan's [`Resonance`] (its modes too).
pub fn draw_map_with(
    table: &ResultsTable,
    spec: &MapSpec,
    out: &Path,
    resonance: &Resonance,
) -> Result<Vec<String>> {
    let ext = output_kind(out)?;
    let map = MapData::build(table, spec, resonance)?;
    map.write(out, ext)?;
    Ok(map.notes)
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

/// Everything needed to write one map in any format.
#[derive(Debug, Clone)]
struct MapData {
    x: Axis,
    y: Axis,
    x_label: String,
    y_label: String,
    /// Row-major: `cells[j * nx + i]` is (x_i, y_j).
    cells: Vec<Cell>,
    /// Empty for a continuous metric.
    categories: Vec<Category>,
    /// The values at the two ends of the colour bar (numeric metrics).
    color: (f64, f64),
    metric_label: String,
    title: String,
    subtitle: String,
    lines: Vec<ResLine>,
    /// With a plan's modes: the legend's line for them (`+ modes ≥ 10 % mesh energy`), and
    /// overlapping line labels are moved apart. `None`: the SDOF's drawing, unchanged.
    modes_legend: Option<String>,
    /// For the user: which swept value a near filter value took.
    notes: Vec<String>,
}

impl MapData {
    fn build(t: &ResultsTable, spec: &MapSpec, resonance: &Resonance) -> Result<Self> {
        Self::build_with_grid(t, spec, resonance).map(|(m, _)| m)
    }

    /// [`MapData::build`] and the grid of rows it placed (the HTML report's readouts).
    fn build_with_grid(
        t: &ResultsTable,
        spec: &MapSpec,
        resonance: &Resonance,
    ) -> Result<(Self, Grid)> {
        let metric = Metric::parse(&spec.metric);
        let cols = Columns::resolve(t, spec, &metric)?;
        let (selected, notes) = grid::select_rows(t, spec, &metric, &cols)?;
        if metric.hysteresis {
            grid::check_directions(t, spec, &cols, &selected)?;
        }
        let grid = Grid::build(t, spec, &cols, &selected, metric.hysteresis)?;
        let categorical = grid::is_categorical(t, &cols, &metric);
        if categorical && spec.reduce.is_some() {
            return Err(Error::input(
                "map.reduce",
                &spec.metric,
                "reduce needs a numeric metric (this one is drawn as categories)",
            ));
        }
        let raw = grid.values(t, cols.metric, &metric.name, categorical);
        let categories = match (categorical, metric.hysteresis) {
            (false, _) => Vec::new(),
            (true, true) => categories::hysteresis_categories(),
            (true, false) => categories::categories(
                &metric.name,
                raw.iter().filter_map(|c| match c {
                    Raw::Text(k) => Some(k.as_str()),
                    _ => None,
                }),
            ),
        };
        let cells = index_categories(raw, &categories);
        let color = color_scale(spec, &cells, categorical)?;
        let x = Axis::new(&spec.x, grid.xs.clone());
        let y = Axis::new(&spec.y, grid.ys.clone());
        let threshold = spec.mode_energy_threshold();
        let lines = resonance::resonance_lines(t, &grid, &x, &y, resonance, threshold);
        let modes_legend = (!resonance.modes.is_empty())
            .then(|| format!("+ modes ≥ {} % mesh energy", fmt_tick(100.0 * threshold)));
        let metric_label = metric_label(&metric, categorical);
        let mut title = format!(
            "{metric_label} over {} × {}",
            labels::short_label(&spec.x),
            labels::short_label(&spec.y)
        );
        if let (Some(r), false) = (spec.reduce, grid.reduced_over.is_empty()) {
            title = format!(
                "{}; {}",
                title,
                views::reduced_over_text(t, r, &grid.reduced_over, &selected)
            );
        }
        let subtitle = subtitle(spec, &grid, &cells, color, metric.hysteresis);
        let map = MapData {
            x_label: column_label(&x.name),
            y_label: column_label(&y.name),
            x,
            y,
            cells,
            categories,
            color,
            metric_label,
            title,
            subtitle,
            lines,
            modes_legend,
            notes,
        };
        Ok((map, grid))
    }

    fn nx(&self) -> usize {
        self.x.values.len()
    }

    fn write(&self, out: &Path, ext: &str) -> Result<()> {
        match ext {
            "csv" => crate::io::write_atomic(out, &self.matrix_csv()?),
            "svg" => figure::save(out, PlotFormat::Svg, self),
            _ => figure::save(out, PlotFormat::Png, self),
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
}

impl Figure for MapData {
    fn size(&self) -> (u32, u32) {
        render::SIZE
    }

    fn what(&self) -> &str {
        "resonance map"
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        render::render(root, self)
    }
}

/// The cells with category keys replaced by their index in `categories`.
fn index_categories(raw: Vec<Raw>, categories: &[Category]) -> Vec<Cell> {
    raw.into_iter()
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
        .collect()
}

/// The colour-bar label: the metric's label, or what the hysteresis map compares.
fn metric_label(metric: &Metric, categorical: bool) -> String {
    let label = column_label(&metric.name);
    match (metric.hysteresis, categorical) {
        (false, _) => label,
        (true, true) => format!("up vs down branch: {label}"),
        (true, false) => format!("|up − down| of {label}"),
    }
}

/// `nx × ny cells`, the filters, the continuation, and a fixed colour scale.
fn subtitle(spec: &MapSpec, grid: &Grid, cells: &[Cell], color: (f64, f64), hyst: bool) -> String {
    let mut sub = vec![format!("{} × {} cells", grid.nx(), grid.ny())];
    sub.extend(spec.filters.iter().map(|(c, v)| format!("{c} = {v}")));
    if hyst {
        sub.push("continuation up and down".into());
    }
    // nvh (issue 25): a free scale over less than 2 % of its values says so.
    if let (true, Some((lo, hi))) = (spec.color_range.is_free(), value_range(cells)) {
        let rel = (hi - lo) / hi.abs().max(lo.abs());
        if hi > lo && rel < 0.02 {
            sub.push(format!(
                "range {}–{}, {:.1} %",
                axis::fmt_tick3(lo),
                axis::fmt_tick3(hi),
                100.0 * rel
            ));
        }
    }
    if !spec.color_range.is_free() {
        let beyond = cells
            .iter()
            .filter(|c| matches!(c, Cell::Num(v) if *v < color.0 || *v > color.1))
            .count();
        let mut s = format!(
            "colour scale {} to {}",
            fmt_tick(color.0),
            fmt_tick(color.1)
        );
        if beyond > 0 {
            s.push_str(&format!(" ({beyond} cells beyond it drawn at its ends)"));
        }
        sub.push(s);
    }
    sub.join(",  ")
}

/// The values at the ends of the colour bar: the spec's fixed ends, the data's range for the
/// others (padded when it is a single value).
fn color_scale(spec: &MapSpec, cells: &[Cell], categorical: bool) -> Result<(f64, f64)> {
    let fixed = spec.color_range;
    if categorical && !fixed.is_free() {
        return Err(Error::input(
            "map.color_range",
            &spec.metric,
            "a fixed colour range applies to numeric metrics; this metric is drawn as categories",
        ));
    }
    fixed.check("map")?;
    let data = value_range(cells);
    let (lo, hi) = match (fixed.min, fixed.max) {
        (None, None) => return Ok(data.map_or((0.0, 1.0), |(lo, hi)| pad_range(lo, hi))),
        (Some(a), Some(b)) => return Ok((a, b)),
        (Some(a), None) => (a, data.map_or(a, |d| d.1)),
        (None, Some(b)) => (data.map_or(b, |d| d.0), b),
    };
    if hi > lo {
        return Ok((lo, hi));
    }
    // The data lie beyond the fixed end: a small range on the other side of it.
    let end = if fixed.min.is_some() { lo } else { hi };
    let d = if end != 0.0 { 0.01 * end.abs() } else { 0.5 };
    Ok(if fixed.min.is_some() {
        (end, end + d)
    } else {
        (end - d, end)
    })
}

/// Finite numeric range of the cells.
fn value_range(cells: &[Cell]) -> Option<(f64, f64)> {
    let (lo, hi) = cells
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| match c {
            Cell::Num(v) => (lo.min(*v), hi.max(*v)),
            _ => (lo, hi),
        });
    (lo <= hi).then_some((lo, hi))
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

/// Test helper shared by the map and curve tests: labelled line positions `got` equal `want`
/// (same labels in order, positions within 1e-9 relative).
#[cfg(test)]
pub(crate) fn assert_lines(got: &[(String, f64)], want: &[(&str, f64)]) {
    assert_eq!(got.len(), want.len(), "{got:?}");
    for ((gl, gx), (wl, wx)) in got.iter().zip(want) {
        assert_eq!(gl, wl);
        assert!(
            (gx - wx).abs() < 1e-9 * wx.abs().max(1.0),
            "{gl}: {gx} vs {wx}"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            &Resonance::default(),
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
            &Resonance::new(Some(&info)),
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

    /// Speed ratio 0.1..1.2 × backlash 10, 20, with the pinion speed at Ω = 1 at 100 rad/s.
    fn speed_table() -> ResultsTable {
        let mut s = String::from("speed_ratio,pinion_speed_rad_s,backlash_um,dte_pp_um\n");
        for b in [10.0, 20.0] {
            for k in 1..=12 {
                let o = f64::from(k) / 10.0;
                s.push_str(&format!("{o},{},{b},1\n", 100.0 * o));
            }
        }
        table(&s)
    }

    /// Modes at 0.3 (25 %), 0.6 (5 %) and 1 (70 %) of f_n = 1000 Hz.
    fn three_modes() -> Resonance {
        Resonance {
            info: None,
            modes: shared_modes(&[vec![(300.0, 0.25), (600.0, 0.05), (1000.0, 0.7)]]).unwrap(),
        }
    }

    /// (label, speed) of a map's vertical lines.
    fn vertical(m: &MapData) -> Vec<(String, f64)> {
        assert!(m.lines.iter().all(|l| l.on_x));
        m.lines
            .iter()
            .map(|l| {
                assert!(
                    l.segments.len() == 1
                        && l.segments[0].iter().all(|p| p.0 == l.segments[0][0].0)
                );
                (l.label.clone(), l.segments[0][0].0)
            })
            .collect()
    }

    #[test]
    fn an_sdof_map_gets_exactly_the_f_n_family() {
        let t = speed_table();
        let info = ResonanceInfo {
            natural_frequency_hz: 1000.0,
            pinion_teeth: 20,
        };
        for res in [Resonance::default(), Resonance::new(Some(&info))] {
            for x in ["speed_ratio", "pinion_speed_rad_s"] {
                let m =
                    MapData::build(&t, &MapSpec::new(x, "backlash_um", "dte_pp_um"), &res).unwrap();
                let at = if x == "speed_ratio" { 1.0 } else { 100.0 };
                assert_lines(
                    &vertical(&m),
                    &[("f_n", at), ("f_n/2", at / 2.0), ("f_n/3", at / 3.0)],
                );
                assert!(m.modes_legend.is_none(), "the SDOF legend stays as it was");
            }
        }
    }

    #[test]
    fn mesh_modes_above_the_threshold_get_labelled_lines() {
        let t = speed_table();
        let res = three_modes();
        let f_n = "f_n = f₃ 1000 Hz (70 % mesh)";
        let f1 = "f₁ 300 Hz (25 % mesh)";
        let f2 = "f₂ 600 Hz (5 % mesh)";
        let spec = MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um");
        let m = MapData::build(&t, &spec, &res).unwrap();
        assert_lines(
            &vertical(&m),
            &[(f_n, 1.0), ("f_n/2", 0.5), ("f_n/3", 1.0 / 3.0), (f1, 0.3)],
        );
        assert_eq!(
            m.modes_legend.as_deref(),
            Some("+ modes ≥ 10 % mesh energy")
        );
        // On rad/s: at the f_n line's speed (100 rad/s from speed / Ω) × f_i/f_n.
        let spec = MapSpec::new("pinion_speed_rad_s", "backlash_um", "dte_pp_um");
        let m = MapData::build(&t, &spec, &res).unwrap();
        assert_lines(
            &vertical(&m),
            &[
                (f_n, 100.0),
                ("f_n/2", 50.0),
                ("f_n/3", 100.0 / 3.0),
                (f1, 30.0),
            ],
        );
        // A threshold of 1 % takes the 5 % mode in too.
        let spec = MapSpec {
            mode_energy_threshold: Some(0.01),
            ..MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um")
        };
        let m = MapData::build(&t, &spec, &res).unwrap();
        assert_lines(
            &vertical(&m),
            &[
                (f_n, 1.0),
                ("f_n/2", 0.5),
                ("f_n/3", 1.0 / 3.0),
                (f1, 0.3),
                (f2, 0.6),
            ],
        );
        assert_eq!(m.modes_legend.as_deref(), Some("+ modes ≥ 1 % mesh energy"));
        // From f_n and z1 alone (no speed_ratio column): ω at Ω = 1 is 2π f_n / z1.
        let mut s = String::from("pinion_speed_rad_s,backlash_um,dte_pp_um\n");
        for w in [50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0] {
            s.push_str(&format!("{w},10,1\n"));
        }
        let res = Resonance {
            info: Some(ResonanceInfo {
                natural_frequency_hz: 1000.0,
                pinion_teeth: 20,
            }),
            ..three_modes()
        };
        let spec = MapSpec {
            mode_energy_threshold: Some(0.01),
            ..MapSpec::new("pinion_speed_rad_s", "backlash_um", "dte_pp_um")
        };
        let m = MapData::build(&table(&s), &spec, &res).unwrap();
        let w = 2.0 * std::f64::consts::PI * 1000.0 / 20.0;
        assert_lines(
            &vertical(&m),
            &[
                (f_n, w),
                ("f_n/2", w / 2.0),
                ("f_n/3", w / 3.0),
                (f1, 0.3 * w),
                (f2, 0.6 * w),
            ],
        );
        // The labels are drawn (and moved apart where they meet): SVG text.
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("m.svg");
        draw_map_with(&speed_table(), &spec, &out, &three_modes()).unwrap();
        let svg = std::fs::read_to_string(&out).unwrap();
        for text in [f_n, f1, f2, "f_n/2", "+ modes ≥ 1 % mesh energy"] {
            assert!(svg.contains(text), "SVG lacks {text:?}");
        }
    }

    #[test]
    fn numeric_converged_and_single_value_axes() {
        let m = MapData::build(
            &table("speed_ratio,backlash_um,dte_pp_um,converged\n0.5,10,1,1\n1.0,10,,0\n"),
            &MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um"),
            &Resonance::default(),
        )
        .unwrap();
        assert_eq!(m.cells, vec![Cell::Num(1.0), Cell::Diverged]);
        assert_eq!(m.y.edges, vec![9.5, 10.5]);
        assert_eq!(
            String::from_utf8(m.matrix_csv().unwrap()).unwrap(),
            "backlash_um\\speed_ratio,0.5,1\n10,1,\n"
        );
    }

    #[test]
    fn colour_scale_follows_the_data_or_the_fixed_ends() {
        let cells = [Cell::Num(2.0), Cell::Num(5.0), Cell::NoData];
        let s = MapSpec::new("a", "b", "c");
        assert_eq!(color_scale(&s, &cells, false).unwrap(), (2.0, 5.0));
        let s = s.color_range(0.0, 10.0);
        assert_eq!(color_scale(&s, &cells, false).unwrap(), (0.0, 10.0));
        assert!(color_scale(&s, &cells, true).is_err(), "categorical");
        let mut s = MapSpec::new("a", "b", "c");
        s.color_range.min = Some(0.0);
        assert_eq!(color_scale(&s, &cells, false).unwrap(), (0.0, 5.0));
        s.color_range.min = Some(6.0);
        assert_eq!(color_scale(&s, &cells, false).unwrap(), (6.0, 6.06));
    }
}
