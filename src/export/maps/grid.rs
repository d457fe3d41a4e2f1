//! Grid building: which rows a map uses (filters), which cell each row falls in (x, y and, for a
//! hysteresis map, the direction), the check that no cell holds two different rows, and the
//! value of each cell.

use super::labels::{plot_column, Drawn};
use super::spec::MapSpec;
use super::table::{distinct_values, find_value, fmt_num, list_values, ResultsTable};
use super::HYSTERESIS_PREFIX;
use crate::error::{Error, Result};

/// A filter value given as a number selects the nearest value of the column within this relative
/// tolerance, so a value copied as printed (ticks show 6 significant digits) is accepted.
pub const FILTER_REL_TOL: f64 = 1e-4;

/// Row index meaning "no row".
const NONE: usize = usize::MAX;

/// The metric as named: a column, or the up/down difference of one.
#[derive(Debug, Clone)]
pub(super) struct Metric {
    /// `hysteresis:<column>`.
    pub hysteresis: bool,
    /// The column.
    pub name: String,
}

impl Metric {
    pub fn parse(metric: &str) -> Self {
        match metric.strip_prefix(HYSTERESIS_PREFIX) {
            Some(m) => Metric {
                hysteresis: true,
                name: m.trim().to_string(),
            },
            None => Metric {
                hysteresis: false,
                name: metric.trim().to_string(),
            },
        }
    }
}

/// The table columns a map reads.
#[derive(Debug, Clone, Copy)]
pub(super) struct Columns {
    pub x: usize,
    pub y: usize,
    pub metric: usize,
    pub direction: Option<usize>,
}

impl Columns {
    /// Looks up x, y and the metric; x and y must differ and be numeric.
    pub fn resolve(t: &ResultsTable, spec: &MapSpec, metric: &Metric) -> Result<Self> {
        let x = t.require("map.x", &spec.x)?;
        let y = t.require("map.y", &spec.y)?;
        let m = t.require("map.metric", &metric.name)?;
        if x == y {
            return Err(Error::input(
                "map.y",
                &spec.y,
                "must differ from the x column",
            ));
        }
        for (field, c, name) in [("map.x", x, &spec.x), ("map.y", y, &spec.y)] {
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
        Ok(Columns {
            x,
            y,
            metric: m,
            direction: t.index("direction"),
        })
    }
}

/// Whether the metric is drawn as categories: by its column's kind, or because it holds text.
pub(super) fn is_categorical(t: &ResultsTable, cols: &Columns, metric: &Metric) -> bool {
    plot_column(&metric.name).kind == Drawn::Categorical || !t.is_numeric(cols.metric)
}

// ---------------------------------------------------------------------------------------------
// Filters.

/// What a filter keeps.
#[derive(Debug, Clone)]
enum Target {
    /// Rows whose number is exactly this swept value.
    Num(f64),
    /// Rows whose text is this.
    Text(String),
}

/// One `COL=VALUE` filter, resolved against the table.
#[derive(Debug, Clone)]
struct Filter<'a> {
    col: usize,
    name: &'a str,
    /// As written.
    value: &'a str,
    target: Target,
}

impl Filter<'_> {
    fn keeps(&self, t: &ResultsTable, r: usize) -> bool {
        match &self.target {
            Target::Num(v) => t.num(self.col, r) == Some(*v),
            Target::Text(s) => t.text(self.col, r) == *s,
        }
    }

    fn written(&self) -> String {
        format!("{}={}", self.name, self.value)
    }

    fn values_note(&self, t: &ResultsTable) -> String {
        format!(
            "`{}` takes the values {}",
            self.name,
            list_values(&t.distinct(self.col, 0..t.len()))
        )
    }
}

