//! The sweep plan: the grid (Cartesian product of the axes), the distinct pair models and
//! their node tables, the shared schedule, the work units and their partition into shards and
//! chunks. Everything here is a pure function of the sweep file, so every shard and every
//! resumed run computes the same plan.
//!
//! * **Grid order.** Structural axes first (pair files, geometry, material, mass, stiffness),
//!   then the other lane axes, the speed axis last (fastest varying, sorted ascending). The
//!   point id is the mixed-radix index in that order, so the structural combination of a point
//!   is `point_id / lane_points` and a continuation line is a run of consecutive ids.
//! * **Structural axes** are resolved once per distinct combination through the TOML override
//!   path (the case document with the values written in, then [`CaseFile`] → [`PairModel`]);
//!   combinations with identical node tables share one table.
//! * **Lane axes** (speed, load, backlash, damping, STE, initial state) are applied
//!   numerically to the combination's base [`OperatingPoint`]: no TOML per point.
//! * **Work units**: without continuation one point (one lane); with continuation one line
//!   (all points that share the non-speed axes) in one direction, marched in speed. A unit's
//!   work is its lanes × RK4 steps. [`Plan::shard`] splits the units into N contiguous,
//!   work-balanced ranges that never split a line; [`Plan::chunks`] splits a range into chunks
//!   of at most `chunk_lanes` units — the granularity of on-disk progress and resume.

use super::keys::LaneField;
use super::spec::{Axis, AxisValue, Continuation, Role, SweepFile};
use crate::error::{Error, Result};
use crate::model::layout::{LaneParams, SystemParams};
use crate::model::{
    inline_pair, read_toml_value, CaseFile, NodeTable, OperatingPoint, PairModel, Schedule,
};
use sha2::{Digest, Sha256};
use std::ops::Range;

/// The march direction of a continuation line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Increasing speed.
    Up,
    /// Decreasing speed.
    Down,
}

impl Direction {
    /// The `direction` column value.
    pub fn as_str(self) -> &'static str {
        match self {
            Direction::Up => "up",
            Direction::Down => "down",
        }
    }
}

/// One distinct structural combination: a pair model and its base operating point.
#[derive(Debug, Clone)]
pub struct Combo {
    /// Index into each structural axis's values.
    pub index: Vec<usize>,
    /// The resolved pair.
    pub pair: PairModel,
    /// The operating point of the case document (lane axes at their first values).
    pub base: OperatingPoint,
    /// Node table index.
    pub table: u32,
    /// Friction node table index (issue 23), for a combination with `[friction]`.
    pub friction_table: Option<u32>,
}

/// A unit of work: consecutive points marched in order (continuation) or one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    /// Point id of the lowest-speed point of the unit.
    pub first_point: usize,
    /// Points in the unit (1, or the speed axis length with continuation).
    pub points: usize,
    /// March direction (continuation only).
    pub direction: Option<Direction>,
}

impl Unit {
    /// Point ids in march order.
    pub fn march(&self) -> Vec<usize> {
        let ids = self.first_point..self.first_point + self.points;
        match self.direction {
            Some(Direction::Down) => ids.rev().collect(),
            _ => ids.collect(),
        }
    }
}

/// The resolved plan of a sweep.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The parsed file.
    pub file: SweepFile,
    /// Axes in grid order (structural, lane, speed last).
    pub axes: Vec<Axis>,
    /// Number of structural axes (a prefix of `axes`).
    pub structural: usize,
    /// Distinct structural combinations, in grid order.
    pub combos: Vec<Combo>,
    /// Node tables (deduplicated), indexed by `Combo::table`.
    pub tables: Vec<NodeTable>,
    /// The schedule shared by every lane.
    pub schedule: Schedule,
    /// Continuation.
    pub continuation: Continuation,
    /// Units per chunk.
    pub chunk_lanes: usize,
    /// Grid points.
    pub points: usize,
    /// Points per structural combination.
    pub lane_points: usize,
    /// Speed values per line (1 without a speed axis).
    pub speeds: usize,
    /// SHA-256 of everything that determines the results (version, resolved documents,
    /// axes, schedule, continuation, chunking): resume and merge compare it.
    pub plan_sha256: String,
    /// Whether some pair has a `[modification]`: results.csv then carries the loaded-TE
    /// columns `static_te_pp_um`, `static_te_mean_um`.
    pub static_te: bool,
    /// Warnings about the plan (a transient shorter than the slowest decay needs): printed,
    /// and recorded in run.json.
    pub warnings: Vec<String>,
}

