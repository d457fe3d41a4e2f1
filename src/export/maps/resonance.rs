//! Resonance lines: where the mesh frequency is f_n, f_n/2 and f_n/3 on a speed axis, in data
//! coordinates (one polyline per connected run; a staircase where f_n varies along the other
//! axis), and, for a `[system]` plan, where it is each other mode's frequency f_i whose mesh
//! energy fraction reaches the threshold (at the f_n line's speed × f_i/f_n).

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

/// Relative tolerance within which the pairs of a plan share their mode ratios f_i/f_n (and
/// mesh energy fractions, absolute).
pub const MODE_RATIO_TOL: f64 = 1e-6;

/// What the resonance lines need when the results do not carry it (no `speed_ratio`,
/// `mesh_frequency_hz` or `natural_frequency_hz` values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResonanceInfo {
    /// Natural frequency of the mesh f_n, Hz.
    pub natural_frequency_hz: f64,
    /// Pinion tooth count z1 (mesh frequency = z1 · pinion speed / 2π).
    pub pinion_teeth: u32,
}

/// One elastic mode of a `[system]` plan, as the resonance lines use it.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeLine {
    /// f_i / f_n: the mode's frequency over the mesh-dominant mode's (1 for that one).
    pub ratio: f64,
    /// Fraction of the mode's strain energy in the mesh (0..=1).
    pub mesh_energy_fraction: f64,
    /// The mesh-dominant mode (f_n): drawn as the f_n, f_n/2, f_n/3 lines, whatever the threshold.
    pub dominant: bool,
    /// The line's label: `f₂ 4419 Hz (89 % mesh)`; for the dominant mode the f_n line's,
    /// `f_n = f₃ 8239 Hz (70 % mesh)`.
    pub label: String,
}

/// Everything the resonance lines take from a plan (or a run.json) besides the results:
/// [`ResonanceInfo`] and the plan's modes. `Resonance::default()` (no info, no modes) draws the
/// f_n family from the results' columns alone.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Resonance {
    /// f_n and z1, for results without `speed_ratio` (maps only).
    pub info: Option<ResonanceInfo>,
    /// The elastic modes of the plan's pairs, in increasing frequency; empty for an SDOF plan, or
    /// when the pairs do not share their mode ratios (see [`shared_modes`]).
    pub modes: Vec<ModeLine>,
}

impl Resonance {
    /// The f_n family only, with `info` as the fallback for placing it.
    pub fn new(info: Option<&ResonanceInfo>) -> Self {
        Resonance {
            info: info.copied(),
            modes: Vec::new(),
        }
    }
}

/// The modes every pair shares, as resonance lines: `pairs[p]` lists pair p's elastic modes as
/// (frequency Hz, mesh energy fraction) in increasing frequency; empty for an SDOF pair. The
/// mesh-dominant mode of a pair is the one with the largest fraction (as
/// `ModalAnalysis::mesh_dominant`), f_n its frequency. Every pair must have the same number of
/// modes, the same dominant one, the same ratios f_i/f_n (relative `MODE_RATIO_TOL`) and
/// fractions (absolute `MODE_RATIO_TOL`); `Err` says why not. Labels give the mode's number
/// (f₁ the lowest) and its mesh share, and its frequency in Hz where every pair has the same
/// (within the same tolerance). No pairs, or SDOF pairs only: `Ok(vec![])`.
pub fn shared_modes(pairs: &[Vec<(f64, f64)>]) -> Result<Vec<ModeLine>, String> {
    let Some(first) = pairs.first() else {
        return Ok(vec![]);
    };
    let dominant = |m: &[(f64, f64)]| {
        m.iter()
            .enumerate()
            .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
            .map(|(i, _)| i)
    };
    let close = |a: f64, b: f64| (a - b).abs() <= MODE_RATIO_TOL * a.abs().max(b.abs());
    let Some(d0) = dominant(first) else {
        return match pairs.iter().position(|p| !p.is_empty()) {
            None => Ok(vec![]),
            Some(p) => Err(format!("pair 1 has no [system] modes, pair {} has", p + 1)),
        };
    };
    let f_n = first[d0].0;
    let mut same_hz = true;
    for (p, m) in pairs.iter().enumerate().skip(1) {
        let why = || format!("pair {} has other modes than pair 1", p + 1);
        let d = dominant(m).ok_or_else(why)?;
        if m.len() != first.len() || d != d0 {
            return Err(why());
        }
        for (a, b) in first.iter().zip(m) {
            if !close(a.0 / f_n, b.0 / m[d].0) || (a.1 - b.1).abs() > MODE_RATIO_TOL {
                return Err(format!(
                    "pair {} has other mode ratios f_i/f_n or mesh energy fractions than pair 1",
                    p + 1
                ));
            }
            same_hz &= close(a.0, b.0);
        }
    }
    Ok(first
        .iter()
        .enumerate()
        .map(|(i, &(f, frac))| {
            let hz = if same_hz {
                format!(" {f:.0} Hz")
            } else {
                String::new()
            };
            let name = format!("f{}{hz} ({:.0} % mesh)", subscript(i + 1), 100.0 * frac);
            ModeLine {
                ratio: f / f_n,
                mesh_energy_fraction: frac,
                dominant: i == d0,
                label: if i == d0 {
                    format!("f_n = {name}")
                } else {
                    name
                },
            }
        })
        .collect())
}

