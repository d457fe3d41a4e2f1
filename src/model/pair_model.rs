//! A gear pair ready for dynamics: geometry, the mesh-stiffness cycle, k_m, m_e and f_n, and the
//! node table (stiffness and STE at the 2M RK4 stage phases) that both engines read.

use super::layout::NODE_STRIDE;
use super::mass::{resolve_mass, MassResolution, MassSource};
use super::modes::{modal_analysis, ModalAnalysis};
use super::spec::DynamicsSpec;
use super::spec::{CaseFile, StiffnessModel};
use super::system::{PairInputs, SystemModel};
use crate::error::{require_positive, Error, Result};
use crate::geometry::{MaterialSpec, PairGeometry, PairSpec};
use crate::stiffness::{
    check_uniform_phases, periodic_lerp, read_columns, Column, LoadedTe, LteSummary,
    MeshStiffnessTable, ModificationSpec, ReliefProfile, MAX_PAIRS,
};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Mutex;

/// Samples used for k_m and the f_n of a pair before the run's step count is known.
pub const REFERENCE_SAMPLES: usize = 1024;

/// Where the stiffness cycle comes from, resolved.
#[derive(Debug, Clone)]
pub enum StiffnessSource {
    /// The analytical model of the pair (recomputed at the node phases).
    Analytical,
    /// A constant stiffness \[N/m\].
    Constant(f64),
    /// A user table (interpolated at the node phases).
    Table(MeshStiffnessTable),
}

/// Tabulated static transmission error per slot \[µm\] over the mesh cycle.
#[derive(Debug, Clone)]
pub struct SteTable {
    /// Sample phases i/N.
    pub phase: Vec<f64>,
    /// STE per slot \[µm\].
    pub pair_um: Vec<[f64; MAX_PAIRS]>,
}

impl SteTable {
    /// Reads `mesh_phase,pair1_um[,pair2_um,pair3_um]`.
    pub fn read_csv(path: &Path) -> Result<Self> {
        let field = format!("excitation.ste_table ({})", path.display());
        let col = |name, required| Column { name, required };
        let cols = [
            col("mesh_phase", true),
            col("pair1_um", true),
            col("pair2_um", false),
            col("pair3_um", false),
        ];
        let rows = read_columns(path, &field, &cols)?;
        let t = SteTable {
            phase: rows.iter().map(|v| v[0].unwrap_or(f64::NAN)).collect(),
            pair_um: rows
                .iter()
                .map(|v| std::array::from_fn(|j| v[1 + j].unwrap_or(0.0)))
                .collect(),
        };
        check_uniform_phases(&field, &t.phase)?;
        Ok(t)
    }

    fn sample(&self, phase: f64) -> [f64; MAX_PAIRS] {
        periodic_lerp(&self.pair_um, phase)
    }
}

/// The file that `field` = `rel` of `case` names, resolved against the case's directory; an
/// error that names the case file, the field and the OS error when it cannot be opened.
fn readable(case: &CaseFile, field: &str, rel: &Path) -> Result<std::path::PathBuf> {
    let path = case.resolve_path(rel);
    match std::fs::File::open(&path) {
        Ok(_) => Ok(path),
        Err(e) => Err(crate::model::referenced(
            &case.path,
            field,
            rel.display(),
            Error::io(&path, e),
        )),
    }
}

