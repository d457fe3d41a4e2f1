//! A sweep's figures, above the sweep layer: the `[[output.map]]`, `[[output.curve]]` and
//! `[[output.bifurcation]]` tables of a sweep file ([`OutputSpecs`], parsed from the raw
//! `[output]` table the sweep layer keeps), their checks against the results header (at plan
//! time, on a stand-in table, and after the run), the resonance data the drawers place lines
//! from, and the drawing of a finished run's figures and report. The sweep layer runs and
//! returns data; [`crate::job`] calls these.

use crate::error::{Error, Result};
use crate::export::maps::views_spec::{BifurcationSpec, CurveSpec};
use crate::export::maps::{MapSpec, Resonance, ResonanceInfo, HYSTERESIS_PREFIX};
use crate::model::layout::LaneState;
use crate::sweep::output::{columns, csv_bytes};
use crate::sweep::Plan;
use std::path::{Path, PathBuf};

/// The figure tables of a sweep file's `[output]`.
#[derive(Debug, Clone, Default)]
pub struct OutputSpecs {
    /// The maps (`[[output.map]]`).
    pub maps: Vec<MapSpec>,
    /// The frequency-response curves (`[[output.curve]]`).
    pub curves: Vec<CurveSpec>,
    /// The bifurcation diagrams (`[[output.bifurcation]]`).
    pub bifurcations: Vec<BifurcationSpec>,
    /// The Campbell diagrams and order maps (`[[output.campbell]]`, `[[output.order_map]]`).
    pub nvh: crate::export::maps::campbell::NvhSpecs,
}

/// One `[[output.<table>]]` kind: how its tables parse, what they must name in the results
/// header, how a finished run's figures of the kind are drawn, and the command that redraws
/// one from a run directory. A new plot kind is its module (the spec and the drawing, on
/// `export/figure.rs`) plus one entry here (with its field of [`OutputSpecs`]).
pub struct OutputKind {
    /// The table: `[[output.<table>]]`.
    pub table: &'static str,
    /// Parses the kind's tables of the `[output]` table into its field of the specs.
    pub parse: fn(&toml::Table, &mut OutputSpecs) -> Result<()>,
    /// Checks that the kind's specs name columns of a results header.
    pub check: fn(&OutputSpecs, &[String]) -> Result<()>,
    /// Draws the kind's figures of a finished run: (plan, specs, run directory, the table the
    /// maps read, resonance data).
    pub draw: fn(&Plan, &OutputSpecs, &Path, &Path, &Resonance) -> Result<Vec<PathBuf>>,
    /// Drawn for a refined map's run too (from results_fine.csv).
    pub refined: bool,
    /// The command that redraws one figure of the kind from a run directory.
    pub redraw: &'static str,
}

/// Every `[[output.*]]` kind, in drawing order.
pub const OUTPUT_KINDS: &[OutputKind] = &[
    OutputKind {
        table: "map",
        parse: parse_map_kind,
        check: check_map_kind,
        draw: draw_map_kind,
        refined: true,
        redraw: "gearsweep map DIR/results.csv --x COL --y COL --metric COL --out FILE",
    },
    OutputKind {
        table: "curve",
        parse: parse_curve_kind,
        check: check_curve_kind,
        draw: draw_curve_kind,
        refined: false,
        redraw: "gearsweep curve DIR/results.csv --x COL --metric COL --out FILE",
    },
    OutputKind {
        table: "bifurcation",
        parse: parse_bifurcation_kind,
        check: check_bifurcation_kind,
        draw: draw_bifurcation_kind,
        refined: false,
        redraw: "gearsweep bifurcation DIR --x COL --out FILE",
    },
    OutputKind {
        table: "campbell",
        parse: parse_campbell_kind,
        check: check_nothing,
        draw: draw_nvh_kind,
        refined: false,
        redraw: "gearsweep campbell DIR --out FILE",
    },
    OutputKind {
        table: "order_map",
        parse: parse_order_map_kind,
        check: check_nothing,
        // Drawn with the Campbell diagrams (one pass over the table).
        draw: draw_nothing,
        refined: false,
        redraw: "gearsweep campbell DIR --order-map --out FILE",
    },
];

