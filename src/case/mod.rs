//! Single-case services, above the engines: one fully resolved [`Case`] (pair model, operating
//! point, schedule and node table) with its one-lane [`Batch`](Case::batch), and the reports of
//! the single-case commands shared by the CLI and the Python binding — the `stiffness` report
//! ([`mod@stiffness`]), the `simulate` report and time series ([`simulate`]), the spectrum
//! ([`mod@spectrum`]) and the modes ([`mod@modes`]).

pub mod modes;
pub mod simulate;
pub mod spectrum;
pub mod stiffness;

pub use modes::{modes, modes_text};
pub use simulate::{
    normal_load, simulate_report, state_name, timeseries, timeseries_window, SimulateReport,
    TimeSeries, Window,
};
pub use spectrum::{spectrum, spectrum_decimation, spectrum_of, Spectrum};
pub use stiffness::{
    quasi_static_friction, stiffness, stiffness_json, stiffness_of, QuasiStaticFriction,
    StiffnessReport, MAX_SAMPLES,
};

use crate::error::Result;
use crate::integrators::Batch;
use crate::model::layout::{LaneParams, LaneState, SystemParams, SystemState};
use crate::model::{finalize, CaseFile, Metrics, NodeTable, OperatingPoint, PairModel, Schedule};
use std::path::Path;

/// One case ready to integrate.
#[derive(Debug, Clone)]
pub struct Case {
    /// The parsed file.
    pub file: CaseFile,
    /// The pair.
    pub pair: PairModel,
    /// The operating point.
    pub point: OperatingPoint,
    /// The RK4 schedule.
    pub schedule: Schedule,
    /// The node table at the schedule's M.
    pub nodes: NodeTable,
    /// The friction node table (issue 23), for a point with μ > 0.
    pub friction_nodes: Option<NodeTable>,
}

impl Case {
    /// Reads and resolves a case file with `--set` overrides.
    pub fn load(path: &Path, sets: &[String]) -> Result<Self> {
        Self::resolve(CaseFile::load(path, sets)?)
    }

    /// Resolves a parsed case file.
    pub fn resolve(file: CaseFile) -> Result<Self> {
        let pair = PairModel::from_case(&file)?;
        let mut point = OperatingPoint::from_spec(&file.spec, pair.geometry.backlash_m * 1e6)?;
        point.resolve_load(&pair);
        point.validate()?;
        crate::validity::check("operating.load_n_per_mm", point.load_n_per_mm)?;
        let ratio = point.speed_ratio(&pair);
        let step_ratio = pair.step_speed_ratio(ratio);
        let schedule = Schedule::resolve(
            &file.spec.integration,
            step_ratio,
            pair.e_fold_cycles(ratio, point.damping_ratio),
        )?;
        let nodes = pair.node_table(schedule.steps_per_mesh)?;
        if point.friction.is_some() {
            crate::model::friction::check_supported(&pair)?;
        }
        let friction_nodes = if point.has_friction(&pair) {
            Some(pair.friction_table(schedule.steps_per_mesh, &nodes)?)
        } else {
            None
        };
        Ok(Self {
            file,
            pair,
            point,
            schedule,
            nodes,
            friction_nodes,
        })
    }

    /// Warnings about the schedule: a transient shorter than the free response needs to
    /// decay ([`Schedule::transient_warning`]), more Poincaré samples asked than recorded
    /// ([`Schedule::poincare_note`]).
    pub fn warnings(&self) -> Vec<String> {
        let e = self
            .pair
            .e_fold_cycles(self.point.speed_ratio(&self.pair), self.point.damping_ratio);
        let mut w: Vec<String> = self.schedule.transient_warning(e).into_iter().collect();
        w.extend(
            self.schedule
                .poincare_note(self.file.spec.integration.poincare_samples),
        );
        w
    }

    /// The lane parameters (table index 0).
    pub fn lane(&self) -> LaneParams<f64> {
        let mut l = self.point.lane_params(&self.pair, &self.nodes, 0);
        if self.friction_nodes.is_some() {
            l.friction_table = 1;
        }
        l
    }

    /// The table `integrators::trajectory` takes for this case's lane: the node table, followed
    /// by the friction table for a lane with friction (issue 23).
    pub fn trajectory_table(&self) -> Vec<f64> {
        let mut t = self.nodes.data.clone();
        if let Some(f) = &self.friction_nodes {
            t.extend_from_slice(&f.data);
        }
        t
    }

    /// The lane's lumped system parameters (`[system]` with extra coordinates), else `None`.
    pub fn system_lane(&self) -> Option<SystemParams<f64>> {
        self.point.system_params(&self.pair, &self.lane())
    }

    /// A one-lane batch.
    pub fn batch(&self) -> Batch {
        Batch {
            schedule: self.schedule,
            tables: std::iter::once(&self.nodes)
                .chain(&self.friction_nodes)
                .cloned()
                .collect(),
            lanes: vec![self.lane()],
            systems: self.system_lane().into_iter().collect(),
            groups: Default::default(),
        }
    }

    /// Metrics of a final state of this case's lane (`sys`: its system state, for a case
    /// with a `[system]`).
    pub fn metrics(&self, s: &LaneState<f64>, sys: Option<&SystemState<f64>>) -> Metrics {
        let mut m = finalize(
            s,
            &self.lane(),
            &self.schedule,
            self.point.mesh_frequency_hz(&self.pair),
            self.pair.natural_frequency_hz(),
        );
        m.set_operating(
            self.point.pinion_speed_rad_s(&self.pair),
            &self.pair,
            self.point.normal_load_n(&self.pair),
        );
        if let (Some(r), Some(st)) = (&self.pair.system, sys) {
            m.set_system(r, st);
        }
        m.set_friction(s, &self.schedule, &self.pair, &self.point);
        m
    }
}
