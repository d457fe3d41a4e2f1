//! Tooth friction (issue 23): the `[friction]` table, the coefficient of an operating point
//! (constant μ or the ISO/TR 14179-2 mean coefficient μ_mz), the friction node table both
//! engines read beside the stiffness table, the quasi-static mesh efficiency and Ohlendorf's
//! gear loss factor H_V. The derivation is in docs/model.md ("Tooth friction").
//!
//! Sign convention: s is the contact position measured from the pitch point C along the line of
//! action, positive towards the pinion tip (E). Under rigid kinematics the sliding velocity is
//! s·(ω1 + ω2); it reverses at C. A tooth pair carrying the normal force F adds, in the x_d
//! equation, the friction term μ|F|Λ with Λ = σ tan α_wt + |s| (w1 − w2/u)/r_b1, σ = sign s,
//! w_i = m_e r_bi²/J_i the inertia shares (w1 + w2 = 1) and u = r_b2/r_b1.

use super::pair_model::{NodeTable, PairModel, StiffnessSource, JUMP_CELL_SUBSAMPLES};
use crate::error::{require_positive, Error, Result};
use crate::stiffness::MAX_PAIRS;
use serde::{Deserialize, Serialize};

/// `[friction]`: tooth friction. Either `coefficient = μ` (constant) or `model = "iso14179"`
/// with the lubricant and roughness inputs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// `"constant"` (default; needs `coefficient`) or `"iso14179"` (ISO/TR 14179-2 μ_mz).
    #[serde(default)]
    pub model: FrictionModel,
    /// Constant coefficient of friction μ (0 ≤ μ ≤ 0.3).
    pub coefficient: Option<f64>,
    /// Dynamic viscosity of the oil at its operating temperature η_oil \[mPa·s\] (iso14179).
    pub oil_viscosity_mpa_s: Option<f64>,
    /// Arithmetic mean roughness R_a, the mean of both flanks \[µm\] (iso14179).
    pub roughness_ra_um: Option<f64>,
    /// Lubricant factor X_L (iso14179; default 1.0, mineral oil).
    pub lubricant_factor: Option<f64>,
}

/// How the coefficient of friction is given.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrictionModel {
    /// `coefficient`: one μ for the whole mesh cycle.
    #[default]
    Constant,
    /// ISO/TR 14179-2's mean coefficient μ_mz of the operating point.
    Iso14179,
}

/// Largest constant coefficient accepted (dry steel on steel is about 0.6; lubricated gear
/// meshes run at 0.02–0.1).
pub const MAX_FRICTION_COEFFICIENT: f64 = 0.3;

/// The friction inputs of one operating point (lane values: every field is sweepable).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrictionPoint {
    /// The model.
    pub model: FrictionModel,
    /// μ (constant model) \[-\].
    pub coefficient: Option<f64>,
    /// η_oil \[mPa·s\].
    pub oil_viscosity_mpa_s: Option<f64>,
    /// R_a \[µm\].
    pub roughness_ra_um: Option<f64>,
    /// X_L \[-\].
    pub lubricant_factor: f64,
}

impl FrictionPoint {
    /// The point of a `[friction]` table.
    pub fn from_spec(s: &FrictionSpec) -> Self {
        FrictionPoint {
            model: s.model,
            coefficient: s.coefficient,
            oil_viscosity_mpa_s: s.oil_viscosity_mpa_s,
            roughness_ra_um: s.roughness_ra_um,
            lubricant_factor: s.lubricant_factor.unwrap_or(1.0),
        }
    }

    /// A constant coefficient μ.
    pub fn constant(mu: f64) -> Self {
        FrictionPoint {
            model: FrictionModel::Constant,
            coefficient: Some(mu),
            oil_viscosity_mpa_s: None,
            roughness_ra_um: None,
            lubricant_factor: 1.0,
        }
    }

