//! The `results.csv` layout, joined from the column registry: the run's own columns (declared
//! here), the swept inputs (declared with their keys in [`super::keys::SWEEPABLE`]) and the
//! metrics (declared in [`crate::model::METRICS`]). [`lookup`] finds any column's
//! description; [`header`] and [`ResultRow`] are the one place the column order is decided.
//!
//! Order: `point_id`, (`direction`), the swept inputs in grid order, `pinion_speed_rad_s` (when
//! the speed is not swept in rad/s), (`start_dte_um`, `start_dte_velocity_mm_s` with
//! continuation), (`stiffness_ripple`, a per-pair column, when the plan has a helical pair), the
//! metrics. Inputs that are also metrics (`speed_ratio`,
//! `natural_frequency_hz`) appear once, in the metric column.

use super::keys::{input_column, Role, SpeedKind, ValueKind};
use super::plan::{Direction, Plan};
use super::spec::{AxisValue, Continuation};
use crate::model::columns::{Cell, ColumnInfo, ColumnKind};
use crate::model::layout::{LaneParams, LaneState, SystemState};
use crate::model::{finalize, metric, Metrics};

/// `point_id`: the point's mixed-radix grid index.
pub const POINT_ID: ColumnInfo = ColumnInfo {
    name: "point_id",
    label: "point id",
    kind: ColumnKind::Integer,
    doc: "the point's index in the grid (structural axes slowest, speed fastest)",
};

/// `direction`: the continuation branch (`continuation = "both"` only).
pub const DIRECTION: ColumnInfo = ColumnInfo {
    name: "direction",
    label: "continuation direction",
    kind: ColumnKind::Categorical(&["up", "down"]),
    doc: "the branch of a continuation line: `up` or `down` in speed",
};

/// `pinion_speed_rad_s` when the speed is swept another way: the speed key's own column.
fn pinion_speed() -> &'static ColumnInfo {
    input_column("pinion_speed_rad_s").expect("the speed key is registered")
}

/// `start_dte_um`: x_d at the start of a continuation point (the previous point's end).
pub const START_DTE: ColumnInfo = ColumnInfo {
    name: "start_dte_um",
    label: "start DTE x_d [µm]",
    kind: ColumnKind::Number,
    doc: "x_d at the start of the point (continuation: the previous speed's final state)",
};

/// `start_dte_velocity_mm_s`: dx_d/dt at the start of a continuation point.
pub const START_VELOCITY: ColumnInfo = ColumnInfo {
    name: "start_dte_velocity_mm_s",
    label: "start DTE velocity [mm/s]",
    kind: ColumnKind::Number,
    doc: "dx_d/dt at the start of the point (continuation)",
};

/// `static_te_pp_um`: peak-to-peak of the loaded (quasi-static) TE at the point's load.
pub const STATIC_TE_PP: ColumnInfo = ColumnInfo {
    name: "static_te_pp_um",
    label: "loaded TE pp [µm]",
    kind: ColumnKind::Number,
    doc: "peak-to-peak of the loaded (quasi-static) transmission error at the point's load, with \
          the pair's profile relief (computed once per distinct pair and load; sweeps with a \
          `[modification]` only)",
};

/// `static_te_mean_um`: mean of the loaded TE at the point's load.
pub const STATIC_TE_MEAN: ColumnInfo = ColumnInfo {
    name: "static_te_mean_um",
    label: "loaded TE mean [µm]",
    kind: ColumnKind::Number,
    doc: "mean of the loaded (quasi-static) transmission error at the point's load (sweeps with \
          a `[modification]` only)",
};

/// `sample` of `poincare.csv`: the Poincaré sample's index, 0 = oldest.
pub const POINCARE_SAMPLE: ColumnInfo = ColumnInfo {
    name: "sample",
    label: "Poincaré sample (0 = oldest)",
    kind: ColumnKind::Integer,
    doc: "index of a lane's Poincaré sample in poincare.csv, oldest first",
};

/// `dte_um` of `poincare.csv`: x_d at mesh phase 0.
pub const POINCARE_DTE: ColumnInfo = ColumnInfo {
    name: "dte_um",
    label: "DTE x_d at mesh phase 0 [µm]",
    kind: ColumnKind::Number,
    doc: "x_d at the start of a mesh cycle of the record window (poincare.csv)",
};

/// `sample_id`: the index of a point's sample in a sampled design (`method` other than grid).
pub const SAMPLE_ID: ColumnInfo = ColumnInfo {
    name: "sample_id",
    label: "sample",
    kind: ColumnKind::Integer,
    doc: "the index of the point's sample in the sampled design (saltelli: A rows 0..N, B rows N..2N, then AB_1 … AB_k)",
};