/// Default chunk size rule: about 1/16 of the units, at least 1024 and at most 65 536.
pub fn default_chunk_lanes(units: usize) -> usize {
    units.div_ceil(16).clamp(1024, 65_536)
}

fn rebad(key: &str, e: Error) -> Error {
    match e {
        Error::Input { value, rule, field } => Error::input(
            format!("sweep.{key}"),
            value,
            format!("{rule} (as {field})"),
        ),
        other => Error::input(format!("sweep.{key}"), "(value)", other.to_string()),
    }
}

/// Sets `doc[a][b]... = value` for `a.b[i]...` (an `[i]` suffix addresses an array element).
fn set_path(doc: &mut toml::Value, path: &str, value: toml::Value) -> Result<()> {
    let (path, index) = match path.split_once('[') {
        Some((p, rest)) => (p, rest.trim_end_matches(']').parse::<usize>().ok()),
        None => (path, None),
    };
    let mut cur = doc;
    let parts: Vec<&str> = path.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        let t = cur
            .as_table_mut()
            .ok_or_else(|| Error::input(path, p, "is not a table"))?;
        cur = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()));
    }
    let last = parts[parts.len() - 1];
    let t = cur
        .as_table_mut()
        .ok_or_else(|| Error::input(path, last, "is not a table"))?;
    match index {
        None => {
            t.insert(last.to_string(), value);
        }
        Some(i) => {
            let arr = t.entry(last.to_string()).or_insert_with(|| {
                toml::Value::Array(vec![toml::Value::Float(0.0), toml::Value::Float(0.0)])
            });
            let a = arr
                .as_array_mut()
                .filter(|a| i < a.len())
                .ok_or_else(|| Error::input(path, i, "no such element"))?;
            a[i] = value;
        }
    }
    Ok(())
}

/// Copies the referenced pair file's `[modification]` into the case document when the document
/// has none, so a swept relief key changes one entry of the pair's profile, not all of it.
fn inherit_modification(doc: &mut toml::Value, base_dir: &std::path::Path) -> Result<()> {
    let t = doc.as_table_mut().expect("case document is a table");
    if t.contains_key("modification") {
        return Ok(());
    }
    let Some(toml::Value::String(rel)) = t.get("pair").cloned() else {
        return Ok(());
    };
    let pf = read_toml_value(&base_dir.join(&rel))?;
    if let Some(m) = pf.as_table().and_then(|x| x.get("modification")) {
        t.insert("modification".into(), m.clone());
    }
    Ok(())
}

const SPEED_KEYS: [&str; 3] = ["pinion_speed_rad_s", "pinion_speed_rpm", "speed_ratio"];

impl Plan {
    /// Resolves a parsed sweep file: checks every value, resolves every distinct pair, the
    /// schedule and the node tables. Nothing is written.
    pub fn new(file: SweepFile) -> Result<Self> {
        let (axes, structural) = grid_order(&file.axes);
        let speed_axis = axes.iter().position(|a| matches!(a.role, Role::Speed(_)));
        let speeds = speed_axis.map_or(1, |i| axes[i].values.len());
        let lane_points: usize = dims(&axes[structural..]).iter().product();
        let combos_n: usize = dims(&axes[..structural]).iter().product();
        let points = lane_points
            .checked_mul(combos_n)
            .filter(|p| *p <= 1usize << 40)
            .ok_or_else(|| Error::input("sweep", "(grid)", "the grid has more than 2^40 points"))?;
        // Issue 23: one way to give the load.
        let loads: Vec<&str> = axes
            .iter()
            .filter(|a| {
                matches!(
                    a.role,
                    Role::Lane(LaneField::Load | LaneField::Torque | LaneField::Power)
                )
            })
            .map(|a| a.written.as_str())
            .collect();
        if loads.len() > 1 {
            return Err(Error::input(
                "sweep",
                loads.join(", "),
                "give only one of load_n_per_mm, pinion_torque_nm, power_kw",
            ));
        }
        let resolver = Resolver::new(&file, &axes, structural, speed_axis);
        // 1. Each structural value on its own, so an error names its key and value.
        resolver.check_each_value()?;
        // 2. Every combination.
        let (mut combos, docs, stiffness_ids) = resolver.combos(combos_n)?;
        // 3. Lane values against the operating rules.
        check_lane_values(&axes, &combos[0].base)?;
        // 4. The schedule.
        let (schedule, warnings) = resolve_schedule(&file, &axes, structural, &combos)?;
        check_spectrum_orders(&file.metrics.orders, schedule.steps_per_mesh)?;
        // 5. Node tables, one per distinct pair.
        let mut tables = node_tables(&mut combos, &stiffness_ids, schedule.steps_per_mesh)?;
        friction_tables(&mut combos, &mut tables, schedule.steps_per_mesh)?;
        let combos_have_modification = combos.iter().any(|c| c.pair.modification.is_some());
        let static_te = resolver.modification_axes || combos_have_modification;
        let mut plan = Plan {
            continuation: file.continuation,
            chunk_lanes: 0,
            file,
            axes,
            structural,
            combos,
            tables,
            schedule,
            points,
            lane_points,
            speeds,
            plan_sha256: String::new(),
            static_te,
            warnings,
        };
        plan.chunk_lanes = plan
            .file
            .chunk_lanes
            .unwrap_or_else(|| default_chunk_lanes(plan.units()));
        plan.plan_sha256 = plan_hash(&plan, &docs);
        Ok(plan)
    }