/// A gear pair with everything the equation of motion needs.
#[derive(Debug, Clone)]
pub struct PairModel {
    /// Pair geometry.
    pub geometry: PairGeometry,
    /// Material.
    pub material: MaterialSpec,
    /// Stiffness source.
    pub source: StiffnessSource,
    /// Reference cycle (REFERENCE_SAMPLES samples, or the user's table).
    pub reference: MeshStiffnessTable,
    /// Mean mesh stiffness k_m \[N/m\] (of the reference cycle).
    pub mean_stiffness_n_per_m: f64,
    /// m_e and f_n.
    pub mass: MassResolution,
    /// ISO 6336-1 Method B inputs (`[iso6336]` of the case), for the `kv_iso6336` columns.
    pub iso6336: Option<super::iso_kv::IsoPair>,
    /// Optional tabulated STE.
    pub ste: Option<SteTable>,
    /// Profile modifications (`[modification]`), resolved; `None` without the table.
    pub modification: Option<ReliefProfile>,
    /// The lumped system around the mesh and its modes (`[system]` with shafts or flexible
    /// bearings); `None`: the SDOF.
    pub system: Option<SystemResolution>,
    /// Inertia shares [w1, w2] = m_e·[r_b1²/J1, r_b2²/J2] (w1 + w2 = 1) of the pinion and the
    /// wheel, for the friction torques (issue 23): from `[dynamics] inertia_kg_m2`, else the
    /// solid blanks' proportion (also when `natural_frequency_hz` or `equivalent_mass_kg` fixes
    /// m_e).
    pub inertia_shares: [f64; 2],
    /// Loaded-TE summaries by load, computed once per pair and load.
    static_te: StaticTeCache,
}

/// A pair's resolved `[system]` and its modal analysis.
#[derive(Debug, Clone)]
pub struct SystemResolution {
    /// The lumped model.
    pub model: SystemModel,
    /// Its modes at k_m.
    pub modes: ModalAnalysis,
}

/// m_e and f_n, and the lumped system when `[system]` adds degrees of freedom. Without
/// `[system]` this is [`resolve_mass`] unchanged; with one that only lumps drive inertias
/// (rigid shafts and bearings), the SDOF with the lumped inertias.
fn resolve_system(
    case: &CaseFile,
    geometry: &PairGeometry,
    material: &MaterialSpec,
    k_m: f64,
) -> Result<(MassResolution, Option<SystemResolution>)> {
    let d = &case.spec.dynamics;
    let blanks = || geometry.solid_blank_inertia_kg_m2(material);
    let Some(sys) = &case.spec.system else {
        return Ok((resolve_mass(d, k_m, geometry.base_radius_m, blanks)?, None));
    };
    for (given, key) in [
        (
            d.natural_frequency_hz.is_some(),
            "dynamics.natural_frequency_hz",
        ),
        (
            d.equivalent_mass_kg.is_some(),
            "dynamics.equivalent_mass_kg",
        ),
    ] {
        if given {
            return Err(Error::input(
                key,
                "(given)",
                "with [system] the frequencies come from the inertias: give \
                 dynamics.inertia_kg_m2 (or nothing, for solid blanks) instead",
            ));
        }
    }
    let j = match d.inertia_kg_m2 {
        Some(j) => {
            require_positive("dynamics.inertia_kg_m2[0]", j[0])?;
            require_positive("dynamics.inertia_kg_m2[1]", j[1])?;
            j
        }
        None => blanks(),
    };
    sys.check_orphans()?;
    if !sys.adds_dofs() {
        if let Some(c) = sys.bearing_clearance_um {
            if let Some(g) = (0..2).find(|&g| c[g] != 0.0) {
                return Err(Error::input(
                    format!("system.bearing_clearance_um[{g}]"),
                    c[g],
                    "a clearance needs a finite bearing stiffness (bearing_stiffness_n_per_um)",
                ));
            }
        }
        let lumped = DynamicsSpec {
            inertia_kg_m2: Some(sys.lumped_inertia_kg_m2(j)?),
            ..d.clone()
        };
        let mut m = resolve_mass(&lumped, k_m, geometry.base_radius_m, blanks)?;
        if d.inertia_kg_m2.is_none() && m.source == MassSource::Inertia {
            m.source = MassSource::SolidBlanks;
        }
        return Ok((m, None));
    }
    let model = SystemModel::resolve(
        sys,
        &PairInputs {
            inertia_kg_m2: j,
            base_radius_m: geometry.base_radius_m,
            blank_mass_kg: geometry.solid_blank_mass_kg(material),
            mean_stiffness_n_per_m: k_m,
            damping_ratio: d
                .damping_ratio
                .unwrap_or(super::spec::DEFAULT_DAMPING_RATIO),
        },
    )?;
    let modes = modal_analysis(&model);
    let f = modes.mesh_dominant().frequency_hz;
    let w = 2.0 * std::f64::consts::PI * f;
    let mass = MassResolution {
        equivalent_mass_kg: k_m / (w * w),
        natural_frequency_hz: f,
        source: MassSource::System,
    };
    Ok((mass, Some(SystemResolution { model, modes })))
}

