//! `stats` and `sensitivity` of a run directory: the metric's column of results.csv (or
//! results.parquet), grouped by a grid axis when asked, and the design recorded in run.json.

use super::estimators::{mean_sd, quantile_sorted, sobol_indices, wilson, Index, QUANTILES};
use crate::error::{Error, Result};
use crate::export::maps::ResultsTable;
use crate::export::stats_plot;
use crate::sweep::sampling::{DesignInfo, Method};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};

/// The distribution summary of a metric over a set of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Points with a finite metric.
    pub n: usize,
    /// Points whose metric is empty (diverged lanes): counted apart, not in `n`.
    pub diverged: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub sd: f64,
    /// p01, p05, p50, p95, p99 (linear interpolation between order statistics).
    pub quantiles: [f64; 5],
    /// P(M > X) over the `n` finite points and its 95 % Wilson interval (with `--exceed`).
    pub exceed: Option<(f64, [f64; 2])>,
}

impl Summary {
    /// Summarises `values` (NaN = diverged); `exceed` the threshold.
    pub fn of(values: &[f64], exceed: Option<f64>) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let (mean, sd) = if v.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            mean_sd(&v)
        };
        Summary {
            n: v.len(),
            diverged: values.len() - v.len(),
            mean,
            sd,
            quantiles: QUANTILES.map(|(q, _)| quantile_sorted(&v, q)),
            exceed: exceed.map(|x| {
                let k = v.iter().filter(|&&y| y > x).count();
                (
                    if v.is_empty() {
                        f64::NAN
                    } else {
                        k as f64 / v.len() as f64
                    },
                    wilson(k, v.len()),
                )
            }),
        }
    }

    fn json(&self) -> Map<String, Value> {
        let num = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        let mut m = Map::new();
        m.insert("n".into(), json!(self.n));
        m.insert("diverged".into(), json!(self.diverged));
        m.insert("mean".into(), num(self.mean));
        m.insert("sd".into(), num(self.sd));
        let q: Map<String, Value> = QUANTILES
            .iter()
            .zip(self.quantiles)
            .map(|((_, name), x)| (name.to_string(), num(x)))
            .collect();
        m.insert("quantiles".into(), Value::Object(q));
        if let Some((p, ci)) = self.exceed {
            m.insert("p_exceed".into(), num(p));
            m.insert("p_exceed_ci".into(), json!([num(ci[0]), num(ci[1])]));
        }
        m
    }
}

/// The result of `stats`.
#[derive(Debug, Clone, PartialEq)]
pub struct StatsReport {
    /// The metric.
    pub metric: String,
    /// The threshold of `--exceed`.
    pub threshold: Option<f64>,
    /// Over all points.
    pub all: Summary,
    /// The `--by` axis and the summary at each of its values (ascending).
    pub by: Option<(String, Vec<(f64, Summary)>)>,
    /// The figures written.
    pub figures: Vec<PathBuf>,
}

impl StatsReport {
    /// The JSON form: `metric`, `n`, `diverged`, `mean`, `sd`, `quantiles` {p01…p99},
    /// `p_exceed`, `p_exceed_ci` [lo, hi], `threshold`, and `by` (a list of the same per value
    /// of the axis, each with the axis value under its column name).
    pub fn json(&self) -> Value {
        let mut m = Map::new();
        m.insert("metric".into(), json!(self.metric));
        if let Some(t) = self.threshold {
            m.insert("threshold".into(), json!(t));
        }
        m.extend(self.all.json());
        if let Some((key, rows)) = &self.by {
            m.insert("by_key".into(), json!(key));
            let list: Vec<Value> = rows
                .iter()
                .map(|(x, s)| {
                    let mut e = Map::new();
                    e.insert(key.clone(), json!(x));
                    e.extend(s.json());
                    Value::Object(e)
                })
                .collect();
            m.insert("by".into(), Value::Array(list));
        }
        m.insert(
            "figures".into(),
            json!(self
                .figures
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()),
        );
        Value::Object(m)
    }
}

