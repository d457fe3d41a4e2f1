//! Input description of a spur or helical gear pair (`[pair]`, `[material]`), as read from TOML.
//! All lengths in the input are millimetres; the library converts to SI.

use serde::{Deserialize, Serialize};

fn default_pressure_angle() -> f64 {
    20.0
}
fn default_addendum() -> f64 {
    1.0
}
fn default_dedendum() -> f64 {
    1.25
}
fn default_tip_radius() -> f64 {
    0.38
}
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// `[pair]`: the gear pair's basic data (ISO 21771 symbols in the field docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSpec {
    /// Tooth numbers \[z1 (pinion), z2 (wheel)\].
    pub teeth: [u32; 2],
    /// Module \[mm\]: the normal module m_n (for a spur pair, β = 0, the module m).
    pub module_mm: f64,
    /// Profile-shift coefficients \[x1, x2\].
    #[serde(default)]
    pub profile_shift: [f64; 2],
    /// Pressure angle of the basic rack α (normal section, α_n) \[deg\]; default 20°.
    #[serde(default = "default_pressure_angle")]
    pub pressure_angle_deg: f64,
    /// Face width b \[mm\].
    pub face_width_mm: f64,
    /// Helix angle at the reference circle β \[deg\], 0 ≤ β ≤ 45; default 0 (spur). The pair's
    /// two gears have opposite hands (external pair); the hand does not change the mesh.
    /// Omitted from the serialised spec when 0, so a spur pair's document is unchanged.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub helix_angle_deg: f64,
    /// Working centre distance a_w \[mm\]; default: the zero-backlash working centre distance.
    #[serde(default)]
    pub center_distance_mm: Option<f64>,
    /// Addendum coefficient of the basic rack h_aP*; default 1.0.
    #[serde(default = "default_addendum")]
    pub addendum_coeff: f64,
    /// Dedendum coefficient of the basic rack h_fP*; default 1.25.
    #[serde(default = "default_dedendum")]
    pub dedendum_coeff: f64,
    /// Tip-radius coefficient of the generating tool ρ_fP*; default 0.38.
    #[serde(default = "default_tip_radius")]
    pub tool_tip_radius_coeff: f64,
    /// Bore diameters \[pinion, wheel\] \[mm\]; default: see `geometry` docs.
    #[serde(default)]
    pub bore_diameter_mm: Option<[f64; 2]>,
}

fn default_e() -> f64 {
    206.0
}
fn default_nu() -> f64 {
    0.3
}
fn default_rho() -> f64 {
    7850.0
}

/// `[material]`: one material for both gears; default steel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Young's modulus E \[GPa\]; default 206.
    #[serde(default = "default_e")]
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio ν; default 0.3.
    #[serde(default = "default_nu")]
    pub poisson_ratio: f64,
    /// Density ρ \[kg/m³\]; default 7850.
    #[serde(default = "default_rho")]
    pub density_kg_m3: f64,
}

impl Default for MaterialSpec {
    fn default() -> Self {
        Self {
            youngs_modulus_gpa: default_e(),
            poisson_ratio: default_nu(),
            density_kg_m3: default_rho(),
        }
    }
}
