//! The key registry of sweep files: every key a `[sweep]` table may name, declared once with
//! its dotted path in the case file, its results columns (name with unit suffix, plot label
//! with unit, kind, documentation line), its role (speed, lane value, structural) and its value
//! type; for lane values also how the value is written into and read back from an
//! [`OperatingPoint`] (so a swept value reaches the lane without a TOML round trip, and its
//! results column is the value the lane integrated).

use crate::error::{Error, Result};
use crate::model::columns::{ColumnInfo, ColumnKind};
use crate::model::friction::{FrictionModel, FrictionPoint};
use crate::model::{
    LoadInput, OperatingPoint, Speed, NATURAL_FREQUENCY_COLUMN, SPEED_RATIO_COLUMN,
};

/// What a sweepable key does to a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// The speed axis (one of three ways to give it). Lane axis.
    Speed(SpeedKind),
    /// A per-lane operating value, applied numerically (no TOML per point).
    Lane(LaneField),
    /// Changes the pair model (geometry, material, mass, stiffness): resolved once per
    /// distinct combination through the TOML override path.
    Structural,
    /// `pair = ["a.toml", "b.toml"]`: a list of pair files (structural).
    PairFile,
    /// The `sample_id` axis of a sampled design (the index of the sample; no input).
    Sample,
}

/// The three ways to give the speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedKind {
    /// `operating.pinion_speed_rad_s`.
    RadPerS,
    /// `operating.pinion_speed_rpm`.
    Rpm,
    /// `operating.speed_ratio` (f_mesh / f_n).
    Ratio,
}

/// Per-lane operating values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LaneField {
    /// `operating.load_n_per_mm` \[N/mm\].
    Load,
    /// `operating.backlash_um` \[µm\].
    Backlash,
    /// `dynamics.damping_ratio` \[-\].
    Damping,
    /// `excitation.ste_amplitude_um` \[µm\].
    Ste,
    /// `initial.dte_um` \[µm\].
    InitialDte,
    /// `initial.dte_velocity_mm_s` \[mm/s\].
    InitialVelocity,
    /// `operating.pinion_torque_nm` \[N·m\] (issue 23).
    Torque,
    /// `operating.power_kw` \[kW\] (issue 23).
    Power,
    /// `friction.coefficient` \[-\] (issue 23).
    FrictionCoefficient,
    /// `friction.oil_viscosity_mpa_s` \[mPa·s\] (issue 23).
    OilViscosity,
    /// `friction.roughness_ra_um` \[µm\] (issue 23).
    Roughness,
    /// `friction.lubricant_factor` \[-\] (issue 23).
    LubricantFactor,
}

/// The value type a key takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// A real number.
    Number,
    /// A `[pinion, wheel]` pair of numbers.
    Pair,
    /// A `[pinion, wheel]` pair of integers.
    IntPair,
    /// A file path (string).
    Path,
}

impl LaneField {
    /// Writes `x` (in the key's user units) into an operating point.
    pub fn set(self, p: &mut OperatingPoint, x: f64) {
        match self {
            LaneField::Load => {
                p.load = LoadInput::LinePerMm;
                p.load_n_per_mm = x;
            }
            LaneField::Torque => p.load = LoadInput::TorqueNm(x),
            LaneField::Power => p.load = LoadInput::PowerKw(x),
            LaneField::FrictionCoefficient => match &mut p.friction {
                Some(f) => f.coefficient = Some(x),
                None => p.friction = Some(FrictionPoint::constant(x)),
            },
            LaneField::OilViscosity => friction_mut(p).oil_viscosity_mpa_s = Some(x),
            LaneField::Roughness => friction_mut(p).roughness_ra_um = Some(x),
            LaneField::LubricantFactor => friction_mut(p).lubricant_factor = x,
            LaneField::Backlash => p.backlash_um = x,
            LaneField::Damping => p.damping_ratio = x,
            LaneField::Ste => p.ste_amplitude_um = x,
            LaneField::InitialDte => p.dte0_um = Some(x),
            LaneField::InitialVelocity => p.dte_velocity_mm_s = x,
        }
    }

