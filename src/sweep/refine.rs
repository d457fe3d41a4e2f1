//! Adaptive refinement of a 2-D map (`[sweep.refine]`): start from the grid the two axes'
//! ranges give, subdivide the cells whose corner points differ (in a categorical metric such as
//! `regime`, or a numeric one by more than `tolerance`) level by level, and evaluate only the
//! new points (each flagged cell's edge midpoints and centre; shared points once).
//!
//! ```toml
//! [sweep]
//! speed_ratio = { from = 0.3, to = 1.5, steps = 25 }   # the coarse grid
//! backlash_um = { from = 0.05, to = 50, steps = 13, scale = "log" }
//! [sweep.refine]
//! axes = ["speed_ratio", "backlash_um"]
//! on = "regime"        # or a numeric metric with `tolerance = t`
//! levels = 2           # finest grid: (steps − 1) · 2^levels + 1 per axis
//! ```
//!
//! The plan is the finest grid (point ids are fine-grid ids); results.csv holds the evaluated
//! points in point-id order with a `refine_level` column; `results_fine.csv` is the whole finest
//! grid, each fine point taking the row of the nearest corner of the smallest evaluated cell
//! that covers it (its own row when it was evaluated), and the maps are drawn from it, so a map
//! has the finest grid's shape. Cells whose corners agree are not refined: a feature thinner
//! than a coarse cell between agreeing corners is not seen. Continuation, shards and `--resume`
//! are refused with a refined map (each level depends on the previous one's results).

use super::output::{self, columns, csv_bytes};
use super::plan::Plan;
use super::run::{RunOptions, RunSummary};
use crate::error::{Error, Result};
use crate::integrators::{Batch, Control, Engine};
use std::collections::{BTreeMap, HashMap};
use std::time::Instant;

/// The `[sweep.refine]` table.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RefineSpec {
    /// The two refined axes, as written.
    pub axes: [String; 2],
    /// The metric compared at a cell's corners.
    pub on: String,
    /// Numeric metrics: refine where corners differ by more than this.
    pub tolerance: Option<f64>,
    /// Subdivision levels.
    pub levels: u32,
    /// Coarse steps of the two axes (as written).
    pub coarse_steps: [usize; 2],
}

/// The `refine_level` column: the level at which a point was first evaluated (0: the coarse grid).
pub const REFINE_LEVEL: &str = "refine_level";

/// The most levels.
pub const MAX_LEVELS: u32 = 10;

fn bad(key: &str, value: impl std::fmt::Display, rule: impl Into<String>) -> Error {
    Error::input(format!("sweep.refine.{key}"), value, rule)
}

/// Parses `[sweep.refine]` (the axes are checked against the sweep's axes by the caller).
pub fn parse(v: &toml::Value) -> Result<(RefineSpec, u32)> {
    let t = v
        .as_table()
        .ok_or_else(|| Error::input("sweep.refine", v, "must be a table"))?;
    for k in t.keys() {
        if !["axes", "on", "tolerance", "levels"].contains(&k.as_str()) {
            return Err(bad(
                k,
                &t[k],
                "unknown field (expected axes, on, tolerance, levels)",
            ));
        }
    }
    let axes = t
        .get("axes")
        .and_then(|a| a.as_array())
        .filter(|a| a.len() == 2 && a.iter().all(|x| x.is_str()))
        .ok_or_else(|| {
            bad(
                "axes",
                t.get("axes").map_or("(missing)".into(), |a| a.to_string()),
                "give two axis names, e.g. [\"speed_ratio\", \"backlash_um\"]",
            )
        })?;
    let axes = [
        axes[0].as_str().unwrap_or("").to_string(),
        axes[1].as_str().unwrap_or("").to_string(),
    ];
    if axes[0] == axes[1] {
        return Err(bad("axes", &axes[0], "the two refined axes must differ"));
    }
    let on = t
        .get("on")
        .and_then(|x| x.as_str())
        .ok_or_else(|| {
            bad(
                "on",
                t.get("on").map_or("(missing)".into(), |a| a.to_string()),
                "give the metric to compare, e.g. \"regime\" or \"dynamic_factor\"",
            )
        })?
        .to_string();
    let m = crate::model::metric(&on)
        .ok_or_else(|| bad("on", &on, "is not a metric column of results.csv"))?;
    let categorical = matches!(
        m.info.kind,
        crate::model::columns::ColumnKind::Categorical(_)
    );
    let tolerance = match t.get("tolerance") {
        None => None,
        Some(x) => Some(
            x.as_float()
                .or(x.as_integer().map(|i| i as f64))
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or_else(|| bad("tolerance", x, "must be a number > 0"))?,
        ),
    };
    if categorical && tolerance.is_some() {
        return Err(bad("tolerance", tolerance.unwrap_or(0.0), format!("`{on}` is categorical: cells are refined where its corners differ; remove tolerance")));
    }
    if !categorical && tolerance.is_none() {
        return Err(bad("tolerance", "(missing)", format!("`{on}` is numeric: give tolerance = t (refine where corner values differ by more than t)")));
    }
    let levels = t
        .get("levels")
        .and_then(|x| x.as_integer())
        .filter(|l| (1..=MAX_LEVELS as i64).contains(l))
        .ok_or_else(|| {
            bad(
                "levels",
                t.get("levels")
                    .map_or("(missing)".into(), |a| a.to_string()),
                format!("must be an integer 1..={MAX_LEVELS}"),
            )
        })? as u32;
    Ok((
        RefineSpec {
            axes,
            on,
            tolerance,
            levels,
            coarse_steps: [0, 0],
        },
        levels,
    ))
}