    /// Axis value indices of a point (grid order).
    pub fn indices(&self, point: usize) -> Vec<usize> {
        decode(point, &self.axes)
    }

    /// The combination and operating point of a grid point.
    pub fn point(&self, point: usize) -> (&Combo, OperatingPoint) {
        let combo = &self.combos[point / self.lane_points];
        let mut op = combo.base;
        let idx = decode(point % self.lane_points, &self.axes[self.structural..]);
        for (a, &i) in self.axes[self.structural..].iter().zip(&idx) {
            apply_lane(&mut op, a, &a.values[i]);
        }
        op.resolve_load(&combo.pair);
        (combo, op)
    }

    /// The lane parameters of a grid point (from the case's initial state).
    pub fn lane(&self, point: usize) -> LaneParams<f64> {
        let (c, op) = self.point(point);
        let mut l = op.lane_params(&c.pair, &self.tables[c.table as usize], c.table);
        if let (Some(t), true) = (c.friction_table, op.has_friction(&c.pair)) {
            l.friction_table = t;
        }
        l
    }

    /// True when results.csv carries the operating and friction columns (issue 23): some
    /// combination has `[friction]` or gives the load as a torque or a power.
    pub fn has_friction_columns(&self) -> bool {
        self.combos.iter().any(|c| {
            c.base.friction.is_some() || !matches!(c.base.load, crate::model::LoadInput::LinePerMm)
        })
    }

    /// The lumped-system parameters of a grid point's lane `lane` (`None`: an SDOF pair).
    pub fn system(&self, point: usize, lane: &LaneParams<f64>) -> Option<SystemParams<f64>> {
        let (c, op) = self.point(point);
        op.system_params(&c.pair, lane)
    }

    /// True when some pair of the plan has a lumped `[system]` (its batches carry systems).
    pub fn has_systems(&self) -> bool {
        self.combos.iter().any(|c| c.pair.system.is_some())
    }

    /// The system entries of a batch of lanes at `points` (empty without systems; an SDOF
    /// lane among system lanes gets `dof` 1).
    pub fn systems(&self, points: &[usize], lanes: &[LaneParams<f64>]) -> Vec<SystemParams<f64>> {
        if !self.has_systems() {
            return Vec::new();
        }
        points
            .iter()
            .zip(lanes)
            .map(|(&p, l)| {
                self.system(p, l).unwrap_or(SystemParams {
                    dof: 1,
                    ..Default::default()
                })
            })
            .collect()
    }

    /// Number of work units.
    pub fn units(&self) -> usize {
        match self.continuation {
            Continuation::None => self.points,
            Continuation::Up | Continuation::Down => self.points / self.speeds,
            Continuation::Both => 2 * self.points / self.speeds,
        }
    }

    /// Work unit `u`.
    pub fn unit(&self, u: usize) -> Unit {
        match self.continuation {
            Continuation::None => Unit {
                first_point: u,
                points: 1,
                direction: None,
            },
            Continuation::Up => Unit {
                first_point: u * self.speeds,
                points: self.speeds,
                direction: Some(Direction::Up),
            },
            Continuation::Down => Unit {
                first_point: u * self.speeds,
                points: self.speeds,
                direction: Some(Direction::Down),
            },
            Continuation::Both => Unit {
                first_point: (u / 2) * self.speeds,
                points: self.speeds,
                direction: Some(if u % 2 == 0 {
                    Direction::Up
                } else {
                    Direction::Down
                }),
            },
        }
    }

    /// Result rows (= lane runs) per unit.
    pub fn rows_per_unit(&self) -> usize {
        if self.continuation == Continuation::None {
            1
        } else {
            self.speeds
        }
    }