/// The run directory's table and run.json.
struct Run {
    table: ResultsTable,
    run_json: Option<Value>,
}

fn open_run(dir: &Path) -> Result<Run> {
    let path = crate::sweep::parquet::results_file(dir).ok_or_else(|| {
        Error::input(
            "DIR",
            dir.display(),
            "no results.csv or results.parquet there: give a finished sweep's output directory",
        )
    })?;
    let table = ResultsTable::read(&path)?;
    let rj = dir.join("run.json");
    let run_json = match std::fs::read(&rj) {
        Ok(b) => Some(serde_json::from_slice(&b).map_err(|e| Error::Parse {
            path: rj.clone(),
            message: e.to_string(),
        })?),
        Err(_) => None,
    };
    Ok(Run { table, run_json })
}

impl Run {
    fn design(&self) -> Option<DesignInfo> {
        let d = self.run_json.as_ref()?.get("sweep")?.get("design")?;
        serde_json::from_value(d.clone()).ok()
    }

    /// Columns of the grid axes with more than one value (from run.json).
    fn varying_grid_columns(&self) -> Vec<String> {
        let Some(axes) = self
            .run_json
            .as_ref()
            .and_then(|r| r.pointer("/sweep/axes"))
            .and_then(Value::as_array)
        else {
            return vec![];
        };
        axes.iter()
            .filter(|a| a.get("sampled").and_then(Value::as_bool) != Some(true))
            .filter(|a| {
                a.get("values")
                    .and_then(Value::as_array)
                    .is_some_and(|v| v.len() > 1)
            })
            .filter_map(|a| a.get("columns").and_then(Value::as_array).cloned())
            .flatten()
            .filter_map(|c| c.as_str().map(str::to_string))
            .collect()
    }

    /// The numeric metric column, or an error naming the rule.
    fn metric(&self, metric: &str) -> Result<Vec<f64>> {
        let col = self.table.index(metric).ok_or_else(|| {
            Error::input(
                "--metric",
                metric,
                format!(
                    "no such column in {}; available columns: {}",
                    self.table.source().display(),
                    self.table.columns().join(", ")
                ),
            )
        })?;
        let categorical = crate::sweep::columns::lookup(metric)
            .is_some_and(|c| matches!(c.kind, crate::model::columns::ColumnKind::Categorical(_)));
        if categorical || !self.table.is_numeric(col) {
            return Err(Error::input(
                "--metric",
                metric,
                "is a categorical metric: statistics and sensitivity indices need a numeric metric (e.g. dynamic_factor, dte_pp_um)",
            ));
        }
        Ok((0..self.table.len())
            .map(|r| self.table.num(col, r).unwrap_or(f64::NAN))
            .collect())
    }

    /// Groups of rows by the distinct values of numeric column `key` (ascending).
    fn groups(&self, key: &str) -> Result<Vec<(f64, Vec<usize>)>> {
        let col = self.table.index(key).ok_or_else(|| {
            Error::input(
                "--by",
                key,
                format!(
                    "no such column; available columns: {}",
                    self.table.columns().join(", ")
                ),
            )
        })?;
        if !self.table.is_numeric(col) {
            return Err(Error::input(
                "--by",
                key,
                "--by takes a numeric grid axis (e.g. speed_ratio)",
            ));
        }
        if let Some(d) = self.design() {
            if d.keys.iter().any(|k| k.columns.iter().any(|c| c == key)) || key == "sample_id" {
                return Err(Error::input(
                    "--by",
                    key,
                    "is a sampled key (each sample has its own value): --by takes a grid axis (a list or range key)",
                ));
            }
        }
        let mut groups: Vec<(f64, Vec<usize>)> = Vec::new();
        let mut order: Vec<(f64, usize)> = (0..self.table.len())
            .map(|r| (self.table.num(col, r).unwrap_or(f64::NAN), r))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (x, r) in order {
            match groups.last_mut() {
                Some((g, rows)) if g.to_bits() == x.to_bits() => rows.push(r),
                _ => groups.push((x, vec![r])),
            }
        }
        Ok(groups)
    }
}

