//! Mesh stiffness of a helical pair by the slice method, in its exact cumulative-integral form.
//!
//! # Model (the "traditional" slice model; Wan, Cao, Zi, He & He, MMT 92, 2015)
//! The face width b is cut into thin transverse slices; each slice is a spur pair of the
//! **transverse** section (z, m_t, α_t, base radii, the transverse tooth thickness, see
//! [`crate::geometry`]) evaluated with the spur model of [`super::analytical`] (PEM bending,
//! shear and axial compression, the Sainsot fillet foundation, the linear Hertz term) per unit
//! face width: k′(s) = k_pair(s)/b, exact because every compliance of that model is ∝ 1/b.
//! The slices are independent springs (no load spreading along the contact line; see
//! docs/model.md for what that misses).
//!
//! **Load direction.** The tooth force acts along the normal line of action, F_bn, inclined at
//! β_b to the transverse plane. Its transverse component F_bt = F_bn cos β_b loads the transverse
//! section (the axial component F_bn sin β_b is neglected, as in the traditional slice model; Wang
//! et al., MSSP 106, 2018, show that this is accurate at small β and stiffens the pair as β grows).
//! The section's deflection along the transverse line of action is δ_t = F_bt/k_sec, so along
//! the normal k_n = F_bn/δ_n = k_sec/cos²β_b, and projected back onto the transverse line of
//! action (the model's one coordinate) k_t = k_n cos²β_b = k_sec: the transverse-section
//! stiffness is the transverse mesh stiffness with no extra factor. The normal-section variant
//! (a virtual spur gear z_n, m_n, α_n per unit contact-line length, k′_t = k′_n cos β_b) is not
//! used.
//!
//! **Position of a slice.** Tooth pair n's contact line runs on the transverse path of contact
//! from its trailing face end at u_t = (φ + n)·p_bt (measured from A) to its leading end
//! u_t + b tan β_b (b tan β_b = ε_β p_bt, the stagger); a slice at distance b_s from the trailing
//! face end sits at u_t + b_s tan β_b and is in contact while 0 ≤ u < g_α = AE. Summed over the
//! slices (Δb → 0):
//! ```text
//! k_n(φ) = ∫_0^b k′(u_t + z tan β_b)·1[0 ≤ · < g_α] dz = [K(clip(u_t + ε_β p_bt)) − K(clip(u_t))] / tan β_b
//! K(u)   = ∫_0^u k′(v) dv        (cumulative single-pair stiffness along the active path)
//! ```
//! ([`SliceMethod::Exact`], the N_s → ∞ limit of the slice sum, no slice-count error;
//! Wan et al. call it the accumulated-integral PEM). K is tabulated once on
//! [`HELICAL_GRID_INTERVALS`] intervals of AE (Gauss–Legendre per interval) and interpolated
//! with cubic Hermite polynomials (K′ = k′ known at the nodes). [`SliceMethod::Slices`]`(N_s)`
//! evaluates the finite slice sum (slice centres z_j = (j + ½)b/N_s) with the PEM at every
//! slice, for the convergence study.
//!
//! # Slots
//! Tooth pair n goes to slot n mod 3 ([`MAX_PAIRS`]). Pairs in contact at one phase are
//! consecutive (ε_γ p_bt is the time a pair spends in contact), so while ε_γ ≤ 3 each slot holds
//! exactly one tooth pair, and slot 0 (the pair whose trailing end lies in [A, A + p_bt)) is
//! always in contact. For ε_γ > 3 two pairs share a slot. That is exact for the dynamics as long
//! as all pairs have the same unloaded gap: Σ_j k_j g(x + e_j) = (Σ_j k_j) g(x) when every e_j = 0
//! (no per-pair STE table; the harmonic STE is common to all pairs), so only the per-slot
//! breakdown is then a grouping, not the total.

use super::analytical::AnalyticalModel;
use super::quadrature::GaussLegendre;
use super::table::{MeshStiffnessTable, MAX_PAIRS};
use crate::error::{Error, Result};
use crate::geometry::{MaterialSpec, PairGeometry};

/// Intervals of the path of contact on which the cumulative stiffness K is tabulated.
pub const HELICAL_GRID_INTERVALS: usize = 256;

/// Gauss–Legendre points per grid interval for K.
const GRID_GAUSS_POINTS: usize = 4;

/// How the slices are summed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SliceMethod {
    /// The exact integral over the face (infinitely many slices); the default.
    #[default]
    Exact,
    /// N_s slices of width b/N_s, centred at (j + ½)b/N_s.
    Slices(usize),
}

/// The slice model of a helical pair (also valid, and then the spur model, for β = 0 only with
/// [`SliceMethod::Slices`]; spur pairs use [`AnalyticalModel`] directly).
#[derive(Debug, Clone)]
pub struct HelicalMesh {
    model: AnalyticalModel,
    method: SliceMethod,
    t1a: f64,
    path: f64,
    pitch: f64,
    stagger: f64,
    width: f64,
    tan_beta_b: f64,
    h: f64,
    k_nodes: Vec<f64>,
    cum: Vec<f64>,
}

