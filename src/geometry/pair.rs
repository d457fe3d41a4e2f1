//! Resolved geometry of an external spur or helical pair (ISO 21771 conventions, pinion
//! driving).
//!
//! # Helical pairs (β > 0)
//! `module_mm` is the normal module m_n and `pressure_angle_deg` the normal pressure angle α_n
//! of the basic rack; everything in the transverse plane follows ISO 21771:
//! ```text
//! α_t = atan(tan α_n / cos β)    m_t = m_n / cos β    d = z m_t    d_b = d cos α_t
//! β_b = asin(sin β cos α_n)      p_bt = π m_t cos α_t
//! inv α_wt = inv α_t + 2 tan α_n (x1 + x2)/(z1 + z2)    a_w0 = a cos α_t / cos α_wt
//! d_a = d + 2 m_n (h_aP* + x [− k])    d_f = d − 2 m_n (h_fP* − x)
//! ε_α = g_α / p_bt    ε_β = b sin β / (π m_n)    ε_γ = ε_α + ε_β    z_n = z / (cos² β_b cos β)
//! ```
//! The rules below use the helical forms: undercut and the form circle on the transverse
//! generating line of action (`ρ_F = r sin α_t − m_n(h_FfP* − x)/sin α_t`, which is the
//! virtual-spur-gear undercut limit `x ≥ h_FfP* − z sin²α_t/(2 cos β)`), the pointed-tooth rule on
//! the **normal** tip thickness `s_an = s_at cos β_a` (`tan β_a = tan β · d_a/d`), tip
//! interference and ε_α on the transverse path of contact. With β = 0 every expression reduces
//! to the spur one exactly (α_t is taken as α itself, not atan(tan α), so spur results are
//! bit-for-bit those of the spur code). β outside 0 ≤ β ≤ 45° is rejected.
//!
//! # Conventions and choices
//! - **Working pressure angle** from `inv α_w0 = inv α + 2 tan α (x1 + x2)/(z1 + z2)` (zero
//!   backlash at the nominal tooth thicknesses `s = m(π/2 + 2x tan α)`), solved with
//!   [`inv_inverse`]; zero-backlash centre distance `a_w0 = a cos α / cos α_w0`.
//! - An explicit `center_distance_mm` must be ≥ a_w0 (a smaller one would need the teeth to
//!   overlap: tooth interference). Above a_w0 the pair runs at `cos α_w = a cos α / a_w` and has the
//!   geometric backlash along the line of action `j_bn = (d_b1 + d_b2)(inv α_w − inv α_w0)`.
//! - **No tip shortening** by default: `d_a = d + 2m(h_aP* + x)` (what ISO 21771 gives with
//!   k* = 0, and what the FZG-C and ISO/TR 6336-30 reference values use). The tip-shortening
//!   coefficient `k = (x1 + x2) − y` (y = (a_w0 − a)/m) is always computed and reported; pass
//!   [`GeometryOptions::tip_shortening`] to apply `d_a = d + 2m(h_aP* + x − k)`. Either way the
//!   tip clearance `a_w − r_a − r_f(mate)` must stay ≥ 0.
//! - Root circle `d_f = d − 2m(h_fP* − x)`; the involute starts at the **form circle** generated
//!   by the end of the rack's straight flank, at depth `h_FfP = m[h_fP* − ρ_fP*(1 − sin α)]` below
//!   the datum: its distance from the base tangency point along the generating line of action is
//!   `ρ_F = r sin α − (h_FfP − x m)/sin α` (negative ⇒ undercut).
//! - Line-of-action points from T1 (pinion base tangency point), T1T2 = a_w sin α_w:
//!   `T1A = T1T2 − √(r_a2² − r_b2²)`, `T1E = √(r_a1² − r_b1²)`, `T1B = T1E − p_b`,
//!   `T1C = r_b1 tan α_w`, `T1D = T1A + p_b`, `ε_α = AE/p_b`.
//!
//! # Rejected pairs
//! Each check returns [`Error::input`] naming the field and the rule: non-positive or out-of-range
//! sizes; a tool tip radius that does not fit the rack tooth; undercut; pointed teeth (tip
//! thickness below [`MIN_TIP_THICKNESS_COEFF`]·m); a centre distance below the zero-backlash one;
//! a tip circle inside the base circle; no tip clearance; tip interference (A or E outside the
//! generated involute, i.e. below the mating gear's form circle); ε_α < 1; ε_α ≥ 3.