/// Per-load cache of the loaded-TE summary. A clone starts empty (a clone may get another
/// modification), so a cache never outlives the pair it was computed for.
#[derive(Default)]
struct StaticTeCache(Mutex<HashMap<u64, LteSummary>>);

impl Clone for StaticTeCache {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for StaticTeCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("StaticTeCache")
    }
}

/// The node table of one pair at M steps per mesh: 2M nodes (phases n/2M), each
/// `[κ0, κ1, κ2, e0, e1, e2, cos 2πφ, 0]` with κ = k/k_m and e in µm.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeTable {
    /// 2M × NODE_STRIDE values.
    pub data: Vec<f64>,
    /// Slots ever in contact (1..=3).
    pub slots: u32,
}

impl PairModel {
    /// Resolves the pair of a case file (geometry, stiffness source, mass).
    pub fn from_case(case: &CaseFile) -> Result<Self> {
        let (pair, material) = case.pair_and_material()?;
        Self::new(&pair, &material, case)
    }

    /// Resolves a given pair with the `[stiffness]`, `[dynamics]` and `[excitation]` of `case`.
    pub fn new(pair: &PairSpec, material: &MaterialSpec, case: &CaseFile) -> Result<Self> {
        let geometry = PairGeometry::new(pair)?;
        let s = &case.spec.stiffness;
        let (source, reference) = match s.model {
            StiffnessModel::Analytical => {
                if s.mean_n_per_um.is_some() || s.table.is_some() {
                    return Err(Error::input(
                        "stiffness.model",
                        "analytical",
                        "mean_n_per_um/table need model = \"constant\"/\"table\"",
                    ));
                }
                let t = crate::stiffness::analytical_table(&geometry, material, REFERENCE_SAMPLES)?;
                (StiffnessSource::Analytical, t)
            }
            StiffnessModel::Constant => {
                let k = s.mean_n_per_um.ok_or_else(|| {
                    Error::input(
                        "stiffness.mean_n_per_um",
                        "(missing)",
                        "required when stiffness.model = \"constant\"",
                    )
                })?;
                require_positive("stiffness.mean_n_per_um", k)?;
                crate::validity::check("stiffness.mean_n_per_um", k)?;
                (
                    StiffnessSource::Constant(k * 1e6),
                    MeshStiffnessTable::constant(k * 1e6, 2),
                )
            }
            StiffnessModel::Table => {
                let rel = s.table.as_ref().ok_or_else(|| {
                    Error::input(
                        "stiffness.table",
                        "(missing)",
                        "required when stiffness.model = \"table\"",
                    )
                })?;
                let t = MeshStiffnessTable::read_csv(&readable(case, "stiffness.table", rel)?)?;
                (StiffnessSource::Table(t.clone()), t)
            }
        };
        let k_m = reference.mean();
        let (mass, system) = resolve_system(case, &geometry, material, k_m)?;
        let ste = match &case.spec.excitation.ste_table {
            // Helical pairs with ε_γ > 3 share slots between tooth pairs, which is exact only
            // for equal per-pair gaps (stiffness::helical, "Slots").
            Some(rel) if geometry.total_contact_ratio > MAX_PAIRS as f64 => {
                return Err(Error::input(
                    "excitation.ste_table",
                    rel.display(),
                    format!(
                        "a per-pair STE table needs at most {MAX_PAIRS} tooth pairs in contact \
                         (ε_γ = {:.4} > {MAX_PAIRS}: tooth pairs share slots)",
                        geometry.total_contact_ratio
                    ),
                ))
            }
            Some(rel) => Some(SteTable::read_csv(&readable(
                case,
                "excitation.ste_table",
                rel,
            )?)?),

            None => None,
        };
        let modification = match case.modification_spec()? {
            Some(m) => Some(ReliefProfile::resolve(&m, &geometry)?),
            None => None,
        };
        // ISO's C_a: the [iso6336] value, else the modelled tip relief (the larger of the two
        // gears'), else ISO's C_ay.
        let modelled_ca = modification
            .as_ref()
            .map(|m| {
                let c = m.tip_relief_um();
                c[0].max(c[1])
            })
            .filter(|c| *c > 0.0);
        let iso6336 = case
            .spec
            .iso6336
            .as_ref()
            .map(|i| super::iso_kv::IsoPair::new(i, &geometry, material, modelled_ca))
            .transpose()?;
        let inertia_shares = {
            let j = case
                .spec
                .dynamics
                .inertia_kg_m2
                .unwrap_or_else(|| geometry.solid_blank_inertia_kg_m2(material));
            let [r1, r2] = geometry.base_radius_m;
            let (a, b) = (r1 * r1 / j[0], r2 * r2 / j[1]);
            [a / (a + b), b / (a + b)]
        };
        Ok(Self {
            inertia_shares,
            geometry,
            material: material.clone(),
            source,
            reference,
            mean_stiffness_n_per_m: k_m,
            mass,
            ste,
            iso6336,
            modification,
            system,
            static_te: StaticTeCache::default(),
        })
    }

