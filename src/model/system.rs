//! The gear-rotor-bearing system around the mesh (`[system]`): drive inertias on torsional
//! shafts and the pinion and wheel on bearings along the line of action, as a lumped linear
//! model with one nonlinear mesh spring (and optional bearing clearances).
//!
//! Physical coordinates (only those present): motor θ_m, pinion θ_1, wheel θ_2, load θ_L
//! \[rad\], pinion y_1 and wheel y_2 \[m\] along the line of action, with the diagonal mass
//! matrix M = diag(J_m, J_1, J_2, J_L, m_1, m_2). Every element deforms by one linear
//! combination r_e = B_e·u of them:
//!
//! | element | deformation r_e | stiffness |
//! |---|---|---|
//! | mesh | r_b1 θ_1 − r_b2 θ_2 + y_1 − y_2 \[m\] (= x_d) | k(t) as the SDOF, with backlash |
//! | input shaft | θ_m − θ_1 \[rad\] | `input_shaft_stiffness_nm_per_rad` |
//! | output shaft | θ_2 − θ_L \[rad\] | `output_shaft_stiffness_nm_per_rad` |
//! | pinion bearing | y_1 \[m\] | `bearing_stiffness_n_per_um[0]`, clearance law |
//! | wheel bearing | y_2 \[m\] | `bearing_stiffness_n_per_um[1]`, clearance law |
//!
//! so K = Bᵀ diag(k_e) B and C = Bᵀ diag(c_e) B. The motor torque drives θ_m (θ_1 without an
//! input shaft), the load torque resists at θ_L (θ_2): T_1 = F_n r_b1, T_2 = F_n r_b2. These
//! loads are balanced by the static element forces f_s (mesh F_n, shafts F_n at their base
//! circle, bearings −F_n and +F_n), P = Bᵀ f_s, so in the element coordinates r = B u the
//! equations of motion are exactly
//!
//!   r'' = G·(f_s − f(r, r')),   G = B M⁻¹ Bᵀ,
//!
//! the form both engines integrate (x_d is r_0): the rigid-body rotation carries no element
//! force and drops out, so 6 physical degrees of freedom need at most 5 coordinates. An
//! infinite drive inertia (`inf`) is a speed source (its column of M⁻¹ is 0). Without a
//! `[system]` (or with rigid shafts and bearings: no stiffness given), G = 1/m_e and the model
//! is the seed's SDOF, integrated by the SDOF kernel itself.
//!
//! Damping: the mesh keeps the SDOF's c_0 = 2ξ√(k_m m_e) (ξ = `[dynamics] damping_ratio`, m_e
//! of the pinion and wheel inertias); a shaft or bearing e has c_e = 2ξ_e √(k_e/G_ee) (ξ_e its
//! damping ratio against its own effective mass 1/G_ee).

