//! Frequency-response curves and bifurcation diagrams from a sweep's tables: the data (this
//! file: rows selected, reduced and ordered into lines) and the drawing (`views/draw.rs`).
//!
//! A curve ([`CurveSpec`]) is `metric` against `x` over the rows the filters keep, one line per
//! (series value, continuation direction): up and down branches share their series' colour, up
//! solid with filled markers, down dashed with open markers, so the jump between them is seen
//! where the two lines part. Rows falling on one point (same series, direction and x) that differ
//! in some other swept column are combined by `reduce` (an error without it, naming the
//! columns); the title says what was reduced over. For `dynamic_factor` with a `kv_iso6336`
//! column, the ISO 6336-1 K_v curve (per series) is drawn beside it, dotted black. Diverged rows
//! (`converged = false`) are left out. The CSV has one row per point: (series), (direction), x,
//! the metric, (kv_iso6336).
//!
//! When x is a speed axis (`speed_ratio`, `pinion_speed_rad_s`, `pinion_speed_rpm`,
//! `mesh_frequency_hz`, whichever `speed_axis` shows), grey dashed vertical lines mark f_mesh =
//! f_n, f_n/2 and f_n/3 and, for a `[system]` plan ([`Resonance`] with its modes), f_mesh = f_i
//! for every other mode with at least `mode_energy_threshold` (default 0.10) of its strain
//! energy in the mesh; each is labelled at the top of the plot (labels that would overlap take
//! another row). Off `speed_ratio` the lines sit where the rows' speed / Ω is (the same on every
//! row, else no lines and a note: f_n varies over the curve). The CSV is not affected.
//!
//! A bifurcation diagram ([`BifurcationSpec`]) scatters every Poincaré sample of poincare.csv
//! against its point's `x` (from results.csv, filtered there), the up and down branches in two
//! colours. The legend is drawn in a panel right of the plot, so it never covers the data.

use super::grid::{self, Columns, Metric};
use super::labels::{column_label, short_label};
use super::resonance::{self, CurveMark, Resonance};
use super::table::{fmt_num, ResultsTable};
use super::views_spec::{x_column, BifurcationSpec, CurveSpec, Reduce};
use super::MapSpec;
use crate::error::{Error, Result};
use crate::export::figure::{self, categorical, DrawResult, Figure, FONT_FAMILY};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod draw;

/// One drawn line or point set.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Series index (colour).
    pub colour: usize,
    /// `up`, `down` or empty.
    pub direction: String,
    /// ISO K_v line.
    pub iso: bool,
    /// (x, y) in x order.
    pub points: Vec<(f64, f64)>,
}

/// A curve or bifurcation diagram ready to draw or write.
#[derive(Debug, Clone)]
pub struct ViewData {
    /// Title (what, and what was reduced over).
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// Lines (curve) or point sets (bifurcation).
    pub lines: Vec<Line>,
    /// Scatter instead of lines.
    pub scatter: bool,
    /// Log scale on y.
    pub log_y: bool,
    /// CSV header and rows.
    pub csv: (Vec<String>, Vec<Vec<String>>),
    /// Resonance lines (curves over a speed axis), in the drawn x range.
    pub marks: Vec<CurveMark>,
    /// With a plan's modes: the legend's words for them (`+ modes ≥ 10 % mesh energy`).
    pub modes_legend: Option<String>,
    /// Notes (filter values taken).
    pub notes: Vec<String>,
}

pub(crate) fn select(
    t: &ResultsTable,
    x: usize,
    metric: usize,
    filters: &[(String, String)],
) -> Result<(Vec<usize>, Vec<String>)> {
    let spec = MapSpec {
        filters: filters.to_vec(),
        ..MapSpec::default()
    };
    let cols = Columns {
        x,
        y: x,
        metric,
        direction: t.index("direction"),
    };
    let (rows, notes) = grid::select_rows(t, &spec, &Metric::parse(""), &cols)?;
    let conv = t.index("converged");
    let rows = rows
        .into_iter()
        .filter(|&r| !conv.is_some_and(|c| t.text(c, r).eq_ignore_ascii_case("false")))
        .collect();
    Ok((rows, notes))
}

fn numeric(t: &ResultsTable, field: &str, name: &str) -> Result<usize> {
    let c = t.require(field, name)?;
    if !t.is_numeric(c) {
        return Err(Error::input(field, name, "must be a numeric column"));
    }
    Ok(c)
}