    /// This pair with another `[modification]` (everything else shared): how a sweep over
    /// relief reuses one stiffness model for every profile.
    pub fn with_modification(&self, spec: Option<&ModificationSpec>) -> Result<Self> {
        let mut p = self.clone();
        p.modification = match spec {
            Some(m) => Some(ReliefProfile::resolve(m, &self.geometry)?),
            None => None,
        };
        Ok(p)
    }

    /// The modelled tip relief C_a `[pinion, wheel]` \[µm\] (zeros without `[modification]`):
    /// the design tip relief that ISO 6336-1's K_v (Method B) takes as C_a.
    pub fn tip_relief_um(&self) -> [f64; 2] {
        self.modification
            .as_ref()
            .map_or([0.0; 2], ReliefProfile::tip_relief_um)
    }

    /// True when some slot has a non-zero unloaded gap (relief or a user STE table), so the node
    /// table needs per-pair labels at φ = 1 → 0.
    pub(crate) fn has_slot_gaps(&self) -> bool {
        self.ste.is_some() || self.modification.as_ref().is_some_and(|m| !m.is_zero())
    }

    /// True when the stiffness is given per tooth pair (the analytical model, or a table with
    /// more than one slot in use); a constant or slot-0-only stiffness is a mesh total.
    fn per_pair_stiffness(&self) -> bool {
        match &self.source {
            StiffnessSource::Analytical => true,
            StiffnessSource::Constant(_) => false,
            StiffnessSource::Table(t) => t.pairs() > 1,
        }
    }

    /// Unloaded gap of each slot at `phase` \[µm\]: the profile relief minus a user STE table's
    /// value (an STE table's e_j enters the kernels as g(q + e_j), a relief delays contact).
    pub fn slot_gaps_um(&self, phase: f64) -> [f64; MAX_PAIRS] {
        let mut g = match &self.modification {
            Some(m) => m.slot_gaps_um(phase),
            None => [0.0; MAX_PAIRS],
        };
        if let Some(s) = &self.ste {
            let e = s.sample(phase);
            for j in 0..MAX_PAIRS {
                g[j] -= e[j];
            }
        }
        g
    }

    /// The loaded (quasi-static) TE over one cycle at `samples` phases for the load
    /// `load_n_per_mm` (F_n = load × b), with the pair's per-slot stiffness and gaps.
    pub fn loaded_te(&self, load_n_per_mm: f64, samples: usize) -> Result<LoadedTe> {
        let force = load_n_per_mm * self.geometry.spec.face_width_mm;
        let eps = self.geometry.contact_ratio;
        let gaps = |phase: f64| self.slot_gaps_um(phase);
        if matches!(self.source, StiffnessSource::Analytical) && self.reference.len() == samples {
            // The reference cycle holds exactly the analytical values at i/N.
            // (The model itself between samples: the continuity test looks just before E.)
            let r = &self.reference;
            let model = crate::stiffness::AnalyticalModel::new(&self.geometry, &self.material)?;
            let k = |phase: f64| {
                let p = phase * samples as f64;
                if (p - p.round()).abs() < 1e-9 {
                    r.pair_n_per_m[(p.round() as usize) % samples]
                } else {
                    model.slot_stiffness(phase)
                }
            };
            return Ok(LoadedTe::solve(&k, &gaps, force, samples, eps));
        }
        let k = self.slot_stiffness_fn()?;
        Ok(LoadedTe::solve(&*k, &gaps, force, samples, eps))
    }