    /// Checks the inputs of the model; errors name the `friction.*` key.
    pub fn validate(&self) -> Result<()> {
        match self.model {
            FrictionModel::Constant => {
                let mu = self.coefficient.ok_or_else(|| {
                    Error::input(
                        "friction.coefficient",
                        "(missing)",
                        "give coefficient = μ, or model = \"iso14179\" with oil_viscosity_mpa_s and roughness_ra_um",
                    )
                })?;
                if !(0.0..=MAX_FRICTION_COEFFICIENT).contains(&mu) {
                    return Err(Error::input(
                        "friction.coefficient",
                        mu,
                        format!("must be 0 ≤ μ ≤ {MAX_FRICTION_COEFFICIENT}"),
                    ));
                }
                for (k, v) in [
                    ("friction.oil_viscosity_mpa_s", self.oil_viscosity_mpa_s),
                    ("friction.roughness_ra_um", self.roughness_ra_um),
                ] {
                    if let Some(v) = v {
                        return Err(Error::input(
                            k,
                            v,
                            "is an input of model = \"iso14179\" (the constant model takes coefficient only)",
                        ));
                    }
                }
            }
            FrictionModel::Iso14179 => {
                if let Some(mu) = self.coefficient {
                    return Err(Error::input(
                        "friction.coefficient",
                        mu,
                        "give coefficient (constant μ) or model = \"iso14179\", not both",
                    ));
                }
                let need = |k: &str, v: Option<f64>| -> Result<f64> {
                    let v = v.ok_or_else(|| {
                        Error::input(k, "(missing)", "required with model = \"iso14179\"")
                    })?;
                    require_positive(k, v)?;
                    Ok(v)
                };
                need("friction.oil_viscosity_mpa_s", self.oil_viscosity_mpa_s)?;
                need("friction.roughness_ra_um", self.roughness_ra_um)?;
                require_positive("friction.lubricant_factor", self.lubricant_factor)?;
            }
        }
        Ok(())
    }

    /// The coefficient μ at an operating point with transverse load `load_n_per_mm` (F_bt/b)
    /// and pinion speed `omega1_rad_s` on `pair`.
    pub fn coefficient_at(&self, pair: &PairModel, load_n_per_mm: f64, omega1_rad_s: f64) -> f64 {
        match self.model {
            FrictionModel::Constant => self.coefficient.unwrap_or(0.0),
            FrictionModel::Iso14179 => iso14179_mu_mz(
                &IsoInputs::of(pair, load_n_per_mm, omega1_rad_s),
                self.oil_viscosity_mpa_s.unwrap_or(f64::NAN),
                self.roughness_ra_um.unwrap_or(f64::NAN),
                self.lubricant_factor,
            ),
        }
    }
}

/// The operating-point quantities of ISO/TR 14179-2's μ_mz, in the standard's units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IsoInputs {
    /// Transverse tooth load per face width F_bt/b \[N/mm\].
    pub load_n_per_mm: f64,
    /// Sum velocity at the pitch point v_ΣC = 2 v_t sin α_wt \[m/s\], v_t = ω1 r_w1.
    pub sum_velocity_m_s: f64,
    /// Reduced radius of curvature at the pitch point (normal section)
    /// ρ_redC = ρ1 ρ2/(ρ1 + ρ2)/cos β_b, ρ_i = r_bi tan α_wt \[mm\].
    pub reduced_radius_mm: f64,
}

impl IsoInputs {
    /// The quantities at `load_n_per_mm` and `omega1_rad_s` on `pair`.
    pub fn of(pair: &PairModel, load_n_per_mm: f64, omega1_rad_s: f64) -> Self {
        let g = &pair.geometry;
        let aw = g.working_pressure_angle_rad;
        let [rb1, rb2] = g.base_radius_m;
        let rw1 = rb1 / aw.cos();
        let vt = omega1_rad_s * rw1;
        let (r1, r2) = (rb1 * aw.tan(), rb2 * aw.tan());
        IsoInputs {
            load_n_per_mm,
            sum_velocity_m_s: 2.0 * vt * aw.sin(),
            reduced_radius_mm: r1 * r2 / (r1 + r2) / g.base_helix_angle_rad.cos() * 1e3,
        }
    }
}