    /// Reads the value back from an operating point (NaN for an unset initial x_d).
    pub fn get(self, p: &OperatingPoint) -> f64 {
        match self {
            LaneField::Load => p.load_n_per_mm,
            LaneField::Torque => match p.load {
                LoadInput::TorqueNm(t) => t,
                _ => f64::NAN,
            },
            LaneField::Power => match p.load {
                LoadInput::PowerKw(x) => x,
                _ => f64::NAN,
            },
            LaneField::FrictionCoefficient => {
                p.friction.and_then(|f| f.coefficient).unwrap_or(f64::NAN)
            }
            LaneField::OilViscosity => p
                .friction
                .and_then(|f| f.oil_viscosity_mpa_s)
                .unwrap_or(f64::NAN),
            LaneField::Roughness => p
                .friction
                .and_then(|f| f.roughness_ra_um)
                .unwrap_or(f64::NAN),
            LaneField::LubricantFactor => p.friction.map_or(f64::NAN, |f| f.lubricant_factor),
            LaneField::Backlash => p.backlash_um,
            LaneField::Damping => p.damping_ratio,
            LaneField::Ste => p.ste_amplitude_um,
            LaneField::InitialDte => p.dte0_um.unwrap_or(f64::NAN),
            LaneField::InitialVelocity => p.dte_velocity_mm_s,
        }
    }
}

/// The point's friction inputs, created as the ISO/TR 14179-2 model when absent (a swept
/// lubricant or roughness input means that model).
fn friction_mut(p: &mut OperatingPoint) -> &mut FrictionPoint {
    p.friction.get_or_insert(FrictionPoint {
        model: FrictionModel::Iso14179,
        coefficient: None,
        oil_viscosity_mpa_s: None,
        roughness_ra_um: None,
        lubricant_factor: 1.0,
    })
}

impl SpeedKind {
    /// The speed `x` given this way.
    pub fn speed(self, x: f64) -> Speed {
        match self {
            SpeedKind::RadPerS => Speed::RadPerS(x),
            SpeedKind::Rpm => Speed::Rpm(x),
            SpeedKind::Ratio => Speed::Ratio(x),
        }
    }

    /// The number of `s` if it is given this way.
    pub fn value(self, s: Speed) -> Option<f64> {
        match (self, s) {
            (SpeedKind::RadPerS, Speed::RadPerS(x))
            | (SpeedKind::Rpm, Speed::Rpm(x))
            | (SpeedKind::Ratio, Speed::Ratio(x)) => Some(x),
            _ => None,
        }
    }
}

/// One sweepable key of the case file.
#[derive(Debug, Clone, Copy)]
pub struct KeyInfo {
    /// Dotted path in the case file; `[i]` addresses one element of a two-element input.
    pub path: &'static str,
    /// Its results column(s) (two for a whole `[pinion, wheel]` pair: pinion first).
    pub columns: &'static [ColumnInfo],
    /// What the key does.
    pub role: Role,
    /// The value type.
    pub kind: ValueKind,
}

const fn col(name: &'static str, label: &'static str, doc: &'static str) -> ColumnInfo {
    ColumnInfo {
        name,
        label,
        kind: ColumnKind::Number,
        doc,
    }
}

const fn int_col(name: &'static str, label: &'static str, doc: &'static str) -> ColumnInfo {
    ColumnInfo {
        name,
        label,
        kind: ColumnKind::Integer,
        doc,
    }
}

macro_rules! key {
    ($path:expr, [$($c:expr),+], $role:expr, $kind:expr) => {
        KeyInfo { path: $path, columns: &[$($c),+], role: $role, kind: $kind }
    };
}