/// Swept input columns (neither outputs, metrics nor run columns) other than `except`.
fn swept_columns(t: &ResultsTable, except: &[usize]) -> Vec<usize> {
    (0..t.columns().len())
        .filter(|c| !except.contains(c))
        .filter(|&c| crate::sweep::columns::is_swept_input(t.name(c)))
        .collect()
}

/// What a reduction ran over: `max over pinion_speed_rad_s (40 values), …`.
pub(super) fn reduced_over_text(
    t: &ResultsTable,
    r: Reduce,
    cols: &[usize],
    rows: &[usize],
) -> String {
    let parts: Vec<String> = cols
        .iter()
        .map(|&c| {
            format!(
                "{} ({} values)",
                short_label(t.name(c)),
                t.distinct(c, rows.iter().copied()).len()
            )
        })
        .collect();
    format!("{} over {}", r.as_str(), parts.join(", "))
}

/// Columns among `cols` that differ inside some group of `groups`.
pub(super) fn varying_in_groups<'a>(
    t: &ResultsTable,
    cols: &[usize],
    groups: impl Iterator<Item = &'a Vec<usize>>,
) -> Vec<usize> {
    let mut v = vec![false; cols.len()];
    for g in groups {
        for (k, &c) in cols.iter().enumerate() {
            if !v[k] && g.iter().any(|&r| !t.same(c, g[0], r)) {
                v[k] = true;
            }
        }
    }
    cols.iter()
        .zip(v)
        .filter(|(_, b)| *b)
        .map(|(&c, _)| c)
        .collect()
}

impl ViewData {
    /// The curve `spec` asks for, from `t` (results.csv), with the f_n family of resonance lines
    /// (no modes).
    pub fn curve(t: &ResultsTable, spec: &CurveSpec) -> Result<Self> {
        Self::curve_with(t, spec, &Resonance::default())
    }

