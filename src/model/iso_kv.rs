//! ISO 6336-1:2006 Method B dynamic factor K_v, computed beside the simulated dynamic factor.
//!
//! ```text
//! c'     = c'_th C_M C_R C_B (E/E_st)                (stiffness/iso6336.rs), × (w/100)^0.25 if w < 100 N/mm
//! c_γα   = c' (0.75 ε_α + 0.25)                       (the transverse ε_α, also for helical pairs)
//! m_red  = (π/8)(d_m1/d_b1)² d_m1² / [1/((1−q1⁴)ρ1) + 1/((1−q2⁴)ρ2 u²)]   (eq. 30) [kg/mm]
//!          d_m = (d_a + d_f)/2, q = d_i/d_m, u = z2/z1
//! n_E1   = 30000/(π z1) √(c_γα/m_red)  [min⁻¹]        (eq. 6);  N = n1/n_E1  (eq. 9)
//! w      = F_t K_A / b,  F_t = F_bt cos α_t           (reference-circle tangential force, α_t
//!          the transverse pressure angle; F_bt the transverse line-of-action force)
//! B_p    = c' f_pb,eff / w,  B_f = c' f_fα,eff / w,  B_k = |1 − c' C_a / w|
//! N_S    = 0.85 (w ≥ 100), else 0.5 + 0.35 √(w/100)
//! C_v1…C_v7 from ε_γ = ε_α + ε_β (Table 8: ε_γ ≤ 2 or > 2)
//! subcritical    N ≤ N_S:        K_v = N (C_v1 B_p + C_v2 B_f + C_v3 B_k) + 1
//! main resonance N_S < N ≤ 1.15: K_v = C_v1 B_p + C_v2 B_f + C_v4 B_k + 1
//! intermediate   1.15 < N < 1.5: K_v = K_v(1.5) + (K_v(1.15) − K_v(1.5))(1.5 − N)/0.35
//! supercritical  N ≥ 1.5:        K_v = C_v5 B_p + C_v6 B_f + C_v7
//! ```
//! With `accuracy_grade` the deviations come from ISO 1328-1:2013 (f_pT, f_fαT of the wheel,
//! the larger values; f_pb = f_pT cos α_t) minus the running-in allowances of case-hardened
//! steel (y = 0.075 f ≤ 3 µm; the material assumption), B_k = 1 (grades ≥ 6) and C_a = C_ay
//! for σ_Hlim when no tip relief is given.
//!
//! ISO's N and the model's Ω differ because ISO's resonance uses c_γα (an empirical fit, with
//! the low-load factor) and m_red from eq. 30 (solid blanks with the pair's bores, density of
//! the material, diameters d_m), while Ω = f_mesh/f_n uses the analytical mean k_m of the
//! stiffness model and the case's m_e (inertias or a given f_n).

use crate::geometry::{MaterialSpec, PairGeometry};
use crate::stiffness::iso6336_method_b;
use serde::{Deserialize, Serialize};

/// `[iso6336]` of a case: the inputs of Method B that the dynamic model does not have.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Iso6336Spec {
    /// Effective base-pitch deviation f_pb,eff \[µm\] (after running-in).
    pub pitch_deviation_um: Option<f64>,
    /// Effective profile form deviation f_fα,eff \[µm\] (after running-in).
    pub profile_deviation_um: Option<f64>,
    /// Tip relief C_a \[µm\]; default C_ay of `sigma_hlim_mpa`.
    pub tip_relief_um: Option<f64>,
    /// Application factor K_A; default 1.
    pub application_factor: Option<f64>,
    /// ISO 1328-1:2013 accuracy class (1..=11) instead of the two deviations.
    pub accuracy_grade: Option<u32>,
    /// σ_Hlim \[N/mm²\] for C_ay; default 1500 (case-hardened steel).
    pub sigma_hlim_mpa: Option<f64>,
}

/// ISO 6336-1 speed range of a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedRange {
    /// N ≤ N_S.
    Subcritical,
    /// N_S < N ≤ 1.15.
    MainResonance,
    /// 1.15 < N < 1.5.
    Intermediate,
    /// N ≥ 1.5.
    Supercritical,
}

/// The range names, in column order.
pub const SPEED_RANGE_NAMES: &[&str] = &[
    "subcritical",
    "main_resonance",
    "intermediate",
    "supercritical",
];

impl SpeedRange {
    /// The CSV name.
    pub fn as_str(self) -> &'static str {
        match self {
            SpeedRange::Subcritical => SPEED_RANGE_NAMES[0],
            SpeedRange::MainResonance => SPEED_RANGE_NAMES[1],
            SpeedRange::Intermediate => SPEED_RANGE_NAMES[2],
            SpeedRange::Supercritical => SPEED_RANGE_NAMES[3],
        }
    }
}

