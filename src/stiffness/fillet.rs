//! Fillet-foundation compliance: Sainsot, Velex & Duverger (2004), "Contribution of gear body
//! to tooth deflections — a new bidimensional analytical formula", J. Mech. Des. 126(4):748–752,
//! doi:10.1115/1.1758252.
//!
//! ```text
//! δ_f = F cos²α_m / (E b) · [ L*(u_f/S_f)² + M*(u_f/S_f) + P*(1 + Q* tan²α_m) ]
//! X*(h_f, θ_f) = A/θ_f² + B h_f² + C h_f/θ_f + D/θ_f + E h_f + F      (X = L, M, P, Q)
//! ```
//!
//! # Definitions chosen here (published codes disagree; see the reference notes)
//! - α_m = α1, the angle between the load line and the normal to the tooth centre line.
//! - h_f = r_f / r_int (root radius over bore radius).
//! - θ_f = half the angle the tooth subtends at the root circle, i.e. from the centre line to the
//!   lowest point of the generated fillet. For a rack-generated tooth this is exactly
//!   `θ_f = [π/2 + 2 tan α (h_a0* − ρ*) + 2ρ*/cos α]/z` with the **tool** addendum
//!   h_a0* = h_fP* (the rack tip-radius centre sits at depth h_a0 − ρ, ρ/cos α inside the flank;
//!   independent of x). ROSS and van Eyk put the gear addendum h_a* = 1 there, which is the
//!   tooth only for ρ = 0 and h_fP* = 1.
//! - S_f = 2 r_f θ_f, the arc of the root circle under the tooth (as ROSS and
//!   `stiffness_solver.py`; GEARpie's 2 r_b θ_f measures it on the base circle instead).
//! - u_f = r_b/cos α1 − r_f: from the root circle, along the centre line, to where the load line
//!   crosses it (as GEARpie and `toothmesh1.m`; ROSS drops the h·tan α1 term, and
//!   `stiffness_solver.py` measures from the root chord).
//! - Plane-stress Young's modulus E, as in Sainsot's paper and the codes built on it.
//!
//! # Validity domain (a documented choice; the paper's fitted range is not in our sources)
//! The X* are a polynomial fit in h_f and 1/θ_f; outside the geometries it was fitted to, the
//! 1/θ_f² and h_f² terms take over. Read physically, a smaller θ_f (more teeth) or a larger h_f
//! (a smaller bore) means a deeper body under the tooth, which can only add compliance or leave
//! it unchanged. The fit obeys that only on part of the plane:
//! - **θ_f (large z).** L*, the tooth-rotation term, peaks at θ_f = −2A/(C h_f + D) =
//!   0.025…0.035 rad for h_f = 1.4…7 and falls below it; P* and Q* peak at θ_f ≈ 0.019 and fall
//!   to negative values by θ_f ≈ 0.006 (z ≈ 500), i.e. a negative foundation compliance: k_m
//!   was +24 % at z = 500 for h_f = 2, +83 % at 1000 and −96 % at 2000. The coefficients are
//!   therefore evaluated at max(θ_f, [`SAINSOT_THETA_F_MIN`] = 0.035), the smallest θ_f above
//!   which no coefficient turns (z ≈ 86 for the standard rack). S_f and u_f keep the real
//!   geometry. A larger wheel then has the foundation of an 86-tooth wheel of the same h_f (the
//!   body deeper than about 10 root widths below the tooth acts as rigid), and k_m tends to the
//!   rack limit as the involute straightens, monotonically.
//! - **h_f (the bore).** P* grows as B·h_f² (B = 0.1855): this is the twist of the blank between
//!   the rigidly held bore and the root circle (a disc in torsion gives ≈ 0.18 (h_f² − 1) in these
//!   units), so smaller bores are softer. That growth is physical, but beyond h_f ≈ 8 Q* turns
//!   and the hub's twist is a shaft compliance rather than the mesh's, so h_f is limited to
//!   [`SAINSOT_H_F_MAX`] = 7 (bore ≥ d_f/7). At the other end, the fit keeps a foundation
//!   compliance (P* ≈ 1.5) when the rim vanishes (h_f → 1), which no clamped rim has: h_f ≥
//!   [`SAINSOT_H_F_MIN`] = 1.25 (bore ≤ 0.8·d_f). Bores outside are refused by
//!   [`check_bore`], naming the field, the value and the accepted range.
//! - **θ_f > 0.18 (z < 17, profile-shifted pinions)** is evaluated as fitted: every coefficient
//!   is smooth and monotone there, and the paper's pinions (θ_f = 0.167) sit at that edge.

