//! The analytical ("improved") mesh-stiffness model of the seed paper §3: each tooth is a
//! non-uniform cantilever on a flexible fillet/foundation, meshing through a Hertzian contact.
//!
//! # Tooth (potential-energy method, closed angular form)
//! Yang & Lin 1987 (bending, axial) and Tian 2004 (shear), integrated over the involute
//! parameter α from the contact point (−α1) towards the base circle:
//! ```text
//! 1/k_b = ∫ 3{1 + cos α1\[(α2−α) sin α − cos α\]}² (α2−α) cos α / (2 E b \[sin α + (α2−α) cos α\]³) dα
//! 1/k_s = ∫ 1.2(1+ν)(α2−α) cos α cos²α1 / (E b \[sin α + (α2−α) cos α\]) dα
//! 1/k_a = ∫ (α2−α) cos α sin²α1 / (2 E b \[sin α + (α2−α) cos α\]) dα
//! ```
//! with α2 = π/(2z) + inv α + 2x tan α/z (the profile shift enters here) and α1 = φ − α2, φ the
//! roll angle s/r_b of the contact point (s measured from the gear's own base tangency point).
//!
//! **Root circle vs base circle** (Liang, Zuo & Pandey 2014; Ma et al. 2015):
//! - r_b ≥ r_f (small z, e.g. z ≤ 41 for x = 0): the integrals run to α2 (the base circle) and a
//!   straight segment of half thickness r_b sin α2 from the root circle (at x = r_f cos α3,
//!   sin α3 = r_b sin α2 / r_f) up to the base circle is added in closed form, with the
//!   dimensionally correct 1/r_b factors (`stiffness_solver.py` omits them in the shear and
//!   axial terms):
//!   ```text
//!   Δ(1/k_b) = [(1 − (r_f/r_b) cos α1 cos α3)³ − (1 − cos α1 cos α2)³] / (2 E b cos α1 sin³α2)
//!   Δ(1/k_s) = 1.2(1+ν) cos²α1 d1 / (E b r_b sin α2),   Δ(1/k_a) = sin²α1 d1 / (2 E b r_b sin α2)
//!   d1 = r_b cos α2 − r_f cos α3
//!   ```
//! - r_b < r_f: the integrals stop at α5 = α2 − √((r_f/r_b)² − 1), where the involute meets the
//!   root circle (the short fillet is neglected).
//!
//! Integration is composite Gauss–Legendre, graded towards the (thin) contact end, with
//! [`PEM_QUADRATURE_POINTS`] points per panel (see [`super::quadrature`]; tested for convergence
//! and against an independent adaptive-Simpson integration).
//!
//! **Large z.** As z → ∞ the involute straightens and these integrals converge to the rack
//! tooth's (k_m at z2 = 5000 is within 0.2 % of z2 = 100 000). There is no harmful cancellation:
//! the differences formed are O(m/r_b) and lose at most ~1e-10 relative at z = 100 000. The
//! fillet-foundation fit is what broke there; see the validity domain in [`super::fillet`].
//!
//! # Pair and mesh
//! `1/k_pair = 1/k_h + Σ_{pinion, wheel} (1/k_b + 1/k_s + 1/k_a + 1/k_f)` with the
//! fillet-foundation term of [`super::fillet`] and the Hertz term of [`super::hertz`]; the pairs in
//! contact add in parallel.
//!
//! # Elastic state (a documented choice; see [`Elasticity`])
//! The tooth-beam terms (bending, shear, axial) use the plane-strain modulus E/(1 − ν²) by
//! default: spur teeth with b ≳ 4m bend as wide plates (cylindrical bending, no anticlastic
//! curvature), and the Yang–Sun Hertz term is itself a plane-strain line-contact result, so the
//! pair is then elastically consistent. Tian 2004 and most PEM codes use plane stress (E);
//! [`Elasticity::PlaneStress`] gives that (k_m 4–5 % lower for the paper's pairs). Sainsot's
//! fillet formula is a fit published with E and is kept as published unless
//! [`AnalyticalOptions::plane_strain_fillet`] is set.