use super::layout::{SystemParams, MAX_DOF};
use crate::error::{require_non_negative, require_positive, Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Default damping ratio of shafts and bearings when not given.
pub const DEFAULT_ELEMENT_DAMPING_RATIO: f64 = 0.02;
/// Default mesh-energy fraction above which a mode is drawn as a resonance line.
pub const DEFAULT_MESH_ENERGY_THRESHOLD: f64 = 0.10;

/// `[system]`: what surrounds the mesh. Every key is optional; a shaft is modelled when its
/// stiffness is given, a bearing when its stiffness is.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    /// Motor (driving) inertia J_m \[kg·m²\]; `inf` for a speed source. Without an input
    /// shaft it is lumped with the pinion (a rigid shaft).
    pub motor_inertia_kg_m2: Option<f64>,
    /// Torsional stiffness of the input shaft (motor–pinion) \[N·m/rad\].
    pub input_shaft_stiffness_nm_per_rad: Option<f64>,
    /// Damping ratio of the input shaft; default 0.02.
    pub input_shaft_damping_ratio: Option<f64>,
    /// Load (driven) inertia J_L \[kg·m²\]; `inf` for a speed sink. Without an output shaft it
    /// is lumped with the wheel.
    pub load_inertia_kg_m2: Option<f64>,
    /// Torsional stiffness of the output shaft (wheel–load) \[N·m/rad\].
    pub output_shaft_stiffness_nm_per_rad: Option<f64>,
    /// Damping ratio of the output shaft; default 0.02.
    pub output_shaft_damping_ratio: Option<f64>,
    /// Bearing stiffness along the line of action `[pinion, wheel]` \[N/µm\]; `inf` for a rigid
    /// bearing.
    pub bearing_stiffness_n_per_um: Option<[f64; 2]>,
    /// Damping ratio of the bearings; default 0.02.
    pub bearing_damping_ratio: Option<f64>,
    /// Total radial clearance of each bearing `[pinion, wheel]` \[µm\] (the backlash law:
    /// contact on either side, free inside); default 0.
    pub bearing_clearance_um: Option<[f64; 2]>,
    /// Translational masses of pinion and wheel (with what moves with them) \[kg\]; default:
    /// the solid blanks.
    pub gear_mass_kg: Option<[f64; 2]>,
}

/// The elements of the lumped model, in coordinate order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Element {
    /// The mesh spring (coordinate x_d).
    Mesh,
    /// Motor–pinion shaft.
    InputShaft,
    /// Wheel–load shaft.
    OutputShaft,
    /// Pinion bearing.
    PinionBearing,
    /// Wheel bearing.
    WheelBearing,
}

impl Element {
    /// Snake-case name (JSON, CSV).
    pub fn name(self) -> &'static str {
        match self {
            Element::Mesh => "mesh",
            Element::InputShaft => "input_shaft",
            Element::OutputShaft => "output_shaft",
            Element::PinionBearing => "pinion_bearing",
            Element::WheelBearing => "wheel_bearing",
        }
    }
}

/// Physical degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Dof {
    /// Motor rotation \[rad\].
    MotorRotation,
    /// Pinion rotation \[rad\].
    PinionRotation,
    /// Wheel rotation \[rad\].
    WheelRotation,
    /// Load rotation \[rad\].
    LoadRotation,
    /// Pinion displacement along the line of action \[m\].
    PinionTranslation,
    /// Wheel displacement along the line of action \[m\].
    WheelTranslation,
}

impl Dof {
    /// Snake-case name with unit.
    pub fn name(self) -> &'static str {
        match self {
            Dof::MotorRotation => "motor_theta_rad",
            Dof::PinionRotation => "pinion_theta_rad",
            Dof::WheelRotation => "wheel_theta_rad",
            Dof::LoadRotation => "load_theta_rad",
            Dof::PinionTranslation => "pinion_y_m",
            Dof::WheelTranslation => "wheel_y_m",
        }
    }
}

/// One element of the resolved model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElementModel {
    /// Which element.
    pub element: Element,
    /// Stiffness k_e \[N/m or N·m/rad\] (the mesh: k_m).
    pub stiffness: f64,
    /// Damping ratio ξ_e.
    pub damping_ratio: f64,
    /// Total clearance \[µm\] (bearings; 0 otherwise).
    pub clearance_um: f64,
    /// Static element force per newton of mean normal load F_n \[N/N or N·m/N\].
    pub static_force_per_n: f64,
    /// Scale from the element's deformation to µm at the base circle (1e6 for m; r_b·1e6 for
    /// rad): the kernel's coordinate units.
    pub to_um: f64,
}

/// The resolved lumped model of one pair under one `[system]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SystemModel {
    /// Physical degrees of freedom, in matrix order.
    pub dofs: Vec<Dof>,
    /// Their inertias / masses \[kg·m² or kg\] (may be infinite).
    pub masses: Vec<f64>,
    /// Elements, mesh first (the kernel's coordinate order).
    pub elements: Vec<ElementModel>,
    /// B: row e is element e's deformation per physical coordinate.
    pub b: Vec<Vec<f64>>,
    /// m_e of the pinion and wheel inertias, J1 J2/(J1 r_b2² + J2 r_b1²) \[kg\]: the mesh damping
    /// is the SDOF's, c_0 = 2ξ√(k_m m_e), whatever surrounds the mesh.
    pub mesh_damping_mass_kg: f64,
}