/// The run's own columns (neither a swept key nor a metric), those of poincare.csv included.
pub const RUN_COLUMNS: [ColumnInfo; 9] = [
    POINT_ID,
    SAMPLE_ID,
    DIRECTION,
    START_DTE,
    START_VELOCITY,
    STATIC_TE_PP,
    STATIC_TE_MEAN,
    POINCARE_SAMPLE,
    POINCARE_DTE,
];

/// `stiffness_ripple`: a structural per-pair quantity of the point's pair (its reference
/// stiffness cycle), written only when the plan has a helical pair, so spur sweeps keep their
/// columns.
pub const STIFFNESS_RIPPLE: ColumnInfo = ColumnInfo {
    name: "stiffness_ripple",
    label: "stiffness ripple (k_max − k_min)/k_m",
    kind: ColumnKind::Number,
    doc: "peak-to-peak ripple of the pair's total mesh stiffness over its mean k_m (written when the plan has a helical pair)",
};

/// `mesh_efficiency` (issue 23): 1 − mean friction power / mean input power.
pub const MESH_EFFICIENCY: ColumnInfo = ColumnInfo {
    name: "mesh_efficiency",
    label: "mesh efficiency η",
    kind: ColumnKind::Number,
    doc: "1 − mean friction power / mean input power over the record window (sweeps with [friction] or a torque/power load only)",
};

/// `friction_power_loss_w` (issue 23): the mean friction power.
pub const FRICTION_LOSS: ColumnInfo = ColumnInfo {
    name: "friction_power_loss_w",
    label: "friction power loss [W]",
    kind: ColumnKind::Number,
    doc: "mean tooth-friction power μ Σ|F_j||s_j|(ω1 + ω2) over the record window (sweeps with [friction] or a torque/power load only)",
};

/// The friction output columns (issue 23).
pub const FRICTION_COLUMNS: [ColumnInfo; 2] = [MESH_EFFICIENCY, FRICTION_LOSS];

/// The operating columns a friction or torque/power sweep writes when they are not swept
/// (issue 23): F_n/b, T1, P, μ.
const OPERATING_COLUMNS: [&str; 4] = [
    "load_n_per_mm",
    "pinion_torque_nm",
    "power_kw",
    "friction_coefficient",
];

/// The operating columns of `plan` not already written as swept inputs (issue 23).
fn operating_columns(plan: &Plan) -> Vec<&'static str> {
    if !plan.has_friction_columns() {
        return Vec::new();
    }
    OPERATING_COLUMNS
        .into_iter()
        .filter(|n| {
            !plan
                .axes
                .iter()
                .any(|a| a.columns.iter().any(|c| c.name == *n))
        })
        .collect()
}

/// Per-pair (structural) output columns.
pub const PAIR_COLUMNS: [ColumnInfo; 1] = [STIFFNESS_RIPPLE];

/// Whether results.csv of `plan` has the [`STIFFNESS_RIPPLE`] column.
fn has_stiffness_ripple(plan: &Plan) -> bool {
    plan.combos.iter().any(|c| c.pair.geometry.is_helical())
}

/// The description of any results column: a run column, a swept input or a metric.
pub fn lookup(name: &str) -> Option<&'static ColumnInfo> {
    RUN_COLUMNS
        .iter()
        .chain(&PAIR_COLUMNS)
        .chain(&FRICTION_COLUMNS)
        .find(|c| c.name == name)
        .or_else(|| input_column(name))
        .or_else(|| metric(name).map(|m| &m.info))
}

/// True for columns that are pure outputs of a simulation (never a swept input).
pub fn is_output_column(name: &str) -> bool {
    name == POINT_ID.name
        || name == "converged"
        || name == STATIC_TE_PP.name
        || name == STATIC_TE_MEAN.name
        || FRICTION_COLUMNS.iter().any(|c| c.name == name)
        || crate::model::is_response_metric(name)
}

/// True for a swept input column (a sweepable key's column that is not written as a metric):
/// the columns a curve or map reduction runs over.
pub fn is_swept_input(name: &str) -> bool {
    input_column(name).is_some() && metric(name).is_none()
}

/// True when an axis's column is written in the metric columns instead (speed ratio, f_n).
fn written_as_metric(col: &ColumnInfo) -> bool {
    metric(col.name).is_some()
}