/// `n` in subscript digits: 12 → `₁₂`.
fn subscript(n: usize) -> String {
    n.to_string()
        .chars()
        .map(|c| char::from_u32(0x2080 + c.to_digit(10).expect("digit")).expect("subscript"))
        .collect()
}

/// One line of the family: at the speed where Ω = 1, × `num` / `den`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Order {
    num: f64,
    den: f64,
    pub label: String,
    /// A mode other than the mesh-dominant one.
    pub mode: bool,
}

impl Order {
    /// The speed of this line when Ω = 1 is at `at_f_n`: the f_n family as `at_f_n / k` (the
    /// same arithmetic as before modes existed), a mode as `at_f_n · f_i/f_n`.
    fn speed(&self, at_f_n: f64) -> f64 {
        at_f_n * self.num / self.den
    }
}

/// The lines to draw: the f_n family (labelled `f_n`, or the dominant mode's label), then every
/// other mode whose mesh energy fraction is at least `threshold`.
pub(super) fn orders(res: &Resonance, threshold: f64) -> Vec<Order> {
    let dominant = res.modes.iter().find(|m| m.dominant);
    let mut out: Vec<Order> = ORDERS
        .iter()
        .map(|&(k, label)| Order {
            num: 1.0,
            den: k,
            label: match dominant {
                Some(d) if k == 1.0 => d.label.clone(),
                _ => label.to_string(),
            },
            mode: false,
        })
        .collect();
    out.extend(
        res.modes
            .iter()
            .filter(|m| !m.dominant && m.mesh_energy_fraction >= threshold)
            .map(|m| Order {
                num: m.ratio,
                den: 1.0,
                label: m.label.clone(),
                mode: true,
            }),
    );
    out
}

/// Checks a mode-energy threshold: a fraction in [0, 1]; `field` names the key in errors.
pub fn check_mode_energy_threshold(field: &str, v: f64) -> crate::error::Result<f64> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(crate::error::Error::input(
            field,
            v,
            "must be a fraction from 0 to 1 (the share of a mode's strain energy in the mesh \
             above which the mode gets a resonance line; default 0.10)",
        ))
    }
}

/// A resonance line in data coordinates (one polyline per connected run).
#[derive(Debug, Clone)]
pub(super) struct ResLine {
    /// True: the speed axis is x (the line is vertical).
    pub on_x: bool,
    pub segments: Vec<Vec<(f64, f64)>>,
    pub label: String,
}

/// The resonance lines of a map whose cells hold the rows `grid.first`, on each speed axis:
/// [`orders`] of `res` at `threshold`.
pub(super) fn resonance_lines(
    t: &ResultsTable,
    grid: &Grid,
    x: &Axis,
    y: &Axis,
    res: &Resonance,
    threshold: f64,
) -> Vec<ResLine> {
    let info = res.info.as_ref();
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
        for order in orders(res, threshold) {
            let segments = line_segments(&at_f_n, other, speed, &order);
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
                label: order.label,
            });
        }
    }
    out
}

/// A vertical resonance line of a curve: its x and label.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveMark {
    /// Position on the curve's x axis.
    pub x: f64,
    /// `f_n`, `f_n/2`, …, or the mode's label.
    pub label: String,
    /// A mode other than the mesh-dominant one.
    pub mode: bool,
}