    /// Work of unit `u`: lanes × RK4 steps.
    pub fn unit_work(&self, u: usize) -> u64 {
        self.unit(u).points as u64 * self.schedule.total_steps()
    }

    /// Total result rows.
    pub fn rows(&self) -> usize {
        self.units() * self.rows_per_unit()
    }

    /// The units of shard `k` of `n` (0-based): see [`partition`].
    pub fn shard(&self, k: usize, n: usize) -> Result<Range<usize>> {
        if n == 0 || k >= n {
            return Err(Error::input(
                "--shard",
                format!("{k}/{n}"),
                "needs 0 <= K < N",
            ));
        }
        Ok(partition(self.units(), n, |u| self.unit_work(u))[k].clone())
    }

    /// Chunks of at most `chunk_lanes` units covering `range`, in order.
    pub fn chunks(&self, range: Range<usize>) -> Vec<Range<usize>> {
        let l = self.chunk_lanes.max(1);
        (range.start..range.end)
            .step_by(l)
            .map(|a| a..(a + l).min(range.end))
            .collect()
    }

    /// The speed axis, if any.
    pub fn speed_axis(&self) -> Option<&Axis> {
        self.axes.iter().find(|a| matches!(a.role, Role::Speed(_)))
    }
}

/// The axes in grid order — pair files, structural, lane axes, the speed last (stable: file
/// order within a group) — and the number of structural axes (a prefix).
fn grid_order(file_axes: &[Axis]) -> (Vec<Axis>, usize) {
    let mut axes = file_axes.to_vec();
    // The sampled keys are one zipped dimension: among the structural axes (after them) when
    // one of them is structural, else after the lane axes (before the speed, so that each
    // sample runs at every speed and a continuation line is one sample's speeds).
    let sampled_structural = axes
        .iter()
        .any(|a| a.sampled && matches!(a.role, Role::Structural | Role::PairFile));
    let rank = |a: &Axis| match a.role {
        _ if a.sampled && sampled_structural => 3,
        _ if a.sampled => 5,
        Role::PairFile => 0,
        Role::Structural => 2,
        Role::Lane(_) | Role::Sample => 4,
        Role::Speed(_) => 6,
    };
    axes.sort_by_key(rank);
    let structural = axes.iter().filter(|a| rank(a) < 4).count();
    (axes, structural)
}

/// One structural combination, resolved.
struct Resolved {
    pair: PairModel,
    base: OperatingPoint,
    /// What determines the combination's results (hashed into the plan).
    text: String,
    /// The shared pair model of relief axes (`usize::MAX`: none).
    stiffness_id: usize,
}

/// Resolves structural combinations through the case document.
struct Resolver<'a> {
    file: &'a SweepFile,
    axes: &'a [Axis],
    structural: usize,
    speed_axis: Option<usize>,
    base_dir: std::path::PathBuf,
    /// Relief axes change only the gaps: the pair model (stiffness, mass) and the stiffness
    /// columns of its node table are computed once per distinct rest of the document and
    /// shared by every profile.
    modification_axes: bool,
    pair_cache: std::cell::RefCell<std::collections::HashMap<String, (PairModel, usize)>>,
    /// Pair models by case document (no relief axes).
    model_cache: std::cell::RefCell<std::collections::HashMap<String, PairModel>>,
}

impl<'a> Resolver<'a> {
    fn new(
        file: &'a SweepFile,
        axes: &'a [Axis],
        structural: usize,
        speed_axis: Option<usize>,
    ) -> Self {
        Resolver {
            file,
            axes,
            structural,
            speed_axis,
            base_dir: file
                .path
                .parent()
                .map(|p| p.to_path_buf())
                .unwrap_or_default(),
            modification_axes: axes[..structural]
                .iter()
                .any(|a| a.path.starts_with("modification.")),
            pair_cache: Default::default(),
            model_cache: Default::default(),
        }
    }