/// The rows that pass every filter of `spec`, and a note for each numeric filter value that was
/// not in the table exactly but near a value that is (which value it took).
pub(super) fn select_rows(
    t: &ResultsTable,
    spec: &MapSpec,
    metric: &Metric,
    cols: &Columns,
) -> Result<(Vec<usize>, Vec<String>)> {
    let mut filters = Vec::with_capacity(spec.filters.len());
    for (c, v) in &spec.filters {
        let col = t.require("map.where", c)?;
        if metric.hysteresis && Some(col) == cols.direction {
            return Err(Error::input(
                "map.where",
                format!("{c}={v}"),
                "a hysteresis map compares both directions; do not filter `direction`",
            ));
        }
        filters.push(Filter {
            col,
            name: c,
            value: v,
            target: Target::Text(v.clone()),
        });
    }
    let mut notes = Vec::new();
    for f in &mut filters {
        resolve_target(t, f, &mut notes)?;
    }
    let selected: Vec<usize> = (0..t.len())
        .filter(|&r| filters.iter().all(|f| f.keeps(t, r)))
        .collect();
    if selected.is_empty() && !filters.is_empty() {
        let value = filters
            .iter()
            .map(Filter::written)
            .collect::<Vec<_>>()
            .join(" ");
        let values: Vec<String> = filters.iter().map(|f| f.values_note(t)).collect();
        return Err(Error::input(
            "map.where",
            value,
            format!(
                "no row matches all the filters together; {}",
                values.join("; ")
            ),
        ));
    }
    if selected.is_empty() {
        return Err(Error::input(
            "map",
            t.source().display(),
            "the results table has no rows",
        ));
    }
    Ok((selected, notes))
}

/// A number on a numeric column selects the nearest value of the column, if it is within
/// [`FILTER_REL_TOL`]; anything else compares as text. A filter that keeps no row on its own is
/// an error that lists the column's values.
fn resolve_target(t: &ResultsTable, f: &mut Filter, notes: &mut Vec<String>) -> Result<()> {
    let numbers = f
        .value
        .parse::<f64>()
        .ok()
        .and_then(|v| Some((v, t.distinct_nums(f.col, 0..t.len())?)));
    let no_match = |f: &Filter| {
        Error::input(
            "map.where",
            f.written(),
            format!("no row matches this filter; {}", f.values_note(t)),
        )
    };
    match numbers {
        Some((want, values)) => {
            let Some(got) = nearest_within(&values, want, FILTER_REL_TOL) else {
                return Err(no_match(f));
            };
            if got != want {
                notes.push(format!(
                    "where {}: no row has exactly this value; took the nearest, {} = {}",
                    f.written(),
                    f.name,
                    fmt_num(got)
                ));
            }
            f.target = Target::Num(got);
        }
        None => {
            if !(0..t.len()).any(|r| f.keeps(t, r)) {
                return Err(no_match(f));
            }
        }
    }
    Ok(())
}

/// The value of sorted `values` nearest to `want`, if within `rel_tol` of it (relative to the
/// larger magnitude; near zero, to the column's largest magnitude times 1e-12).
pub(super) fn nearest_within(values: &[f64], want: f64, rel_tol: f64) -> Option<f64> {
    let scale = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let best = values
        .iter()
        .copied()
        .min_by(|a, b| (a - want).abs().total_cmp(&(b - want).abs()))?;
    let d = (best - want).abs();
    (d <= rel_tol * best.abs().max(want.abs()) || d <= 1e-12 * scale).then_some(best)
}

