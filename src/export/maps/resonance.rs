//! Resonance lines: where the mesh frequency is f_n, f_n/2 and f_n/3 on a speed axis, in data
//! coordinates (one polyline per connected run; a staircase where f_n varies along the other
//! axis).

use super::axis::Axis;
use super::grid::Grid;
use super::table::ResultsTable;

/// Columns that are speed axes (resonance lines are drawn on them).
pub const SPEED_COLUMNS: [&str; 4] = [
    "speed_ratio",
    "mesh_frequency_hz",
    "pinion_speed_rad_s",
    "pinion_speed_rpm",
];

/// The lines drawn: mesh frequency = f_n / k.
const ORDERS: [(f64, &str); 3] = [(1.0, "f_n"), (2.0, "f_n/2"), (3.0, "f_n/3")];

/// What the resonance lines need when the results do not carry it (no `speed_ratio`,
/// `mesh_frequency_hz` or `natural_frequency_hz` values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResonanceInfo {
    /// Natural frequency of the mesh f_n, Hz.
    pub natural_frequency_hz: f64,
    /// Pinion tooth count z1 (mesh frequency = z1 · pinion speed / 2π).
    pub pinion_teeth: u32,
}

/// A resonance line in data coordinates (one polyline per connected run).
#[derive(Debug, Clone)]
pub(super) struct ResLine {
    /// True: the speed axis is x (the line is vertical).
    pub on_x: bool,
    pub segments: Vec<Vec<(f64, f64)>>,
    pub label: String,
}

/// The resonance lines of a map whose cells hold the rows `grid.first`, on each speed axis.
pub(super) fn resonance_lines(
    t: &ResultsTable,
    grid: &Grid,
    x: &Axis,
    y: &Axis,
    info: Option<&ResonanceInfo>,
) -> Vec<ResLine> {
    let mut out = Vec::new();
    for on_x in [true, false] {
        let (speed, other) = if on_x { (x, y) } else { (y, x) };
        let Some(sc) = t.index(&speed.name) else {
            continue;
        };
        if !SPEED_COLUMNS.contains(&speed.name.as_str()) {
            continue;
        }
        let at_f_n = speed_at_f_n(t, grid, sc, speed, on_x, info);
        if at_f_n.iter().all(Option::is_none) {
            log::warn!(
                "map {}: no resonance lines (no speed_ratio, f_n or pinion teeth known)",
                speed.name
            );
            continue;
        }
        for (k, label) in ORDERS {
            let segments = line_segments(&at_f_n, other, speed, k);
            if segments.is_empty() {
                continue;
            }
            out.push(ResLine {
                on_x,
                segments: segments
                    .into_iter()
                    .map(|s| {
                        s.into_iter()
                            .map(|(sp, o)| if on_x { (sp, o) } else { (o, sp) })
                            .collect()
                    })
                    .collect(),
                label: label.to_string(),
            });
        }
    }
    out
}

/// For each value j of the other axis, the speed-axis value where Ω = f_mesh/f_n = 1: from the
/// rows of that line (their mean), else from [`ResonanceInfo`].
fn speed_at_f_n(
    t: &ResultsTable,
    grid: &Grid,
    speed_col: usize,
    speed: &Axis,
    on_x: bool,
    info: Option<&ResonanceInfo>,
) -> Vec<Option<f64>> {
    let n_other = if on_x { grid.ny() } else { grid.nx() };
    if speed.name == "speed_ratio" {
        return vec![Some(1.0); n_other];
    }
    let mut c: Vec<Option<f64>> = (0..n_other)
        .map(|j| mean_estimate(t, grid, speed_col, speed, on_x, j, info))
        .collect();
    if c.iter().all(Option::is_none) {
        let v = info.and_then(|i| speed_of_f_n(&speed.name, i));
        c.iter_mut().for_each(|x| *x = v);
    }
    c
}

/// The mean over the rows of line `j` of each row's estimate of the speed at Ω = 1.
fn mean_estimate(
    t: &ResultsTable,
    grid: &Grid,
    speed_col: usize,
    speed: &Axis,
    on_x: bool,
    j: usize,
    info: Option<&ResonanceInfo>,
) -> Option<f64> {
    let omega = t.index("speed_ratio");
    let (fm, fnat) = (
        t.index("mesh_frequency_hz"),
        t.index("natural_frequency_hz"),
    );
    let fixed_fn = info
        .map(|i| i.natural_frequency_hz)
        .filter(|f| f.is_finite() && *f > 0.0);
    let (mut sum, mut count) = (0.0, 0usize);
    for s in 0..speed.values.len() {
        let (i, jj) = if on_x { (s, j) } else { (j, s) };
        for r in grid.rows_of_cell(i, jj) {
            let sp = t.num(speed_col, r).unwrap_or(f64::NAN);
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
                sum += e;
                count += 1;
            }
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// The speed at f_mesh = f_n from f_n and z1 alone.
fn speed_of_f_n(speed: &str, i: &ResonanceInfo) -> Option<f64> {
    if i.natural_frequency_hz <= 0.0 {
        return None;
    }
    let f = i.natural_frequency_hz;
    let z = f64::from(i.pinion_teeth);
    match speed {
        "mesh_frequency_hz" => Some(f),
        "pinion_speed_rad_s" if z > 0.0 => Some(2.0 * std::f64::consts::PI * f / z),
        "pinion_speed_rpm" if z > 0.0 => Some(60.0 * f / z),
        _ => None,
    }
}

/// The polylines of the line at speed `at_f_n[j] / k`, as (speed, other) points: one vertical
/// run when the speed is the same on every line (within 1e-4), else a staircase over the cells of
/// the other axis, broken where the line leaves the speed range.
fn line_segments(
    at_f_n: &[Option<f64>],
    other: &Axis,
    speed: &Axis,
    k: f64,
) -> Vec<Vec<(f64, f64)>> {
    let steps: Vec<(Option<f64>, f64, f64)> = if is_constant(at_f_n) {
        let o = other.range();
        let v = at_f_n.iter().flatten().next().copied();
        vec![(v, o.start, o.end)]
    } else {
        at_f_n
            .iter()
            .enumerate()
            .map(|(j, v)| (*v, other.edges[j], other.edges[j + 1]))
            .collect()
    };
    let r = speed.range();
    let (lo, hi) = (r.start.min(r.end), r.end.max(r.start));
    let mut segments: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (v, a, b) in steps {
        match v.map(|v| v / k).filter(|s| *s >= lo && *s <= hi) {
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
    segments
}

/// Whether every known value equals the first within 1e-6 relative (or 1e-4 of the first).
fn is_constant(at_f_n: &[Option<f64>]) -> bool {
    let known: Vec<f64> = at_f_n.iter().flatten().copied().collect();
    known.iter().all(|&v| {
        v == known[0]
            || (v - known[0]).abs() <= 1e-6 * v.abs().max(known[0].abs())
            || (v - known[0]).abs() <= 1e-4 * known[0]
    })
}