    fn structural_axes(&self) -> &'a [Axis] {
        &self.axes[..self.structural]
    }

    /// The case document of a structural combination (lane axes are not in it).
    fn doc_for(&self, index: &[usize]) -> Result<toml::Value> {
        let axes = self.structural_axes();
        let mut doc = self.file.case_doc.clone();
        for (a, &i) in axes.iter().zip(index) {
            if a.role == Role::PairFile {
                set_path(&mut doc, "pair", a.values[i].to_toml(a.kind))?;
            }
        }
        // The pair file's [modification] first: inlining replaces the file reference.
        if self.modification_axes {
            inherit_modification(&mut doc, &self.base_dir)?;
        }
        if axes.iter().any(|a| a.path.starts_with("pair.")) {
            inline_pair(&mut doc, &self.file.path)?;
        }
        for (a, &i) in axes.iter().zip(index) {
            if matches!(a.role, Role::Structural) {
                set_path(&mut doc, a.path, a.values[i].to_toml(a.kind))?;
            }
        }
        // Lane axes (speed included) are not written into the document: they are applied
        // to the operating point numerically (`apply_lane`), the speed's keys removed so
        // the swept speed replaces the file's, whatever its unit.
        if self.speed_axis.is_some() {
            if let Some(op) = doc.get_mut("operating").and_then(|o| o.as_table_mut()) {
                for k in SPEED_KEYS {
                    op.remove(k);
                }
            }
        }
        Ok(doc)
    }

    /// The pair model of a case document (shared between relief profiles).
    fn pair_model(&self, doc: toml::Value, case: &CaseFile) -> Result<(PairModel, usize)> {
        if !self.modification_axes {
            // Sampled structural keys resolve many combinations to few distinct documents.
            let key = toml::to_string(&doc).unwrap_or_default();
            if let Some(p) = self.model_cache.borrow().get(&key) {
                return Ok((p.clone(), usize::MAX));
            }
            let p = PairModel::from_case(case)?;
            self.model_cache.borrow_mut().insert(key, p.clone());
            return Ok((p, usize::MAX));
        }
        let mut rest = doc;
        if let Some(t) = rest.as_table_mut() {
            t.remove("modification");
        }
        let key = toml::to_string(&rest).unwrap_or_default();
        let modification = case.spec.modification.clone();
        let cached = self.pair_cache.borrow().get(&key).cloned();
        Ok(match cached {
            Some((p, id)) => (p.with_modification(modification.as_ref())?, id),
            None => {
                let p = PairModel::from_case(case)?;
                let id = self.pair_cache.borrow().len();
                self.pair_cache.borrow_mut().insert(key, (p.clone(), id));
                (p, id)
            }
        })
    }

    /// Names the sweep key of an input error raised for one of the axes' paths.
    fn name_the_key(&self, e: Error) -> Error {
        match e {
            Error::Input { field, value, rule } => match self.axes.iter().find(|a| a.path == field)
            {
                Some(a) => Error::input(format!("sweep.{}", a.written), value, rule),
                None => Error::Input { field, value, rule },
            },
            other => other,
        }
    }

    fn resolve(&self, index: &[usize]) -> Result<Resolved> {
        let doc = self.doc_for(index)?;
        let text = toml::to_string(&doc).unwrap_or_default();
        let case = CaseFile::from_value(doc.clone(), &self.file.path)?;
        let (pair, stiffness_id) = self.pair_model(doc, &case)?;
        // The base point: the file's values with every lane axis at its first value.
        let axes = self.axes;
        let speed = self.speed_axis.map(|si| {
            let mut p = OperatingPoint::placeholder();
            apply_lane(&mut p, &axes[si], &axes[si].values[0]);
            p.speed
        });
        let mut base = OperatingPoint::read(&case.spec, pair.geometry.backlash_m * 1e6, speed)?;
        for a in &axes[self.structural..] {
            apply_lane(&mut base, a, &a.values[0]);
        }
        // Sampled lane keys of a structural sample dimension: the combination's sample.
        for (a, &i) in axes[..self.structural].iter().zip(index) {
            apply_lane(&mut base, a, &a.values[i]);
        }
        // A lane axis's first value breaks a rule: name the sweep key.
        base.validate().map_err(|e| self.name_the_key(e))?;
        base.resolve_load(&pair);
        if base.friction.is_some() {
            crate::model::friction::check_supported(&pair)?;
        }
        // The document names pair files by path only: hash what they resolved to (the pair,
        // its material, k_m, m_e, f_n), so a changed pair file is a different plan.
        let text = format!(
            "{text}\n{}\n{}\n{:e} {:e} {:e}",
            toml::to_string(&pair.geometry.spec).unwrap_or_default(),
            toml::to_string(&pair.material).unwrap_or_default(),
            pair.mean_stiffness_n_per_m,
            pair.mass.equivalent_mass_kg,
            pair.natural_frequency_hz()
        );
        Ok(Resolved {
            pair,
            base,
            text,
            stiffness_id,
        })
    }

    /// Resolves each structural value on its own (the others at their first values), so an
    /// error names its key and value.
    fn check_each_value(&self) -> Result<()> {
        let first = vec![0usize; self.structural];
        self.resolve(&first).map_err(|e| self.name_the_key(e))?;
        for (ai, a) in self.structural_axes().iter().enumerate() {
            if !matches!(a.role, Role::Structural | Role::PairFile) {
                continue; // sampled lane keys: checked with the lane values
            }
            for vi in 1..a.values.len() {
                let mut idx = first.clone();
                idx[ai] = vi;
                self.resolve(&idx).map_err(|e| {
                    let key = format!("{} = {}", a.written, a.values[vi]);
                    match e {
                        Error::Input { field, rule, .. } if field == a.path => {
                            Error::input(format!("sweep.{}", a.written), &a.values[vi], rule)
                        }
                        Error::Input { field, value, rule } => Error::input(
                            format!("sweep.{}", a.written),
                            &a.values[vi],
                            format!("{field} = {value}: {rule}"),
                        ),
                        Error::Parse { path, message } => Error::Parse {
                            path,
                            message: format!("{key}: {message}"),
                        },
                        other => other,
                    }
                })?;
            }
        }
        Ok(())
    }

    /// Every combination in grid order, with its hashed text and shared-pair id.
    fn combos(&self, combos_n: usize) -> Result<(Vec<Combo>, Vec<String>, Vec<usize>)> {
        let axes = self.structural_axes();
        let mut combos = Vec::with_capacity(combos_n);
        let mut docs = Vec::with_capacity(combos_n);
        let mut stiffness_ids = Vec::with_capacity(combos_n);
        for c in 0..combos_n {
            let index = decode(c, axes);
            let r = self.resolve(&index).map_err(|e| {
                let combo: Vec<String> = axes
                    .iter()
                    .zip(&index)
                    .map(|(a, &i)| format!("{} = {}", a.written, a.values[i]))
                    .collect();
                match e {
                    Error::Input { field, value, rule } => Error::input(
                        format!("sweep ({})", combo.join(", ")),
                        value,
                        format!("{field}: {rule}"),
                    ),
                    other => other,
                }
            })?;
            combos.push(Combo {
                index,
                pair: r.pair,
                base: r.base,
                table: 0,
                friction_table: None,
            });
            docs.push(r.text);
            stiffness_ids.push(r.stiffness_id);
        }
        Ok((combos, docs, stiffness_ids))
    }
}