/// The `[[output.<key>]]` tables of `t` alone, as an `[output]` table.
fn only(t: &toml::Table, key: &str) -> toml::Value {
    let mut o = toml::Table::new();
    if let Some(v) = t.get(key) {
        o.insert(key.into(), v.clone());
    }
    toml::Value::Table(o)
}

fn parse_campbell_kind(t: &toml::Table, s: &mut OutputSpecs) -> Result<()> {
    s.nvh.campbell =
        crate::export::maps::campbell::parse_nvh(Some(&mut only(t, "campbell")))?.campbell;
    Ok(())
}

fn parse_order_map_kind(t: &toml::Table, s: &mut OutputSpecs) -> Result<()> {
    s.nvh.order_maps =
        crate::export::maps::campbell::parse_nvh(Some(&mut only(t, "order_map")))?.order_maps;
    Ok(())
}

/// Campbell diagrams and order maps name no column of their own: they are checked on the
/// planned table (the speed axis, the order columns, `where`) in [`check_outputs_planned`].
fn check_nothing(_: &OutputSpecs, _: &[String]) -> Result<()> {
    Ok(())
}

fn draw_nothing(
    _: &Plan,
    _: &OutputSpecs,
    _: &Path,
    _: &Path,
    _: &Resonance,
) -> Result<Vec<PathBuf>> {
    Ok(vec![])
}

fn draw_nvh_kind(
    _: &Plan,
    s: &OutputSpecs,
    dir: &Path,
    _: &Path,
    res: &Resonance,
) -> Result<Vec<PathBuf>> {
    crate::export::maps::campbell::draw_nvh(
        &dir.join("results.csv"),
        &s.nvh,
        &dir.join("curves"),
        res,
    )
}

/// The keys of `[output]` that are the sweep's, not figure tables (`metrics` is taken out by
/// the sweep file's reader).
pub const SWEEP_OUTPUT_KEYS: &[&str] = &["report"];

/// Whether `key` of `[output]` is known (a figure kind's table or a sweep key).
pub fn is_output_key(key: &str) -> bool {
    OUTPUT_KINDS.iter().any(|k| k.table == key) || SWEEP_OUTPUT_KEYS.contains(&key)
}

/// The rule an unknown `[output]` key breaks.
pub fn unknown_key_rule() -> String {
    let tables: Vec<String> = OUTPUT_KINDS
        .iter()
        .map(|k| format!("[[output.{}]]", k.table))
        .collect();
    format!(
        "unknown output key (expected {} or report = true/false)",
        tables.join(", ")
    )
}

fn parse_map_kind(t: &toml::Table, s: &mut OutputSpecs) -> Result<()> {
    s.maps = crate::export::maps::parse_output(Some(toml::Value::Table(t.clone())))?;
    Ok(())
}

fn parse_curve_kind(t: &toml::Table, s: &mut OutputSpecs) -> Result<()> {
    s.curves = crate::export::maps::views_spec::parse_curves(t)?;
    Ok(())
}

fn parse_bifurcation_kind(t: &toml::Table, s: &mut OutputSpecs) -> Result<()> {
    s.bifurcations = crate::export::maps::views_spec::parse_bifurcations(t)?;
    Ok(())
}

fn check_map_kind(s: &OutputSpecs, header: &[String]) -> Result<()> {
    check_maps(&s.maps, header)
}

fn draw_map_kind(
    _: &Plan,
    s: &OutputSpecs,
    dir: &Path,
    table: &Path,
    res: &Resonance,
) -> Result<Vec<PathBuf>> {
    draw_maps(table, &s.maps, &dir.join("maps"), res)
}

fn draw_curve_kind(
    _: &Plan,
    s: &OutputSpecs,
    dir: &Path,
    _: &Path,
    res: &Resonance,
) -> Result<Vec<PathBuf>> {
    if s.curves.is_empty() {
        return Ok(vec![]);
    }
    crate::export::maps::views::draw_curves_with(
        &dir.join("results.csv"),
        &s.curves,
        &dir.join("curves"),
        res,
    )
}