/// The columns of results.csv for `plan`.
pub fn header(plan: &Plan) -> Vec<String> {
    let mut c = vec![POINT_ID.name.to_string()];
    if plan.continuation == Continuation::Both {
        c.push(DIRECTION.name.into());
    }
    for a in &plan.axes {
        for col in a.columns {
            if !written_as_metric(col) {
                c.push(col.name.to_string());
            }
        }
    }
    if !c.iter().any(|x| x == pinion_speed().name) {
        c.push(pinion_speed().name.into());
    }
    if plan.continuation != Continuation::None {
        c.push(START_DTE.name.into());
        c.push(START_VELOCITY.name.into());
    }
    if has_stiffness_ripple(plan) {
        c.push(STIFFNESS_RIPPLE.name.into());
    }
    c.extend(
        crate::model::spectrum::metric_columns(&plan.file.metrics.orders)
            .iter()
            .map(|m| m.info.name.to_string()),
    );
    if plan.static_te {
        c.push(STATIC_TE_PP.name.into());
        c.push(STATIC_TE_MEAN.name.into());
    }
    if plan.has_friction_columns() {
        c.extend(operating_columns(plan).iter().map(|n| n.to_string()));
        c.extend(FRICTION_COLUMNS.iter().map(|x| x.name.to_string()));
    }
    c
}

/// One typed row of results.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultRow {
    /// The point id.
    pub point_id: u64,
    /// The continuation branch (`continuation = "both"` only).
    pub direction: Option<Direction>,
    /// The swept inputs' cells, in header order (the values the lane integrated).
    pub inputs: Vec<Cell>,
    /// The pinion speed \[rad/s\], when it is not a swept input.
    pub pinion_speed_rad_s: Option<f64>,
    /// Start x_d \[µm\] and dx_d/dt \[mm/s\] (continuation only).
    pub start: Option<(f64, f64)>,
    /// The pair's stiffness ripple (plans with a helical pair only).
    pub stiffness_ripple: Option<f64>,
    /// The lane's metrics.
    pub metrics: Metrics,
    /// Loaded TE \[pp, mean\] \[µm\] at the point's load (sweeps with a `[modification]`).
    pub static_te: Option<[f64; 2]>,
    /// Issue 23: the operating and friction cells (plans with friction or a torque/power load).
    pub friction: Vec<Cell>,
}

impl ResultRow {
    /// The row of `point` from its lane parameters and final state.
    pub fn new(
        plan: &Plan,
        point: usize,
        direction: Option<Direction>,
        lane: &LaneParams<f64>,
        state: &LaneState<f64>,
        sys: Option<&SystemState<f64>>,
    ) -> Self {
        Self::build(plan, point, direction, lane, state, sys, true)
    }

    /// The row of `point` without integrating: its inputs as [`new`](Self::new) writes them
    /// (the metrics of `state`, no loaded TE solve) — the stand-in the output specs are checked
    /// against at plan time.
    pub fn planned(
        plan: &Plan,
        point: usize,
        direction: Option<Direction>,
        lane: &LaneParams<f64>,
        state: &LaneState<f64>,
    ) -> Self {
        Self::build(plan, point, direction, lane, state, None, false)
    }

    fn build(
        plan: &Plan,
        point: usize,
        direction: Option<Direction>,
        lane: &LaneParams<f64>,
        state: &LaneState<f64>,
        sys: Option<&SystemState<f64>>,
        with_static_te: bool,
    ) -> Self {
        let (combo, op) = plan.point(point);
        let f_mesh = op.mesh_frequency_hz(&combo.pair);
        let mut m = finalize(
            state,
            lane,
            &plan.schedule,
            f_mesh,
            combo.pair.natural_frequency_hz(),
        );
        m.keep_groups(plan.file.metrics);
        m.set_operating(
            op.pinion_speed_rad_s(&combo.pair),
            &combo.pair,
            op.normal_load_n(&combo.pair),
        );
        if let (Some(r), Some(st)) = (&combo.pair.system, sys) {
            m.set_system(r, st);
        }
        m.set_friction(state, &plan.schedule, &combo.pair, &op);
        let friction = if plan.has_friction_columns() {
            let f = m.friction.unwrap_or_default();
            let mut cells: Vec<Cell> = operating_columns(plan)
                .iter()
                .map(|n| {
                    Cell::Num(match *n {
                        "load_n_per_mm" => op.load_n_per_mm,
                        "pinion_torque_nm" => f.pinion_torque_nm,
                        "power_kw" => f.power_kw,
                        _ => f.friction_coefficient,
                    })
                })
                .collect();
            cells.push(Cell::Num(f.mesh_efficiency));
            cells.push(Cell::Num(f.friction_power_loss_w));
            cells
        } else {
            Vec::new()
        };
        let idx = plan.indices(point);
        let mut inputs = Vec::new();
        let mut speed_in_rad_s = false;
        for (a, &i) in plan.axes.iter().zip(&idx) {
            let v = &a.values[i];
            match a.role {
                // The speed the lane ran at, as it was given.
                Role::Speed(kind) => {
                    let x = kind.value(op.speed).unwrap_or(f64::NAN);
                    match kind {
                        SpeedKind::Ratio => m.speed_ratio = x,
                        SpeedKind::RadPerS => {
                            speed_in_rad_s = true;
                            inputs.push(Cell::Num(x));
                        }
                        SpeedKind::Rpm => m.pinion_speed_rpm = x,
                    }
                }
                // The lane's own value (what it integrated).
                Role::Lane(field) => inputs.push(Cell::Num(field.get(&op))),
                Role::Sample => inputs.push(Cell::Int(v.num() as u64)),
                Role::Structural | Role::PairFile => {
                    if a.columns.len() == 1 && written_as_metric(&a.columns[0]) {
                        // natural_frequency_hz: the exact input value, in the metric column.
                        m.natural_frequency_hz = v.num();
                    } else {
                        inputs.extend(axis_cells(v, a.kind));
                    }
                }
            }
        }
        ResultRow {
            point_id: point as u64,
            direction: if plan.continuation == Continuation::Both {
                direction
            } else {
                None
            },
            inputs,
            pinion_speed_rad_s: (!speed_in_rad_s).then(|| op.pinion_speed_rad_s(&combo.pair)),
            start: (plan.continuation != Continuation::None)
                .then_some((lane.dte0_um, lane.velocity0 * f_mesh * 1e-3)),
            stiffness_ripple: has_stiffness_ripple(plan).then(|| combo.pair.reference.ripple()),
            metrics: m,
            static_te: plan.static_te.then(|| {
                if with_static_te {
                    let s = combo.pair.static_te(op.load_n_per_mm);
                    [s.pp, s.mean]
                } else {
                    [f64::NAN; 2]
                }
            }),
            friction,
        }
    }