use super::involute::{inv, inv_inverse};
use super::{MaterialSpec, PairSpec};
use crate::error::{require_positive, Error, Result};
use std::f64::consts::PI;

/// Most tooth pairs that can be in contact at once (ε_α < 3): the stiffness model's and the
/// kernels' slot count, checked here against the contact ratio.
pub const MAX_PAIRS: usize = 3;

/// Largest h_f = r_f/r_int the fillet-foundation stiffness (Sainsot et al. 2004,
/// `stiffness::fillet`) is fitted for: the smallest bore is d_f/7.
pub const SAINSOT_H_F_MAX: f64 = 7.0;

/// Smallest normal tip thickness accepted, as a multiple of the module (s_a ≥ 0.2·m, the usual
/// design limit for hardened gears, e.g. Niemann & Winter). Thinner tips count as pointed teeth.
pub const MIN_TIP_THICKNESS_COEFF: f64 = 0.2;

/// Default bore diameter as a fraction of the root diameter, used when `bore_diameter_mm` is
/// absent: d_i = 0.5·d_f, i.e. h_f = r_f/r_int = 2 in the Sainsot et al. (2004) fillet-foundation
/// formula (a moderate shaft for a solid gear; the stiffness model accepts 1.25 ≤ h_f ≤ 7, see
/// [`crate::stiffness::fillet`]). The same bore is taken out of the solid-blank inertia.
pub const DEFAULT_BORE_TO_ROOT_RATIO: f64 = 0.5;

/// Points on the line of action, measured from T1 (the pinion's base tangency point) \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineOfAction {
    /// Start of engagement (wheel tip).
    pub a: f64,
    /// Lowest point of single contact on the pinion.
    pub b: f64,
    /// Pitch point.
    pub c: f64,
    /// Highest point of single contact on the pinion.
    pub d: f64,
    /// End of engagement (pinion tip).
    pub e: f64,
}

impl LineOfAction {
    /// Length of the path of contact g_α = AE \[m\].
    pub fn length(&self) -> f64 {
        self.e - self.a
    }
}

/// Options of the geometry construction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GeometryOptions {
    /// Apply the tip shortening k·m to both tip diameters (default: no shortening).
    pub tip_shortening: bool,
}

/// Largest helix angle accepted \[deg\] (the slice model's axial-force neglect and the ISO
/// 6336-1 fits are not meant for more).
pub const MAX_HELIX_ANGLE_DEG: f64 = 45.0;