fn label(name: &str) -> String {
    crate::sweep::columns::label(name)
}

/// `gearsweep stats DIR --metric M [--exceed X] [--by KEY]`: the summary, and the figure
/// `DIR/stats_M.png` and `.svg` (quantile bands or exceedance probability over `by`; without
/// `by`, a histogram) when `figures`.
pub fn stats(
    dir: &Path,
    metric: &str,
    exceed: Option<f64>,
    by: Option<&str>,
    figures: bool,
) -> Result<StatsReport> {
    if let Some(x) = exceed.filter(|x| !x.is_finite()) {
        return Err(Error::input("--exceed", x, "must be a finite number"));
    }
    let run = open_run(dir)?;
    let y = run.metric(metric)?;
    if y.is_empty() {
        return Err(Error::input("DIR", dir.display(), "results has no rows"));
    }
    let all = Summary::of(&y, exceed);
    let by = match by {
        None => None,
        Some(key) => {
            let rows = run
                .groups(key)?
                .into_iter()
                .map(|(x, rows)| {
                    let v: Vec<f64> = rows.iter().map(|&r| y[r]).collect();
                    (x, Summary::of(&v, exceed))
                })
                .collect();
            Some((key.to_string(), rows))
        }
    };
    let mut report = StatsReport {
        metric: metric.into(),
        threshold: exceed,
        all,
        by,
        figures: vec![],
    };
    if figures {
        for ext in ["png", "svg"] {
            let path = dir.join(format!("stats_{metric}.{ext}"));
            let mlabel = label(metric);
            match &report.by {
                None => {
                    let finite: Vec<f64> = y.iter().copied().filter(|v| v.is_finite()).collect();
                    let title = format!(
                        "{mlabel}: {} points (diverged {}), mean {:.4}, sd {:.4}",
                        report.all.n, report.all.diverged, report.all.mean, report.all.sd
                    );
                    stats_plot::draw_histogram(
                        &path,
                        &stats_plot::Histogram {
                            title: &title,
                            x_label: &mlabel,
                            values: &finite,
                            threshold: exceed,
                        },
                    )?;
                }
                Some((key, rows)) => {
                    let points: Vec<stats_plot::BandPoint> = rows
                        .iter()
                        .map(|(x, s)| match s.exceed {
                            Some((p, ci)) => stats_plot::BandPoint {
                                x: *x,
                                mid: p,
                                inner: ci,
                                outer: ci,
                            },
                            None => stats_plot::BandPoint {
                                x: *x,
                                mid: s.quantiles[2],
                                inner: [s.quantiles[1], s.quantiles[3]],
                                outer: [s.quantiles[0], s.quantiles[4]],
                            },
                        })
                        .collect();
                    let (title, y_label) = match exceed {
                        Some(t) => (
                            format!("P({metric} > {t}) over {key}"),
                            format!("P({metric} > {t})"),
                        ),
                        None => (format!("{mlabel} quantiles over {key}"), mlabel.clone()),
                    };
                    stats_plot::draw_bands(
                        &path,
                        &stats_plot::Bands {
                            title: &title,
                            x_label: &label(key),
                            y_label: &y_label,
                            points: &points,
                            exceedance: exceed.is_some(),
                        },
                    )?;
                }
            }
            report.figures.push(path);
        }
    }
    Ok(report)
}

/// One value of a `--by` axis: the value, the base rows used and the indices there.
pub type IndicesAt = (f64, usize, Vec<Index>);

/// The Saltelli evaluations of a metric: f(A), f(B) and f(AB_i) per base row.
type SaltelliColumns = (Vec<f64>, Vec<f64>, Vec<Vec<f64>>);