fn draw_bifurcation_kind(
    _: &Plan,
    s: &OutputSpecs,
    dir: &Path,
    _: &Path,
    _: &Resonance,
) -> Result<Vec<PathBuf>> {
    if !dir.join(crate::sweep::poincare::POINCARE_CSV).is_file() {
        return Ok(vec![]);
    }
    crate::export::maps::views::draw_bifurcations(dir, &s.bifurcations, &dir.join("curves"))
}

impl OutputSpecs {
    /// Parses the figure tables of an `[output]` table, kind by kind ([`OUTPUT_KINDS`]); its
    /// other keys ([`SWEEP_OUTPUT_KEYS`]) are the sweep's, any other is refused.
    pub fn parse(output: Option<&toml::Value>) -> Result<Self> {
        let mut specs = Self::default();
        let Some(output) = output else {
            return Ok(specs);
        };
        let Some(table) = output.as_table() else {
            return Err(Error::input("output", output, "must be a table"));
        };
        if let Some((k, v)) = table.iter().find(|(k, _)| !is_output_key(k)) {
            return Err(Error::input(format!("output.{k}"), v, unknown_key_rule()));
        }
        for kind in OUTPUT_KINDS {
            (kind.parse)(table, &mut specs)?;
        }
        Ok(specs)
    }

    /// The figure tables of a plan's file.
    pub fn of(plan: &Plan) -> Result<Self> {
        Self::parse(plan.file.output.as_ref())
    }

    /// Nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.maps.is_empty()
            && self.curves.is_empty()
            && self.bifurcations.is_empty()
            && self.nvh.is_empty()
    }

    /// The `[[output.map]]` tables as run.json records them (`sweep.maps`).
    pub fn run_json(&self) -> Vec<serde_json::Value> {
        self.maps
            .iter()
            .map(|m| serde_json::json!({ "x": m.x, "y": m.y, "metric": m.metric, "where": m.filters, "name": m.name }))
            .collect()
    }
}

/// The resonance data of a plan for the map and curve drawers: f_n and z1 of its first pair
/// (the drawer prefers the per-row `speed_ratio` / `natural_frequency_hz` columns, which every
/// results.csv has) and, for a `[system]` plan, the modes, when every pair has the same mode
/// ratios f_i/f_n and mesh energy fractions (within 1e-6); otherwise only the f_n family is
/// drawn, and a warning says so (when the plan draws maps or curves).
pub fn resonance(plan: &Plan, specs: &OutputSpecs) -> Resonance {
    let r = plan_resonance(plan);
    if let Err(why) = &r.1 {
        if !specs.maps.is_empty() || !specs.curves.is_empty() {
            log::warn!(
                "resonance lines: only f_n, f_n/2 and f_n/3 are drawn, not the [system] modes: {why}"
            );
        }
    }
    r.0
}

/// [`resonance`] without the warning, and why the modes were left out.
fn plan_resonance(plan: &Plan) -> (Resonance, std::result::Result<(), String>) {
    let c = &plan.combos[0];
    let info = ResonanceInfo {
        natural_frequency_hz: c.pair.natural_frequency_hz(),
        pinion_teeth: c.pair.geometry.spec.teeth[0],
    };
    let pairs: Vec<Vec<(f64, f64)>> = plan
        .combos
        .iter()
        .map(|c| {
            c.pair.system.as_ref().map_or(vec![], |s| {
                s.modes
                    .modes
                    .iter()
                    .map(|m| (m.frequency_hz, m.mesh_energy_fraction))
                    .collect()
            })
        })
        .collect();
    let (modes, why) = match crate::export::maps::shared_modes(&pairs) {
        Ok(m) => (m, Ok(())),
        Err(e) => (vec![], Err(e)),
    };
    (
        Resonance {
            info: Some(info),
            modes,
        },
        why,
    )
}