/// Resolved geometry of a spur or helical pair (SI units). Arrays are \[pinion, wheel\].
/// Pitches, radii, angles and the line of action are transverse (for β = 0 the spur values).
#[derive(Debug, Clone)]
pub struct PairGeometry {
    /// The input it was built from.
    pub spec: PairSpec,
    /// Normal module m_n \[m\] (spur: the module m).
    pub module_m: f64,
    /// Normal pressure angle of the basic rack α_n \[rad\].
    pub pressure_angle_rad: f64,
    /// Helix angle at the reference circle β \[rad\].
    pub helix_angle_rad: f64,
    /// Base helix angle β_b = asin(sin β cos α_n) \[rad\].
    pub base_helix_angle_rad: f64,
    /// Transverse module m_t = m_n / cos β \[m\].
    pub transverse_module_m: f64,
    /// Transverse pressure angle α_t = atan(tan α_n / cos β) \[rad\] (α itself for β = 0).
    pub transverse_pressure_angle_rad: f64,
    /// Overlap ratio ε_β = b sin β / (π m_n).
    pub overlap_ratio: f64,
    /// Total contact ratio ε_γ = ε_α + ε_β.
    pub total_contact_ratio: f64,
    /// Virtual tooth numbers z_n = z / (cos² β_b cos β).
    pub virtual_teeth: [f64; 2],
    /// Reference radii r = m_t z/2 \[m\].
    pub reference_radius_m: [f64; 2],
    /// Base radii r_b = r cos α_t \[m\].
    pub base_radius_m: [f64; 2],
    /// Tip radii r_a \[m\] (tip shortening applied only with [`GeometryOptions::tip_shortening`]).
    pub tip_radius_m: [f64; 2],
    /// Root radii r_f = r − m(h_fP* − x) \[m\].
    pub root_radius_m: [f64; 2],
    /// Radii of the form circle where the generated involute starts \[m\].
    pub form_radius_m: [f64; 2],
    /// Bore radii r_int \[m\] (input or `DEFAULT_BORE_TO_ROOT_RATIO`·r_f).
    pub bore_radius_m: [f64; 2],
    /// Half the angular (transverse) tooth thickness on the base circle,
    /// α2 = π/(2z) + inv α_t + 2x tan α_n/z \[rad\].
    pub base_half_angle_rad: [f64; 2],
    /// Normal tooth thickness at the tip circle s_an = s_at cos β_a \[m\] (spur: s_a).
    pub tip_thickness_m: [f64; 2],
    /// Tip clearance a_w − r_a(i) − r_f(mate) \[m\].
    pub tip_clearance_m: [f64; 2],
    /// Transverse base pitch p_bt = π m_t cos α_t \[m\] (spur: p_b = π m cos α).
    pub base_pitch_m: f64,
    /// Transverse contact ratio ε_α.
    pub contact_ratio: f64,
    /// Working centre distance a_w \[m\].
    pub center_distance_m: f64,
    /// Zero-backlash working centre distance a_w0 \[m\].
    pub zero_backlash_center_distance_m: f64,
    /// Standard centre distance a = m_t(z1 + z2)/2 \[m\].
    pub reference_center_distance_m: f64,
    /// Working (transverse) pressure angle α_wt \[rad\].
    pub working_pressure_angle_rad: f64,
    /// Tip-shortening coefficient k = (x1 + x2) − y of the zero-backlash mesh (≥ 0).
    pub tip_shortening_coeff: f64,
    /// Whether k was applied to the tip diameters.
    pub tip_shortening_applied: bool,
    /// Geometric backlash along the line of action from a centre distance above the
    /// zero-backlash one \[m\] (0 otherwise).
    pub backlash_m: f64,
    /// Length T1T2 = a_w sin α_w of the line of action between the base tangency points \[m\].
    pub t1t2_m: f64,
    /// Line-of-action points from T1 \[m\].
    pub line_of_action: LineOfAction,
}

fn check_finite(field: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::input(field, v, "must be a finite number"))
    }
}

impl PairGeometry {
    /// Builds and validates the geometry (no tip shortening).
    pub fn new(spec: &PairSpec) -> Result<Self> {
        Self::with_options(spec, GeometryOptions::default())
    }