/// The resonance lines of a curve over `rows` with `xname` on x, inside `x_range`: none when x
/// is not a speed axis. The speed at Ω = 1 is 1 on `speed_ratio`, else the mean of the rows'
/// estimates (as on maps), else from `res.info`. `Err` (a note for the user) when the rows'
/// estimates differ (f_n varies over the curve, e.g. several pairs) or none is known.
pub(super) fn curve_marks(
    t: &ResultsTable,
    rows: &[usize],
    xname: &str,
    res: &Resonance,
    threshold: f64,
    x_range: (f64, f64),
) -> Result<Vec<CurveMark>, String> {
    if !SPEED_COLUMNS.contains(&xname) {
        return Ok(vec![]);
    }
    let at_f_n = if xname == "speed_ratio" {
        Some(1.0)
    } else {
        let col = t.index(xname).expect("x column");
        let fixed_fn = fixed_f_n(res.info.as_ref());
        let est: Vec<Option<f64>> = rows
            .iter()
            .map(|&r| row_estimate(t, r, col, xname, fixed_fn))
            .collect();
        if !is_constant(&est) {
            return Err(format!(
                "no resonance lines: the {xname} where Ω = 1 differs between the curve's rows (f_n varies); draw it over speed_ratio to see them"
            ));
        }
        let known: Vec<f64> = est.into_iter().flatten().collect();
        if known.is_empty() {
            res.info.as_ref().and_then(|i| speed_of_f_n(xname, i))
        } else {
            Some(known.iter().sum::<f64>() / known.len() as f64)
        }
    };
    let Some(at_f_n) = at_f_n else {
        return Err(format!(
            "no resonance lines on {xname} (no speed_ratio, f_n or pinion teeth known)"
        ));
    };
    let (lo, hi) = (x_range.0.min(x_range.1), x_range.0.max(x_range.1));
    Ok(orders(res, threshold)
        .into_iter()
        .map(|o| CurveMark {
            x: o.speed(at_f_n),
            mode: o.mode,
            label: o.label,
        })
        .filter(|m| m.x >= lo && m.x <= hi)
        .collect())
}

