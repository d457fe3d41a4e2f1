//! ISO 6336-1 Method B tooth stiffness: single stiffness c' and mesh stiffness c_γα, the
//! engineering cross-check of the analytical model.
//!
//! ```text
//! q'    = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1 + C6 x2 + C7 x2/z_n2 + C8 x1² + C9 x2²  \[mm·µm/N\]
//! c'_th = 1/q'
//! c'    = c'_th · C_M · C_R · C_B · cos β · E/E_st
//! C_M   = 0.8,  C_R = 1 (solid disc),  C_B = \[1 + 0.5(1.2 − h_fP/m_n)\] · \[1 − 0.02(20° − α_Pn)\]
//! c_γα  = c' (0.75 ε_α + 0.25)
//! ```
//! Not applied here (documented limits of the cross-check): the low-load factor
//! (F_t K_A/b / 100)^0.25 (the stiffness command has no load), the up-to-10 % reduction for spur
//! gears with ε_α < 1.2, and C_R for webbed blanks. The q' fit is stated for x1 ≥ x2 and
//! −0.5 ≤ x1 + x2 ≤ 2; [`Iso6336Stiffness::within_fit_range`] says whether that holds.

use crate::geometry::{MaterialSpec, PairGeometry};
use serde::Serialize;

/// ISO 6336-1 Table 9 coefficients C1..C9 of q' \[mm·µm/N\].
pub const ISO6336_Q_COEFFS: [f64; 9] = [
    0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182,
];

/// C_M, the ISO correction from theoretical to measured stiffness.
pub const ISO6336_C_M: f64 = 0.8;

/// Young's modulus of steel the ISO fit refers to, E_st \[GPa\].
pub const ISO6336_E_STEEL_GPA: f64 = 206.0;

/// Minimum flexibility q' \[mm·µm/N\] for virtual tooth numbers z_n1, z_n2 and profile shifts x1, x2.
pub fn iso6336_q_prime(zn1: f64, zn2: f64, x1: f64, x2: f64) -> f64 {
    let c = ISO6336_Q_COEFFS;
    c[0] + c[1] / zn1
        + c[2] / zn2
        + c[3] * x1
        + c[4] * x1 / zn1
        + c[5] * x2
        + c[6] * x2 / zn2
        + c[7] * x1 * x1
        + c[8] * x2 * x2
}

/// Basic-rack factor C_B for dedendum h_fP/m_n and pressure angle α_Pn \[deg\].
pub fn iso6336_c_b(hfp_over_mn: f64, alpha_pn_deg: f64) -> f64 {
    (1.0 + 0.5 * (1.2 - hfp_over_mn)) * (1.0 - 0.02 * (20.0 - alpha_pn_deg))
}

/// Single stiffness of a steel pair, for any helix angle (used directly by the ISO/TR 6336-30
/// example test, which is helical).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Iso6336Single {
    /// q' \[mm·µm/N\].
    pub q_prime_mm_um_per_n: f64,
    /// c'_th = 1/q' \[N/(mm·µm)\].
    pub theoretical_single_n_per_mm_um: f64,
    /// C_B.
    pub c_b: f64,
    /// c' = c'_th C_M C_R C_B cos β \[N/(mm·µm)\].
    pub single_stiffness_n_per_mm_um: f64,
}

/// c'_th and c' from the virtual tooth numbers z_n = z/(cos²β_b cos β), profile shifts, helix
/// angle β \[rad\], rack dedendum h_fP/m_n, rack pressure angle α_Pn \[deg\] and C_R (steel, C_M = 0.8).
#[allow(clippy::too_many_arguments)] // mirrors the standard's inputs one to one
pub fn iso6336_single_stiffness(
    zn1: f64,
    zn2: f64,
    x1: f64,
    x2: f64,
    beta_rad: f64,
    hfp_over_mn: f64,
    alpha_pn_deg: f64,
    c_r: f64,
) -> Iso6336Single {
    let q = iso6336_q_prime(zn1, zn2, x1, x2);
    let c_b = iso6336_c_b(hfp_over_mn, alpha_pn_deg);
    Iso6336Single {
        q_prime_mm_um_per_n: q,
        theoretical_single_n_per_mm_um: 1.0 / q,
        c_b,
        single_stiffness_n_per_mm_um: ISO6336_C_M * c_r * c_b * beta_rad.cos() / q,
    }
}

/// Mesh stiffness c_γα = c'(0.75 ε_α + 0.25) \[N/(mm·µm)\].
pub fn iso6336_mesh_stiffness(single_n_per_mm_um: f64, contact_ratio: f64) -> f64 {
    single_n_per_mm_um * (0.75 * contact_ratio + 0.25)
}

/// ISO 6336-1 Method B stiffness of a spur or helical pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Iso6336Stiffness {
    /// q' \[mm·µm/N\].
    pub q_prime_mm_um_per_n: f64,
    /// c'_th = 1/q' \[N/(mm·µm)\].
    pub theoretical_single_n_per_mm_um: f64,
    /// c' (with C_M, C_R = 1, C_B and the material factor E/E_st) \[N/(mm·µm)\].
    pub single_stiffness_n_per_mm_um: f64,
    /// c_γα \[N/(mm·µm)\].
    pub mesh_stiffness_n_per_mm_um: f64,
    /// c_γα · b \[N/µm\], comparable to the analytical mean k_m.
    pub mesh_stiffness_n_per_um: f64,
    /// C_B.
    pub c_b: f64,
    /// E/E_st.
    pub material_factor: f64,
    /// Whether x1 ≥ x2 and −0.5 ≤ x1 + x2 ≤ 2 (the stated range of the q' fit).
    pub within_fit_range: bool,
}

/// ISO 6336-1 Method B c'_th, c' and c_γα of a spur or helical pair (solid blanks: C_R = 1):
/// q' from the virtual tooth numbers z_n (= z for β = 0), c' with its cos β, c_γα with the
/// transverse ε_α only.
pub fn iso6336_method_b(geom: &PairGeometry, material: &MaterialSpec) -> Iso6336Stiffness {
    let s = &geom.spec;
    let [x1, x2] = s.profile_shift;
    let single = iso6336_single_stiffness(
        geom.virtual_teeth[0],
        geom.virtual_teeth[1],
        x1,
        x2,
        geom.helix_angle_rad,
        s.dedendum_coeff,
        s.pressure_angle_deg,
        1.0,
    );
    let material_factor = material.youngs_modulus_gpa / ISO6336_E_STEEL_GPA;
    let c1 = single.single_stiffness_n_per_mm_um * material_factor;
    let cg = iso6336_mesh_stiffness(c1, geom.contact_ratio);
    Iso6336Stiffness {
        q_prime_mm_um_per_n: single.q_prime_mm_um_per_n,
        theoretical_single_n_per_mm_um: single.theoretical_single_n_per_mm_um,
        single_stiffness_n_per_mm_um: c1,
        mesh_stiffness_n_per_mm_um: cg,
        mesh_stiffness_n_per_um: cg * s.face_width_mm,
        c_b: single.c_b,
        material_factor,
        within_fit_range: x1 >= x2 && (-0.5..=2.0).contains(&(x1 + x2)),
    }
}