    /// [`ViewData::curve`] with a plan's [`Resonance`] (its modes' lines too).
    pub fn curve_with(t: &ResultsTable, spec: &CurveSpec, res: &Resonance) -> Result<Self> {
        let xname = x_column(&spec.x, spec.speed_axis);
        let x = numeric(t, "curve.x", &xname)?;
        let m = numeric(t, "curve.metric", &spec.metric)?;
        let series = spec
            .series
            .as_deref()
            .map(|s| t.require("curve.series", s))
            .transpose()?;
        let dir = t.index("direction");
        let (rows, notes) = select(t, x, m, &spec.filters)?;
        let kv = (spec.metric == "dynamic_factor")
            .then(|| t.index("kv_iso6336"))
            .flatten()
            .filter(|&c| {
                t.is_numeric(c)
                    && rows
                        .iter()
                        .any(|&r| t.num(c, r).is_some_and(f64::is_finite))
            });
        // Groups: (series, direction) → x → rows.
        type Key = (String, String);
        let mut groups: BTreeMap<Key, BTreeMap<u64, (f64, Vec<usize>)>> = BTreeMap::new();
        for &r in &rows {
            let xv = t.num(x, r).expect("numeric");
            let y = t.num(m, r).expect("numeric");
            if !xv.is_finite() || !y.is_finite() {
                continue;
            }
            let key = (
                series.map_or(String::new(), |c| t.text(c, r)),
                dir.map_or(String::new(), |c| t.text(c, r)),
            );
            groups
                .entry(key)
                .or_default()
                .entry(order_key(xv))
                .or_insert((xv, vec![]))
                .1
                .push(r);
        }
        if groups.is_empty() {
            return Err(Error::input(
                "curve",
                &spec.metric,
                "no converged row with a finite value to draw",
            ));
        }
        let mut except = vec![x];
        except.extend(series);
        except.extend(dir);
        for (c, _) in &spec.filters {
            except.extend(t.index(c));
        }
        let swept = swept_columns(t, &except);
        let varying = varying_in_groups(
            t,
            &swept,
            groups.values().flat_map(|g| g.values().map(|(_, r)| r)),
        );
        let vary_metric = groups
            .values()
            .flat_map(|g| g.values())
            .any(|(_, g)| g.iter().any(|&r| t.num(m, r) != t.num(m, g[0])));
        let reduce = match spec.reduce {
            Some(r) => Some(r),
            None if vary_metric && !varying.is_empty() => {
                let names: Vec<String> = varying
                    .iter()
                    .map(|&c| {
                        format!(
                            "`{}` ({})",
                            t.name(c),
                            super::table::list_values(&t.distinct(c, rows.iter().copied()))
                        )
                    })
                    .collect();
                return Err(Error::input(
                    "curve.where",
                    spec.filters.iter().map(|(c, v)| format!("{c}={v}")).collect::<Vec<_>>().join(" "),
                    format!(
                        "column(s) {} vary at one point of the curve: fix them with a filter (--where COL=VALUE), draw one line per value with series, or combine them with reduce = \"max\" | \"min\" | \"mean\"",
                        names.join(", ")
                    ),
                ));
            }
            None => None,
        };
        let agg = |g: &[usize], c: usize| -> f64 {
            let vals = g
                .iter()
                .filter_map(|&r| t.num(c, r))
                .filter(|v| v.is_finite());
            match reduce {
                Some(r) => r.apply(vals).unwrap_or(f64::NAN),
                None => vals.into_iter().next().unwrap_or(f64::NAN),
            }
        };
        let mut header = vec![];
        if let Some(s) = &spec.series {
            header.push(s.clone());
        }
        if dir.is_some() {
            header.push("direction".into());
        }
        header.push(xname.clone());
        header.push(spec.metric.clone());
        if kv.is_some() {
            header.push("kv_iso6336".into());
        }
        let series_index: BTreeMap<String, usize> = groups
            .keys()
            .map(|k| k.0.clone())
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .enumerate()
            .map(|(i, s)| (s, i))
            .collect();
        let mut lines = vec![];
        let mut csv = vec![];
        let mut iso_done = std::collections::BTreeSet::new();
        for ((s, d), pts) in &groups {
            let label = match (&spec.series, d.as_str()) {
                (Some(c), "") => format!("{} = {s}", short_label(c)),
                (Some(c), d) => format!("{} = {s}, {d}", short_label(c)),
                (None, "") => short_label(&spec.metric),
                (None, d) => format!("{}, {d}", short_label(&spec.metric)),
            };
            let mut line = Line {
                label,
                colour: series_index[s],
                direction: d.clone(),
                iso: false,
                points: vec![],
            };
            let mut iso_pts = vec![];
            for (xv, g) in pts.values() {
                let y = agg(g, m);
                line.points.push((*xv, y));
                let mut row = vec![];
                if spec.series.is_some() {
                    row.push(s.clone());
                }
                if dir.is_some() {
                    row.push(d.clone());
                }
                row.push(fmt_num(*xv));
                row.push(fmt_num(y));
                if let Some(c) = kv {
                    let k = agg(g, c);
                    row.push(fmt_num(k));
                    if k.is_finite() {
                        iso_pts.push((*xv, k));
                    }
                }
                csv.push(row);
            }
            if d.as_str() == "down" {
                line.points.reverse();
            }
            lines.push(line);
            if kv.is_some() && !iso_pts.is_empty() && iso_done.insert(s.clone()) {
                lines.push(Line {
                    label: match &spec.series {
                        Some(c) => format!("ISO 6336-1 K_v, {} = {s}", short_label(c)),
                        None => "ISO 6336-1 K_v (Method B)".into(),
                    },
                    colour: series_index[s],
                    direction: String::new(),
                    iso: true,
                    points: iso_pts,
                });
            }
        }
        let mut title = match &spec.series {
            Some(c) => format!(
                "{} vs {} by {}",
                short_label(&spec.metric),
                short_label(&xname),
                short_label(c)
            ),
            None => format!("{} vs {}", short_label(&spec.metric), short_label(&xname)),
        };
        if !spec.filters.is_empty() {
            let f: Vec<String> = spec
                .filters
                .iter()
                .map(|(c, v)| format!("{c}={v}"))
                .collect();
            title.push_str(&format!(" ({})", f.join(", ")));
        }
        if let Some(r) = reduce {
            if !varying.is_empty() {
                title.push_str(&format!("; {}", reduced_over_text(t, r, &varying, &rows)));
            }
        }
        let y_label = if kv.is_some() {
            "dynamic factor K_v (simulated: max force / static)".to_string()
        } else {
            column_label(&spec.metric)
        };
        let mut notes = notes;
        let threshold = spec.mode_energy_threshold();
        let range = x_range(&lines, spec.log_y);
        let marks = resonance::curve_marks(t, &rows, &xname, res, threshold, range).unwrap_or_else(
            |note| {
                notes.push(note);
                vec![]
            },
        );
        let modes_legend = (!res.modes.is_empty() && !marks.is_empty()).then(|| {
            format!(
                "+ modes ≥ {} % mesh energy",
                super::axis::fmt_tick(100.0 * threshold)
            )
        });
        Ok(ViewData {
            title,
            x_label: column_label(&xname),
            y_label,
            lines,
            scatter: false,
            log_y: spec.log_y,
            csv: (header, csv),
            marks,
            modes_legend,
            notes,
        })
    }