/// The result of `sensitivity`.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivityReport {
    /// The metric.
    pub metric: String,
    /// Base samples N of the Saltelli design.
    pub n_base: usize,
    /// The sampled keys, in design order.
    pub keys: Vec<String>,
    /// Without `by`: the base rows used (those with every evaluation finite) and the indices.
    pub all: Option<(usize, Vec<Index>)>,
    /// The `--by` axis and, per value, the rows used and the indices.
    pub by: Option<(String, Vec<IndicesAt>)>,
    /// The figures written.
    pub figures: Vec<PathBuf>,
}

fn indices_json(keys: &[String], idx: &[Index]) -> Value {
    let num = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
    Value::Object(
        keys.iter()
            .zip(idx)
            .map(|(k, i)| {
                (
                    k.clone(),
                    json!({
                        "first": num(i.first),
                        "total": num(i.total),
                        "first_ci": [num(i.first_ci[0]), num(i.first_ci[1])],
                        "total_ci": [num(i.total_ci[0]), num(i.total_ci[1])],
                    }),
                )
            })
            .collect(),
    )
}

impl SensitivityReport {
    /// The JSON form: `metric`, `n_base`, `indices` {key: {`first`, `total`, `first_ci`,
    /// `total_ci`}} (with `--by`: `by`, a list of {axis value, `n_used`, `indices`}).
    pub fn json(&self) -> Value {
        let mut m = Map::new();
        m.insert("metric".into(), json!(self.metric));
        m.insert("n_base".into(), json!(self.n_base));
        m.insert("keys".into(), json!(self.keys));
        if let Some((used, idx)) = &self.all {
            m.insert("n_used".into(), json!(used));
            m.insert("indices".into(), indices_json(&self.keys, idx));
        }
        if let Some((key, rows)) = &self.by {
            m.insert("by_key".into(), json!(key));
            m.insert(
                "by".into(),
                Value::Array(
                    rows.iter()
                        .map(|(x, used, idx)| {
                            json!({ key.clone(): x, "n_used": used, "indices": indices_json(&self.keys, idx) })
                        })
                        .collect(),
                ),
            );
        }
        m.insert(
            "figures".into(),
            json!(self
                .figures
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()),
        );
        Value::Object(m)
    }
}

/// The seed of the bootstrap resampling (fixed: the same run gives the same intervals).
pub const BOOTSTRAP_SEED: u64 = 0x5eed;

/// The Saltelli blocks of rows `rows`: `fa`, `fb`, `fab[i]` by base index, keeping only the
/// base indices whose k + 2 evaluations are all present and finite.
fn blocks(
    sample: &[f64],
    y: &[f64],
    rows: &[usize],
    n: usize,
    k: usize,
    others: &[String],
) -> Result<SaltelliColumns> {
    let mut by_sample = vec![f64::NAN; n * (k + 2)];
    let mut seen = vec![false; n * (k + 2)];
    for &r in rows {
        let s = sample[r];
        if !(s >= 0.0 && (s as usize) < by_sample.len()) {
            return Err(Error::input(
                "sample_id",
                s,
                format!("outside the design's {} samples", n * (k + 2)),
            ));
        }
        let s = s as usize;
        if seen[s] {
            return Err(Error::input(
                "--by",
                if others.is_empty() { "(none)".to_string() } else { others.join(", ") },
                format!(
                    "sample {s} has several rows: the run has grid axes with several values ({}); choose one with --by (the rest must be single-valued)",
                    if others.is_empty() { "direction".to_string() } else { others.join(", ") }
                ),
            ));
        }
        seen[s] = true;
        by_sample[s] = y[r];
    }
    let keep: Vec<usize> = (0..n)
        .filter(|&j| (0..k + 2).all(|b| by_sample[b * n + j].is_finite()))
        .collect();
    let col = |b: usize| {
        keep.iter()
            .map(|&j| by_sample[b * n + j])
            .collect::<Vec<f64>>()
    };
    Ok((col(0), col(1), (0..k).map(|i| col(2 + i)).collect()))
}