    /// LTE summary at `load_n_per_mm` over [`REFERENCE_SAMPLES`] phases, computed once per load.
    pub fn static_te(&self, load_n_per_mm: f64) -> LteSummary {
        let key = load_n_per_mm.to_bits();
        if let Some(s) = self
            .static_te
            .0
            .lock()
            .ok()
            .and_then(|c| c.get(&key).copied())
        {
            return s;
        }
        let s = self
            .loaded_te(load_n_per_mm, REFERENCE_SAMPLES)
            .map(|t| t.summary())
            .unwrap_or(LteSummary {
                mean: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
                pp: f64::NAN,
            });
        if let Ok(mut c) = self.static_te.0.lock() {
            c.insert(key, s);
        }
        s
    }

    /// Natural frequency f_n \[Hz\] (with a `[system]`: its mesh-dominant mode).
    pub fn natural_frequency_hz(&self) -> f64 {
        self.mass.natural_frequency_hz
    }

    /// The speed ratio that sets the RK4 step count at speed ratio Ω: Ω itself for the SDOF,
    /// f_mesh / f_highest with a `[system]` (its stiffest mode must be resolved too).
    pub fn step_speed_ratio(&self, speed_ratio: f64) -> f64 {
        match &self.system {
            None => speed_ratio,
            Some(s) => {
                let top = s
                    .modes
                    .modes
                    .iter()
                    .fold(0.0f64, |x, m| x.max(m.frequency_hz));
                speed_ratio * self.natural_frequency_hz() / top.max(self.natural_frequency_hz())
            }
        }
    }

    /// Mesh cycles per e-fold of the slowest free decay at speed ratio Ω and mesh damping
    /// ratio ξ: Ω/(2πξ) for the SDOF; with a `[system]` the largest f_mesh/(2π ξ_i f_i) over
    /// its modes (modal damping ratios ξ_i at this ξ).
    pub fn e_fold_cycles(&self, speed_ratio: f64, damping_ratio: f64) -> f64 {
        match &self.system {
            None => super::e_fold_cycles(speed_ratio, damping_ratio),
            Some(s) => {
                let xi0 = s.model.elements[0].damping_ratio;
                let f_mesh = speed_ratio * self.natural_frequency_hz();
                s.modes.modes.iter().fold(0.0f64, |e, m| {
                    let xi = m.damping_ratio + (damping_ratio - xi0) * m.mesh_damping_sensitivity;
                    e.max(super::e_fold_cycles(f_mesh / m.frequency_hz, xi))
                })
            }
        }
    }

    /// Mesh frequency \[Hz\] at pinion speed ω1 \[rad/s\]: z1·ω1/(2π).
    pub fn mesh_frequency_hz(&self, pinion_speed_rad_s: f64) -> f64 {
        self.geometry.spec.teeth[0] as f64 * pinion_speed_rad_s / (2.0 * std::f64::consts::PI)
    }

    /// Per-slot stiffness cycle sampled at `samples` phases i/samples.
    pub fn stiffness_cycle(&self, samples: usize) -> Result<MeshStiffnessTable> {
        Ok(match &self.source {
            StiffnessSource::Analytical => {
                crate::stiffness::analytical_table(&self.geometry, &self.material, samples)?
            }
            StiffnessSource::Constant(k) => MeshStiffnessTable::constant(*k, samples),
            StiffnessSource::Table(t) if t.len() == samples => t.clone(),
            StiffnessSource::Table(t) => MeshStiffnessTable {
                phase: (0..samples).map(|i| i as f64 / samples as f64).collect(),
                position_m: vec![f64::NAN; samples],
                pair_n_per_m: (0..samples)
                    .map(|i| t.sample(i as f64 / samples as f64))
                    .collect(),
            },
        })
    }