/// Method B inputs of one pair, resolved once (everything but the line load and the speed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IsoPair {
    /// z1.
    pub z1: f64,
    /// c' without the low-load factor \[N/(mm·µm)\].
    pub single_stiffness: f64,
    /// ε_α, the transverse contact ratio (c_γα).
    pub eps_alpha: f64,
    /// ε_γ = ε_α + ε_β (the C_v coefficients; = ε_α for spur pairs).
    pub eps_gamma: f64,
    /// m_red \[kg/mm\] (eq. 30).
    pub m_red_kg_per_mm: f64,
    /// cos α_t, the transverse pressure angle (F_t = F_bt cos α_t; cos α for spur pairs).
    pub cos_alpha_t: f64,
    /// b \[mm\].
    pub face_width_mm: f64,
    /// f_pb,eff \[µm\].
    pub f_pb_eff: f64,
    /// f_fα,eff \[µm\].
    pub f_fa_eff: f64,
    /// C_a \[µm\].
    pub c_a: f64,
    /// B_k forced to 1 (accuracy grade ≥ 6).
    pub b_k_one: bool,
    /// K_A.
    pub k_a: f64,
}

/// The result at one operating point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IsoKv {
    /// K_v.
    pub kv: f64,
    /// N = n1/n_E1.
    pub resonance_ratio: f64,
    /// The speed range.
    pub range: SpeedRange,
}

/// ISO rounding of a tolerance: > 10 µm to 1 µm, 5..10 µm to 0.5 µm, below to 0.1 µm (half away
/// from zero).
pub fn round_iso1328(x: f64) -> f64 {
    let step = if x > 10.0 {
        1.0
    } else if x >= 5.0 {
        0.5
    } else {
        0.1
    };
    (x / step).round() * step
}

/// ISO 1328-1:2013 single pitch f_pT and profile form f_fαT \[µm\] of class `a` for reference
/// diameter `d` and module `m` \[mm\] (rounded).
pub fn iso1328_tolerances(a: u32, d_mm: f64, m_mm: f64) -> (f64, f64) {
    let g = 2f64.sqrt().powi(a as i32 - 5);
    (
        round_iso1328((0.001 * d_mm + 0.4 * m_mm + 5.0) * g),
        round_iso1328((0.55 * m_mm + 5.0) * g),
    )
}

/// C_ay = (1/18)(σ_Hlim/97 − 18.45)² + 1.5 \[µm\].
pub fn c_ay(sigma_hlim: f64) -> f64 {
    (sigma_hlim / 97.0 - 18.45).powi(2) / 18.0 + 1.5
}

/// m_red of eq. 30 \[kg/mm\] from d_a, d_f, d_b, bore d_i \[mm\], density \[kg/mm³\] and u.
pub fn reduced_mass_kg_per_mm(
    da: [f64; 2],
    df: [f64; 2],
    db1: f64,
    di: [f64; 2],
    rho: f64,
    u: f64,
) -> f64 {
    let dm = [(da[0] + df[0]) / 2.0, (da[1] + df[1]) / 2.0];
    let q = [di[0] / dm[0], di[1] / dm[1]];
    let den = 1.0 / ((1.0 - q[0].powi(4)) * rho) + 1.0 / ((1.0 - q[1].powi(4)) * rho * u * u);
    std::f64::consts::PI / 8.0 * (dm[0] / db1).powi(2) * dm[0] * dm[0] / den
}