/// Rows of labels that do not overlap: `spans[i]` is label i's (left, right) extent in pixels;
/// each label takes the lowest row (0 first) where it keeps `gap` pixels from every label
/// already there, in the order given.
pub(super) fn label_rows(spans: &[(i32, i32)], gap: i32) -> Vec<usize> {
    let mut rows: Vec<Vec<(i32, i32)>> = Vec::new();
    spans
        .iter()
        .map(|&(a, b)| {
            let free =
                |row: &Vec<(i32, i32)>| row.iter().all(|&(c, d)| b + gap <= c || d + gap <= a);
            let r = rows.iter().position(free).unwrap_or(rows.len());
            if r == rows.len() {
                rows.push(Vec::new());
            }
            rows[r].push((a, b));
            r
        })
        .collect()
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
    let fixed_fn = fixed_f_n(info);
    let (mut sum, mut count) = (0.0, 0usize);
    for s in 0..speed.values.len() {
        let (i, jj) = if on_x { (s, j) } else { (j, s) };
        for r in grid.rows_of_cell(i, jj) {
            if let Some(e) = row_estimate(t, r, speed_col, &speed.name, fixed_fn) {
                sum += e;
                count += 1;
            }
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// f_n of `info` when it is a positive number.
fn fixed_f_n(info: Option<&ResonanceInfo>) -> Option<f64> {
    info.map(|i| i.natural_frequency_hz)
        .filter(|f| f.is_finite() && *f > 0.0)
}

/// Row `r`'s estimate of the speed (column `speed_col`, named `speed`) at Ω = 1: speed / Ω, or
/// speed / f_mesh · f_n (preferred on the `mesh_frequency_hz` axis; f_n from the row, else
/// `fixed_fn`).
fn row_estimate(
    t: &ResultsTable,
    r: usize,
    speed_col: usize,
    speed: &str,
    fixed_fn: Option<f64>,
) -> Option<f64> {
    let omega = t.index("speed_ratio");
    let (fm, fnat) = (
        t.index("mesh_frequency_hz"),
        t.index("natural_frequency_hz"),
    );
    let sp = t.num(speed_col, r).unwrap_or(f64::NAN);
    let get = |c: Option<usize>| {
        c.and_then(|c| t.num(c, r))
            .filter(|v| v.is_finite() && *v > 0.0)
    };
    let est = match (get(omega), get(fm), get(fnat).or(fixed_fn)) {
        (Some(o), _, _) if speed != "mesh_frequency_hz" => Some(sp / o),
        (_, Some(f), Some(n)) => Some(sp / f * n),
        (Some(o), _, _) => Some(sp / o),
        _ => None,
    };
    est.filter(|e| e.is_finite() && *e > 0.0)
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

/// The polylines of the line `order` (at speed `at_f_n[j] / k`, or `at_f_n[j] · f_i/f_n`), as
/// (speed, other) points: one vertical
/// run when the speed is the same on every line (within 1e-4), else a staircase over the cells of
/// the other axis, broken where the line leaves the speed range.
fn line_segments(
    at_f_n: &[Option<f64>],
    other: &Axis,
    speed: &Axis,
    order: &Order,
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
        match v.map(|v| order.speed(v)).filter(|s| *s >= lo && *s <= hi) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_modes_label_and_compare_the_pairs() {
        // SDOF pairs: no modes.
        assert_eq!(shared_modes(&[vec![], vec![]]), Ok(vec![]));
        assert_eq!(shared_modes(&[]), Ok(vec![]));
        let a = vec![(1325.7, 0.11), (4419.2, 0.89)];
        let m = shared_modes(&[a.clone(), a.clone()]).unwrap();
        assert_eq!(m.len(), 2);
        assert!((m[0].ratio - 1325.7 / 4419.2).abs() < 1e-15 && !m[0].dominant);
        assert_eq!(m[0].label, "f₁ 1326 Hz (11 % mesh)");
        assert_eq!((m[1].ratio, m[1].dominant), (1.0, true));
        assert_eq!(m[1].label, "f_n = f₂ 4419 Hz (89 % mesh)");
        // Same ratios at other frequencies: the labels leave the Hz out.
        let b: Vec<(f64, f64)> = a.iter().map(|&(f, e)| (2.0 * f, e)).collect();
        let m = shared_modes(&[a.clone(), b]).unwrap();
        assert_eq!(m[0].label, "f₁ (11 % mesh)");
        // Other ratios, a missing [system], another mode count: not shared.
        let c = vec![(1000.0, 0.11), (4419.2, 0.89)];
        assert!(shared_modes(&[a.clone(), c])
            .unwrap_err()
            .contains("pair 2"));
        assert!(shared_modes(&[a.clone(), vec![]]).is_err());
        assert!(shared_modes(&[vec![], a.clone()]).is_err());
        assert!(shared_modes(&[a.clone(), a[..1].to_vec()]).is_err());
        assert_eq!(subscript(12), "₁₂");
    }

    #[test]
    fn orders_are_the_f_n_family_then_the_mesh_modes() {
        let sdof: Vec<(String, f64)> = orders(&Resonance::default(), 0.1)
            .into_iter()
            .map(|o| (o.label.clone(), o.speed(6.0)))
            .collect();
        assert_eq!(
            sdof,
            [
                ("f_n".into(), 6.0),
                ("f_n/2".into(), 3.0),
                ("f_n/3".into(), 2.0)
            ]
        );
        let res = Resonance {
            info: None,
            modes: shared_modes(&[vec![(300.0, 0.25), (600.0, 0.05), (1000.0, 0.7)]]).unwrap(),
        };
        let o = orders(&res, 0.1);
        assert_eq!(o.len(), 4);
        assert_eq!(o[0].label, "f_n = f₃ 1000 Hz (70 % mesh)");
        assert_eq!(
            (o[3].label.as_str(), o[3].mode),
            ("f₁ 300 Hz (25 % mesh)", true)
        );
        assert!((o[3].speed(1.0) - 0.3).abs() < 1e-15);
        assert_eq!(orders(&res, 0.01).len(), 5);
        // The dominant mode keeps its lines whatever the threshold.
        assert_eq!(orders(&res, 1.0).len(), 3);
    }

    #[test]
    fn label_rows_keep_labels_apart() {
        // 0 and 2 overlap, 1 clears both; 3 overlaps 0 and 2.
        let rows = label_rows(&[(0, 50), (100, 140), (40, 90), (45, 60)], 6);
        assert_eq!(rows, vec![0, 0, 1, 2]);
        assert_eq!(label_rows(&[(0, 10), (16, 20)], 6), vec![0, 0]);
        assert_eq!(label_rows(&[(0, 10), (15, 20)], 6), vec![0, 1]);
    }

    #[test]
    fn thresholds_are_fractions() {
        assert_eq!(check_mode_energy_threshold("k", 0.0).unwrap(), 0.0);
        assert_eq!(check_mode_energy_threshold("k", 1.0).unwrap(), 1.0);
        for bad in [1.5, -0.1, f64::NAN] {
            let e = check_mode_energy_threshold("out.k", bad)
                .unwrap_err()
                .to_string();
            assert!(e.contains("out.k") && e.contains("from 0 to 1"), "{e}");
        }
    }
}