    /// Per-slot stiffness \[N/m\] at any phase: exact for the analytical and constant models,
    /// linearly interpolated for a user table.
    pub fn slot_stiffness_fn(&self) -> Result<Box<dyn Fn(f64) -> [f64; MAX_PAIRS] + '_>> {
        Ok(match &self.source {
            StiffnessSource::Analytical => {
                // Spur model, or the helical slice integral (same slots, see stiffness::helical).
                let model = crate::stiffness::MeshModel::new(&self.geometry, &self.material)?;
                Box::new(move |phase: f64| model.slot_stiffness(phase))
            }
            StiffnessSource::Constant(k) => {
                let k = *k;
                Box::new(move |_| [k, 0.0, 0.0])
            }
            StiffnessSource::Table(t) => Box::new(move |phase| t.sample(phase)),
        })
    }

    /// The node table for M = `steps_per_mesh` (2M nodes), normalised by k_m. See
    /// [`NodeTable::build`] for how cells containing a contact change are treated.
    ///
    /// With per-slot gaps (relief, a user STE table) the table keeps each physical pair's values
    /// together across φ = 1 → 0 ([`NodeTable::build_per_pair`]) and the gap columns hold
    /// −gap (a relief delays contact); without them it is built exactly as before.
    pub fn node_table(&self, steps_per_mesh: u32) -> Result<NodeTable> {
        self.node_table_with(steps_per_mesh, None)
    }

    /// The stiffness-only part of this pair's per-pair node table (gap columns zero): node
    /// tables of the same stiffness with other gaps can reuse it ([`Self::node_table_with`]).
    pub fn kappa_table(&self, steps_per_mesh: u32) -> Result<NodeTable> {
        let k = self.slot_stiffness_fn()?;
        Ok(NodeTable::build_per_pair(
            steps_per_mesh,
            self.mean_stiffness_n_per_m,
            &*k,
            &|_| [0.0; MAX_PAIRS],
        ))
    }

    /// [`Self::node_table`], reusing `kappa` (a [`Self::kappa_table`] of a pair with the same
    /// stiffness) for the stiffness columns when the table needs per-pair labels.
    pub fn node_table_with(
        &self,
        steps_per_mesh: u32,
        kappa: Option<&NodeTable>,
    ) -> Result<NodeTable> {
        let e = |phase: f64| self.slot_gaps_um(phase).map(|g| -g);
        if !self.has_slot_gaps() {
            let k = self.slot_stiffness_fn()?;
            return Ok(NodeTable::build(
                steps_per_mesh,
                self.mean_stiffness_n_per_m,
                &*k,
                &|_| [0.0; MAX_PAIRS],
            ));
        }
        if !self.per_pair_stiffness() {
            // A constant or slot-0-only stiffness has no pairs to keep apart: slot by slot.
            let k = self.slot_stiffness_fn()?;
            return Ok(NodeTable::build(
                steps_per_mesh,
                self.mean_stiffness_n_per_m,
                &*k,
                &e,
            ));
        }
        let mut t = match kappa {
            Some(t) => t.clone(),
            None => self.kappa_table(steps_per_mesh)?,
        };
        let nodes = t.data.len() / NODE_STRIDE;
        for n in 0..nodes {
            let en = e(n as f64 / nodes as f64);
            t.data[n * NODE_STRIDE + 3..n * NODE_STRIDE + 3 + MAX_PAIRS].copy_from_slice(&en);
        }
        Ok(t)
    }
}

/// Sub-intervals used to average a node cell that contains a contact change.
pub const JUMP_CELL_SUBSAMPLES: usize = 32;

impl NodeTable {
    /// A constant unit stiffness (κ = 1, one slot, no STE table) at M = `steps_per_mesh`:
    /// the classic constant-mesh-stiffness benchmark.
    pub fn unit_constant(steps_per_mesh: u32) -> NodeTable {
        NodeTable::build(steps_per_mesh, 1.0, &|_| [1.0, 0.0, 0.0], &|_| {
            [0.0; MAX_PAIRS]
        })
    }