impl HelicalMesh {
    /// Builds the slice model of `geom` (β > 0 for [`SliceMethod::Exact`]).
    pub fn new(geom: &PairGeometry, material: &MaterialSpec, method: SliceMethod) -> Result<Self> {
        let model = AnalyticalModel::new(geom, material)?;
        let l = geom.line_of_action;
        let width = geom.face_width_m();
        let stagger = geom.contact_line_stagger_m();
        match method {
            SliceMethod::Exact if stagger <= 0.0 => {
                return Err(Error::input(
                    "pair.helix_angle_deg",
                    geom.spec.helix_angle_deg,
                    "the exact slice integral needs β > 0 (a spur pair uses the spur model)",
                ))
            }
            SliceMethod::Slices(0) => {
                return Err(Error::input("slices", 0, "needs at least one slice"))
            }
            _ => {}
        }
        let path = l.length();
        let n = HELICAL_GRID_INTERVALS;
        let h = path / n as f64;
        let line = |u: f64| model.pair_stiffness(l.a + u) / width;
        let mut k_nodes = Vec::new();
        let mut cum = Vec::new();
        if method == SliceMethod::Exact {
            let q = GaussLegendre::new(GRID_GAUSS_POINTS);
            k_nodes = (0..=n).map(|i| line(i as f64 * h)).collect();
            cum.push(0.0);
            for i in 0..n {
                let a = i as f64 * h;
                let v = q.integrate(a, a + h, line);
                cum.push(cum[i] + v);
            }
        }
        Ok(Self {
            model,
            method,
            t1a: l.a,
            path,
            pitch: geom.base_pitch_m,
            stagger,
            width,
            tan_beta_b: geom.base_helix_angle_rad.tan(),
            h,
            k_nodes,
            cum,
        })
    }

    /// The spur-section model the slices are evaluated with.
    pub fn section(&self) -> &AnalyticalModel {
        &self.model
    }

    /// Single-pair stiffness per unit face width k′ at `u` from A along the path \[N/m per m\].
    pub fn line_stiffness(&self, u: f64) -> f64 {
        self.model.pair_stiffness(self.t1a + u) / self.width
    }

    /// K(u) = ∫_0^clip(u) k′ \[N/m\] (cumulative stiffness along the active path, cubic Hermite
    /// between the tabulated nodes).
    pub fn cumulative(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, self.path);
        let n = HELICAL_GRID_INTERVALS;
        let i = ((u / self.h) as usize).min(n - 1);
        let t = (u - i as f64 * self.h) / self.h;
        let (t2, t3) = (t * t, t * t * t);
        let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
        let h10 = t3 - 2.0 * t2 + t;
        let h01 = -2.0 * t3 + 3.0 * t2;
        let h11 = t3 - t2;
        h00 * self.cum[i]
            + h10 * self.h * self.k_nodes[i]
            + h01 * self.cum[i + 1]
            + h11 * self.h * self.k_nodes[i + 1]
    }

    /// Stiffness of one tooth pair whose trailing face end lies at `u_t` from A \[N/m\].
    pub fn tooth_pair_stiffness(&self, u_t: f64) -> f64 {
        match self.method {
            SliceMethod::Exact => {
                if u_t >= self.path || u_t + self.stagger <= 0.0 {
                    return 0.0;
                }
                (self.cumulative(u_t + self.stagger) - self.cumulative(u_t)) / self.tan_beta_b
            }
            SliceMethod::Slices(ns) => {
                let db = self.width / ns as f64;
                (0..ns)
                    .map(|j| u_t + self.stagger * (j as f64 + 0.5) / ns as f64)
                    .filter(|u| (0.0..self.path).contains(u))
                    .map(|u| self.line_stiffness(u) * db)
                    .sum()
            }
        }
    }

    /// Stiffness of each slot at mesh phase `phase` (taken mod 1) \[N/m\]: tooth pair n (trailing
    /// end at (φ + n)·p_bt from A) adds to slot n mod 3.
    pub fn slot_stiffness(&self, phase: f64) -> [f64; MAX_PAIRS] {
        let phase = phase.rem_euclid(1.0);
        let lo = -((self.stagger / self.pitch).ceil() as i64) - 1;
        let hi = (self.path / self.pitch).ceil() as i64;
        let mut k = [0.0; MAX_PAIRS];
        for n in lo..=hi {
            let v = self.tooth_pair_stiffness((phase + n as f64) * self.pitch);
            if v > 0.0 {
                k[n.rem_euclid(MAX_PAIRS as i64) as usize] += v;
            }
        }
        k
    }

    /// The sampled cycle (phases i/N; `position_m` is slot 0's trailing end from T1).
    pub fn table(&self, samples: usize) -> Result<MeshStiffnessTable> {
        MeshStiffnessTable::from_slots(samples, self.t1a, self.pitch, |ph| self.slot_stiffness(ph))
    }
}

/// The mesh model of any pair: the spur model for β = 0, the exact slice integral for β > 0.
#[derive(Debug, Clone)]
pub enum MeshModel {
    /// A spur pair.
    Spur(AnalyticalModel),
    /// A helical pair.
    Helical(HelicalMesh),
}

impl MeshModel {
    /// The model of `geom` (spur or helical by its helix angle).
    pub fn new(geom: &PairGeometry, material: &MaterialSpec) -> Result<Self> {
        Ok(if geom.is_helical() {
            MeshModel::Helical(HelicalMesh::new(geom, material, SliceMethod::Exact)?)
        } else {
            MeshModel::Spur(AnalyticalModel::new(geom, material)?)
        })
    }

    /// Per-slot stiffness at mesh phase `phase` \[N/m\].
    pub fn slot_stiffness(&self, phase: f64) -> [f64; MAX_PAIRS] {
        match self {
            MeshModel::Spur(m) => m.slot_stiffness(phase),
            MeshModel::Helical(m) => m.slot_stiffness(phase),
        }
    }

    /// The sampled cycle.
    pub fn table(&self, samples: usize) -> Result<MeshStiffnessTable> {
        match self {
            MeshModel::Spur(m) => m.table(samples),
            MeshModel::Helical(m) => m.table(samples),
        }
    }
}