use crate::error::{Error, Result};

/// Sainsot's fit coefficients \[A, B, C, D, E, F\] for L*, M*, P*, Q* (the same values appear
/// in every published implementation).
pub const SAINSOT_COEFFS: [[f64; 6]; 4] = [
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [
        -6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904,
    ],
];

/// Smallest θ_f \[rad\] at which the coefficients are evaluated: smaller root half angles
/// (z ≳ 86 for the standard rack) are evaluated at this value (see "Validity domain" above).
pub const SAINSOT_THETA_F_MIN: f64 = 0.035;

/// Largest h_f = r_f/r_int accepted (the smallest bore is d_f/7; see "Validity domain" above);
/// defined with the geometry that checks the bore.
pub use crate::geometry::SAINSOT_H_F_MAX;

/// Smallest h_f = r_f/r_int accepted (the largest bore is 0.8·d_f, a rim of 0.1·d_f; see
/// "Validity domain" above).
pub const SAINSOT_H_F_MIN: f64 = 1.25;

/// Evaluates \[L*, M*, P*, Q*\] at h_f = r_f/r_int and θ_f \[rad\].
pub fn sainsot_coefficients(h_f: f64, theta_f: f64) -> [f64; 4] {
    SAINSOT_COEFFS.map(|[a, b, c, d, e, f]| {
        a / (theta_f * theta_f) + b * h_f * h_f + c * h_f / theta_f + d / theta_f + e * h_f + f
    })
}

/// Half angle θ_f \[rad\] subtended at the root circle by a tooth generated by a rack with
/// dedendum (= tool addendum) `h_fp_coeff`·m, tip radius `rho_coeff`·m and pressure angle
/// `alpha_rad`, for `z` teeth.
pub fn root_half_angle(z: f64, alpha_rad: f64, h_fp_coeff: f64, rho_coeff: f64) -> f64 {
    (std::f64::consts::FRAC_PI_2
        + 2.0 * alpha_rad.tan() * (h_fp_coeff - rho_coeff)
        + 2.0 * rho_coeff / alpha_rad.cos())
        / z
}

/// Fillet-foundation geometry of one gear: root radius r_f \[m\], base radius r_b \[m\], h_f, θ_f \[rad\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilletFoundation {
    /// Root radius r_f \[m\].
    pub root_radius_m: f64,
    /// Base radius r_b \[m\].
    pub base_radius_m: f64,
    /// \[L*, M*, P*, Q*\] evaluated for this gear.
    pub coeffs: [f64; 4],
    /// Root arc S_f = 2 r_f θ_f \[m\].
    pub root_arc_m: f64,
}

impl FilletFoundation {
    /// Sets up the foundation of a gear with root radius `r_f`, base radius `r_b`, bore
    /// radius `r_int` \[m\] and root half angle `theta_f` \[rad\]. The coefficients are
    /// evaluated at max(θ_f, [`SAINSOT_THETA_F_MIN`]); h_f is used as given (see [`check_bore`]).
    pub fn new(r_f: f64, r_b: f64, r_int: f64, theta_f: f64) -> Self {
        Self {
            root_radius_m: r_f,
            base_radius_m: r_b,
            coeffs: sainsot_coefficients(r_f / r_int, theta_f.max(SAINSOT_THETA_F_MIN)),
            root_arc_m: 2.0 * r_f * theta_f,
        }
    }

    /// Compliance 1/k_f \[m/N\] for load angle α1 \[rad\], Young's modulus `e` \[Pa\], face width `b` \[m\].
    pub fn compliance(&self, alpha1: f64, e: f64, b: f64) -> f64 {
        let [l, m, p, q] = self.coeffs;
        let c = alpha1.cos();
        let u = (self.base_radius_m / c - self.root_radius_m) / self.root_arc_m;
        let t = alpha1.tan();
        c * c / (e * b) * (l * u * u + m * u + p * (1.0 + q * t * t))
    }
}