/// Checks every lane axis value against the operating rules (on `base`).
fn check_lane_values(lane_axes: &[Axis], base: &OperatingPoint) -> Result<()> {
    for a in lane_axes {
        for v in &a.values {
            let mut p = *base;
            apply_lane(&mut p, a, v);
            p.validate().map_err(|e| rebad(&a.written, e))?;
        }
    }
    Ok(())
}

/// The schedule of a run and its warnings: one M for the whole run, from its smallest speed
/// ratio; one transient, from its slowest free decay (the largest Ω/ξ: the fastest speed with
/// the smallest damping ratio of each pair).
fn resolve_schedule(
    file: &SweepFile,
    axes: &[Axis],
    structural: usize,
    combos: &[Combo],
) -> Result<(Schedule, Vec<String>)> {
    let speed_axis = axes.iter().position(|a| matches!(a.role, Role::Speed(_)));
    let mut min_ratio = f64::INFINITY;
    let mut slowest = 0.0f64;
    let mut undamped = false;
    let _ = structural;
    let damping = axes
        .iter()
        .find(|a| a.role == Role::Lane(crate::sweep::keys::LaneField::Damping));
    for c in combos {
        let mut p = c.base;
        if let Some(si) = speed_axis {
            apply_lane(&mut p, &axes[si], &axes[si].values[0]);
        }
        min_ratio = min_ratio.min(c.pair.step_speed_ratio(p.speed_ratio(&c.pair)));
        if let Some(si) = speed_axis {
            apply_lane(
                &mut p,
                &axes[si],
                &axes[si].values[axes[si].values.len() - 1],
            );
        }
        let max_ratio = p.speed_ratio(&c.pair);
        let min_xi = damping.map_or(p.damping_ratio, |a| {
            a.values
                .iter()
                .map(|v| v.num())
                .fold(f64::INFINITY, f64::min)
        });
        let e = c.pair.e_fold_cycles(max_ratio, min_xi);
        if e.is_finite() {
            slowest = slowest.max(e);
        } else {
            undamped = true;
        }
    }
    let schedule = Schedule::resolve(&file.case_doc_integration()?, min_ratio, slowest)?;
    let mut warnings: Vec<String> = schedule.transient_warning(slowest).into_iter().collect();
    if undamped {
        warnings.extend(schedule.transient_warning(f64::INFINITY));
    }
    warnings.extend(schedule.poincare_note(file.case_doc_integration()?.poincare_samples));
    Ok((schedule, warnings))
}