/// The resonance data a results directory records: the modes its `run.json` lists per pair
/// (`pairs[].modes`, written for `[system]` plans), for redrawing maps and curves without the
/// plan. Without run.json, or an SDOF run, or modes not shared by every pair: the f_n family
/// only (`Resonance::default()`; the lines are placed from the results' columns).
pub fn resonance_of_run(dir: &Path) -> Resonance {
    let Ok(bytes) = std::fs::read(dir.join("run.json")) else {
        return Resonance::default();
    };
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(&bytes) else {
        return Resonance::default();
    };
    let pairs: Vec<Vec<(f64, f64)>> = v
        .get("pairs")
        .and_then(|p| p.as_array())
        .map_or(&[][..], |a| a.as_slice())
        .iter()
        .map(|p| {
            p.get("modes")
                .and_then(|m| m.as_array())
                .map_or(&[][..], |a| a.as_slice())
                .iter()
                .filter_map(|m| {
                    Some((
                        m.get("frequency_hz")?.as_f64()?,
                        m.get("mesh_energy_fraction")?.as_f64()?,
                    ))
                })
                .collect()
        })
        .collect();
    match crate::export::maps::shared_modes(&pairs) {
        Ok(modes) => Resonance { info: None, modes },
        Err(why) => {
            log::warn!(
                "resonance lines: only f_n, f_n/2 and f_n/3 are drawn, not the [system] modes of {}: {why}",
                dir.join("run.json").display()
            );
            Resonance::default()
        }
    }
}

/// Checks that each map names existing columns.
pub fn check_maps(maps: &[MapSpec], columns: &[String]) -> Result<()> {
    for (i, m) in maps.iter().enumerate() {
        let has = |c: &str| columns.iter().any(|x| x == c);
        let metric = m
            .metric
            .strip_prefix(HYSTERESIS_PREFIX)
            .unwrap_or(&m.metric);
        if metric.len() != m.metric.len() && !has("direction") {
            return Err(Error::input(
                format!("output.map[{i}].metric"),
                &m.metric,
                "hysteresis maps need both branches: set continuation = \"both\"",
            ));
        }
        for (f, c) in [("x", m.x.as_str()), ("y", m.y.as_str()), ("metric", metric)] {
            if !has(c) {
                return Err(Error::input(
                    format!("output.map[{i}].{f}"),
                    c,
                    format!("not a results.csv column ({})", columns.join(", ")),
                ));
            }
        }
        for (c, _) in &m.filters {
            if !has(c) {
                return Err(Error::input(
                    format!("output.map[{i}].where.{c}"),
                    c,
                    "not a results.csv column",
                ));
            }
        }
    }
    Ok(())
}

/// Plans larger than this many rows skip [`check_outputs_planned`]'s stand-in table (the
/// column checks of [`check_maps`] and [`check_views`] still apply).
pub const PLANNED_CHECK_MAX_ROWS: usize = 400_000;

/// A stand-in for an empty metric cell: a value of the column's kind, `None` for a number.
fn placeholder(column: &str) -> Option<String> {
    use crate::model::columns::ColumnKind as K;
    let base = column.rsplit('.').next().unwrap_or(column);
    match crate::sweep::columns::lookup(base).map(|c| c.kind) {
        Some(K::Categorical(values)) => Some(values.first().copied().unwrap_or("x").to_string()),
        Some(K::Boolean) => Some("true".into()),
        Some(K::Text) => Some("x".into()),
        _ => None,
    }
}