use Role::{Lane, PairFile, Speed as SpeedRole, Structural};
use ValueKind::{IntPair, Number, Pair, Path as PathKind};

const PINION_BEARING_K: ColumnInfo = col(
    "pinion_bearing_stiffness_n_per_um",
    "pinion bearing stiffness [N/µm]",
    "pinion bearing stiffness along the line of action",
);
const WHEEL_BEARING_K: ColumnInfo = col(
    "wheel_bearing_stiffness_n_per_um",
    "wheel bearing stiffness [N/µm]",
    "wheel bearing stiffness along the line of action",
);
const PINION_BEARING_C: ColumnInfo = col(
    "pinion_bearing_clearance_um",
    "pinion bearing clearance [µm]",
    "total radial clearance of the pinion bearing",
);
const WHEEL_BEARING_C: ColumnInfo = col(
    "wheel_bearing_clearance_um",
    "wheel bearing clearance [µm]",
    "total radial clearance of the wheel bearing",
);

/// `pinion_torque_nm`: the pinion torque T1 (a key, and a derived results column, issue 23).
pub const PINION_TORQUE: ColumnInfo = col(
    "pinion_torque_nm",
    "pinion torque T₁ [N·m]",
    "pinion torque T_1 = F_bt·r_b1 of the nominal load",
);
/// `power_kw`: the transmitted power T1·ω1 (a key, and a derived results column).
pub const POWER: ColumnInfo = col(
    "power_kw",
    "power P [kW]",
    "transmitted power T_1·ω_1 at the pinion",
);
/// `friction_coefficient`: μ (a key, and the lane's μ in results of friction sweeps).
pub const FRICTION_COEFFICIENT: ColumnInfo = col(
    "friction_coefficient",
    "friction coefficient μ",
    "coefficient of tooth friction μ (constant, or ISO/TR 14179-2 μ_mz of the point)",
);