/// The inputs of [`SystemModel::resolve`] that come from the pair.
#[derive(Debug, Clone, Copy)]
pub struct PairInputs {
    /// Pinion and wheel inertias \[kg·m²\] (`[dynamics] inertia_kg_m2` or the solid blanks).
    pub inertia_kg_m2: [f64; 2],
    /// Base radii \[m\].
    pub base_radius_m: [f64; 2],
    /// Solid-blank masses \[kg\] (default translational masses).
    pub blank_mass_kg: [f64; 2],
    /// Mean mesh stiffness k_m \[N/m\].
    pub mean_stiffness_n_per_m: f64,
    /// Mesh damping ratio ξ (of the case; a lane may override it).
    pub damping_ratio: f64,
}

fn ratio(field: &str, x: Option<f64>) -> Result<f64> {
    let x = x.unwrap_or(DEFAULT_ELEMENT_DAMPING_RATIO);
    require_non_negative(field, x)?;
    if x >= 1.0 {
        return Err(Error::input(
            field,
            x,
            "must be < 1 (an underdamped element)",
        ));
    }
    Ok(x)
}

/// A positive inertia, `inf` allowed where `inf_ok`.
fn inertia(field: &str, x: f64, inf_ok: bool) -> Result<f64> {
    if x == f64::INFINITY && inf_ok {
        return Ok(x);
    }
    if x == f64::INFINITY {
        return Err(Error::input(
            field,
            x,
            "an infinite drive inertia needs its shaft (give the shaft stiffness): lumped with \
             the gear it would stop the pair",
        ));
    }
    require_positive(field, x)?;
    Ok(x)
}

impl SystemSpec {
    /// True when the spec adds degrees of freedom (a shaft or a flexible bearing): the SDOF
    /// kernel cannot integrate it.
    pub fn adds_dofs(&self) -> bool {
        self.input_shaft_stiffness_nm_per_rad.is_some()
            || self.output_shaft_stiffness_nm_per_rad.is_some()
            || self
                .bearing_stiffness_n_per_um
                .is_some_and(|k| k.iter().any(|k| k.is_finite()))
    }

    /// Refuses a damping ratio of an element the drive does not have (it would be ignored): a
    /// shaft's without its stiffness, the bearings' with both bearings rigid. A drive inertia
    /// without its shaft is not refused: it is lumped with its gear (a rigid shaft).
    pub fn check_orphans(&self) -> Result<()> {
        let orphans = [
            (
                "system.input_shaft_damping_ratio",
                self.input_shaft_damping_ratio,
                self.input_shaft_stiffness_nm_per_rad,
                "system.input_shaft_stiffness_nm_per_rad",
            ),
            (
                "system.output_shaft_damping_ratio",
                self.output_shaft_damping_ratio,
                self.output_shaft_stiffness_nm_per_rad,
                "system.output_shaft_stiffness_nm_per_rad",
            ),
        ];
        for (field, v, shaft, shaft_key) in orphans {
            if let (Some(v), None) = (v, shaft) {
                return Err(Error::input(
                    field,
                    crate::error::num(v),
                    format!("belongs to a shaft the drive does not have: give {shaft_key} too, or drop {field}"),
                ));
            }
        }
        if let Some(xi) = self.bearing_damping_ratio {
            let rigid = self
                .bearing_stiffness_n_per_um
                .is_none_or(|k| k.iter().all(|k| k.is_infinite() && *k > 0.0));
            if rigid {
                return Err(Error::input(
                    "system.bearing_damping_ratio",
                    crate::error::num(xi),
                    "damps bearings the drive does not have (both rigid): give system.bearing_stiffness_n_per_um too, or drop it",
                ));
            }
        }
        Ok(())
    }