    /// The bifurcation diagram `spec` asks for: `p` is poincare.csv, `t` results.csv.
    pub fn bifurcation(t: &ResultsTable, p: &ResultsTable, spec: &BifurcationSpec) -> Result<Self> {
        let xname = x_column(&spec.x, spec.speed_axis);
        let x = numeric(t, "bifurcation.x", &xname)?;
        let id = numeric(t, "point_id", "point_id")?;
        let (rows, notes) = select(t, x, x, &spec.filters)?;
        let dir = t.index("direction");
        let mut xs: BTreeMap<(u64, String), f64> = BTreeMap::new();
        for &r in &rows {
            let key = (
                t.num(id, r).expect("numeric") as u64,
                dir.map_or(String::new(), |c| t.text(c, r)),
            );
            xs.insert(key, t.num(x, r).expect("numeric"));
        }
        let pid = numeric(p, "poincare.point_id", "point_id")?;
        let ps = numeric(p, "poincare.sample", "sample")?;
        let pv = numeric(p, "poincare.dte_um", "dte_um")?;
        let pdir = p.index("direction");
        let mut sets: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        let mut csv = vec![];
        for r in 0..p.len() {
            let d = pdir.map_or(String::new(), |c| p.text(c, r));
            let Some(&xv) = xs.get(&(p.num(pid, r).expect("numeric") as u64, d.clone())) else {
                continue;
            };
            let v = p.num(pv, r).expect("numeric");
            sets.entry(d.clone()).or_default().push((xv, v));
            let mut row = vec![fmt_num(xv)];
            if pdir.is_some() {
                row.push(d);
            }
            row.push(fmt_num(p.num(ps, r).expect("numeric")));
            row.push(fmt_num(v));
            csv.push(row);
        }
        if csv.is_empty() {
            return Err(Error::input(
                "bifurcation",
                p.source().display(),
                "no Poincaré sample belongs to a selected converged point",
            ));
        }
        let mut header = vec![xname.clone()];
        if pdir.is_some() {
            header.push("direction".into());
        }
        header.extend(["sample".to_string(), "dte_um".to_string()]);
        let lines = sets
            .into_iter()
            .map(|(d, points)| Line {
                label: if d.is_empty() {
                    "Poincaré samples".into()
                } else {
                    format!("{d} sweep")
                },
                colour: usize::from(d == "down"),
                direction: d,
                iso: false,
                points,
            })
            .collect();
        let mut title = format!(
            "Bifurcation diagram: x_d at mesh phase 0 vs {}",
            short_label(&xname)
        );
        if !spec.filters.is_empty() {
            let f: Vec<String> = spec
                .filters
                .iter()
                .map(|(c, v)| format!("{c}={v}"))
                .collect();
            title.push_str(&format!(" ({})", f.join(", ")));
        }
        Ok(ViewData {
            title,
            x_label: column_label(&xname),
            y_label: "Poincaré sample x_d [µm]".into(),
            lines,
            scatter: true,
            log_y: false,
            csv: (header, csv),
            marks: vec![],
            modes_legend: None,
            notes,
        })
    }

    /// Writes `out` by its extension: png, svg or csv.
    pub fn write(&self, out: &Path) -> Result<()> {
        match super::output_kind(out)? {
            "csv" => crate::io::write_atomic(
                out,
                &crate::sweep::output::csv_bytes(&self.csv.0, &self.csv.1)?,
            ),
            _ => figure::save(out, figure::plot_format("--out", out)?, self),
        }
    }
}

/// The x range the figure draws for `lines` (their finite points, padded by 2 %).
fn x_range(lines: &[Line], log_y: bool) -> (f64, f64) {
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    for l in lines {
        for &(x, y) in &l.points {
            if x.is_finite() && y.is_finite() && (!log_y || y > 0.0) {
                x0 = x0.min(x);
                x1 = x1.max(x);
            }
        }
    }
    if !x0.is_finite() {
        return (0.0, 1.0);
    }
    let px = 0.02 * (x1 - x0).max(1e-12);
    (x0 - px, x1 + px)
}