/// Every key a `[sweep]` table may name.
pub const SWEEPABLE: &[KeyInfo] = &[
    key!(
        "operating.pinion_speed_rad_s",
        [col(
            "pinion_speed_rad_s",
            "pinion speed ω₁ [rad/s]",
            "pinion speed ω_1"
        )],
        SpeedRole(SpeedKind::RadPerS),
        Number
    ),
    key!(
        "operating.pinion_speed_rpm",
        [col(
            "pinion_speed_rpm",
            "pinion speed n₁ [rpm]",
            "pinion speed n_1"
        )],
        SpeedRole(SpeedKind::Rpm),
        Number
    ),
    key!(
        "operating.speed_ratio",
        [SPEED_RATIO_COLUMN],
        SpeedRole(SpeedKind::Ratio),
        Number
    ),
    key!(
        "operating.load_n_per_mm",
        [col(
            "load_n_per_mm",
            "load F_n/b [N/mm]",
            "transmitted normal load per face width"
        )],
        Lane(LaneField::Load),
        Number
    ),
    key!(
        "operating.pinion_torque_nm",
        [PINION_TORQUE],
        Lane(LaneField::Torque),
        Number
    ),
    key!(
        "operating.power_kw",
        [POWER],
        Lane(LaneField::Power),
        Number
    ),
    key!(
        "friction.coefficient",
        [FRICTION_COEFFICIENT],
        Lane(LaneField::FrictionCoefficient),
        Number
    ),
    key!(
        "friction.oil_viscosity_mpa_s",
        [col(
            "oil_viscosity_mpa_s",
            "oil viscosity η_oil [mPa·s]",
            "dynamic oil viscosity at the operating temperature (ISO/TR 14179-2 μ_mz)"
        )],
        Lane(LaneField::OilViscosity),
        Number
    ),
    key!(
        "friction.roughness_ra_um",
        [col(
            "roughness_ra_um",
            "roughness R_a [µm]",
            "arithmetic mean roughness of both flanks (ISO/TR 14179-2 μ_mz)"
        )],
        Lane(LaneField::Roughness),
        Number
    ),
    key!(
        "friction.lubricant_factor",
        [col(
            "lubricant_factor",
            "lubricant factor X_L",
            "lubricant factor X_L of ISO/TR 14179-2 (1 for mineral oil)"
        )],
        Lane(LaneField::LubricantFactor),
        Number
    ),
    key!(
        "operating.backlash_um",
        [col(
            "backlash_um",
            "backlash δ [µm]",
            "total backlash along the line of action"
        )],
        Lane(LaneField::Backlash),
        Number
    ),
    key!(
        "dynamics.damping_ratio",
        [col(
            "damping_ratio",
            "damping ratio ξ",
            "mesh damping ratio ξ of eq. (8)"
        )],
        Lane(LaneField::Damping),
        Number
    ),
    key!(
        "excitation.ste_amplitude_um",
        [col(
            "ste_amplitude_um",
            "STE amplitude [µm]",
            "amplitude A of the harmonic STE A·cos 2πφ"
        )],
        Lane(LaneField::Ste),
        Number
    ),
    key!(
        "initial.dte_um",
        [col(
            "initial_dte_um",
            "initial DTE x_d(0) [µm]",
            "initial x_d"
        )],
        Lane(LaneField::InitialDte),
        Number
    ),
    key!(
        "initial.dte_velocity_mm_s",
        [col(
            "initial_dte_velocity_mm_s",
            "initial DTE velocity [mm/s]",
            "initial dx_d/dt"
        )],
        Lane(LaneField::InitialVelocity),
        Number
    ),
    key!(
        "pair",
        [ColumnInfo {
            name: "pair",
            label: "pair file",
            kind: ColumnKind::Text,
            doc: "the pair file, as written in the sweep file",
        }],
        PairFile,
        PathKind
    ),
    key!(
        "pair.module_mm",
        [col("module_mm", "module m [mm]", "module")],
        Structural,
        Number
    ),
    key!(
        "pair.face_width_mm",
        [col("face_width_mm", "face width b [mm]", "face width")],
        Structural,
        Number
    ),
    key!(
        "pair.helix_angle_deg",
        [col(
            "helix_angle_deg",
            "helix angle β [°]",
            "helix angle at the reference circle (0 = spur)"
        )],
        Structural,
        Number
    ),
    key!(
        "pair.center_distance_mm",
        [col(
            "center_distance_mm",
            "centre distance a_w [mm]",
            "working centre distance"
        )],
        Structural,
        Number
    ),
    key!(
        "pair.pressure_angle_deg",
        [col(
            "pressure_angle_deg",
            "pressure angle α [°]",
            "basic-rack pressure angle"
        )],
        Structural,
        Number
    ),
    key!(
        "pair.addendum_coeff",
        [col(
            "addendum_coeff",
            "addendum coefficient h_aP*",
            "basic-rack addendum coefficient"
        )],
        Structural,
        Number
    ),
    key!(
        "pair.dedendum_coeff",
        [col(
            "dedendum_coeff",
            "dedendum coefficient h_fP*",
            "basic-rack dedendum coefficient"
        )],
        Structural,
        Number
    ),
    key!(
        "pair.tool_tip_radius_coeff",
        [col(
            "tool_tip_radius_coeff",
            "tool tip radius coefficient ρ_fP*",
            "basic-rack tip radius coefficient"
        )],
        Structural,
        Number
    ),
    key!(
        "pair.profile_shift",
        [PINION_SHIFT, WHEEL_SHIFT],
        Structural,
        Pair
    ),
    key!("pair.profile_shift[0]", [PINION_SHIFT], Structural, Number),
    key!("pair.profile_shift[1]", [WHEEL_SHIFT], Structural, Number),
    key!(
        "pair.teeth",
        [
            int_col("pinion_teeth", "pinion teeth z₁", "pinion tooth number"),
            int_col("wheel_teeth", "wheel teeth z₂", "wheel tooth number")
        ],
        Structural,
        IntPair
    ),
    key!(
        "pair.bore_diameter_mm",
        [
            col(
                "pinion_bore_diameter_mm",
                "pinion bore diameter [mm]",
                "pinion bore"
            ),
            col(
                "wheel_bore_diameter_mm",
                "wheel bore diameter [mm]",
                "wheel bore"
            )
        ],
        Structural,
        Pair
    ),
    key!(
        "material.youngs_modulus_gpa",
        [col(
            "youngs_modulus_gpa",
            "Young's modulus E [GPa]",
            "Young's modulus of both gears"
        )],
        Structural,
        Number
    ),
    key!(
        "material.poisson_ratio",
        [col(
            "poisson_ratio",
            "Poisson's ratio ν",
            "Poisson's ratio of both gears"
        )],
        Structural,
        Number
    ),
    key!(
        "material.density_kg_m3",
        [col(
            "density_kg_m3",
            "density [kg/m³]",
            "density of both gears"
        )],
        Structural,
        Number
    ),
    key!(
        "dynamics.natural_frequency_hz",
        [NATURAL_FREQUENCY_COLUMN],
        Structural,
        Number
    ),
    key!(
        "dynamics.equivalent_mass_kg",
        [col(
            "equivalent_mass_kg",
            "equivalent mass m_e [kg]",
            "equivalent mass of eq. (9)"
        )],
        Structural,
        Number
    ),
    key!(
        "dynamics.inertia_kg_m2",
        [
            col(
                "pinion_inertia_kg_m2",
                "pinion inertia J₁ [kg·m²]",
                "pinion polar inertia"
            ),
            col(
                "wheel_inertia_kg_m2",
                "wheel inertia J₂ [kg·m²]",
                "wheel polar inertia"
            )
        ],
        Structural,
        Pair
    ),
    key!(
        "stiffness.mean_n_per_um",
        [col(
            "mean_stiffness_n_per_um",
            "mean mesh stiffness k_m [N/µm]",
            "mean mesh stiffness (constant model)"
        )],
        Structural,
        Number
    ),
    // Profile modifications ([modification]): structural, one node table per distinct profile.
    // The whole key takes one number for both gears; `[0]`/`[1]` address the pinion/wheel.
    key!(
        "modification.tip_relief_um",
        [col(
            "tip_relief_um",
            "tip relief [µm]",
            "tip relief amount of both gears"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.tip_relief_um[0]",
        [col(
            "pinion_tip_relief_um",
            "pinion tip relief C_a1 [µm]",
            "pinion tip relief amount"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.tip_relief_um[1]",
        [col(
            "wheel_tip_relief_um",
            "wheel tip relief C_a2 [µm]",
            "wheel tip relief amount"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.tip_relief_length_mm",
        [col(
            "tip_relief_length_mm",
            "tip relief length L_a [mm]",
            "tip relief length on the path of contact, both gears"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.tip_relief_length_mm[0]",
        [col(
            "pinion_tip_relief_length_mm",
            "pinion tip relief length L_a1 [mm]",
            "pinion tip relief length on the path of contact"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.tip_relief_length_mm[1]",
        [col(
            "wheel_tip_relief_length_mm",
            "wheel tip relief length L_a2 [mm]",
            "wheel tip relief length on the path of contact"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.root_relief_um",
        [col(
            "root_relief_um",
            "root relief C_f [µm]",
            "root relief amount of both gears"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.root_relief_um[0]",
        [col(
            "pinion_root_relief_um",
            "pinion root relief C_f1 [µm]",
            "pinion root relief amount"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.root_relief_um[1]",
        [col(
            "wheel_root_relief_um",
            "wheel root relief C_f2 [µm]",
            "wheel root relief amount"
        )],
        Structural,
        Number
    ),
    key!(
        "modification.root_relief_length_mm",
        [col(
            "root_relief_length_mm",
            "root relief length L_f [mm]",
            "root relief length on the path of contact, both gears"
        )],
        Structural,
        Number
    ),
    key!(
        "system.motor_inertia_kg_m2",
        [col(
            "motor_inertia_kg_m2",
            "motor inertia J_m [kg·m²]",
            "motor (driving) inertia of `[system]`"
        )],
        Structural,
        Number
    ),
    key!(
        "system.load_inertia_kg_m2",
        [col(
            "load_inertia_kg_m2",
            "load inertia J_L [kg·m²]",
            "load (driven) inertia of `[system]`"
        )],
        Structural,
        Number
    ),
    key!(
        "system.input_shaft_stiffness_nm_per_rad",
        [col(
            "input_shaft_stiffness_nm_per_rad",
            "input shaft stiffness [N·m/rad]",
            "torsional stiffness of the motor–pinion shaft"
        )],
        Structural,
        Number
    ),
    key!(
        "system.output_shaft_stiffness_nm_per_rad",
        [col(
            "output_shaft_stiffness_nm_per_rad",
            "output shaft stiffness [N·m/rad]",
            "torsional stiffness of the wheel–load shaft"
        )],
        Structural,
        Number
    ),
    key!(
        "system.bearing_stiffness_n_per_um",
        [PINION_BEARING_K, WHEEL_BEARING_K],
        Structural,
        Pair
    ),
    key!(
        "system.bearing_stiffness_n_per_um[0]",
        [PINION_BEARING_K],
        Structural,
        Number
    ),
    key!(
        "system.bearing_stiffness_n_per_um[1]",
        [WHEEL_BEARING_K],
        Structural,
        Number
    ),
    key!(
        "system.bearing_clearance_um",
        [PINION_BEARING_C, WHEEL_BEARING_C],
        Structural,
        Pair
    ),
    key!(
        "system.bearing_clearance_um[0]",
        [PINION_BEARING_C],
        Structural,
        Number
    ),
    key!(
        "system.bearing_clearance_um[1]",
        [WHEEL_BEARING_C],
        Structural,
        Number
    ),
];

const PINION_SHIFT: ColumnInfo = col(
    "pinion_profile_shift",
    "pinion profile shift x₁",
    "pinion profile-shift coefficient",
);
const WHEEL_SHIFT: ColumnInfo = col(
    "wheel_profile_shift",
    "wheel profile shift x₂",
    "wheel profile-shift coefficient",
);

/// The input column named `name`, if a sweepable key writes it.
pub fn input_column(name: &str) -> Option<&'static ColumnInfo> {
    SWEEPABLE
        .iter()
        .flat_map(|k| k.columns.iter())
        .find(|c| c.name == name)
}

/// Keys of `[sweep]` that are settings, not axes.
pub const SETTINGS: &[&str] = &["continuation", "chunk_lanes", "method", "samples", "seed"];

/// The registry entries a written key can mean (before looking at the values).
fn candidates(written: &str) -> Vec<&'static KeyInfo> {
    if let Some(k) = SWEEPABLE.iter().find(|k| k.path == written) {
        return vec![k];
    }
    // `pair.tip_relief_um[0]`: the modification keys also answer to the pair's prefix.
    if let Some(rest) = written.strip_prefix("pair.") {
        let alias = format!("modification.{rest}");
        if let Some(k) = SWEEPABLE.iter().find(|k| k.path == alias) {
            return vec![k];
        }
    }
    if written.contains('.') {
        return vec![];
    }
    let base = |p: &str| {
        p.rsplit('.')
            .next()
            .unwrap_or(p)
            .split('[')
            .next()
            .unwrap_or("")
            .to_string()
    };
    let exact: Vec<_> = SWEEPABLE
        .iter()
        .filter(|k| k.path.rsplit('.').next() == Some(written))
        .collect();
    if written.contains('[') {
        return exact;
    }
    let all: Vec<_> = SWEEPABLE
        .iter()
        .filter(|k| base(k.path) == written)
        .collect();
    if all.is_empty() {
        exact
    } else {
        all
    }
}

/// Resolves a written key against the registry, using the value type to tell a whole
/// `[pinion, wheel]` key from its elements.
pub fn resolve_key(written: &str, value: &toml::Value) -> Result<&'static KeyInfo> {
    let cands = candidates(written);
    if cands.is_empty() {
        let paths: Vec<&str> = SWEEPABLE.iter().map(|k| k.path).collect();
        let hint = if written.starts_with("integration.")
            || [
                "steps_per_mesh",
                "transient_mesh_cycles",
                "record_mesh_cycles",
            ]
            .contains(&written)
        {
            "the schedule is shared by all lanes of a sweep: set it in [integration], not [sweep]"
                .to_string()
        } else {
            format!(
                "unknown sweep key; sweepable keys are {}, plus the settings {}",
                paths.join(", "),
                SETTINGS.join(", ")
            )
        };
        return Err(bad(written, value, hint));
    }
    if cands.len() == 1 {
        return Ok(cands[0]);
    }
    // Several keys share the bare name: let the value type decide (pairs vs scalars).
    let first = first_value(value);
    let wants_pair = matches!(first, Some(toml::Value::Array(_)));
    let fit: Vec<_> = cands
        .iter()
        .copied()
        .filter(|k| matches!(k.kind, ValueKind::Pair | ValueKind::IntPair) == wants_pair)
        .collect();
    if fit.len() == 1 {
        return Ok(fit[0]);
    }
    // A bare name whose whole key takes one number (`tip_relief_um = [0, 10]`: both gears).
    let whole: Vec<_> = fit
        .iter()
        .filter(|k| k.path.rsplit('.').next() == Some(written))
        .collect();
    if whole.len() == 1 {
        return Ok(whole[0]);
    }
    let names: Vec<String> = fit
        .iter()
        .chain(if fit.is_empty() {
            cands.iter()
        } else {
            [].iter()
        })
        .map(|k| k.path.to_string())
        .collect();
    Err(bad(
        written,
        value,
        format!(
            "ambiguous bare name: it could be {}; write the dotted path{}",
            names.join(" or "),
            if wants_pair {
                ""
            } else {
                " (quoted, e.g. \"pair.profile_shift[0]\"), or give [pinion, wheel] pairs"
            }
        ),
    ))
}

/// The dotted path a bare `--set` name means (`backlash_um` → `operating.backlash_um`),
/// resolved exactly as a `[sweep]` key is (the value's type tells a `[pinion, wheel]` key
/// from its elements); a [`crate::model::BareKeys`] for `--set`.
pub fn bare_set_key(
    written: &str,
    value: &toml::Value,
) -> std::result::Result<&'static str, String> {
    if SETTINGS.contains(&written) {
        return Err(format!(
            "`{written}` is a [sweep] setting: write sweep.{written}"
        ));
    }
    if candidates(written).is_empty() {
        return Err(format!(
            "`{written}` is neither a dotted path (table.key, e.g. operating.backlash_um) nor the bare name of a sweepable key"
        ));
    }
    // `--set` gives one value: as a one-value list it resolves as `[sweep]` resolves a list.
    let one = toml::Value::Array(vec![value.clone()]);
    resolve_key(written, &one)
        .map(|k| k.path)
        .map_err(|e| match e {
            Error::Input { rule, .. } => format!("`{written}`: {rule}"),
            other => other.to_string(),
        })
}

fn first_value(v: &toml::Value) -> Option<&toml::Value> {
    match v {
        toml::Value::Array(a) => a.first(),
        toml::Value::Table(_) => None,
        other => Some(other),
    }
}

fn bad(key: &str, value: impl std::fmt::Display, rule: impl Into<String>) -> Error {
    Error::input(format!("sweep.{key}"), value, rule)
}