    /// The typed cells in header order.
    pub fn cells(&self) -> Vec<Cell> {
        let mut c = vec![Cell::Int(self.point_id)];
        if let Some(d) = self.direction {
            c.push(Cell::Text(d.as_str().into()));
        }
        c.extend(self.inputs.iter().cloned());
        if let Some(w) = self.pinion_speed_rad_s {
            c.push(Cell::Num(w));
        }
        if let Some((q, v)) = self.start {
            c.push(Cell::Num(q));
            c.push(Cell::Num(v));
        }
        if let Some(r) = self.stiffness_ripple {
            c.push(Cell::Num(r));
        }
        c.extend(
            crate::model::spectrum::metric_columns(&self.metrics.spectrum_orders)
                .iter()
                .map(|col| col.cell(&self.metrics)),
        );
        if let Some([pp, mean]) = self.static_te {
            c.push(Cell::Num(pp));
            c.push(Cell::Num(mean));
        }
        c.extend(self.friction.iter().cloned());
        c
    }

    /// The CSV cells in header order.
    pub fn csv_cells(&self) -> Vec<String> {
        self.cells().iter().map(Cell::csv).collect()
    }
}

impl serde::Serialize for ResultRow {
    /// A row serialises as the sequence of its CSV cells (header order).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let cells = self.csv_cells();
        let mut seq = s.serialize_seq(Some(cells.len()))?;
        for c in &cells {
            seq.serialize_element(c)?;
        }
        seq.end()
    }
}

/// The cells of a structural axis value (one per `[pinion, wheel]` element).
fn axis_cells(v: &AxisValue, kind: ValueKind) -> Vec<Cell> {
    match v {
        AxisValue::Num(x) => vec![Cell::Num(*x)],
        AxisValue::Pair(p) if kind == ValueKind::IntPair => {
            p.iter().map(|x| Cell::Int(*x as u64)).collect()
        }
        AxisValue::Pair(p) => p.iter().map(|x| Cell::Num(*x)).collect(),
        AxisValue::Path(s) => vec![Cell::Text(s.clone())],
    }
}

/// The plot label (with unit) of a column; a readable fallback for columns the registry does
/// not know (foreign CSV files).
pub fn label(name: &str) -> String {
    match lookup(name) {
        Some(c) => c.label.to_string(),
        None => name.replace('_', " "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::METRICS;

    #[test]
    fn every_column_name_is_declared_once() {
        let mut names: Vec<&str> = RUN_COLUMNS
            .iter()
            .chain(&PAIR_COLUMNS)
            .chain(&FRICTION_COLUMNS)
            .map(|c| c.name)
            .collect();
        for k in super::super::keys::SWEEPABLE {
            for c in k.columns {
                if written_as_metric(c) {
                    continue;
                }
                // Two keys may write one column (`profile_shift` and its elements); the
                // descriptions must then agree.
                if let Some(other) = input_column(c.name) {
                    assert_eq!(other, c, "{}", c.name);
                }
                if !names.contains(&c.name) {
                    names.push(c.name);
                }
            }
        }
        for m in METRICS {
            assert!(
                !names.contains(&m.info.name),
                "{} declared twice",
                m.info.name
            );
            names.push(m.info.name);
        }
        for n in &names {
            assert!(lookup(n).is_some(), "{n}");
            assert!(!lookup(n).unwrap().label.is_empty(), "{n}");
        }
    }
}