/// A cell of the map: the lower corner (fine indices of the two axes), its size in fine steps,
/// and the other axes' combination.
#[derive(Debug, Clone, Copy)]
struct Cell {
    other: usize,
    i: usize,
    j: usize,
    s: usize,
}

struct Grid<'a> {
    plan: &'a Plan,
    ax: usize,
    ay: usize,
    nx: usize,
    ny: usize,
    others: Vec<usize>,
}

impl Grid<'_> {
    /// The point id of (other combination, i, j): mixed radix over the plan's axes.
    fn point(&self, other: usize, i: usize, j: usize) -> usize {
        let mut idx = vec![0usize; self.plan.axes.len()];
        let mut o = other;
        for &k in self.others.iter().rev() {
            let n = self.plan.axes[k].values.len();
            idx[k] = o % n;
            o /= n;
        }
        idx[self.ax] = i;
        idx[self.ay] = j;
        let mut p = 0usize;
        for (k, a) in self.plan.axes.iter().enumerate() {
            p = p * a.values.len() + idx[k];
        }
        p
    }
}

/// The evaluated rows by point id: (level, CSV cells).
type Rows = BTreeMap<usize, (u32, Vec<String>)>;

fn evaluate(
    plan: &Plan,
    points: &[usize],
    level: u32,
    engine: &mut dyn Engine,
    ctl: &Control,
    rows: &mut Rows,
) -> Result<u64> {
    let mut steps = 0u64;
    let mut tables = plan.tables.clone();
    for chunk in points.chunks(plan.chunk_lanes.max(1)) {
        if ctl
            .cancel
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::SeqCst))
        {
            return Err(Error::Cancelled);
        }
        let lanes: Vec<_> = chunk.iter().map(|&p| plan.lane(p)).collect();
        let systems = plan.systems(chunk, &lanes);
        let batch = Batch {
            schedule: plan.schedule,
            tables: std::mem::take(&mut tables),
            lanes,
            systems,
            groups: plan.file.metrics,
        };
        let out = engine.run_systems(&batch, ctl);
        tables = batch.tables;
        let (states, sys) = out?;
        for (k, &p) in chunk.iter().enumerate() {
            let row = output::row(plan, p, None, &batch.lanes[k], &states[k], sys.get(k));
            rows.insert(p, (level, row));
        }
        steps += chunk.len() as u64 * plan.schedule.total_steps();
    }
    Ok(steps)
}

/// What a refinement level did.
#[derive(Debug, Clone, serde::Serialize)]
struct LevelJson {
    level: u32,
    cells: usize,
    flagged: usize,
    new_points: usize,
}