/// A hysteresis map needs a direction column with both branches among the selected rows.
pub(super) fn check_directions(
    t: &ResultsTable,
    spec: &MapSpec,
    cols: &Columns,
    selected: &[usize],
) -> Result<()> {
    let Some(dc) = cols.direction else {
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
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The grid of cells.

/// The cells of a map: the distinct x and y values and the row in each cell and slot (one slot
/// for a plain map; up and down for a hysteresis map).
#[derive(Debug, Clone)]
pub(super) struct Grid {
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub nslots: usize,
    /// `first[((j * nx) + i) * nslots + slot]`: the first row of cell (x_i, y_j), or [`NONE`].
    first: Vec<usize>,
    /// With `reduce`: every row of each cell and slot (same index as `first`).
    all: Option<(super::views_spec::Reduce, Vec<Vec<usize>>)>,
    /// With `reduce`: the swept columns that vary within some cell (the title names them).
    pub reduced_over: Vec<usize>,
}

impl Grid {
    /// Places the selected rows; errors out when a cell holds rows that differ in some column.
    pub fn build(
        t: &ResultsTable,
        spec: &MapSpec,
        cols: &Columns,
        selected: &[usize],
        hysteresis: bool,
    ) -> Result<Self> {
        let axis_values = |c: usize| {
            distinct_values(selected.iter().map(|&r| t.num(c, r).expect("numeric axis")))
        };
        let (xs, ys) = (axis_values(cols.x), axis_values(cols.y));
        if xs.is_empty() || ys.is_empty() {
            return Err(Error::input(
                "map",
                &spec.metric,
                "the selected rows have no numeric x or y values",
            ));
        }
        let nslots = if hysteresis { 2 } else { 1 };
        let n = xs.len() * ys.len() * nslots;
        let mut grid = Grid {
            first: vec![NONE; n],
            all: spec.reduce.map(|r| (r, vec![Vec::new(); n])),
            reduced_over: vec![],
            xs,
            ys,
            nslots,
        };
        let conflicts = grid.place(t, cols, selected, hysteresis);
        match &grid.all {
            None => check_conflicts(t, spec, &conflicts, selected, [cols.x, cols.y], hysteresis)?,
            Some((_, all)) => {
                let mut except = vec![cols.x, cols.y];
                if hysteresis {
                    except.extend(cols.direction);
                }
                for (c, _) in &spec.filters {
                    except.extend(t.index(c));
                }
                let swept: Vec<usize> = (0..t.columns().len())
                    .filter(|c| !except.contains(c))
                    .filter(|&c| {
                        crate::sweep::columns::is_swept_input(t.name(c)) || t.name(c) == "direction"
                    })
                    .collect();
                grid.reduced_over = super::views::varying_in_groups(
                    t,
                    &swept,
                    all.iter().filter(|g| !g.is_empty()),
                );
            }
        }
        Ok(grid)
    }

    pub fn nx(&self) -> usize {
        self.xs.len()
    }

    pub fn ny(&self) -> usize {
        self.ys.len()
    }

    /// The row of cell (x_i, y_j) in `slot` (0; a hysteresis map: 0 up, 1 down), if any.
    pub fn slot_row(&self, i: usize, j: usize, slot: usize) -> Option<usize> {
        let r = self.first[(j * self.nx() + i) * self.nslots + slot];
        (r != NONE).then_some(r)
    }

    /// The rows of cell (x_i, y_j), one per slot that has one.
    pub fn rows_of_cell(&self, i: usize, j: usize) -> impl Iterator<Item = usize> + '_ {
        let k = (j * self.nx() + i) * self.nslots;
        self.first[k..k + self.nslots]
            .iter()
            .copied()
            .filter(|&r| r != NONE)
    }

    /// Records the first row of each cell and slot; returns (first, other) pairs of rows that
    /// fall into an occupied slot (at most 10 000).
    fn place(
        &mut self,
        t: &ResultsTable,
        cols: &Columns,
        selected: &[usize],
        hysteresis: bool,
    ) -> Vec<(usize, usize)> {
        let slot_of = |r: usize| -> Option<usize> {
            if !hysteresis {
                return Some(0);
            }
            match t.text(cols.direction.expect("checked"), r).as_str() {
                "up" => Some(0),
                "down" => Some(1),
                _ => None,
            }
        };
        let nx = self.nx();
        let mut conflicts = Vec::new();
        for &r in selected {
            let (Some(s), Some(i), Some(j)) = (
                slot_of(r),
                find_value(&self.xs, t.num(cols.x, r).expect("numeric")),
                find_value(&self.ys, t.num(cols.y, r).expect("numeric")),
            ) else {
                continue;
            };
            let k = (j * nx + i) * self.nslots + s;
            if let Some((_, all)) = &mut self.all {
                all[k].push(r);
            }
            if self.first[k] == NONE {
                self.first[k] = r;
            } else if conflicts.len() < 10_000 {
                conflicts.push((self.first[k], r));
            }
        }
        conflicts
    }

    /// The value of every cell, row-major (`[j * nx + i]`): the metric of its row, or for a
    /// hysteresis map |up − down| (numbers) or `same`/`differs` (categories).
    pub fn values(
        &self,
        t: &ResultsTable,
        metric_col: usize,
        metric: &str,
        categorical: bool,
    ) -> Vec<Raw> {
        let conv_col = t.index("converged");
        let diverged =
            |r: usize| conv_col.is_some_and(|c| t.text(c, r).eq_ignore_ascii_case("false"));
        let raw = |r: usize| -> Raw {
            if r == NONE {
                Raw::NoData
            } else if diverged(r) {
                Raw::Diverged
            } else if categorical {
                let s = t.text(metric_col, r);
                if s.is_empty() {
                    Raw::Diverged
                } else {
                    Raw::Text(super::categories::category_key(metric, &s))
                }
            } else {
                match t.num(metric_col, r).expect("numeric") {
                    v if v.is_finite() => Raw::Num(v),
                    _ => Raw::Diverged,
                }
            }
        };
        if let Some((reduce, all)) = &self.all {
            // A cell's value is the reduction of its rows' values; a diverged row makes the
            // whole cell diverged (a reduction over the rest would hide it).
            let cell = |rows: &Vec<usize>| -> Raw {
                if rows.is_empty() {
                    return Raw::NoData;
                }
                let vals: Vec<Raw> = rows.iter().map(|&r| raw(r)).collect();
                if vals.contains(&Raw::Diverged) {
                    return Raw::Diverged;
                }
                let nums = vals.iter().filter_map(|v| match v {
                    Raw::Num(x) => Some(*x),
                    _ => None,
                });
                match reduce.apply(nums) {
                    Some(v) => Raw::Num(v),
                    None => vals[0].clone(),
                }
            };
            return all
                .chunks(self.nslots)
                .map(|slots| combine(slots.iter().map(cell).collect()))
                .collect();
        }
        self.first
            .chunks(self.nslots)
            .map(|slots| combine(slots.iter().map(|&r| raw(r)).collect()))
            .collect()
    }
}

/// A cell's value before categories are indexed.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Raw {
    NoData,
    Diverged,
    Num(f64),
    Text(String),
}