impl IsoPair {
    /// Resolves `[iso6336]` for a pair; C_a is `tip_relief_um` when given, else
    /// `modelled_tip_relief_um` (the pair's modelled tip relief), else ISO's C_ay.
    pub fn new(
        spec: &Iso6336Spec,
        geom: &PairGeometry,
        material: &MaterialSpec,
        modelled_tip_relief_um: Option<f64>,
    ) -> crate::error::Result<Self> {
        use crate::error::Error;
        let s = &geom.spec;
        let st = iso6336_method_b(geom, material);
        let mm = |r: f64| 2e3 * r;
        let d = [
            mm(geom.reference_radius_m[0]),
            mm(geom.reference_radius_m[1]),
        ];
        let di = [mm(geom.bore_radius_m[0]), mm(geom.bore_radius_m[1])];
        let m_red = reduced_mass_kg_per_mm(
            [mm(geom.tip_radius_m[0]), mm(geom.tip_radius_m[1])],
            [mm(geom.root_radius_m[0]), mm(geom.root_radius_m[1])],
            mm(geom.base_radius_m[0]),
            di,
            material.density_kg_m3 * 1e-9,
            s.teeth[1] as f64 / s.teeth[0] as f64,
        );
        // Transverse: F_t = F_bt cos α_t and f_pb = f_pt cos α_t (α_t = α for spur pairs).
        let cos_at = geom.transverse_pressure_angle_rad.cos();
        let given = [
            ("iso6336.pitch_deviation_um", spec.pitch_deviation_um),
            ("iso6336.profile_deviation_um", spec.profile_deviation_um),
            ("iso6336.tip_relief_um", spec.tip_relief_um),
            ("iso6336.application_factor", spec.application_factor),
            ("iso6336.sigma_hlim_mpa", spec.sigma_hlim_mpa),
        ];
        for (key, v) in given.iter().filter_map(|(k, v)| v.map(|v| (*k, v))) {
            crate::validity::check(key, v)?;
        }
        let sigma = spec.sigma_hlim_mpa.unwrap_or(1500.0);
        let (f_pb, f_fa, b_k_one) = match (
            spec.accuracy_grade,
            spec.pitch_deviation_um,
            spec.profile_deviation_um,
        ) {
            (Some(a), None, None) => {
                if !(1..=11).contains(&a) {
                    return Err(Error::input(
                        "iso6336.accuracy_grade",
                        a,
                        "must be 1..=11 (ISO 1328-1:2013)",
                    ));
                }
                // The wheel's (larger) tolerances; case-hardened running-in y = 0.075 f ≤ 3 µm.
                let (fpt, ffa) = iso1328_tolerances(a, d[0].max(d[1]), geom.module_m * 1e3);
                let fpb = fpt * cos_at;
                let eff = |f: f64| (f - (0.075 * f).min(3.0)).max(0.0);
                (eff(fpb), eff(ffa), a >= 6)
            }
            (None, Some(p), Some(f)) => (p, f, false),
            _ => {
                return Err(Error::input(
                    "iso6336",
                    "…",
                    "give pitch_deviation_um and profile_deviation_um, or accuracy_grade",
                ))
            }
        };
        Ok(IsoPair {
            z1: s.teeth[0] as f64,
            single_stiffness: st.single_stiffness_n_per_mm_um,
            // c_γα takes the transverse ε_α; ε_γ = ε_α + ε_β chooses the C_v coefficients.
            eps_alpha: geom.contact_ratio,
            eps_gamma: geom.total_contact_ratio,
            m_red_kg_per_mm: m_red,
            cos_alpha_t: cos_at,
            face_width_mm: s.face_width_mm,
            f_pb_eff: f_pb,
            f_fa_eff: f_fa,
            c_a: spec
                .tip_relief_um
                .or(modelled_tip_relief_um)
                .unwrap_or_else(|| c_ay(sigma)),
            b_k_one,
            k_a: spec.application_factor.unwrap_or(1.0),
        })
    }

    /// K_v at pinion speed n1 \[min⁻¹\] and the transverse line-of-action force F_bt \[N\]
    /// (F_n of a spur pair).
    pub fn kv(&self, n1_rpm: f64, normal_force_n: f64) -> IsoKv {
        let w = normal_force_n * self.cos_alpha_t * self.k_a / self.face_width_mm;
        let c1 = if w < 100.0 {
            self.single_stiffness * (w / 100.0).powf(0.25)
        } else {
            self.single_stiffness
        };
        let e = self.eps_gamma;
        let c_ga = c1 * (0.75 * self.eps_alpha + 0.25);
        let n_e1 =
            30000.0 / (std::f64::consts::PI * self.z1) * (c_ga / self.m_red_kg_per_mm).sqrt();
        let n = n1_rpm / n_e1;
        let bp = c1 * self.f_pb_eff / w;
        let bf = c1 * self.f_fa_eff / w;
        let bk = if self.b_k_one {
            1.0
        } else {
            (1.0 - c1 * self.c_a / w).abs()
        };
        let (cv1, cv5) = (0.32, 0.47);
        let (cv2, cv3, cv4, cv6) = if e <= 2.0 {
            (0.34, 0.23, 0.90, 0.47)
        } else {
            (
                0.57 / (e - 0.3),
                0.096 / (e - 1.56),
                (0.57 - 0.05 * e) / (e - 1.44),
                0.12 / (e - 1.74),
            )
        };
        let cv7 = if e <= 1.5 {
            0.75
        } else if e <= 2.5 {
            0.125 * (std::f64::consts::PI * (e - 2.0)).sin() + 0.875
        } else {
            1.0
        };
        let ns = if w >= 100.0 {
            0.85
        } else {
            0.5 + 0.35 * (w / 100.0).sqrt()
        };
        let main = cv1 * bp + cv2 * bf + cv4 * bk + 1.0;
        let sup = cv5 * bp + cv6 * bf + cv7;
        let (kv, range) = if n <= ns {
            (
                n * (cv1 * bp + cv2 * bf + cv3 * bk) + 1.0,
                SpeedRange::Subcritical,
            )
        } else if n <= 1.15 {
            (main, SpeedRange::MainResonance)
        } else if n < 1.5 {
            (
                sup + (main - sup) * (1.5 - n) / 0.35,
                SpeedRange::Intermediate,
            )
        } else {
            (sup, SpeedRange::Supercritical)
        };
        IsoKv {
            kv,
            resonance_ratio: n,
            range,
        }
    }
}
