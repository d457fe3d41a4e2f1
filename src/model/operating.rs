//! One operating point of a pair (speed, load, backlash, damping, STE, initial state) and its
//! conversion into the non-dimensional lane parameters both engines integrate.

use super::layout::{LaneInputs, LaneParams};
use super::pair_model::{NodeTable, PairModel};
use super::spec::{CaseSpec, DEFAULT_DAMPING_RATIO};
use crate::error::{require_non_negative, require_positive, Error, Result};
use serde::Serialize;
use std::f64::consts::PI;

/// Default transmitted load per face width \[N/mm\] when `[operating] load_n_per_mm` is absent.
pub const DEFAULT_LOAD_N_PER_MM: f64 = 10.0;

/// How the speed was given.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Speed {
    /// Pinion speed ω1 \[rad/s\].
    RadPerS(f64),
    /// Pinion speed \[rpm\].
    Rpm(f64),
    /// Ω = f_mesh / f_n.
    Ratio(f64),
}

impl std::fmt::Display for Speed {
    /// The speed as its input key: `pinion_speed_rad_s = 50`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Speed::RadPerS(x) => write!(f, "pinion_speed_rad_s = {x}"),
            Speed::Rpm(x) => write!(f, "pinion_speed_rpm = {x}"),
            Speed::Ratio(x) => write!(f, "speed_ratio = {x}"),
        }
    }
}

/// How the transmitted load was given (issue 23): as F_n/b, a pinion torque or a power.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LoadInput {
    /// `load_n_per_mm` (the point's `load_n_per_mm` itself).
    LinePerMm,
    /// `pinion_torque_nm` T1 \[N·m\].
    TorqueNm(f64),
    /// `power_kw` P \[kW\].
    PowerKw(f64),
}

/// A resolved operating point (user-facing units as in the input).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OperatingPoint {
    /// Speed.
    pub speed: Speed,
    /// F_n/b \[N/mm\] (F_bt/b for helical pairs); from the torque or power when `load` says
    /// so ([`resolve_load`](Self::resolve_load)).
    pub load_n_per_mm: f64,
    /// How the load was given.
    pub load: LoadInput,
    /// Tooth friction (`[friction]`); `None`: frictionless.
    pub friction: Option<super::friction::FrictionPoint>,
    /// δ \[µm\].
    pub backlash_um: f64,
    /// ξ.
    pub damping_ratio: f64,
    /// Harmonic STE amplitude \[µm\].
    pub ste_amplitude_um: f64,
    /// Initial x_d \[µm\]; `None`: static deflection.
    pub dte0_um: Option<f64>,
    /// Initial ẋ_d \[mm/s\].
    pub dte_velocity_mm_s: f64,
}

impl OperatingPoint {
    /// Reads `[operating]`, `[dynamics] damping_ratio`, `[excitation]`, `[initial]` of a case;
    /// `default_backlash_um` applies when `backlash_um` is absent.
    pub fn from_spec(spec: &CaseSpec, default_backlash_um: f64) -> Result<Self> {
        let p = Self::read(spec, default_backlash_um, None)?;
        p.validate()?;
        Ok(p)
    }