    /// Pinion and wheel inertias with the drive inertias of rigid shafts lumped in.
    pub fn lumped_inertia_kg_m2(&self, blanks: [f64; 2]) -> Result<[f64; 2]> {
        let mut j = blanks;
        if self.input_shaft_stiffness_nm_per_rad.is_none() {
            if let Some(jm) = self.motor_inertia_kg_m2 {
                j[0] += inertia("system.motor_inertia_kg_m2", jm, false)?;
            }
        }
        if self.output_shaft_stiffness_nm_per_rad.is_none() {
            if let Some(jl) = self.load_inertia_kg_m2 {
                j[1] += inertia("system.load_inertia_kg_m2", jl, false)?;
            }
        }
        Ok(j)
    }
}

impl SystemModel {
    /// Resolves `[system]` on a pair; every error names its key.
    pub fn resolve(s: &SystemSpec, p: &PairInputs) -> Result<Self> {
        let [r1, r2] = p.base_radius_m;
        let j = s.lumped_inertia_kg_m2(p.inertia_kg_m2)?;
        let mut dofs = Vec::new();
        let mut masses = Vec::new();
        let mut add = |d: Dof, m: f64| {
            dofs.push(d);
            masses.push(m);
            dofs.len() - 1
        };
        let shaft_in = s.input_shaft_stiffness_nm_per_rad;
        let shaft_out = s.output_shaft_stiffness_nm_per_rad;
        let need = |field: &str, v: Option<f64>, shaft: &str| {
            v.ok_or_else(|| {
                Error::input(
                    field,
                    "(missing)",
                    format!("required with {shaft} (may be inf)"),
                )
            })
        };
        s.check_orphans()?;
        let motor = match shaft_in {
            Some(k) => {
                require_positive("system.input_shaft_stiffness_nm_per_rad", k)?;
                let jm = need(
                    "system.motor_inertia_kg_m2",
                    s.motor_inertia_kg_m2,
                    "system.input_shaft_stiffness_nm_per_rad",
                )?;
                Some(add(
                    Dof::MotorRotation,
                    inertia("system.motor_inertia_kg_m2", jm, true)?,
                ))
            }
            None => None,
        };
        let pin = add(Dof::PinionRotation, j[0]);
        let whl = add(Dof::WheelRotation, j[1]);
        let load = match shaft_out {
            Some(k) => {
                require_positive("system.output_shaft_stiffness_nm_per_rad", k)?;
                let jl = need(
                    "system.load_inertia_kg_m2",
                    s.load_inertia_kg_m2,
                    "system.output_shaft_stiffness_nm_per_rad",
                )?;
                Some(add(
                    Dof::LoadRotation,
                    inertia("system.load_inertia_kg_m2", jl, true)?,
                ))
            }
            None => None,
        };
        let kb = s.bearing_stiffness_n_per_um.unwrap_or([f64::INFINITY; 2]);
        let cl = s.bearing_clearance_um.unwrap_or([0.0; 2]);
        let gm = s.gear_mass_kg.unwrap_or(p.blank_mass_kg);
        let mut bearing = [None; 2];
        for g in 0..2 {
            let field = format!("system.bearing_stiffness_n_per_um[{g}]");
            if kb[g].is_nan() || kb[g] <= 0.0 {
                return Err(Error::input(
                    field,
                    kb[g],
                    "must be > 0 (inf: a rigid bearing)",
                ));
            }
            require_non_negative(&format!("system.bearing_clearance_um[{g}]"), cl[g])?;
            if kb[g].is_finite() {
                require_positive(&format!("system.gear_mass_kg[{g}]"), gm[g])?;
                let d = [Dof::PinionTranslation, Dof::WheelTranslation][g];
                bearing[g] = Some(add(d, gm[g]));
            } else if cl[g] > 0.0 {
                return Err(Error::input(
                    format!("system.bearing_clearance_um[{g}]"),
                    cl[g],
                    "a clearance needs a finite bearing stiffness (bearing_stiffness_n_per_um)",
                ));
            }
        }
        let n = dofs.len();
        let row = |terms: &[(usize, f64)]| {
            let mut r = vec![0.0; n];
            for &(i, c) in terms {
                r[i] += c;
            }
            r
        };
        let mut mesh_terms = vec![(pin, r1), (whl, -r2)];
        if let Some(y1) = bearing[0] {
            mesh_terms.push((y1, 1.0));
        }
        if let Some(y2) = bearing[1] {
            mesh_terms.push((y2, -1.0));
        }
        let mut elements = vec![ElementModel {
            element: Element::Mesh,
            stiffness: p.mean_stiffness_n_per_m,
            damping_ratio: p.damping_ratio,
            clearance_um: 0.0,
            static_force_per_n: 1.0,
            to_um: 1e6,
        }];
        let mut b = vec![row(&mesh_terms)];
        if let (Some(m), Some(k)) = (motor, shaft_in) {
            elements.push(ElementModel {
                element: Element::InputShaft,
                stiffness: k,
                damping_ratio: ratio(
                    "system.input_shaft_damping_ratio",
                    s.input_shaft_damping_ratio,
                )?,
                clearance_um: 0.0,
                static_force_per_n: r1,
                to_um: r1 * 1e6,
            });
            b.push(row(&[(m, 1.0), (pin, -1.0)]));
        }
        if let (Some(l), Some(k)) = (load, shaft_out) {
            elements.push(ElementModel {
                element: Element::OutputShaft,
                stiffness: k,
                damping_ratio: ratio(
                    "system.output_shaft_damping_ratio",
                    s.output_shaft_damping_ratio,
                )?,
                clearance_um: 0.0,
                static_force_per_n: r2,
                to_um: r2 * 1e6,
            });
            b.push(row(&[(whl, 1.0), (l, -1.0)]));
        }
        let xi_b = ratio("system.bearing_damping_ratio", s.bearing_damping_ratio)?;
        for g in 0..2 {
            if let Some(y) = bearing[g] {
                elements.push(ElementModel {
                    element: [Element::PinionBearing, Element::WheelBearing][g],
                    stiffness: kb[g] * 1e6,
                    damping_ratio: xi_b,
                    clearance_um: cl[g],
                    static_force_per_n: if g == 0 { -1.0 } else { 1.0 },
                    to_um: 1e6,
                });
                b.push(row(&[(y, 1.0)]));
            }
        }
        debug_assert!(elements.len() <= MAX_DOF);
        Ok(Self {
            dofs,
            masses,
            elements,
            b,
            mesh_damping_mass_kg: super::equivalent_mass(j, p.base_radius_m),
        })
    }