/// Runs a refined sweep into `opts.out` (see the module docs).
pub fn run(
    plan: &Plan,
    engine: &mut dyn Engine,
    opts: &RunOptions,
    plan_s: f64,
    spec: &RefineSpec,
) -> Result<RunSummary> {
    let t0 = Instant::now();
    if opts.shard.1 > 1 {
        return Err(Error::input(
            "--shard",
            format!("{}/{}", opts.shard.0, opts.shard.1),
            "a refined map ([sweep.refine]) runs level by level in one process: no shards",
        ));
    }
    if opts.resume {
        return Err(Error::input(
            "--resume",
            "",
            "a refined map ([sweep.refine]) is not resumable: run it again",
        ));
    }
    let dir = &opts.out;
    let mut header = columns(plan);
    header.push(REFINE_LEVEL.into());
    let find = |w: &str| {
        plan.axes
            .iter()
            .position(|a| a.written == w)
            .expect("checked by the spec")
    };
    let (ax, ay) = (find(&spec.axes[0]), find(&spec.axes[1]));
    let others: Vec<usize> = (0..plan.axes.len())
        .filter(|&k| k != ax && k != ay)
        .collect();
    let n_other: usize = others.iter().map(|&k| plan.axes[k].values.len()).product();
    let g = Grid {
        plan,
        ax,
        ay,
        nx: plan.axes[ax].values.len(),
        ny: plan.axes[ay].values.len(),
        others,
    };
    let s0 = 1usize << spec.levels;
    let mcol = header
        .iter()
        .position(|c| *c == spec.on)
        .ok_or_else(|| bad("on", &spec.on, "not a column of this sweep's results"))?;
    let ctl = Control {
        progress: None,
        cancel: opts.cancel,
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut rows: Rows = BTreeMap::new();
    let t_int = Instant::now();
    // Level 0: the coarse grid.
    let mut pts = Vec::new();
    let mut cells = Vec::new();
    for other in 0..n_other {
        for i in (0..g.nx).step_by(s0) {
            for j in (0..g.ny).step_by(s0) {
                pts.push(g.point(other, i, j));
                if i + s0 < g.nx && j + s0 < g.ny {
                    cells.push(Cell { other, i, j, s: s0 });
                }
            }
        }
    }
    let mut lane_steps = evaluate(plan, &pts, 0, engine, &ctl, &mut rows)?;
    let mut levels = vec![LevelJson {
        level: 0,
        cells: cells.len(),
        flagged: 0,
        new_points: pts.len(),
    }];
    let differ = |ps: &[usize], rows: &Rows| -> bool {
        let cells: Vec<&str> = ps.iter().map(|p| rows[p].1[mcol].as_str()).collect();
        match spec.tolerance {
            None => cells.iter().any(|c| *c != cells[0]),
            Some(t) => {
                let v: Vec<f64> = cells
                    .iter()
                    .map(|c| c.parse().unwrap_or(f64::NAN))
                    .collect();
                if v.iter().any(|x| x.is_nan()) {
                    return !v.iter().all(|x| x.is_nan());
                }
                let (lo, hi) = v
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                        (a.min(x), b.max(x))
                    });
                hi - lo > t
            }
        }
    };
    let mut finals: Vec<Cell> = Vec::new();
    for level in 1..=spec.levels {
        let mut next = Vec::new();
        let mut new_pts: Vec<usize> = Vec::new();
        let mut flagged = 0;
        for c in &cells {
            let s = c.s;
            let corners = [
                g.point(c.other, c.i, c.j),
                g.point(c.other, c.i + s, c.j),
                g.point(c.other, c.i, c.j + s),
                g.point(c.other, c.i + s, c.j + s),
            ];
            if !differ(&corners, &rows) {
                finals.push(*c);
                continue;
            }
            flagged += 1;
            let h = s / 2;
            for (di, dj) in [(0, 0), (h, 0), (0, h), (h, h)] {
                next.push(Cell {
                    other: c.other,
                    i: c.i + di,
                    j: c.j + dj,
                    s: h,
                });
            }
            for (di, dj) in [(h, 0), (0, h), (h, h), (s, h), (h, s)] {
                let p = g.point(c.other, c.i + di, c.j + dj);
                if !rows.contains_key(&p) && !new_pts.contains(&p) {
                    new_pts.push(p);
                }
            }
        }
        new_pts.sort_unstable();
        new_pts.dedup();
        lane_steps += evaluate(plan, &new_pts, level, engine, &ctl, &mut rows)?;
        levels.push(LevelJson {
            level,
            cells: cells.len(),
            flagged,
            new_points: new_pts.len(),
        });
        cells = next;
    }
    finals.extend(cells);
    let integrate_s = t_int.elapsed().as_secs_f64();
    // The finest grid: each fine point from the nearest corner of its covering cell.
    let mut source: HashMap<usize, usize> = HashMap::new();
    for c in &finals {
        for di in 0..=c.s {
            for dj in 0..=c.s {
                let p = g.point(c.other, c.i + di, c.j + dj);
                if rows.contains_key(&p) {
                    source.insert(p, p);
                    continue;
                }
                let ci = if 2 * di <= c.s { 0 } else { c.s };
                let cj = if 2 * dj <= c.s { 0 } else { c.s };
                source
                    .entry(p)
                    .or_insert_with(|| g.point(c.other, c.i + ci, c.j + cj));
            }
        }
    }
    let ycols: Vec<usize> = [ax, ay]
        .iter()
        .flat_map(|&k| plan.axes[k].columns.iter())
        .filter_map(|c| header.iter().position(|h| h == c.name))
        .collect();
    let fine: Vec<Vec<String>> = (0..plan.points)
        .map(|p| {
            let q = source.get(&p).copied().unwrap_or(p);
            let (lvl, r) = &rows[&q];
            let mut r = r.clone();
            if q != p {
                // The fine point's own coordinates and id; the covering point's response.
                let idx = plan.indices(p);
                let own: Vec<String> = [ax, ay]
                    .iter()
                    .flat_map(|&k| plan.axes[k].values[idx[k]].cells())
                    .collect();
                for (&c, v) in ycols.iter().zip(own) {
                    r[c] = v;
                }
                r[0] = p.to_string();
            }
            r.push(lvl.to_string());
            r
        })
        .collect();
    let evaluated: Vec<Vec<String>> = rows
        .values()
        .map(|(l, r)| {
            let mut r = r.clone();
            r.push(l.to_string());
            r
        })
        .collect();
    let conv = header.iter().position(|c| c == "converged");
    let diverged = evaluated
        .iter()
        .filter(|r| conv.is_some_and(|c| r[c] == "false"))
        .count();
    let results = dir.join("results.csv");
    crate::io::write_atomic(&results, &csv_bytes(&header, &evaluated)?)?;
    let fine_path = dir.join("results_fine.csv");
    crate::io::write_atomic(&fine_path, &csv_bytes(&header, &fine)?)?;
    let run_json = serde_json::json!({
        "gearsweep_version": env!("CARGO_PKG_VERSION"),
        "file": plan.file.path,
        "input_sha256": plan.file.input_sha256,
        "plan_sha256": plan.plan_sha256,
        "sets": plan.file.sets,
        "sweep": { "axes": plan.axes, "continuation": plan.continuation, "refine": spec },
        "backend": opts.backend,
        "engine": opts.backend_note,
        "refine": {
            "points_run": evaluated.len(),
            "fine_points": plan.points,
            "fraction_run": evaluated.len() as f64 / plan.points as f64,
            "levels": levels,
        },
        "rows": evaluated.len(),
        "diverged_rows": diverged,
        "lane_steps": lane_steps,
        "timings_s": { "plan": plan_s, "integrate": integrate_s, "maps": 0.0, "total": plan_s + t0.elapsed().as_secs_f64() },
    });
    let text = serde_json::to_string_pretty(&run_json).map_err(|e| Error::Other(e.to_string()))?;
    crate::io::write_atomic(&dir.join("run.json"), text.as_bytes())?;
    Ok(RunSummary {
        results,
        rows: evaluated.len(),
        diverged,
        chunks_run: 0,
        chunks_reused: 0,
        rejected: vec![],
        lane_steps,
        integrate_s,
        total_s: t0.elapsed().as_secs_f64(),
        figures_due: true,
        figures_table: fine_path,
        scratch: None,
    })
}