/// Checks that gear `gear`'s bore lies in the fillet-foundation fit's range
/// [`SAINSOT_H_F_MIN`] ≤ h_f = r_f/r_int ≤ [`SAINSOT_H_F_MAX`] (root radius `r_f` \[m\],
/// bore diameter `bore_mm` \[mm\] as the input gives it).
pub fn check_bore(gear: usize, r_f: f64, bore_mm: f64) -> Result<()> {
    let h_f = r_f / (0.5e-3 * bore_mm);
    if (SAINSOT_H_F_MIN..=SAINSOT_H_F_MAX).contains(&h_f) {
        return Ok(());
    }
    let d_f = 2e3 * r_f;
    let (lo, hi) = (d_f / SAINSOT_H_F_MAX, d_f / SAINSOT_H_F_MIN);
    Err(Error::input(
        format!("pair.bore_diameter_mm[{gear}]"),
        bore_mm,
        format!(
            "the fillet-foundation model (Sainsot et al. 2004) covers {SAINSOT_H_F_MIN} <= \
             h_f = r_f/r_int <= {SAINSOT_H_F_MAX}, i.e. a bore between d_f/{SAINSOT_H_F_MAX} = \
             {lo:.3} mm and d_f/{SAINSOT_H_F_MIN} = {hi:.3} mm for this root diameter \
             d_f = {d_f:.3} mm (here h_f = {h_f:.3}); {}",
            if h_f > SAINSOT_H_F_MAX {
                "a smaller bore puts the twist of the hub, a shaft compliance, into the mesh \
                 stiffness"
            } else {
                "a thinner rim needs a rim model the stiffness model does not have"
            }
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn theta_f_sharp_tool_is_exact() {
        // ρ = 0: the tool corner sits π m/4 + h_a0 tan α from the tooth centre line at the
        // reference circle, i.e. θ_f = (π/2 + 2 h_a0* tan α)/z.
        let a = 20f64.to_radians();
        let t = root_half_angle(30.0, a, 1.25, 0.0);
        assert!((t - (std::f64::consts::FRAC_PI_2 + 2.5 * a.tan()) / 30.0).abs() < 1e-15);
        // With the gear addendum (h = 1) and ρ = 0.38 this is ROSS's value for z = 62 (0.0456585).
        assert!((root_half_angle(62.0, a, 1.0, 0.38) - 0.0456585).abs() < 2e-6);
        // and the tool-addendum value the reference notes derive (0.04859).
        assert!((root_half_angle(62.0, a, 1.25, 0.38) - 0.04859).abs() < 1e-5);
    }

    #[test]
    fn coefficients_at_a_typical_point() {
        // L*, M*, P*, Q* at h_f = 2, θ_f = 0.1 by hand from the table.
        let c = sainsot_coefficients(2.0, 0.1);
        let l = -5.574e-5 / 0.01 - 1.9986e-3 * 4.0 - 2.3015e-4 * 20.0
            + 4.7702e-3 * 10.0
            + 0.0271 * 2.0
            + 6.8045;
        assert!((c[0] - l).abs() < 1e-12);
        assert!(c.iter().all(|v| *v > 0.0));
    }

    #[test]
    fn small_root_half_angles_use_the_edge_of_the_fit() {
        let at_min = FilletFoundation::new(1.0, 0.94, 0.5, SAINSOT_THETA_F_MIN).coeffs;
        for t in [0.03, 0.01, 1e-3, 3e-5] {
            let f = FilletFoundation::new(1.0, 0.94, 0.5, t);
            assert_eq!(f.coeffs, at_min, "θ_f = {t}");
            assert_eq!(f.root_arc_m, 2.0 * t, "S_f keeps the real θ_f");
        }
        // Above the edge the fit is used as published (the paper's pairs: θ_f ≥ 0.0396).
        let t = 0.0396;
        assert_eq!(
            FilletFoundation::new(1.0, 0.94, 0.5, t).coeffs,
            sainsot_coefficients(2.0, t)
        );
    }

    #[test]
    fn bores_outside_the_fit_are_refused_by_name() {
        assert!(check_bore(0, 0.02565, 25.65).is_ok());
        assert!(check_bore(1, 0.02565, 51.3 / 7.0 * 1.000001).is_ok());
        let e = check_bore(0, 0.02565, 1.0).unwrap_err().to_string();
        assert!(
            e.contains("`pair.bore_diameter_mm[0]` = 1:")
                && e.contains("<= 7")
                && e.contains("7.329 mm"),
            "{e}"
        );
        let e = check_bore(1, 0.02565, 45.0).unwrap_err().to_string();
        assert!(
            e.contains("`pair.bore_diameter_mm[1]` = 45:")
                && e.contains("1.25 <= h_f")
                && e.contains("41.040 mm"),
            "{e}"
        );
    }
}