/// `gearsweep sensitivity DIR --metric M [--by KEY]` on a `saltelli` run: first-order
/// (Saltelli 2010) and total (Jansen 1999) Sobol indices of each sampled key with bootstrap
/// 95 % intervals; the chart `DIR/sensitivity_M.png` and `.svg` when `figures`.
pub fn sensitivity(
    dir: &Path,
    metric: &str,
    by: Option<&str>,
    figures: bool,
) -> Result<SensitivityReport> {
    let run = open_run(dir)?;
    let design = run.design().filter(|d| d.method == Method::Saltelli).ok_or_else(|| {
        Error::input(
            "DIR",
            dir.display(),
            "is not a saltelli run: sensitivity indices need [sweep] method = \"saltelli\" (its run.json records the design)",
        )
    })?;
    let y = run.metric(metric)?;
    let sid = run
        .table
        .index("sample_id")
        .ok_or_else(|| Error::input("DIR", dir.display(), "results has no sample_id column"))?;
    let sample: Vec<f64> = (0..run.table.len())
        .map(|r| run.table.num(sid, r).unwrap_or(f64::NAN))
        .collect();
    let (n, k) = (design.samples, design.keys.len());
    let keys: Vec<String> = design.keys.iter().map(|k| k.key.clone()).collect();
    let varying = run.varying_grid_columns();
    let compute = |rows: &[usize], others: &[String]| -> Result<(usize, Vec<Index>)> {
        let (fa, fb, fab) = blocks(&sample, &y, rows, n, k, others)?;
        if fa.len() < 2 {
            return Err(Error::input(
                "--metric",
                metric,
                format!(
                    "fewer than 2 base samples have every evaluation finite ({} of {n})",
                    fa.len()
                ),
            ));
        }
        Ok((fa.len(), sobol_indices(&fa, &fb, &fab, BOOTSTRAP_SEED)))
    };
    let mut report = SensitivityReport {
        metric: metric.into(),
        n_base: n,
        keys: keys.clone(),
        all: None,
        by: None,
        figures: vec![],
    };
    match by {
        None => {
            let rows: Vec<usize> = (0..run.table.len()).collect();
            report.all = Some(compute(&rows, &varying)?);
        }
        Some(key) => {
            let others: Vec<String> = varying.iter().filter(|c| *c != key).cloned().collect();
            let mut out = Vec::new();
            for (x, rows) in run.groups(key)? {
                let (used, idx) = compute(&rows, &others)?;
                out.push((x, used, idx));
            }
            report.by = Some((key.to_string(), out));
        }
    }
    if figures {
        let pair = |i: &Index| ((i.first, i.first_ci), (i.total, i.total_ci));
        let (xs, first, total): (Vec<f64>, Vec<Vec<_>>, Vec<Vec<_>>) =
            match (&report.all, &report.by) {
                (Some((_, idx)), _) => (
                    vec![],
                    vec![idx.iter().map(|i| pair(i).0).collect()],
                    vec![idx.iter().map(|i| pair(i).1).collect()],
                ),
                (None, Some((_, rows))) => (
                    rows.iter().map(|r| r.0).collect(),
                    rows.iter()
                        .map(|r| r.2.iter().map(|i| pair(i).0).collect())
                        .collect(),
                    rows.iter()
                        .map(|r| r.2.iter().map(|i| pair(i).1).collect())
                        .collect(),
                ),
                _ => unreachable!("one of the two"),
            };
        let by_label = by.map(label).unwrap_or_default();
        let title = match by {
            None => format!("Sobol indices of {} (N = {n})", label(metric)),
            Some(b) => format!("Sobol indices of {} over {b} (N = {n})", label(metric)),
        };
        for ext in ["png", "svg"] {
            let path = dir.join(format!("sensitivity_{metric}.{ext}"));
            // One --by value draws bars at that value.
            stats_plot::draw_indices(
                &path,
                &stats_plot::IndexChart {
                    title: &title,
                    keys: &keys,
                    x_label: &by_label,
                    xs: &xs,
                    first: &first,
                    total: &total,
                },
            )?;
            report.figures.push(path);
        }
    }
    Ok(report)
}