/// Checks every `[[output.map]]`, `[[output.curve]]` and `[[output.bifurcation]]` of the plan
/// before any lane runs (nothing is written when one is refused): against the columns, and
/// then by building each (as the drawers do after integrating) on a stand-in of the run's
/// results.csv and poincare.csv — every row with its real inputs, a placeholder in each
/// response metric. So a `where` value the sweep never takes, a swept column left unfixed,
/// `color_min` on a categorical metric, two specs writing one file name or a bifurcation
/// without Poincaré samples are refused at plan time, naming `output.curve[1].where` etc.
pub fn check_outputs_planned(plan: &Plan, specs: &OutputSpecs) -> Result<()> {
    let header = columns(plan);
    check_header(specs, &header)?;
    let f = specs;
    if f.is_empty() {
        return Ok(());
    }
    let count = if f.bifurcations.is_empty() {
        0
    } else {
        crate::sweep::poincare::count(plan)?
    };
    if plan.rows() * (1 + count) > PLANNED_CHECK_MAX_ROWS {
        return Ok(());
    }
    let state = LaneState::<f64>::default();
    let fill: Vec<Option<String>> = header.iter().map(|c| placeholder(c)).collect();
    // The response columns (what integrating computes) all get stand-ins.
    let outputs: Vec<bool> = header
        .iter()
        .map(|c| c != "point_id" && crate::sweep::columns::is_output_column(c))
        .collect();
    let mut rows = Vec::with_capacity(plan.rows());
    let mut samples = Vec::new();
    let with_dir = plan.continuation == crate::sweep::spec::Continuation::Both;
    for u in 0..plan.units() {
        let unit = plan.unit(u);
        for p in unit.first_point..unit.first_point + unit.points {
            let lane = plan.lane(p);
            let mut cells =
                crate::sweep::columns::ResultRow::planned(plan, p, unit.direction, &lane, &state)
                    .csv_cells();
            // Numeric placeholders differ from row to row, as real responses do (a drawer
            // that only objects where the metric varies must see it vary).
            let n = rows.len() + 1;
            for ((c, ph), stand_in) in cells.iter_mut().zip(&fill).zip(&outputs) {
                if *stand_in || c.is_empty() {
                    *c = match ph {
                        Some(text) => text.clone(),
                        None => n.to_string(),
                    };
                }
            }
            rows.push(cells);
            for k in 0..count {
                let mut r = vec![p.to_string()];
                if with_dir {
                    r.push(unit.direction.map_or("", |d| d.as_str()).to_string());
                }
                r.push(k.to_string());
                r.push("0".into());
                samples.push(r);
            }
        }
    }
    let planned = |name: &str, h: &[String], rows: &[Vec<String>]| -> Result<_> {
        crate::export::maps::ResultsTable::from_reader(
            &csv_bytes(h, rows)?[..],
            Path::new(&format!("{name} (planned)")),
        )
    };
    let t = planned("results.csv", &header, &rows)?;
    let res = plan_resonance(plan).0;
    crate::export::maps::check_maps_on(&t, &f.maps, &res)?;
    let p = if f.bifurcations.is_empty() {
        None
    } else {
        Some(planned(
            crate::sweep::poincare::POINCARE_CSV,
            &crate::sweep::poincare::header(plan),
            &samples,
        )?)
    };
    crate::export::maps::views::check_views_on(&t, p.as_ref(), &f.curves, &f.bifurcations, &res)?;
    crate::export::maps::campbell::check_nvh_on(&t, &f.nvh, &res)
}

/// Draws the file's maps from results.csv into `maps_dir` (PNG, SVG and the matrix as CSV).
pub fn draw_maps(
    results_csv: &Path,
    maps: &[MapSpec],
    maps_dir: &Path,
    resonance: &Resonance,
) -> Result<Vec<PathBuf>> {
    if maps.is_empty() {
        return Ok(vec![]);
    }
    crate::export::maps::draw_maps_from_csv_with(results_csv, maps, maps_dir, resonance)
}

/// Writes `DIR/report.html` ([`crate::export::html_report`]) at the end of a run whose file
/// asks for it (`[output] report`, default true); a report that cannot be written is a warning,
/// not a failed run (the results are complete). Returns the page and its size.
pub fn write_report(plan: &Plan, dir: &Path) -> Option<(PathBuf, usize)> {
    if !plan.file.report {
        return None;
    }
    match crate::export::html_report::write_report(dir, None) {
        Ok(r) => Some((r.path, r.bytes)),
        Err(e) => {
            log::warn!("report.html not written: {e}");
            None
        }
    }
}

/// Checks that each curve and bifurcation diagram names existing columns.
pub fn check_views(specs: &OutputSpecs, columns: &[String]) -> Result<()> {
    check_curve_kind(specs, columns)?;
    check_bifurcation_kind(specs, columns)
}