    /// Builds the 2M-node table from per-slot stiffness `k(φ)` \[N/m\] (normalised by `k_m`) and
    /// per-slot STE `e(φ)` \[µm\].
    ///
    /// Node n (phase n/2M) stands for the cell of half a step around it. Where a slot enters or
    /// leaves contact inside that cell (and at φ = 0, where the slot labels shift by one pair)
    /// the node holds the cell average of k (midpoint rule, [`JUMP_CELL_SUBSAMPLES`] points), so
    /// the impulse of the stiffness jump is right whatever the jump's position relative to the
    /// nodes; elsewhere it holds the point value, which keeps RK4's fourth order on smooth
    /// stretches. Without this the error at a jump depends erratically on where the jump falls
    /// between nodes and does not converge with M (see the convergence study in docs/model.md).
    pub fn build(
        steps_per_mesh: u32,
        k_m: f64,
        k: &dyn Fn(f64) -> [f64; MAX_PAIRS],
        e: &dyn Fn(f64) -> [f64; MAX_PAIRS],
    ) -> NodeTable {
        Self::build_labelled(steps_per_mesh, k_m, k, e, false)
    }

    /// [`Self::build`] with each physical pair kept in its slot across φ = 1 → 0: the cell of
    /// node 0 straddles the relabelling, and its sub-samples before φ = 0 take slot j's value
    /// from slot j − 1 one cycle earlier (slot 0 there: the pair not yet in contact, k = 0). So
    /// node 0's κ_j is the cell average of the pair whose gap e_j(0) the node holds. With equal
    /// gaps in every slot both labellings give the same tooth force in exact arithmetic;
    /// [`Self::build`] is kept for those so existing results stay bit-identical.
    pub fn build_per_pair(
        steps_per_mesh: u32,
        k_m: f64,
        k: &dyn Fn(f64) -> [f64; MAX_PAIRS],
        e: &dyn Fn(f64) -> [f64; MAX_PAIRS],
    ) -> NodeTable {
        Self::build_labelled(steps_per_mesh, k_m, k, e, true)
    }

    fn build_labelled(
        steps_per_mesh: u32,
        k_m: f64,
        k_raw: &dyn Fn(f64) -> [f64; MAX_PAIRS],
        e: &dyn Fn(f64) -> [f64; MAX_PAIRS],
        per_pair: bool,
    ) -> NodeTable {
        let k = |phase: f64| -> [f64; MAX_PAIRS] {
            if per_pair && phase < 0.0 {
                let prev = k_raw(phase + 1.0);
                std::array::from_fn(|j| if j == 0 { 0.0 } else { prev[j - 1] })
            } else {
                k_raw(phase)
            }
        };
        let nodes = 2 * steps_per_mesh as usize;
        let half_cell = 0.25 / steps_per_mesh as f64;
        let mut data = vec![0.0; nodes * NODE_STRIDE];
        let mut slots = 1;
        for n in 0..nodes {
            let phase = n as f64 / nodes as f64;
            let mut kn = k(phase);
            let (lo, hi) = (k(phase - half_cell), k(phase + half_cell));
            for j in 0..MAX_PAIRS {
                let on = |v: [f64; MAX_PAIRS]| v[j] > 0.0;
                if n == 0 || on(lo) != on(kn) || on(hi) != on(kn) {
                    let w = 2.0 * half_cell / JUMP_CELL_SUBSAMPLES as f64;
                    kn[j] = (0..JUMP_CELL_SUBSAMPLES)
                        .map(|i| k(phase - half_cell + (i as f64 + 0.5) * w)[j])
                        .sum::<f64>()
                        / JUMP_CELL_SUBSAMPLES as f64;
                }
                if kn[j] > 0.0 {
                    slots = slots.max(j + 1);
                }
            }
            let en = e(phase);
            let row = &mut data[n * NODE_STRIDE..(n + 1) * NODE_STRIDE];
            for j in 0..MAX_PAIRS {
                row[j] = kn[j] / k_m;
                row[3 + j] = en[j];
            }
            row[6] = (2.0 * std::f64::consts::PI * phase).cos();
        }
        NodeTable {
            data,
            slots: slots as u32,
        }
    }
}