    /// Builds and validates the geometry with explicit options.
    pub fn with_options(spec: &PairSpec, opts: GeometryOptions) -> Result<Self> {
        check_inputs(spec)?;
        let alpha = spec.pressure_angle_deg.to_radians();
        let (sa, ca, ta) = (alpha.sin(), alpha.cos(), alpha.tan());
        let beta_deg = spec.helix_angle_deg;
        let beta = beta_deg.to_radians();
        let (sb, cb) = (beta.sin(), beta.cos());
        // Transverse pressure angle; exactly α for a spur pair (atan(tan α) need not be α).
        let alpha_t = if beta == 0.0 { alpha } else { (ta / cb).atan() };
        let (sat, cat) = (alpha_t.sin(), alpha_t.cos());
        let beta_b = (sb * ca).asin();

        let mn = spec.module_mm * 1e-3;
        let m = mn / cb; // transverse module m_t (= m for β = 0)
        let z = [spec.teeth[0] as f64, spec.teeth[1] as f64];
        let x = spec.profile_shift;
        let r = [m * z[0] / 2.0, m * z[1] / 2.0];
        let rb = [r[0] * cat, r[1] * cat];
        let rf = [
            r[0] - mn * (spec.dedendum_coeff - x[0]),
            r[1] - mn * (spec.dedendum_coeff - x[1]),
        ];
        let pb = PI * m * cat;

        // ---- undercut / form circle ----
        let h_ffp = spec.dedendum_coeff - spec.tool_tip_radius_coeff * (1.0 - sa); // / m
        let mut rho_f = [0.0; 2];
        for i in 0..2 {
            rho_f[i] = r[i] * sat - (h_ffp - x[i]) * mn / sat;
            if rho_f[i] < -1e-12 * m {
                let x_min = h_ffp - z[i] * sat * sat / (2.0 * cb);
                return Err(Error::input(
                    format!("pair.profile_shift[{i}]"),
                    x[i],
                    format!(
                        "undercut: the generating rack's straight flank reaches below the base circle \
                         of gear {} (z = {}); needs x >= {x_min:.4}",
                        i + 1,
                        spec.teeth[i]
                    ),
                ));
            }
            rho_f[i] = rho_f[i].max(0.0);
        }
        let rform = [rb[0].hypot(rho_f[0]), rb[1].hypot(rho_f[1])];
        if rf[0] <= 0.0 || rf[1] <= 0.0 {
            return Err(Error::input(
                "pair.dedendum_coeff",
                spec.dedendum_coeff,
                "the root circle radius must be > 0",
            ));
        }

        // ---- working pressure angle and centre distance ----
        let a_ref = m * (z[0] + z[1]) / 2.0;
        let inv_w0 = inv(alpha_t) + 2.0 * ta * (x[0] + x[1]) / (z[0] + z[1]);
        if inv_w0.is_nan() || inv_w0 <= 0.0 {
            return Err(Error::input(
                "pair.profile_shift",
                format!("[{}, {}]", x[0], x[1]),
                "x1 + x2 is so negative that no working pressure angle exists (inv α_w <= 0)",
            ));
        }
        let alpha_w0 = inv_inverse(inv_w0);
        let aw0 = a_ref * cat / alpha_w0.cos();
        let y = (aw0 - a_ref) / mn;
        let k_short = (x[0] + x[1]) - y;
        let aw = match spec.center_distance_mm {
            None => aw0,
            Some(c) => {
                let aw = c * 1e-3;
                if aw < aw0 * (1.0 - 1e-12) {
                    return Err(Error::input(
                        "pair.center_distance_mm",
                        c,
                        format!(
                            "tooth interference: below the zero-backlash working centre distance \
                             a_w0 = {:.4} mm for these profile shifts (a larger value gives backlash)",
                            aw0 * 1e3
                        ),
                    ));
                }
                aw
            }
        };
        let alpha_w = if aw <= aw0 {
            alpha_w0
        } else {
            (a_ref * cat / aw).acos()
        };
        let backlash = (2.0 * (rb[0] + rb[1]) * (inv(alpha_w) - inv_w0)).max(0.0);

        // ---- tips ----
        let k_applied = if opts.tip_shortening {
            k_short.max(0.0)
        } else {
            0.0
        };
        let ra = [
            r[0] + mn * (spec.addendum_coeff + x[0] - k_applied),
            r[1] + mn * (spec.addendum_coeff + x[1] - k_applied),
        ];
        let alpha2: [f64; 2] =
            std::array::from_fn(|i| PI / (2.0 * z[i]) + inv(alpha_t) + 2.0 * x[i] * ta / z[i]);
        let mut sa_tip = [0.0; 2];
        for i in 0..2 {
            if ra[i] <= rb[i] {
                return Err(Error::input(
                    "pair.addendum_coeff",
                    spec.addendum_coeff,
                    format!(
                        "the tip circle of gear {} lies inside its base circle: no involute flank",
                        i + 1
                    ),
                ));
            }
            let alpha_a = (rb[i] / ra[i]).acos();
            // Normal tip thickness: the transverse one times cos β_a, tan β_a = tan β · r_a/r
            // (exactly the transverse one for β = 0).
            let cos_beta_a = (beta.tan() * ra[i] / r[i]).atan().cos();
            sa_tip[i] = 2.0 * ra[i] * (alpha2[i] - inv(alpha_a)) * cos_beta_a;
            if sa_tip[i] < MIN_TIP_THICKNESS_COEFF * mn {
                // Blame the input that points the tooth: a long addendum (h_aP* > 1) whose
                // tooth would keep its tip at the standard h_aP* = 1, else the profile shift.
                let ra_std = r[i] + mn * (1.0 + x[i] - k_applied);
                let alpha_std = (rb[i] / ra_std.max(rb[i])).acos();
                let cos_beta_std = (beta.tan() * ra_std / r[i]).atan().cos();
                let sa_std = 2.0 * ra_std * (alpha2[i] - inv(alpha_std)) * cos_beta_std;
                let rule = format!(
                    "pointed tooth: tip thickness of gear {} is {:.4} mm, below the minimum \
                     {MIN_TIP_THICKNESS_COEFF}·m = {:.4} mm (addendum_coeff = {}, profile_shift[{i}] = {})",
                    i + 1,
                    sa_tip[i] * 1e3,
                    MIN_TIP_THICKNESS_COEFF * mn * 1e3,
                    spec.addendum_coeff,
                    x[i]
                );
                return Err(
                    if spec.addendum_coeff > 1.0 && sa_std >= MIN_TIP_THICKNESS_COEFF * mn {
                        Error::input("pair.addendum_coeff", spec.addendum_coeff, rule)
                    } else {
                        Error::input(format!("pair.profile_shift[{i}]"), x[i], rule)
                    },
                );
            }
        }
        let clearance = [aw - ra[0] - rf[1], aw - ra[1] - rf[0]];
        for (i, c) in clearance.iter().enumerate() {
            if *c < -1e-12 * m {
                return Err(Error::input(
                    "pair.center_distance_mm",
                    aw * 1e3,
                    format!(
                        "no tip clearance: the tip circle of gear {} reaches the root circle of gear {} \
                         (clearance {:.4} mm)",
                        i + 1,
                        2 - i,
                        c * 1e3
                    ),
                ));
            }
        }

        // ---- line of action ----
        let t1t2 = aw * alpha_w.sin();
        let t1e = (ra[0] * ra[0] - rb[0] * rb[0]).sqrt();
        let t2a = (ra[1] * ra[1] - rb[1] * rb[1]).sqrt();
        let t1a = t1t2 - t2a;
        if t1a < rho_f[0] {
            return Err(Error::input(
                "pair",
                format!("T1A = {:.4} mm", t1a * 1e3),
                format!(
                    "tip interference: the wheel's tip meets the pinion below its involute form circle \
                     (contact must start at T1A >= {:.4} mm, the form point; below it lies the fillet{})",
                    rho_f[0] * 1e3,
                    if t1a < 0.0 { " and the base circle" } else { "" }
                ),
            ));
        }
        if t1t2 - t1e < rho_f[1] {
            return Err(Error::input(
                "pair",
                format!("T2E = {:.4} mm", (t1t2 - t1e) * 1e3),
                format!(
                    "tip interference: the pinion's tip meets the wheel below its involute form circle \
                     (contact must end at T2E >= {:.4} mm, the form point; below it lies the fillet{})",
                    rho_f[1] * 1e3,
                    if t1t2 - t1e < 0.0 { " and the base circle" } else { "" }
                ),
            ));
        }
        let g = t1e - t1a;
        let eps = g / pb;
        if eps < 1.0 {
            return Err(Error::input(
                "pair",
                format!("ε_α = {eps:.4}"),
                "contact ratio below 1: the transverse contact ratio ε_α must be >= 1 for continuous \
                 meshing",
            ));
        }
        if eps >= MAX_PAIRS as f64 {
            return Err(Error::input(
                "pair",
                format!("ε_α = {eps:.4}"),
                format!(
                    "contact ratio must be below {} (at most {} pairs in contact)",
                    MAX_PAIRS, MAX_PAIRS
                ),
            ));
        }

        let bore = match spec.bore_diameter_mm {
            Some(d) => {
                for i in 0..2 {
                    let f = format!("pair.bore_diameter_mm[{i}]");
                    if !(d[i].is_finite() && d[i] > 0.0) {
                        return Err(Error::input(
                            f,
                            d[i],
                            format!(
                                "must be a finite number > 0 (the stiffness model holds the gear at \
                                 its bore; for a solid gear give the shaft seat, at least d_f/{} = \
                                 {:.3} mm)",
                                SAINSOT_H_F_MAX,
                                2e3 * rf[i] / SAINSOT_H_F_MAX
                            ),
                        ));
                    }
                    if d[i] * 0.5e-3 >= rf[i] {
                        return Err(Error::input(
                            f,
                            d[i],
                            format!(
                                "the bore must be smaller than the root diameter {:.4} mm",
                                2e3 * rf[i]
                            ),
                        ));
                    }
                }
                [d[0] * 0.5e-3, d[1] * 0.5e-3]
            }
            None => [
                DEFAULT_BORE_TO_ROOT_RATIO * rf[0],
                DEFAULT_BORE_TO_ROOT_RATIO * rf[1],
            ],
        };

        let overlap = spec.face_width_mm * sb / (PI * spec.module_mm);
        let zn_div = beta_b.cos().powi(2) * cb;
        Ok(Self {
            spec: spec.clone(),
            module_m: mn,
            pressure_angle_rad: alpha,
            helix_angle_rad: beta,
            base_helix_angle_rad: beta_b,
            transverse_module_m: m,
            transverse_pressure_angle_rad: alpha_t,
            overlap_ratio: overlap,
            total_contact_ratio: eps + overlap,
            virtual_teeth: [z[0] / zn_div, z[1] / zn_div],
            reference_radius_m: r,
            base_radius_m: rb,
            tip_radius_m: ra,
            root_radius_m: rf,
            form_radius_m: rform,
            bore_radius_m: bore,
            base_half_angle_rad: alpha2,
            tip_thickness_m: sa_tip,
            tip_clearance_m: clearance,
            base_pitch_m: pb,
            contact_ratio: eps,
            center_distance_m: aw,
            zero_backlash_center_distance_m: aw0,
            reference_center_distance_m: a_ref,
            working_pressure_angle_rad: alpha_w,
            tip_shortening_coeff: k_short,
            tip_shortening_applied: opts.tip_shortening,
            backlash_m: backlash,
            t1t2_m: t1t2,
            line_of_action: LineOfAction {
                a: t1a,
                b: t1e - pb,
                c: rb[0] * alpha_w.tan(),
                d: t1a + pb,
                e: t1e,
            },
        })
    }