/// Friction (issue 23): the friction node tables of the combinations with `[friction]`,
/// appended to `tables` (deduplicated), and each such combination's index.
fn friction_tables(
    combos: &mut [Combo],
    tables: &mut Vec<NodeTable>,
    steps_per_mesh: u32,
) -> Result<()> {
    let first = tables.len();
    for c in combos.iter_mut().filter(|c| c.base.friction.is_some()) {
        let t = c
            .pair
            .friction_table(steps_per_mesh, &tables[c.table as usize])?;
        c.friction_table = Some(match tables[first..].iter().position(|x| *x == t) {
            Some(i) => (first + i) as u32,
            None => {
                tables.push(t);
                (tables.len() - 1) as u32
            }
        });
    }
    Ok(())
}

/// The node tables of the combinations, one per distinct pair (found by hash: a relief grid
/// has thousands); sets each combination's table index.
fn node_tables(
    combos: &mut [Combo],
    stiffness_ids: &[usize],
    steps_per_mesh: u32,
) -> Result<Vec<NodeTable>> {
    let mut tables: Vec<NodeTable> = Vec::new();
    let mut by_hash: std::collections::HashMap<u64, Vec<u32>> = Default::default();
    let mut kappa: std::collections::HashMap<usize, NodeTable> = Default::default();
    for (c, &sid) in combos.iter_mut().zip(stiffness_ids) {
        let t = if sid == usize::MAX {
            c.pair.node_table(steps_per_mesh)?
        } else {
            if let std::collections::hash_map::Entry::Vacant(v) = kappa.entry(sid) {
                v.insert(c.pair.kappa_table(steps_per_mesh)?);
            }
            c.pair.node_table_with(steps_per_mesh, kappa.get(&sid))?
        };
        let h = {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            for x in &t.data {
                x.to_bits().hash(&mut h);
            }
            t.slots.hash(&mut h);
            h.finish()
        };
        let same = by_hash.entry(h).or_default();
        c.table = match same.iter().find(|&&i| tables[i as usize] == t) {
            Some(&i) => i,
            None => {
                tables.push(t);
                let i = (tables.len() - 1) as u32;
                same.push(i);
                i
            }
        };
    }
    Ok(tables)
}

/// nvh (issue 25): every spectrum order below the step grid's Nyquist order M/2.
fn check_spectrum_orders(
    orders: &crate::model::layout::SpectrumOrders,
    steps_per_mesh: u32,
) -> Result<()> {
    match orders.orders().find(|&k| 2.0 * k >= steps_per_mesh as f64) {
        Some(k) => Err(Error::input(
            "output.spectrum_orders",
            k,
            format!(
                "must be below half the RK4 steps per mesh cycle (M = {steps_per_mesh}: orders < {})",
                steps_per_mesh as f64 / 2.0
            ),
        )),
        None => Ok(()),
    }
}

/// SHA-256 of everything that determines the results: version, resolved documents, axes,
/// schedule, continuation, chunking, node tables.
fn plan_hash(plan: &Plan, docs: &[String]) -> String {
    let mut h = Sha256::new();
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    for d in docs {
        h.update(d.as_bytes());
    }
    h.update(
        serde_json::to_string(&plan.axes)
            .unwrap_or_default()
            .as_bytes(),
    );
    h.update(
        format!(
            "{:?}|{:?}|{}",
            plan.schedule, plan.continuation, plan.chunk_lanes
        )
        .as_bytes(),
    );
    for t in &plan.tables {
        for x in &t.data {
            h.update(x.to_le_bytes());
        }
    }
    // nvh (issue 25): the orders decide the columns (the default list keeps today's hashes).
    let orders = plan.file.metrics.orders;
    if orders != crate::model::layout::SpectrumOrders::DEFAULT {
        h.update(format!("spectrum_orders {:?}", orders.halves()).as_bytes());
    }
    super::spec::hex(&h.finalize())
}

impl SweepFile {
    /// The `[integration]` table of the case document.
    pub fn case_doc_integration(&self) -> Result<crate::model::IntegrationSpec> {
        match self.case_doc.get("integration") {
            None => Ok(Default::default()),
            Some(v) => v
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| Error::Parse {
                    path: self.path.clone(),
                    message: e.to_string(),
                }),
        }
    }
}