/// ISO/TR 14179-2 mean coefficient of friction
/// μ_mz = 0.048 (F_bt/b / (v_ΣC ρ_redC))^0.2 η_oil^−0.05 R_a^0.25 X_L
/// (F_bt/b in N/mm, v_ΣC in m/s, ρ_redC in mm, η_oil in mPa·s, R_a in µm).
pub fn iso14179_mu_mz(i: &IsoInputs, eta_mpa_s: f64, ra_um: f64, xl: f64) -> f64 {
    0.048
        * (i.load_n_per_mm / (i.sum_velocity_m_s * i.reduced_radius_mm)).powf(0.2)
        * eta_mpa_s.powf(-0.05)
        * ra_um.powf(0.25)
        * xl
}

/// Ohlendorf's gear loss factor H_V = π(u + 1)/(z1 u cos β_b)·(1 − ε_α + ε1² + ε2²), ε1, ε2
/// the tip contact ratios (pinion: CE/p_bt, wheel: AC/p_bt); equal load sharing in double
/// contact, the pitch point inside single contact.
pub fn ohlendorf_loss_factor(pair: &PairModel) -> f64 {
    let g = &pair.geometry;
    let l = &g.line_of_action;
    let pb = g.base_pitch_m;
    let (e1, e2) = ((l.e - l.c) / pb, (l.c - l.a) / pb);
    let z1 = g.spec.teeth[0] as f64;
    let u = g.spec.teeth[1] as f64 / z1;
    let ea = (l.e - l.a) / pb;
    std::f64::consts::PI * (u + 1.0) / (z1 * u * g.base_helix_angle_rad.cos())
        * (1.0 - ea + e1 * e1 + e2 * e2)
}

/// −1, 0 or 1.
fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The per-pair kinematics of the friction terms on a spur pair: contact position s of slot j
/// at phase φ (from C, positive towards E) and whether it is on the path of contact.
struct Kinematics {
    /// A − C \[m\] (negative).
    a_minus_c: f64,
    /// Base pitch \[m\].
    pitch: f64,
    /// Path length AE \[m\].
    path: f64,
    /// Pinion base radius \[m\].
    rb1: f64,
}

impl Kinematics {
    fn of(pair: &PairModel) -> Self {
        let g = &pair.geometry;
        Kinematics {
            a_minus_c: g.line_of_action.a - g.line_of_action.c,
            pitch: g.base_pitch_m,
            path: g.line_of_action.length(),
            rb1: g.base_radius_m[0],
        }
    }

    /// (on the path, s) of slot j at phase `phase` with the slot's pair at (φ + j)·p_b from A.
    fn slot(&self, phase: f64, j: usize) -> (bool, f64) {
        let d = (phase + j as f64) * self.pitch;
        ((0.0..self.path).contains(&d), self.a_minus_c + d)
    }
}

/// The x_d friction gains of a pair at coefficient μ: (μ tan α_wt, μ (w1 − w2/u)) — the lane
/// parameters `friction_sign_gain`, `friction_slide_gain`.
pub fn lane_gains(pair: &PairModel, mu: f64) -> (f64, f64) {
    let g = &pair.geometry;
    let [w1, w2] = pair.inertia_shares;
    let u = g.base_radius_m[1] / g.base_radius_m[0];
    (mu * g.working_pressure_angle_rad.tan(), mu * (w1 - w2 / u))
}

/// Checks that friction can be modelled for `pair` (spur, SDOF); the error names `friction`.
pub fn check_supported(pair: &PairModel) -> Result<()> {
    if pair.geometry.is_helical() {
        return Err(Error::input(
            "friction",
            format!("helix_angle_deg = {}", pair.geometry.spec.helix_angle_deg),
            "tooth friction is not supported yet for helical pairs (spur pairs only)",
        ));
    }
    if pair.system.is_some() {
        return Err(Error::input(
            "friction",
            "[system]",
            "tooth friction is not supported yet with a [system] (SDOF lanes only)",
        ));
    }
    Ok(())
}