    /// Face width b \[m\].
    pub fn face_width_m(&self) -> f64 {
        self.spec.face_width_mm * 1e-3
    }

    /// True for a helical pair (β > 0).
    pub fn is_helical(&self) -> bool {
        self.helix_angle_rad > 0.0
    }

    /// Axial stagger of the contact line across the face on the transverse path of contact,
    /// b·tan β_b = ε_β·p_bt \[m\] (0 for a spur pair).
    pub fn contact_line_stagger_m(&self) -> f64 {
        self.face_width_m() * self.base_helix_angle_rad.tan()
    }

    /// Normal force per transverse line-of-action force, F_bn / F_bt = 1 / cos β_b.
    pub fn normal_force_factor(&self) -> f64 {
        1.0 / self.base_helix_angle_rad.cos()
    }

    /// Roll distance of the contact point at `position_m` (from T1) on gear `gear` (0 pinion,
    /// 1 wheel), measured from that gear's own base tangency point \[m\].
    pub fn roll_distance_m(&self, gear: usize, position_m: f64) -> f64 {
        if gear == 0 {
            position_m
        } else {
            self.t1t2_m - position_m
        }
    }

    /// Mass moments of inertia of solid blanks \[kg·m²\], the ISO 6336-1 (Method B, m_red)
    /// idealisation: a disc of the mean diameter d_m = (d_a + d_f)/2 and face width b, minus the
    /// bore: J = ρ b π (d_m⁴ − d_i⁴)/32.
    pub fn solid_blank_inertia_kg_m2(&self, material: &MaterialSpec) -> [f64; 2] {
        let b = self.face_width_m();
        std::array::from_fn(|i| {
            let dm = self.tip_radius_m[i] + self.root_radius_m[i];
            let di = 2.0 * self.bore_radius_m[i];
            material.density_kg_m3 * b * PI * (dm.powi(4) - di.powi(4)) / 32.0
        })
    }