/// The grid dimensions of `axes`: one per axis, except that a run of consecutive sampled
/// (zipped) axes is one dimension, indexed by the sample.
fn dims(axes: &[Axis]) -> Vec<usize> {
    let mut out = Vec::new();
    for (k, a) in axes.iter().enumerate() {
        if !(a.sampled && k > 0 && axes[k - 1].sampled) {
            out.push(a.values.len());
        }
    }
    out
}

/// Mixed-radix decode of `i` over `axes` (last axis fastest); the zipped axes of a sampled
/// design share one digit.
fn decode(mut i: usize, axes: &[Axis]) -> Vec<usize> {
    let mut out = vec![0; axes.len()];
    let mut k = axes.len();
    while k > 0 {
        // The run of zipped axes ending at k - 1 (one axis when not sampled).
        let mut start = k - 1;
        while axes[start].sampled && start > 0 && axes[start - 1].sampled {
            start -= 1;
        }
        let n = axes[k - 1].values.len();
        out[start..k].fill(i % n);
        i /= n;
        k = start;
    }
    out
}

/// Writes a lane axis value into an operating point (the key registry's setter).
fn apply_lane(p: &mut OperatingPoint, a: &Axis, v: &AxisValue) {
    let x = v.num();
    match a.role {
        Role::Speed(kind) => p.speed = kind.speed(x),
        Role::Lane(field) => field.set(p, x),
        Role::Structural | Role::PairFile | Role::Sample => {}
    }
}

/// Splits units `0..units` with work `weight(u)` into `n` contiguous ranges balanced in work:
/// unit u goes to the shard whose equal share of the total work contains the midpoint of u's
/// cumulative work. Deterministic; every unit lands in exactly one range; each range's work
/// differs from total/n by at most one unit's work; a unit (a whole continuation line) is
/// never split. Ranges may be empty when n exceeds the number of units.
pub fn partition(units: usize, n: usize, weight: impl Fn(usize) -> u64) -> Vec<Range<usize>> {
    let total: u128 = (0..units).map(|u| weight(u) as u128).sum();
    let mut bounds = vec![0usize; n + 1];
    let mut cum: u128 = 0;
    let mut shard = 0usize;
    for u in 0..units {
        let w = weight(u) as u128;
        // shard index of the midpoint (cum + w/2) / total · n, computed exactly in integers.
        let mid2 = 2 * cum + w; // twice the midpoint
        let s = if total == 0 {
            (u * n) / units.max(1)
        } else {
            ((mid2 * n as u128) / (2 * total)).min(n as u128 - 1) as usize
        };
        while shard < s {
            shard += 1;
            bounds[shard] = u;
        }
        cum += w;
    }
    while shard < n {
        shard += 1;
        bounds[shard] = units;
    }
    bounds[n] = units;
    (0..n).map(|k| bounds[k]..bounds[k + 1]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(units: usize, n: usize, w: impl Fn(usize) -> u64 + Copy) {
        let parts = partition(units, n, w);
        assert_eq!(parts.len(), n);
        assert_eq!(parts[0].start, 0);
        assert_eq!(parts[n - 1].end, units);
        for p in parts.windows(2) {
            assert_eq!(p[0].end, p[1].start, "contiguous and disjoint");
        }
        let total: u64 = (0..units).map(w).sum();
        let wmax = (0..units).map(w).max().unwrap_or(0);
        for p in &parts {
            let work: u64 = p.clone().map(w).sum();
            let share = total as f64 / n as f64;
            assert!(
                (work as f64 - share).abs() <= wmax as f64 + 1e-9,
                "{parts:?}: {work} vs {share}"
            );
        }
        assert_eq!(parts, partition(units, n, w), "deterministic");
    }

    #[test]
    fn partition_is_balanced_contiguous_and_complete() {
        check(10, 3, |_| 5);
        check(1000, 7, |_| 77);
        check(3, 8, |_| 1); // more shards than units: some empty
        check(100, 4, |u| 1 + (u as u64 % 13) * 1000); // unequal units
        check(0, 2, |_| 1);
        let p = partition(12, 4, |_| 1);
        assert_eq!(p, vec![0..3, 3..6, 6..9, 9..12]);
    }

    #[test]
    fn set_path_addresses_elements() {
        let mut d: toml::Value = toml::from_str("[pair]\nteeth = [18, 29]\n").unwrap();
        set_path(&mut d, "pair.profile_shift[1]", toml::Value::Float(-0.5)).unwrap();
        assert_eq!(d["pair"]["profile_shift"][1].as_float(), Some(-0.5));
        assert_eq!(d["pair"]["profile_shift"][0].as_float(), Some(0.0));
    }
}