/// One value from the slots of a cell: missing or diverged if any slot is, else the only value,
/// or the up/down comparison.
fn combine(v: Vec<Raw>) -> Raw {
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
}

// ---------------------------------------------------------------------------------------------
// Conflicts.

/// Columns that are pure outputs of a simulation: they never count as an unfixed swept column
/// (unless nothing else explains why a cell holds several rows).
fn is_output_column(name: &str) -> bool {
    crate::sweep::columns::is_output_column(name)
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
    let culprits = varying_columns(t, conflicts, axes);
    if culprits.is_empty() {
        return Ok(()); // exact duplicates (e.g. a row written twice): one counts
    }
    let detail: Vec<String> = culprits
        .iter()
        .map(|&c| {
            format!(
                "`{}` ({})",
                t.name(c),
                list_values(&t.distinct(c, selected.iter().copied()))
            )
        })
        .collect();
    let example = t.name(culprits[0]);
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
    if !hysteresis && culprits.iter().any(|&c| t.name(c) == "direction") {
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

/// The columns (other than the axes and `point_id`) in which some conflicting pair of rows
/// differs: the input columns if any, else all of them.
fn varying_columns(t: &ResultsTable, conflicts: &[(usize, usize)], axes: [usize; 2]) -> Vec<usize> {
    let ncols = t.columns().len();
    let point_id = t.index("point_id");
    let mut differ = vec![false; ncols];
    for &(a, b) in conflicts {
        for (c, d) in differ.iter_mut().enumerate() {
            if !*d && !axes.contains(&c) && Some(c) != point_id && !t.same(c, a, b) {
                *d = true;
            }
        }
    }
    let inputs: Vec<usize> = (0..ncols)
        .filter(|&c| differ[c] && !is_output_column(t.name(c)))
        .collect();
    if inputs.is_empty() {
        (0..ncols).filter(|&c| differ[c]).collect()
    } else {
        inputs
    }
}