impl PairModel {
    /// True when the stiffness table holds a mesh total in slot 0 (constant stiffness, a
    /// slot-0-only table): the friction table then shares the load equally among the pairs in
    /// contact (Ohlendorf's assumption); otherwise by the pairs' stiffness.
    pub fn friction_equal_sharing(&self) -> bool {
        match &self.source {
            StiffnessSource::Analytical => false,
            StiffnessSource::Constant(_) => true,
            StiffnessSource::Table(t) => t.pairs() <= 1,
        }
    }

    /// The friction node table beside `stiffness` (this pair's node table at M =
    /// `steps_per_mesh`, 2M nodes): node n holds `[A0, A1, A2, B0, B1, B2, 0, 0]` with
    /// A_j = κ_j σ_j and B_j = κ_j |s_j|/r_b1 (the slot's relative stiffness times the sign and
    /// the size of its sliding), in the stiffness table's slots. Where the node's cell contains
    /// a contact change or the pitch point (σ reverses), or at node 0, the node holds the cell
    /// average of k_j σ_j/k_m and k_j|s_j|/(k_m r_b1) (the stiffness table's rule); elsewhere
    /// the point values, with κ_j taken from `stiffness` itself.
    pub fn friction_table(&self, steps_per_mesh: u32, stiffness: &NodeTable) -> Result<NodeTable> {
        use super::layout::NODE_STRIDE;
        check_supported(self)?;
        let kin = Kinematics::of(self);
        let k = self.slot_stiffness_fn()?;
        let k_m = self.mean_stiffness_n_per_m;
        let equal = self.friction_equal_sharing();
        // The per-pair labelling of the stiffness table (relief or STE table with per-pair
        // stiffness) keeps a pair in its slot across φ = 0; the slot-by-slot one wraps.
        let per_pair = !equal && (self.ste.is_some() || self.modification.is_some());
        let wrap = |phase: f64| {
            if per_pair {
                phase
            } else {
                phase.rem_euclid(1.0)
            }
        };
        // At a phase: the raw slot stiffness k_j [N/m] (the table's labelling), the slot's
        // sliding sign σ_j and |s_j|/r_b1 (equal sharing: slot 0 holds the means over the pairs
        // in contact), and a bit pattern of what is in contact.
        let point = |phase: f64| -> ([f64; MAX_PAIRS], [f64; MAX_PAIRS], [f64; MAX_PAIRS], u32) {
            let kk = if per_pair && phase < 0.0 {
                let prev = k(phase + 1.0);
                std::array::from_fn(|j| if j == 0 { 0.0 } else { prev[j - 1] })
            } else {
                k(phase)
            };
            let ph = wrap(phase);
            let (mut sg, mut sl, mut on) = ([0.0; MAX_PAIRS], [0.0; MAX_PAIRS], 0u32);
            if equal {
                let (mut n, mut sa, mut sb) = (0.0, 0.0, 0.0);
                for j in 0..MAX_PAIRS + 1 {
                    let (c, s) = kin.slot(ph.rem_euclid(1.0), j);
                    if c {
                        n += 1.0;
                        sa += sgn(s);
                        sb += s.abs() / kin.rb1;
                        on |= (1 << j) | (((s > 0.0) as u32) << (8 + j));
                    }
                }
                if n > 0.0 {
                    (sg[0], sl[0]) = (sa / n, sb / n);
                }
            } else {
                for j in 0..MAX_PAIRS {
                    let (_, s) = kin.slot(ph, j);
                    (sg[j], sl[j]) = (sgn(s), s.abs() / kin.rb1);
                    if kk[j] > 0.0 {
                        on |= (1 << j) | (((s > 0.0) as u32) << (8 + j));
                    }
                }
            }
            (kk, sg, sl, on)
        };
        let nodes = 2 * steps_per_mesh as usize;
        let half_cell = 0.25 / steps_per_mesh as f64;
        let mut data = vec![0.0; nodes * NODE_STRIDE];
        for n in 0..nodes {
            let phase = n as f64 / nodes as f64;
            let (_, sg, sl, on) = point(phase);
            let changes =
                n == 0 || point(phase - half_cell).3 != on || point(phase + half_cell).3 != on;
            let row = &mut data[n * NODE_STRIDE..(n + 1) * NODE_STRIDE];
            let krow = &stiffness.data[n * NODE_STRIDE..(n + 1) * NODE_STRIDE];
            for j in 0..MAX_PAIRS {
                if changes {
                    let w = 2.0 * half_cell / JUMP_CELL_SUBSAMPLES as f64;
                    let (mut sa, mut sb) = (0.0, 0.0);
                    for i in 0..JUMP_CELL_SUBSAMPLES {
                        let (kk, sg, sl, _) = point(phase - half_cell + (i as f64 + 0.5) * w);
                        sa += kk[j] * sg[j];
                        sb += kk[j] * sl[j];
                    }
                    row[j] = sa / JUMP_CELL_SUBSAMPLES as f64 / k_m;
                    row[3 + j] = sb / JUMP_CELL_SUBSAMPLES as f64 / k_m;
                } else {
                    // Point values with the stiffness table's own κ_j.
                    row[j] = krow[j] * sg[j];
                    row[3 + j] = krow[j] * sl[j];
                }
            }
        }
        Ok(NodeTable {
            data,
            slots: stiffness.slots,
        })
    }