use super::fillet::{check_bore, root_half_angle, FilletFoundation};
use super::hertz::hertz_compliance;
use super::quadrature::{GaussLegendre, PEM_QUADRATURE_POINTS};
use super::table::{MeshStiffnessTable, MAX_PAIRS};
use crate::error::{Error, Result};
use crate::geometry::{validate_material, MaterialSpec, PairGeometry};

/// Which effective modulus the tooth-beam terms (bending, shear, axial) use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Elasticity {
    /// E: plane stress (narrow teeth), as Tian 2004 and most PEM codes.
    PlaneStress,
    /// E/(1 − ν²): plane strain (wide teeth), consistent with the plane-strain Hertz term.
    #[default]
    PlaneStrain,
}

impl Elasticity {
    /// The effective modulus \[Pa\].
    pub fn tooth_modulus(self, material: &MaterialSpec) -> f64 {
        let e = material.youngs_modulus_gpa * 1e9;
        match self {
            Elasticity::PlaneStress => e,
            Elasticity::PlaneStrain => e / (1.0 - material.poisson_ratio * material.poisson_ratio),
        }
    }
}

/// Options of the analytical model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalyticalOptions {
    /// Gauss–Legendre points for the PEM integrals (default [`PEM_QUADRATURE_POINTS`]).
    pub quadrature_points: usize,
    /// Effective modulus of the tooth-beam terms (default plane strain).
    pub elasticity: Elasticity,
    /// Use E/(1 − ν²) in Sainsot's fillet formula too (default false: the fit as published, with E).
    pub plane_strain_fillet: bool,
}

impl Default for AnalyticalOptions {
    fn default() -> Self {
        Self {
            quadrature_points: PEM_QUADRATURE_POINTS,
            elasticity: Elasticity::default(),
            plane_strain_fillet: false,
        }
    }
}

/// The compliances of one tooth at one contact point \[m/N\].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ToothCompliance {
    /// Bending 1/k_b.
    pub bending: f64,
    /// Shear 1/k_s.
    pub shear: f64,
    /// Axial compression 1/k_a.
    pub axial: f64,
    /// Fillet-foundation 1/k_f.
    pub fillet: f64,
}

impl ToothCompliance {
    /// Sum of the four compliances \[m/N\].
    pub fn total(&self) -> f64 {
        self.bending + self.shear + self.axial + self.fillet
    }
}

/// The compliances of one tooth pair at one contact point \[m/N\].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairCompliance {
    /// Pinion tooth.
    pub pinion: ToothCompliance,
    /// Wheel tooth.
    pub wheel: ToothCompliance,
    /// Hertzian contact 1/k_h.
    pub hertz: f64,
}

impl PairCompliance {
    /// Pair stiffness k = 1/(sum of all compliances) \[N/m\].
    pub fn stiffness(&self) -> f64 {
        1.0 / (self.pinion.total() + self.wheel.total() + self.hertz)
    }
}

/// Where the cantilever is clamped.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Clamp {
    /// r_b ≥ r_f: involute down to the base circle plus a straight segment to the root circle
    /// (`alpha3`, `d1` of that segment).
    BaseWithRootSegment { alpha3: f64, d1: f64 },
    /// r_b < r_f: involute down to the root circle, ending at parameter α5.
    Root { alpha5: f64 },
}

/// One gear's tooth as a cantilever: everything the PEM needs apart from the contact point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToothModel {
    base_radius: f64,
    root_radius: f64,
    alpha2: f64,
    clamp: Clamp,
    e: f64,
    e_fillet: f64,
    nu: f64,
    width: f64,
    foundation: FilletFoundation,
}