/// A sort key for finite f64 in numeric order.
fn order_key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | (1 << 63)
    }
}

/// Draws `curves` from `results_csv` into `out_dir` as `<stem>.png`, `.svg`, `.csv`, with the
/// f_n family of resonance lines.
pub fn draw_curves(
    results_csv: &Path,
    curves: &[CurveSpec],
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    draw_curves_with(results_csv, curves, out_dir, &Resonance::default())
}

/// [`draw_curves`] with a plan's [`Resonance`] (its modes' lines too).
pub fn draw_curves_with(
    results_csv: &Path,
    curves: &[CurveSpec],
    out_dir: &Path,
    res: &Resonance,
) -> Result<Vec<PathBuf>> {
    if curves.is_empty() {
        return Ok(vec![]);
    }
    let t = ResultsTable::read(results_csv)?;
    let data = curves
        .iter()
        .map(|c| Ok((c.file_stem(), ViewData::curve_with(&t, c, res)?)))
        .collect::<Result<Vec<_>>>()?;
    write_all(&data, out_dir)
}

/// Checks curves and bifurcation diagrams against `t` (results.csv) and `p` (poincare.csv) as
/// [`draw_curves_with`] and [`draw_bifurcations`] do, drawing and writing nothing: distinct
/// file names (they share one directory) and every view buildable. Errors name
/// `output.curve[i]` / `output.bifurcation[i]`.
pub fn check_views_on(
    t: &ResultsTable,
    p: Option<&ResultsTable>,
    curves: &[CurveSpec],
    bifurcations: &[BifurcationSpec],
    res: &Resonance,
) -> Result<()> {
    let mut seen: std::collections::HashMap<String, String> = Default::default();
    let stems = curves
        .iter()
        .enumerate()
        .map(|(i, c)| (format!("output.curve[{i}]"), c.file_stem()))
        .chain(
            bifurcations
                .iter()
                .enumerate()
                .map(|(i, b)| (format!("output.bifurcation[{i}]"), b.file_stem())),
        );
    for (table, stem) in stems {
        if let Some(other) = seen.insert(stem.clone(), table.clone()) {
            return Err(Error::input(
                format!("{table}.name"),
                &stem,
                format!("{other} writes the same file name in curves/; give one of them a distinct `name`"),
            ));
        }
    }
    for (i, c) in curves.iter().enumerate() {
        ViewData::curve_with(t, c, res)
            .map_err(|e| super::relabel(e, |rest| format!("output.curve[{i}]{rest}")))?;
    }
    if let Some(p) = p {
        for (i, b) in bifurcations.iter().enumerate() {
            ViewData::bifurcation(t, p, b)
                .map_err(|e| super::relabel(e, |rest| format!("output.bifurcation[{i}]{rest}")))?;
        }
    }
    Ok(())
}

/// Draws `specs` from `DIR/results.csv` and `DIR/poincare.csv` into `out_dir`.
pub fn draw_bifurcations(
    dir: &Path,
    specs: &[BifurcationSpec],
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    if specs.is_empty() {
        return Ok(vec![]);
    }
    let t = ResultsTable::read(&dir.join("results.csv"))?;
    let p = ResultsTable::read(&dir.join(crate::sweep::poincare::POINCARE_CSV))?;
    let data = specs
        .iter()
        .map(|s| Ok((s.file_stem(), ViewData::bifurcation(&t, &p, s)?)))
        .collect::<Result<Vec<_>>>()?;
    write_all(&data, out_dir)
}