    /// Quasi-static mesh efficiency at `load_n_per_mm` with constant μ over `samples` phases:
    /// the per-pair loads F_j(φ) of the loaded-TE solution (stiffness-weighted sharing with
    /// the pair's gaps; equal sharing for a mesh-total stiffness), rigid kinematics,
    /// η = 1 − P_fr/P_in with P_fr = μ Σ_j F_j |s_j| (ω1 + ω2) and
    /// P_in = ω1 Σ_j F_j (r_b1 + μ σ_j X1j), X1j = r_b1 tan α_wt + s_j (the pinion torque).
    pub fn quasi_static_efficiency(
        &self,
        load_n_per_mm: f64,
        mu: f64,
        samples: usize,
    ) -> Result<f64> {
        check_supported(self)?;
        let kin = Kinematics::of(self);
        let k = self.slot_stiffness_fn()?;
        let g = &self.geometry;
        let [rb1, rb2] = g.base_radius_m;
        let tan_a = g.working_pressure_angle_rad.tan();
        let force = load_n_per_mm * g.spec.face_width_mm;
        let equal = self.friction_equal_sharing();
        let (mut loss, mut input) = (0.0, 0.0);
        for i in 0..samples {
            let phase = i as f64 / samples as f64;
            // (F_j, s_j) of the pairs in contact.
            let mut pairs: Vec<(f64, f64)> = Vec::new();
            if equal {
                let on: Vec<f64> = (0..=MAX_PAIRS)
                    .map(|j| kin.slot(phase, j))
                    .filter(|p| p.0)
                    .map(|p| p.1)
                    .collect();
                for s in &on {
                    pairs.push((force / on.len() as f64, *s));
                }
            } else {
                let kk = k(phase);
                let e = self.slot_gaps_um(phase);
                let x = crate::stiffness::loaded_te::solve_load_sharing(&kk, &e, force * 1e6);
                for j in 0..MAX_PAIRS {
                    let f = kk[j] * (x - e[j]).max(0.0) * 1e-6;
                    if f > 0.0 {
                        pairs.push((f, kin.slot(phase, j).1));
                    }
                }
            }
            for (f, s) in pairs {
                loss += mu * f * s.abs() * (1.0 / rb1 + 1.0 / rb2);
                input += f * (rb1 + mu * s.signum() * (rb1 * tan_a + s)) / rb1;
            }
        }
        Ok(1.0 - loss / input)
    }
}