impl ToothModel {
    /// The tooth of gear `gear` (0 pinion, 1 wheel) of `geom`.
    pub fn new(
        geom: &PairGeometry,
        material: &MaterialSpec,
        gear: usize,
        opts: &AnalyticalOptions,
    ) -> Self {
        let rb = geom.base_radius_m[gear];
        let rf = geom.root_radius_m[gear];
        let alpha2 = geom.base_half_angle_rad[gear];
        let clamp = if rb >= rf {
            let alpha3 = (rb * alpha2.sin() / rf).asin();
            Clamp::BaseWithRootSegment {
                alpha3,
                d1: rb * alpha2.cos() - rf * alpha3.cos(),
            }
        } else {
            Clamp::Root {
                alpha5: alpha2 - ((rf / rb).powi(2) - 1.0).sqrt(),
            }
        };
        let s = &geom.spec;
        // The transverse section of the generating rack (module m_t, flank angle α_t): its depth
        // h_fP = h_fP*·m_n and tip radius ρ_fP = ρ_fP*·m_n are m_t·(h*·cos β); the tip circle's
        // transverse section is taken as a circle of the same radius (for β = 0: the spur rack).
        let cb = geom.helix_angle_rad.cos();
        let theta_f = root_half_angle(
            s.teeth[gear] as f64,
            geom.transverse_pressure_angle_rad,
            s.dedendum_coeff * cb,
            s.tool_tip_radius_coeff * cb,
        );
        Self {
            base_radius: rb,
            root_radius: rf,
            alpha2,
            clamp,
            e: opts.elasticity.tooth_modulus(material),
            e_fillet: if opts.plane_strain_fillet {
                Elasticity::PlaneStrain.tooth_modulus(material)
            } else {
                material.youngs_modulus_gpa * 1e9
            },
            nu: material.poisson_ratio,
            width: geom.face_width_m(),
            foundation: FilletFoundation::new(rf, rb, geom.bore_radius_m[gear], theta_f),
        }
    }

    /// True when the root-circle correction (r_b ≥ r_f, straight segment) applies.
    pub fn has_root_segment(&self) -> bool {
        matches!(self.clamp, Clamp::BaseWithRootSegment { .. })
    }

    /// The tooth compliances for load angle α1 \[rad\] with quadrature rule `q`.
    pub fn compliance(&self, alpha1: f64, q: &GaussLegendre) -> ToothCompliance {
        let (a2, e, nu, l) = (self.alpha2, self.e, self.nu, self.width);
        let (s1, c1) = alpha1.sin_cos();
        let end = match self.clamp {
            Clamp::BaseWithRootSegment { .. } => a2,
            Clamp::Root { alpha5 } => alpha5,
        };
        let [ib, is, ia] = if end > -alpha1 {
            // Near-singularity of 1/h_x outside the contact end: δ = h_x / |dh_x/dα| there, with
            // dh_x/dα = −(α2 − α) sin α.
            let h_tip = (-alpha1).sin() + (a2 + alpha1) * alpha1.cos();
            let slope = ((a2 + alpha1) * alpha1.sin()).abs();
            let delta = if slope > 0.0 {
                h_tip / slope
            } else {
                f64::INFINITY
            };
            q.integrate_graded_n(-alpha1, end, delta, |a| {
                let (sa, ca) = a.sin_cos();
                let u = a2 - a;
                let hx = sa + u * ca;
                let arm = 1.0 + c1 * (u * sa - ca);
                let w = u * ca;
                [arm * arm * w / (hx * hx * hx), w / hx, w / hx]
            })
        } else {
            [0.0; 3]
        };
        let mut c = ToothCompliance {
            bending: 1.5 * ib / (e * l),
            shear: 1.2 * (1.0 + nu) * c1 * c1 * is / (e * l),
            axial: s1 * s1 * ia / (2.0 * e * l),
            fillet: self.foundation.compliance(alpha1, self.e_fillet, l),
        };
        if let Clamp::BaseWithRootSegment { alpha3, d1 } = self.clamp {
            let (rb, rf) = (self.base_radius, self.root_radius);
            let sa2 = a2.sin();
            c.bending += ((1.0 - rf / rb * c1 * alpha3.cos()).powi(3)
                - (1.0 - c1 * a2.cos()).powi(3))
                / (2.0 * e * l * c1 * sa2.powi(3));
            c.shear += 1.2 * (1.0 + nu) * c1 * c1 * d1 / (e * l * rb * sa2);
            c.axial += s1 * s1 * d1 / (2.0 * e * l * rb * sa2);
        }
        c
    }
}

/// The analytical model of a pair, ready to evaluate at any contact point.
#[derive(Debug, Clone)]
pub struct AnalyticalModel {
    teeth: [ToothModel; 2],
    hertz: f64,
    quad: GaussLegendre,
    base_radius: [f64; 2],
    alpha2: [f64; 2],
    t1t2: f64,
    t1a: f64,
    path_length: f64,
    base_pitch: f64,
}