    /// Masses of the same solid blanks \[kg\]: m = ρ b π (d_m² − d_i²)/4 (the default
    /// translational masses of a `[system]` with bearings).
    pub fn solid_blank_mass_kg(&self, material: &MaterialSpec) -> [f64; 2] {
        let b = self.face_width_m();
        std::array::from_fn(|i| {
            let dm = self.tip_radius_m[i] + self.root_radius_m[i];
            let di = 2.0 * self.bore_radius_m[i];
            material.density_kg_m3 * b * PI * (dm * dm - di * di) / 4.0
        })
    }
}

/// Largest Young's modulus accepted \[GPa\]: no solid is stiffer than diamond (≈ 1.2e3 GPa);
/// the bound keeps every stiffness finite.
pub const MAX_YOUNGS_MODULUS_GPA: f64 = 1e4;

/// Validates a material: 0 < E <= [`MAX_YOUNGS_MODULUS_GPA`], 0 <= ν < 0.5, ρ > 0.
pub fn validate_material(material: &MaterialSpec) -> Result<()> {
    require_positive("material.youngs_modulus_gpa", material.youngs_modulus_gpa)?;
    if material.youngs_modulus_gpa > MAX_YOUNGS_MODULUS_GPA {
        return Err(Error::input(
            "material.youngs_modulus_gpa",
            crate::error::num(material.youngs_modulus_gpa),
            format!(
                "must be <= {MAX_YOUNGS_MODULUS_GPA:e} GPa (no solid is stiffer than diamond, about 1.2e3 GPa; E is in GPa, e.g. 206 for steel)"
            ),
        ));
    }
    crate::validity::check("material.youngs_modulus_gpa", material.youngs_modulus_gpa)?;
    require_positive("material.density_kg_m3", material.density_kg_m3)?;
    crate::validity::check("material.density_kg_m3", material.density_kg_m3)?;
    if !(material.poisson_ratio >= 0.0 && material.poisson_ratio < 0.5) {
        return Err(Error::input(
            "material.poisson_ratio",
            material.poisson_ratio,
            "must satisfy 0 <= ν < 0.5",
        ));
    }
    Ok(())
}