fn check_curve_kind(specs: &OutputSpecs, columns: &[String]) -> Result<()> {
    use crate::export::maps::views_spec::x_column;
    let mut named: Vec<(String, String)> = vec![];
    for (i, c) in specs.curves.iter().enumerate() {
        let f = format!("output.curve[{i}]");
        named.push((format!("{f}.x"), x_column(&c.x, c.speed_axis)));
        named.push((format!("{f}.metric"), c.metric.clone()));
        named.extend(c.series.clone().map(|s| (format!("{f}.series"), s)));
        named.extend(
            c.filters
                .iter()
                .map(|(k, _)| (format!("{f}.where.{k}"), k.clone())),
        );
    }
    first_missing(named, columns)
}

fn check_bifurcation_kind(specs: &OutputSpecs, columns: &[String]) -> Result<()> {
    use crate::export::maps::views_spec::x_column;
    let mut named: Vec<(String, String)> = vec![];
    for (i, b) in specs.bifurcations.iter().enumerate() {
        let f = format!("output.bifurcation[{i}]");
        named.push((format!("{f}.x"), x_column(&b.x, b.speed_axis)));
        named.extend(
            b.filters
                .iter()
                .map(|(k, _)| (format!("{f}.where.{k}"), k.clone())),
        );
    }
    first_missing(named, columns)
}

/// The first (field, column) whose column is not in `columns`, as an input error.
fn first_missing(named: Vec<(String, String)>, columns: &[String]) -> Result<()> {
    let has = |c: &str| columns.iter().any(|x| x == c);
    match named.into_iter().find(|(_, c)| !has(c)) {
        Some((f, c)) => Err(Error::input(
            f,
            &c,
            format!("not a results.csv column ({})", columns.join(", ")),
        )),
        None => Ok(()),
    }
}

/// Draws a finished run's figures into `dir`, kind by kind ([`OUTPUT_KINDS`]): the maps
/// from `table` (results.csv, or results_fine.csv of a refined map, whose run draws only the
/// kinds marked `refined`) into `maps/`, the curves and bifurcation diagrams (from `dir`'s
/// results.csv and poincare.csv) into `curves/`.
pub fn draw(plan: &Plan, specs: &OutputSpecs, dir: &Path, table: &Path) -> Result<Vec<PathBuf>> {
    let res = resonance(plan, specs);
    let refined = plan.file.refine.is_some();
    let mut paths = vec![];
    for kind in OUTPUT_KINDS.iter().filter(|k| k.refined || !refined) {
        paths.extend((kind.draw)(plan, specs, dir, table, &res)?);
    }
    Ok(paths)
}

/// Checks every kind's specs against a results header ([`OutputKind::check`]).
pub fn check_header(specs: &OutputSpecs, header: &[String]) -> Result<()> {
    for kind in OUTPUT_KINDS {
        (kind.check)(specs, header)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_json_gives_its_modes_to_redrawn_maps_and_curves() {
        let dir = tempfile::tempdir().unwrap();
        // No run.json, or an SDOF one: the f_n family only.
        assert_eq!(resonance_of_run(dir.path()), Resonance::default());
        let pair =
            |modes: &str| format!("{{\"inputs\": [], \"natural_frequency_hz\": 4419.0{modes}}}");
        let write = |pairs: &[String]| {
            std::fs::write(
                dir.path().join("run.json"),
                format!("{{\"pairs\": [{}]}}", pairs.join(", ")),
            )
            .unwrap()
        };
        write(&[pair("")]);
        assert_eq!(resonance_of_run(dir.path()), Resonance::default());
        let modes = ", \"modes\": [{\"frequency_hz\": 1325.7, \"mesh_energy_fraction\": 0.11}, \
                     {\"frequency_hz\": 4419.0, \"mesh_energy_fraction\": 0.89}]";
        write(&[pair(modes), pair(modes)]);
        let r = resonance_of_run(dir.path());
        assert!(r.info.is_none());
        let labels: Vec<&str> = r.modes.iter().map(|m| m.label.as_str()).collect();
        assert_eq!(
            labels,
            ["f₁ 1326 Hz (11 % mesh)", "f_n = f₂ 4419 Hz (89 % mesh)"]
        );
        // Pairs that differ: the f_n family only.
        write(&[pair(modes), pair("")]);
        assert_eq!(resonance_of_run(dir.path()), Resonance::default());
    }
}