impl AnalyticalModel {
    /// Builds the model for `geom` and `material` with the default options.
    pub fn new(geom: &PairGeometry, material: &MaterialSpec) -> Result<Self> {
        Self::with_options(geom, material, &AnalyticalOptions::default())
    }

    /// Builds the model with explicit options.
    pub fn with_options(
        geom: &PairGeometry,
        material: &MaterialSpec,
        opts: &AnalyticalOptions,
    ) -> Result<Self> {
        validate_material(material)?;
        let l = geom.line_of_action;
        let n = opts.quadrature_points;
        if n == 0 {
            return Err(Error::input("quadrature_points", n, "must be >= 1"));
        }
        // The fillet-foundation fit's range in h_f = r_f/r_int (the default bore, h_f = 2, is in it).
        for gear in 0..2 {
            let bore_mm = match geom.spec.bore_diameter_mm {
                Some(d) => d[gear],
                None => 2e3 * geom.bore_radius_m[gear],
            };
            check_bore(gear, geom.root_radius_m[gear], bore_mm)?;
        }
        Ok(Self {
            teeth: [
                ToothModel::new(geom, material, 0, opts),
                ToothModel::new(geom, material, 1, opts),
            ],
            hertz: hertz_compliance(
                material.youngs_modulus_gpa * 1e9,
                material.poisson_ratio,
                geom.face_width_m(),
            ),
            quad: GaussLegendre::new(n),
            base_radius: geom.base_radius_m,
            alpha2: geom.base_half_angle_rad,
            t1t2: geom.t1t2_m,
            t1a: l.a,
            path_length: l.length(),
            base_pitch: geom.base_pitch_m,
        })
    }

    /// The pinion's and the wheel's tooth models.
    pub fn teeth(&self) -> &[ToothModel; 2] {
        &self.teeth
    }

    /// Load angles α1 \[pinion, wheel\] \[rad\] of a contact at `position_m` from T1.
    pub fn load_angles(&self, position_m: f64) -> [f64; 2] {
        [
            position_m / self.base_radius[0] - self.alpha2[0],
            (self.t1t2 - position_m) / self.base_radius[1] - self.alpha2[1],
        ]
    }

    /// All compliances of one tooth pair in contact at `position_m` from T1 \[m/N\].
    pub fn pair_compliance(&self, position_m: f64) -> PairCompliance {
        let [a1, a2] = self.load_angles(position_m);
        PairCompliance {
            pinion: self.teeth[0].compliance(a1, &self.quad),
            wheel: self.teeth[1].compliance(a2, &self.quad),
            hertz: self.hertz,
        }
    }

    /// Stiffness of one tooth pair in contact at `position_m` from T1 \[N/m\].
    pub fn pair_stiffness(&self, position_m: f64) -> f64 {
        self.pair_compliance(position_m).stiffness()
    }

    /// Stiffness of each tooth-pair slot at mesh phase `phase` (any real; taken mod 1) [N/m]:
    /// slot j's contact point lies (φ + j)·p_b from A and is in contact while that is < AE.
    pub fn slot_stiffness(&self, phase: f64) -> [f64; MAX_PAIRS] {
        let phase = phase.rem_euclid(1.0);
        std::array::from_fn(|j| {
            let s = (phase + j as f64) * self.base_pitch;
            if s < self.path_length {
                self.pair_stiffness(self.t1a + s)
            } else {
                0.0
            }
        })
    }

    /// The sampled cycle: phases i/N, slot j in contact at s = (φ + j)·p_b from A while s < AE.
    pub fn table(&self, samples: usize) -> Result<MeshStiffnessTable> {
        MeshStiffnessTable::from_slots(samples, self.t1a, self.base_pitch, |ph| {
            self.slot_stiffness(ph)
        })
    }
}

/// The analytical mesh-stiffness cycle of `geom`, sampled at `samples` phases (see
/// [`MeshStiffnessTable`] for the phase/slot convention): the spur model for β = 0, the exact
/// slice integral of [`super::helical`] for a helical pair.
pub fn analytical_table(
    geom: &PairGeometry,
    material: &MaterialSpec,
    samples: usize,
) -> Result<MeshStiffnessTable> {
    super::helical::MeshModel::new(geom, material)?.table(samples)
}