fn write_all(data: &[(String, ViewData)], out_dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let mut paths = vec![];
    for (stem, d) in data {
        for n in &d.notes {
            log::warn!("{stem}: {n}");
        }
        for ext in ["png", "svg", "csv"] {
            let p = out_dir.join(format!("{stem}.{ext}"));
            d.write(&p)?;
            paths.push(p);
        }
    }
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::maps::{shared_modes, ResonanceInfo, SpeedAxis};

    /// Speed ratio 0.2..1.4 with the pinion at 60 rpm per unit Ω (f_n given per row too).
    fn table(f_n_varies: bool) -> ResultsTable {
        let mut s =
            String::from("speed_ratio,pinion_speed_rpm,natural_frequency_hz,dte_pp_um,converged\n");
        for k in 2..=14 {
            let o = f64::from(k) / 10.0;
            let at = if f_n_varies && k > 8 { 120.0 } else { 60.0 };
            s.push_str(&format!("{o},{},1000,{},true\n", at * o, 1.0 + o));
        }
        ResultsTable::from_reader(s.as_bytes(), Path::new("t.csv")).unwrap()
    }

    fn marks(d: &ViewData) -> Vec<(String, f64)> {
        d.marks.iter().map(|m| (m.label.clone(), m.x)).collect()
    }

    use super::super::assert_lines as assert_marks;

    #[test]
    fn a_curve_over_a_speed_axis_gets_the_resonance_lines() {
        let t = table(false);
        // SDOF: the f_n family, on speed_ratio and on rpm (speed / Ω = 60 rpm at Ω = 1).
        let spec = CurveSpec::new("speed_ratio", "dte_pp_um");
        let d = ViewData::curve(&t, &spec).unwrap();
        assert_marks(
            &marks(&d),
            &[("f_n", 1.0), ("f_n/2", 0.5), ("f_n/3", 1.0 / 3.0)],
        );
        assert!(d.modes_legend.is_none());
        let rpm = CurveSpec {
            speed_axis: Some(SpeedAxis::Rpm),
            ..spec.clone()
        };
        let d = ViewData::curve(&t, &rpm).unwrap();
        assert_marks(
            &marks(&d),
            &[("f_n", 60.0), ("f_n/2", 30.0), ("f_n/3", 20.0)],
        );
        // A [system] plan: + the 25 % mode at 0.3 f_n; the 5 % one from a 1 % threshold.
        let res = Resonance {
            info: Some(ResonanceInfo {
                natural_frequency_hz: 1000.0,
                pinion_teeth: 20,
            }),
            modes: shared_modes(&[vec![(300.0, 0.25), (600.0, 0.05), (1000.0, 0.7)]]).unwrap(),
        };
        let f_n = "f_n = f₃ 1000 Hz (70 % mesh)";
        let d = ViewData::curve_with(&t, &spec, &res).unwrap();
        assert_marks(
            &marks(&d),
            &[
                (f_n, 1.0),
                ("f_n/2", 0.5),
                ("f_n/3", 1.0 / 3.0),
                ("f₁ 300 Hz (25 % mesh)", 0.3),
            ],
        );
        assert_eq!(
            d.modes_legend.as_deref(),
            Some("+ modes ≥ 10 % mesh energy")
        );
        let low = CurveSpec {
            mode_energy_threshold: Some(0.01),
            ..rpm.clone()
        };
        let d = ViewData::curve_with(&t, &low, &res).unwrap();
        assert_marks(
            &marks(&d),
            &[
                (f_n, 60.0),
                ("f_n/2", 30.0),
                ("f_n/3", 20.0),
                ("f₁ 300 Hz (25 % mesh)", 18.0),
                ("f₂ 600 Hz (5 % mesh)", 36.0),
            ],
        );
        // Drawn, labels and legend included; the CSV is the curve's only.
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("c.svg");
        d.write(&out).unwrap();
        let svg = std::fs::read_to_string(&out).unwrap();
        for text in [
            f_n,
            "f₂ 600 Hz (5 % mesh)",
            "resonance: f_mesh = f_n, f_n/2, f_n/3",
        ] {
            assert!(svg.contains(text), "SVG lacks {text:?}");
        }
        assert_eq!(d.csv.0, ["pinion_speed_rpm", "dte_pp_um"]);
    }

    #[test]
    fn curves_off_speed_or_with_varying_f_n_have_no_lines() {
        let t = table(true);
        // Not a speed axis.
        let d = ViewData::curve(&t, &CurveSpec::new("dte_pp_um", "speed_ratio")).unwrap();
        assert!(d.marks.is_empty() && d.notes.is_empty());
        // rpm at Ω = 1 is 60 on some rows, 120 on others: a note instead of lines.
        let rpm = CurveSpec {
            speed_axis: Some(SpeedAxis::Rpm),
            ..CurveSpec::new("speed_ratio", "dte_pp_um")
        };
        let d = ViewData::curve(&t, &rpm).unwrap();
        assert!(d.marks.is_empty());
        assert!(
            d.notes.iter().any(|n| n.contains("f_n varies")),
            "{:?}",
            d.notes
        );
        // On speed_ratio they are where Ω = 1/k whatever f_n is.
        let d = ViewData::curve(&t, &CurveSpec::new("speed_ratio", "dte_pp_um")).unwrap();
        assert_eq!(d.marks.len(), 3);
    }
}