    /// Like [`from_spec`](Self::from_spec) but without checking the values (a sweep applies
    /// its lane axes first, then validates), and with `speed` replacing the file's speed.
    pub fn read(spec: &CaseSpec, default_backlash_um: f64, speed: Option<Speed>) -> Result<Self> {
        let o = &spec.operating;
        let speeds = [
            o.pinion_speed_rad_s.map(Speed::RadPerS),
            o.pinion_speed_rpm.map(Speed::Rpm),
            o.speed_ratio.map(Speed::Ratio),
        ];
        let given: Vec<Speed> =
            speed.map_or_else(|| speeds.into_iter().flatten().collect(), |s| vec![s]);
        let speed = match given.as_slice() {
            [s] => *s,
            [] => {
                return Err(Error::input(
                    "operating",
                    "(no speed)",
                    "give one of pinion_speed_rad_s, pinion_speed_rpm, speed_ratio",
                ))
            }
            _ => {
                return Err(Error::input(
                    "operating",
                    given
                        .iter()
                        .map(|s| s.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                    "give only one of pinion_speed_rad_s, pinion_speed_rpm, speed_ratio",
                ))
            }
        };
        let loads: Vec<String> = [
            ("load_n_per_mm", o.load_n_per_mm),
            ("pinion_torque_nm", o.pinion_torque_nm),
            ("power_kw", o.power_kw),
        ]
        .iter()
        .filter_map(|(k, v)| v.map(|v| format!("{k} = {v}")))
        .collect();
        if loads.len() > 1 {
            return Err(Error::input(
                "operating",
                loads.join(", "),
                "give only one of load_n_per_mm, pinion_torque_nm, power_kw",
            ));
        }
        let load = match (o.pinion_torque_nm, o.power_kw) {
            (Some(t), _) => LoadInput::TorqueNm(t),
            (_, Some(p)) => LoadInput::PowerKw(p),
            _ => LoadInput::LinePerMm,
        };
        let p = OperatingPoint {
            speed,
            load,
            friction: spec
                .friction
                .as_ref()
                .map(super::friction::FrictionPoint::from_spec),
            load_n_per_mm: o.load_n_per_mm.unwrap_or(DEFAULT_LOAD_N_PER_MM),
            backlash_um: o.backlash_um.unwrap_or(default_backlash_um),
            damping_ratio: spec.dynamics.damping_ratio.unwrap_or(DEFAULT_DAMPING_RATIO),
            ste_amplitude_um: spec.excitation.ste_amplitude_um.unwrap_or(0.0),
            dte0_um: spec.initial.dte_um,
            dte_velocity_mm_s: spec.initial.dte_velocity_mm_s.unwrap_or(0.0),
        };
        Ok(p)
    }

    /// A point with every value at its default and a unit speed ratio, to be overwritten.
    pub fn placeholder() -> Self {
        OperatingPoint {
            speed: Speed::Ratio(1.0),
            load: LoadInput::LinePerMm,
            friction: None,
            load_n_per_mm: DEFAULT_LOAD_N_PER_MM,
            backlash_um: 0.0,
            damping_ratio: DEFAULT_DAMPING_RATIO,
            ste_amplitude_um: 0.0,
            dte0_um: None,
            dte_velocity_mm_s: 0.0,
        }
    }

    /// Checks every value against its rule; errors name the input field.
    pub fn validate(&self) -> Result<()> {
        match self.speed {
            Speed::RadPerS(w) => require_positive("operating.pinion_speed_rad_s", w)?,
            Speed::Rpm(n) => require_positive("operating.pinion_speed_rpm", n)?,
            Speed::Ratio(r) => require_positive("operating.speed_ratio", r)?,
        }
        match self.load {
            LoadInput::LinePerMm => {
                require_positive("operating.load_n_per_mm", self.load_n_per_mm)?;
                crate::validity::check("operating.load_n_per_mm", self.load_n_per_mm)?;
            }
            LoadInput::TorqueNm(t) => require_positive("operating.pinion_torque_nm", t)?,
            LoadInput::PowerKw(p) => require_positive("operating.power_kw", p)?,
        }
        if let Some(f) = &self.friction {
            f.validate()?;
        }
        require_non_negative("operating.backlash_um", self.backlash_um)?;
        require_non_negative("dynamics.damping_ratio", self.damping_ratio)?;
        if self.damping_ratio >= 1.0 {
            return Err(Error::input(
                "dynamics.damping_ratio",
                self.damping_ratio,
                "must be < 1 (an underdamped mesh)",
            ));
        }
        require_non_negative("excitation.ste_amplitude_um", self.ste_amplitude_um)?;
        crate::validity::check("excitation.ste_amplitude_um", self.ste_amplitude_um)?;
        if let Some(x) = self.dte0_um {
            if !x.is_finite() {
                return Err(Error::input("initial.dte_um", x, "must be finite"));
            }
            crate::validity::check("initial.dte_um", x)?;
        }
        if !self.dte_velocity_mm_s.is_finite() {
            return Err(Error::input(
                "initial.dte_velocity_mm_s",
                self.dte_velocity_mm_s,
                "must be finite",
            ));
        }
        Ok(())
    }

    /// Sets `load_n_per_mm` from the torque or power on `pair` (F_bt/b = T1/(r_b1·b), r_b1 the
    /// transverse base radius; T1 = P/ω1); a point given as F_n/b is left as it is.
    pub fn resolve_load(&mut self, pair: &PairModel) {
        let t = match self.load {
            LoadInput::LinePerMm => return,
            LoadInput::TorqueNm(t) => t,
            LoadInput::PowerKw(p) => p * 1e3 / self.pinion_speed_rad_s(pair),
        };
        self.load_n_per_mm =
            t / (pair.geometry.base_radius_m[0] * pair.geometry.spec.face_width_mm);
    }

    /// The pinion torque T1 = F_bt·r_b1 \[N·m\] of the (resolved) load on `pair`.
    pub fn pinion_torque_nm(&self, pair: &PairModel) -> f64 {
        match self.load {
            LoadInput::TorqueNm(t) => t,
            _ => self.normal_load_n(pair) * pair.geometry.base_radius_m[0],
        }
    }

    /// The transmitted power P = T1·ω1 \[kW\].
    pub fn power_kw(&self, pair: &PairModel) -> f64 {
        match self.load {
            LoadInput::PowerKw(p) => p,
            _ => self.pinion_torque_nm(pair) * self.pinion_speed_rad_s(pair) * 1e-3,
        }
    }

    /// The coefficient of friction μ of this point on `pair` (0 without friction).
    pub fn friction_coefficient(&self, pair: &PairModel) -> f64 {
        self.friction.map_or(0.0, |f| {
            f.coefficient_at(pair, self.load_n_per_mm, self.pinion_speed_rad_s(pair))
        })
    }

    /// Speed ratio Ω = f_mesh/f_n for `pair`.
    pub fn speed_ratio(&self, pair: &PairModel) -> f64 {
        self.mesh_frequency_hz(pair) / pair.natural_frequency_hz()
    }

    /// Mesh frequency \[Hz\] for `pair`.
    pub fn mesh_frequency_hz(&self, pair: &PairModel) -> f64 {
        match self.speed {
            Speed::RadPerS(w) => pair.mesh_frequency_hz(w),
            Speed::Rpm(n) => pair.mesh_frequency_hz(n * 2.0 * PI / 60.0),
            Speed::Ratio(r) => r * pair.natural_frequency_hz(),
        }
    }

    /// Pinion speed \[rad/s\] for `pair`.
    pub fn pinion_speed_rad_s(&self, pair: &PairModel) -> f64 {
        self.mesh_frequency_hz(pair) * 2.0 * PI / pair.geometry.spec.teeth[0] as f64
    }

    /// F_n \[N\].
    pub fn normal_load_n(&self, pair: &PairModel) -> f64 {
        self.load_n_per_mm * pair.geometry.spec.face_width_mm
    }

    /// The lumped-system parameters of this point on `pair` for its lane `lane` (from
    /// [`lane_params`](Self::lane_params)): `None` for an SDOF pair.
    pub fn system_params(
        &self,
        pair: &PairModel,
        lane: &LaneParams<f64>,
    ) -> Option<super::layout::SystemParams<f64>> {
        pair.system.as_ref().map(|s| {
            s.model.lane(
                self.mesh_frequency_hz(pair),
                self.normal_load_n(pair),
                self.damping_ratio,
                lane.dte0_um,
                lane.velocity0,
            )
        })
    }

    /// The lane parameters of this point on `pair` with node table `nodes` (index `table`).
    pub fn lane_params(&self, pair: &PairModel, nodes: &NodeTable, table: u32) -> LaneParams<f64> {
        let omega = self.speed_ratio(pair);
        let load_um = self.normal_load_n(pair) / pair.mean_stiffness_n_per_m * 1e6;
        let dte0 = self.dte0_um.unwrap_or_else(|| {
            // Static deflection at phase 0 in drive contact: Σκ_j (q + A + e_j) = f.
            let row = &nodes.data[0..8];
            let ksum: f64 = row[0..3].iter().sum();
            let ke: f64 = (0..3)
                .map(|j| row[j] * (self.ste_amplitude_um * row[6] + row[3 + j]))
                .sum();
            (load_um - ke) / ksum
        });
        let mut lane = LaneParams::new(
            &LaneInputs {
                speed_ratio: omega,
                damping_ratio: self.damping_ratio,
                load_um,
                backlash_um: self.backlash_um,
                ste_amplitude_um: self.ste_amplitude_um,
                dte0_um: dte0,
                // mm/s → µm/s → µm per mesh period.
                velocity0: self.dte_velocity_mm_s * 1e3 / self.mesh_frequency_hz(pair),
            },
            table,
            nodes.slots,
        );
        // Friction (issue 23): the gains; the caller points `friction_table` at the pair's
        // friction table. μ = 0 leaves the lane frictionless (the frictionless kernel).
        let mu = self.friction_coefficient(pair);
        if mu > 0.0 {
            (lane.friction_sign_gain, lane.friction_slide_gain) =
                super::friction::lane_gains(pair, mu);
        }
        lane
    }

    /// True when this point runs the friction kernel on `pair` (μ > 0).
    pub fn has_friction(&self, pair: &PairModel) -> bool {
        self.friction_coefficient(pair) > 0.0
    }
}