    /// Coordinates the kernels integrate (elements; 1 = the SDOF).
    pub fn dof(&self) -> usize {
        self.elements.len()
    }

    /// The mass matrix M (diagonal; infinite inertias as given).
    pub fn mass_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&DVector::from_vec(self.masses.clone()))
    }

    fn b_matrix(&self) -> DMatrix<f64> {
        let n = self.dofs.len();
        DMatrix::from_fn(self.elements.len(), n, |e, i| self.b[e][i])
    }

    /// The stiffness matrix K = Bᵀ diag(k_e) B at the mean mesh stiffness.
    pub fn stiffness_matrix(&self) -> DMatrix<f64> {
        let b = self.b_matrix();
        let k = DMatrix::from_diagonal(&DVector::from_iterator(
            self.elements.len(),
            self.elements.iter().map(|e| e.stiffness),
        ));
        b.transpose() * k * b
    }

    /// Element damping coefficients \[N·s/m or N·m·s/rad\]: the mesh's c_0 = 2ξ√(k_m m_e)
    /// with ξ = `mesh_damping_ratio` (the SDOF's, [`Self::mesh_damping_mass_kg`]); a shaft's or
    /// bearing's c_e = 2ξ_e √(k_e/G_ee) (its own effective mass 1/G_ee).
    pub fn damping_coefficients(&self, mesh_damping_ratio: f64) -> Vec<f64> {
        let g = self.element_gain();
        self.elements
            .iter()
            .enumerate()
            .map(|(e, el)| {
                if e == 0 {
                    2.0 * mesh_damping_ratio * (el.stiffness * self.mesh_damping_mass_kg).sqrt()
                } else {
                    2.0 * el.damping_ratio * (el.stiffness / g[(e, e)]).sqrt()
                }
            })
            .collect()
    }

    /// The damping matrix C = Bᵀ diag(c_e) B (the mesh at its resolved ξ).
    pub fn damping_matrix(&self) -> DMatrix<f64> {
        let b = self.b_matrix();
        let c = self.damping_coefficients(self.elements[0].damping_ratio);
        b.transpose() * DMatrix::from_diagonal(&DVector::from_vec(c)) * b
    }

    /// G = B M⁻¹ Bᵀ in the elements' own units (1/M = 0 for an infinite inertia).
    pub fn element_gain(&self) -> DMatrix<f64> {
        let b = self.b_matrix();
        let minv = DMatrix::from_diagonal(&DVector::from_iterator(
            self.masses.len(),
            self.masses.iter().map(|m| 1.0 / m),
        ));
        &b * minv * b.transpose()
    }

    /// The kernel's lane parameters at mesh frequency `f_mesh_hz`, normal load `normal_load_n`
    /// and mesh damping ratio `mesh_damping_ratio`: coordinates in µm at the base circle, time
    /// in mesh periods, forces in µm of k_m deflection. `x0_um` and `v0`: the mesh
    /// coordinate's initial value and rate; the others start at their static deflection, at
    /// rest.
    pub fn lane(
        &self,
        f_mesh_hz: f64,
        normal_load_n: f64,
        mesh_damping_ratio: f64,
        x0_um: f64,
        v0: f64,
    ) -> SystemParams<f64> {
        let km = self.elements[0].stiffness;
        let g = self.element_gain();
        let c = self.damping_coefficients(mesh_damping_ratio);
        let d = self.dof();
        let mut p = SystemParams::<f64> {
            dof: d as u32,
            ..Default::default()
        };
        // Coordinates ρ_e = s_e·r_e [µm]; forces φ_e = f_e·1e12/(s_e·k_m) [µm of k_m
        // deflection] (the mesh: F/k_m in µm; a shaft: its torque over r_b, likewise), so
        // ρ'' = Ĝ(φ_s − φ) with Ĝ_ej = s_e s_j G_ej k_m/(1e12 f_mesh²) and φ_e = k̂_e ρ_e +
        // ĉ_e ρ'_e, k̂_e = k_e·1e12/(s_e² k_m), ĉ_e = c_e f_mesh·1e12/(s_e² k_m).
        let f2 = f_mesh_hz * f_mesh_hz;
        for (e, el) in self.elements.iter().enumerate() {
            let s = el.to_um;
            for (j, elj) in self.elements.iter().enumerate() {
                p.gain[e * MAX_DOF + j] = s * elj.to_um * g[(e, j)] * km / (1e12 * f2);
            }
            let w = 1e12 / (s * s * km);
            p.stiffness[e] = el.stiffness * w;
            p.damping[e] = c[e] * f_mesh_hz * w;
            p.static_force[e] = el.static_force_per_n * normal_load_n * 1e12 / (s * km);
            p.clearance[e] = el.clearance_um * 0.5;
        }
        p.coord0[0] = x0_um;
        p.rate0[0] = v0;
        for e in 1..d {
            let k = p.stiffness[e];
            let f = p.static_force[e];
            p.coord0[e] = f / k + f.signum() * p.clearance[e];
        }
        p
    }
}