/// Checks a pair's sizes and basic-rack values before any geometry is computed; errors name
/// the field, the value and the rule.
fn check_inputs(spec: &PairSpec) -> Result<()> {
    // ---- input sizes ----
    for (i, z) in spec.teeth.iter().enumerate() {
        if *z < 5 {
            return Err(Error::input(
                format!("pair.teeth[{i}]"),
                z,
                "a spur gear needs at least 5 teeth",
            ));
        }
    }
    require_positive("pair.module_mm", spec.module_mm)?;
    crate::validity::check("pair.module_mm", spec.module_mm)?;
    require_positive("pair.face_width_mm", spec.face_width_mm)?;
    crate::validity::check("pair.face_width_mm", spec.face_width_mm)?;
    require_positive("pair.addendum_coeff", spec.addendum_coeff)?;
    require_positive("pair.dedendum_coeff", spec.dedendum_coeff)?;
    for (i, x) in spec.profile_shift.iter().enumerate() {
        check_finite(&format!("pair.profile_shift[{i}]"), *x)?;
    }
    if !(spec.pressure_angle_deg > 0.0 && spec.pressure_angle_deg < 45.0) {
        return Err(Error::input(
            "pair.pressure_angle_deg",
            spec.pressure_angle_deg,
            "must lie strictly between 0 and 45 degrees",
        ));
    }
    let alpha = spec.pressure_angle_deg.to_radians();
    let (sa, ca, ta) = (alpha.sin(), alpha.cos(), alpha.tan());
    let rho_max = (PI / 4.0 - spec.dedendum_coeff * ta) * ca / (1.0 - sa);
    if rho_max <= 0.0 {
        // The rack tooth comes to a point above its dedendum line: no tip radius fits, and
        // the pressure angle (with the dedendum) is what breaks the rule.
        let alpha_max = (PI / 4.0 / spec.dedendum_coeff).atan().to_degrees();
        return Err(Error::input(
            "pair.pressure_angle_deg",
            spec.pressure_angle_deg,
            format!(
                "the basic rack tooth must keep a width at the dedendum depth (h_fP* tan α < π/4): with dedendum_coeff = {} the pressure angle must be below {alpha_max:.2}°",
                spec.dedendum_coeff
            ),
        ));
    }
    if !(spec.tool_tip_radius_coeff >= 0.0 && spec.tool_tip_radius_coeff <= rho_max) {
        return Err(Error::input(
            "pair.tool_tip_radius_coeff",
            spec.tool_tip_radius_coeff,
            format!(
                "the tool tip radius must fit the generating rack tooth: 0 <= rho_fP* <= {rho_max:.4} \
                 (for this dedendum and pressure angle)"
            ),
        ));
    }
    if let Some(c) = spec.center_distance_mm {
        require_positive("pair.center_distance_mm", c)?;
    }
    let beta_deg = spec.helix_angle_deg;
    if !(0.0..=MAX_HELIX_ANGLE_DEG).contains(&beta_deg) {
        return Err(Error::input(
            "pair.helix_angle_deg",
            beta_deg,
            format!(
                "helix angle range: must satisfy 0 <= β <= {MAX_HELIX_ANGLE_DEG} degrees \
                 (0 = spur; one β for both gears, opposite hands)"
            ),
        ));
    }
    Ok(())
}
