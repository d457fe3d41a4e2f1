//! The response metrics of one lane over the record window, computed from the accumulators
//! that the integrators keep on the fly (no trajectory is stored).

use super::columns::{Cell, ColumnInfo, ColumnKind};
use super::iso_kv::{IsoKv, SPEED_RANGE_NAMES};
use super::layout::{status, LaneParams, LaneState, MetricGroups, MAX_PERIOD, POINCARE_RING};
use super::schedule::Schedule;
use super::spectrum::{metric_columns, SpectrumOrders, MAX_SPECTRUM_ORDERS};
use serde::{Deserialize, Serialize};

/// Impact regime over the record window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// Contact never lost.
    NoImpact,
    /// Contact lost, back flank never hit.
    SingleSided,
    /// Back-flank contact occurred.
    DoubleSided,
}

impl Regime {
    /// The name used in JSON/CSV output.
    pub fn as_str(self) -> &'static str {
        match self {
            Regime::NoImpact => "no_impact",
            Regime::SingleSided => "single_sided",
            Regime::DoubleSided => "double_sided",
        }
    }

    /// Parses [`as_str`](Self::as_str) output.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "no_impact" => Some(Regime::NoImpact),
            "single_sided" => Some(Regime::SingleSided),
            "double_sided" => Some(Regime::DoubleSided),
            _ => None,
        }
    }
}

/// Metrics of one simulated operating point (exact names of the `simulate --json` output).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Mean x_d \[µm\].
    pub dte_mean_um: f64,
    /// RMS of x_d about its mean \[µm\].
    pub dte_rms_um: f64,
    /// Peak-to-peak x_d \[µm\].
    pub dte_pp_um: f64,
    /// Minimum x_d \[µm\].
    pub dte_min_um: f64,
    /// Maximum x_d \[µm\].
    pub dte_max_um: f64,
    /// max Σ F_di / F_n (elastic tooth force, eqs. 3 and 7).
    pub dynamic_factor: f64,
    /// Fraction of the window in separation (case ii).
    pub separation_fraction: f64,
    /// Fraction of the window in back-flank contact (case iii).
    pub backside_fraction: f64,
    /// Entries into flank contact (from separation, or from the other flank within one step)
    /// per mesh cycle.
    pub impacts_per_cycle: f64,
    /// Impact regime.
    pub regime: Regime,
    /// Response period in mesh cycles (1..=16), 0 when none was found.
    pub period: u32,
    /// Mesh frequency \[Hz\].
    pub mesh_frequency_hz: f64,
    /// Meshing resonance frequency f_n \[Hz\].
    pub natural_frequency_hz: f64,
    /// Ω = f_mesh / f_n.
    pub speed_ratio: f64,
    /// False when the lane diverged (its other numbers are then meaningless).
    pub converged: bool,
    /// Single-sided amplitudes of x_d at the mesh orders of `spectrum_orders`, in its order
    /// (default 0.5, 1, 2, 3, 4) \[µm\] (running Fourier sums over the record window).
    pub dte_amp_order_um: [f64; MAX_SPECTRUM_ORDERS],
    /// The mesh orders of `dte_amp_order_um` (`[output] spectrum_orders`).
    pub spectrum_orders: SpectrumOrders,
    /// Pinion speed \[min⁻¹\] (NaN until [`Metrics::set_operating`]).
    pub pinion_speed_rpm: f64,
    /// Pitch-line velocity at the pinion's reference circle \[m/s\].
    pub pitch_line_velocity_m_s: f64,
    /// Dynamic factor × F_n \[N\].
    pub max_tooth_force_n: f64,
    /// ISO 6336-1 Method B K_v (with an `[iso6336]` table).
    pub iso6336: Option<IsoKv>,
    /// Shaft and bearing loads of a lane with a `[system]` (None: the SDOF).
    pub system: Option<SystemMetrics>,
    /// Operating point as torque and power, friction loss and mesh efficiency (issue 23):
    /// set by [`Metrics::set_friction`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionMetrics>,
}

/// The operating point's torque and power and the mesh's friction loss over the record window
/// (issue 23).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FrictionMetrics {
    /// Pinion torque T1 = F_bt·r_b1 of the nominal load \[N·m\].
    pub pinion_torque_nm: f64,
    /// Nominal power T1·ω1 \[kW\].
    pub power_kw: f64,
    /// Coefficient of friction μ of the point (0 without friction).
    pub friction_coefficient: f64,
    /// 1 − mean friction power / mean input power over the record window.
    pub mesh_efficiency: f64,
    /// Mean friction power μ Σ_j |F_j| |s_j| (ω1 + ω2) over the record window \[W\].
    pub friction_power_loss_w: f64,
}

/// Loads in the shafts and bearings of a lumped system over the record window (from the
/// element-force extremes the kernels accumulate; each `None` where the element is not
/// modelled).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SystemMetrics {
    /// Largest |force| in the pinion bearing along the line of action \[N\].
    pub pinion_bearing_force_max_n: Option<f64>,
    /// Largest |force| in the wheel bearing \[N\].
    pub wheel_bearing_force_max_n: Option<f64>,
    /// Half the peak-to-peak torque of the input shaft \[N·m\].
    pub input_shaft_torque_amp_nm: Option<f64>,
    /// Half the peak-to-peak torque of the output shaft \[N·m\].
    pub output_shaft_torque_amp_nm: Option<f64>,
    /// Contact regime of the pinion bearing (bearings with a clearance only).
    pub pinion_bearing_regime: Option<BearingRegime>,
    /// Contact regime of the wheel bearing (bearings with a clearance only).
    pub wheel_bearing_regime: Option<BearingRegime>,
    /// Mesh strain-energy fraction of the mesh-dominant mode (the `natural_frequency_hz` one).
    pub mesh_mode_energy_fraction: f64,
}

/// Contact of a bearing with a clearance over the record window, from its elastic force
/// extremes (exactly 0 inside the clearance).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BearingRegime {
    /// Always in contact on one side.
    Loaded,
    /// Entered the clearance (force 0), never hit the other side.
    LiftOff,
    /// Hit both sides of the clearance.
    DoubleSided,
}

/// The bearing regime names, in declaration order.
pub const BEARING_REGIME_NAMES: &[&str] = &["loaded", "lift_off", "double_sided"];

impl BearingRegime {
    /// The name in CSV/JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            BearingRegime::Loaded => "loaded",
            BearingRegime::LiftOff => "lift_off",
            BearingRegime::DoubleSided => "double_sided",
        }
    }

    /// The regime of elastic force extremes `lo..=hi`.
    pub fn of(lo: f64, hi: f64) -> Self {
        if lo < 0.0 && hi > 0.0 {
            BearingRegime::DoubleSided
        } else if lo == 0.0 || hi == 0.0 {
            BearingRegime::LiftOff
        } else {
            BearingRegime::Loaded
        }
    }
}

/// One metric column: its description, whether it describes the response (empty/null when the
/// lane diverged) or locates the operating point (always filled), and its reader.
#[derive(Debug, Clone, Copy)]
pub struct MetricColumn {
    /// Name, label, kind, doc.
    pub info: ColumnInfo,
    /// A response metric: empty in CSV / null in JSON for a diverged lane.
    pub response: bool,
    /// Reads the value from a lane's metrics.
    pub read: fn(&Metrics) -> Cell,
}

impl MetricColumn {
    /// The cell of `m`: [`Cell::Empty`] for a response metric of a diverged lane.
    pub fn cell(&self, m: &Metrics) -> Cell {
        if self.response && !m.converged {
            Cell::Empty
        } else {
            (self.read)(m)
        }
    }
}

/// `speed_ratio`: a metric of every lane, and a speed axis when swept.
pub const SPEED_RATIO_COLUMN: ColumnInfo = ColumnInfo {
    name: "speed_ratio",
    label: "speed ratio Ω = f_mesh/f_n",
    kind: ColumnKind::Number,
    doc: "Ω = f_mesh / f_n",
};

/// `natural_frequency_hz`: a metric of every lane, and a structural axis when swept.
pub const NATURAL_FREQUENCY_COLUMN: ColumnInfo = ColumnInfo {
    name: "natural_frequency_hz",
    label: "natural frequency f_n [Hz]",
    kind: ColumnKind::Number,
    doc: "meshing resonance frequency f_n = √(k_m/m_e)/2π; with a `[system]`, its mesh-dominant mode (the largest mesh strain-energy share)",
};

/// The regime names, in [`Regime::ALL`] order.
pub const REGIME_NAMES: &[&str] = &["no_impact", "single_sided", "double_sided"];

const fn num(
    name: &'static str,
    label: &'static str,
    doc: &'static str,
    read: fn(&Metrics) -> Cell,
) -> MetricColumn {
    MetricColumn {
        info: ColumnInfo {
            name,
            label,
            kind: ColumnKind::Number,
            doc,
        },
        response: true,
        read,
    }
}

/// Every metric column, in output order (`simulate --json` keys, `results.csv` columns).
pub const METRICS: &[MetricColumn] = &[
    num(
        "dte_mean_um",
        "mean DTE x_d [µm]",
        "mean dynamic transmission error x_d over the record window",
        |m| Cell::Num(m.dte_mean_um),
    ),
    num(
        "dte_rms_um",
        "RMS of DTE x_d [µm]",
        "RMS of x_d about its mean",
        |m| Cell::Num(m.dte_rms_um),
    ),
    num(
        "dte_pp_um",
        "peak-to-peak DTE x_d [µm]",
        "peak-to-peak x_d",
        |m| Cell::Num(m.dte_pp_um),
    ),
    num(
        "dte_min_um",
        "minimum DTE x_d [µm]",
        "minimum x_d",
        |m| Cell::Num(m.dte_min_um),
    ),
    num(
        "dte_max_um",
        "maximum DTE x_d [µm]",
        "maximum x_d",
        |m| Cell::Num(m.dte_max_um),
    ),
    num(
        "dynamic_factor",
        "dynamic factor F_dyn/F_stat",
        "max elastic tooth force Σ F_di over the window / F_n",
        |m| Cell::Num(m.dynamic_factor),
    ),
    num(
        "separation_fraction",
        "separation fraction (share of time)",
        "fraction of the window's steps in separation (case ii)",
        |m| Cell::Num(m.separation_fraction),
    ),
    num(
        "backside_fraction",
        "back-side contact fraction (share of time)",
        "fraction of the window's steps in back-flank contact (case iii)",
        |m| Cell::Num(m.backside_fraction),
    ),
    num(
        "impacts_per_cycle",
        "impacts per mesh cycle",
        "entries into flank contact (from separation, or from the other flank when δ is crossed within one step) per mesh cycle",
        |m| Cell::Num(m.impacts_per_cycle),
    ),
    MetricColumn {
        info: ColumnInfo {
            name: "regime",
            label: "contact regime",
            kind: ColumnKind::Categorical(REGIME_NAMES),
            doc: "`no_impact`, `single_sided` (contact lost, back flank never hit) or `double_sided`",
        },
        response: true,
        read: |m| Cell::Text(m.regime.as_str().to_string()),
    },
    MetricColumn {
        info: ColumnInfo {
            name: "period",
            label: "period [mesh cycles]",
            kind: ColumnKind::Integer,
            doc: "response period, 1–16 mesh cycles, from a once-per-cycle Poincaré section of x_d; 0 = none found",
        },
        response: true,
        read: |m| Cell::Int(m.period as u64),
    },
    MetricColumn {
        response: false,
        ..num(
            "mesh_frequency_hz",
            "mesh frequency f_mesh [Hz]",
            "mesh frequency z_1·ω_1/2π",
            |m| Cell::Num(m.mesh_frequency_hz),
        )
    },
    MetricColumn {
        info: NATURAL_FREQUENCY_COLUMN,
        response: false,
        read: |m| Cell::Num(m.natural_frequency_hz),
    },
    MetricColumn {
        info: SPEED_RATIO_COLUMN,
        response: false,
        read: |m| Cell::Num(m.speed_ratio),
    },
    MetricColumn {
        info: ColumnInfo {
            name: "converged",
            label: "integration converged",
            kind: ColumnKind::Boolean,
            doc: "false when the lane diverged: its response metrics are then empty (CSV) or null (JSON)",
        },
        response: false,
        read: |m| Cell::Bool(m.converged),
    },
    num(
        "dte_amp_order0p5_um",
        "DTE amplitude at mesh order 0.5 [µm]",
        "single-sided amplitude √(a²+b²) of x_d at half the mesh frequency (running Fourier sums over the record window's steps)",
        |m| Cell::Num(m.order_amp(1)),
    ),
    num(
        "dte_amp_order1_um",
        "DTE amplitude at mesh order 1 [µm]",
        "single-sided amplitude of x_d at the mesh frequency",
        |m| Cell::Num(m.order_amp(2)),
    ),
    num(
        "dte_amp_order2_um",
        "DTE amplitude at mesh order 2 [µm]",
        "single-sided amplitude of x_d at twice the mesh frequency",
        |m| Cell::Num(m.order_amp(4)),
    ),
    num(
        "dte_amp_order3_um",
        "DTE amplitude at mesh order 3 [µm]",
        "single-sided amplitude of x_d at three times the mesh frequency",
        |m| Cell::Num(m.order_amp(6)),
    ),
    num(
        "dte_amp_order4_um",
        "DTE amplitude at mesh order 4 [µm]",
        "single-sided amplitude of x_d at four times the mesh frequency",
        |m| Cell::Num(m.order_amp(8)),
    ),
    MetricColumn {
        response: false,
        ..num(
            "pinion_speed_rpm",
            "pinion speed n₁ [min⁻¹]",
            "pinion speed n₁ = 60 ω₁/2π",
            |m| Cell::Num(m.pinion_speed_rpm),
        )
    },
    MetricColumn {
        response: false,
        ..num(
            "pitch_line_velocity_m_s",
            "pitch-line velocity v [m/s]",
            "pitch-line velocity ω₁·d₁/2 at the pinion's reference circle",
            |m| Cell::Num(m.pitch_line_velocity_m_s),
        )
    },
    num(
        "max_tooth_force_n",
        "maximum tooth force [N]",
        "dynamic factor × F_n: the largest elastic tooth force along the line of action",
        |m| Cell::Num(m.max_tooth_force_n),
    ),
    MetricColumn {
        response: false,
        ..num(
            "kv_iso6336",
            "ISO 6336-1 K_v (Method B)",
            "ISO 6336-1:2006 Method B dynamic factor K_v of the point (needs an `[iso6336]` table; empty otherwise)",
            |m| m.iso6336.map_or(Cell::Empty, |i| Cell::Num(i.kv)),
        )
    },
    MetricColumn {
        response: false,
        ..num(
            "iso6336_resonance_ratio",
            "ISO resonance ratio N = n₁/n_E1",
            "ISO 6336-1 resonance ratio N = n₁/n_E1 (c_γα and m_red of ISO; differs from Ω, see docs/model.md)",
            |m| m.iso6336.map_or(Cell::Empty, |i| Cell::Num(i.resonance_ratio)),
        )
    },
    MetricColumn {
        info: ColumnInfo {
            name: "iso6336_speed_range",
            label: "ISO 6336-1 speed range",
            kind: ColumnKind::Categorical(SPEED_RANGE_NAMES),
            doc: "`subcritical`, `main_resonance`, `intermediate` or `supercritical` (ISO 6336-1 Method B)",
        },
        response: false,
        read: |m| {
            m.iso6336
                .map_or(Cell::Empty, |i| Cell::Text(i.range.as_str().to_string()))
        },
    },
    num(
        "pinion_bearing_force_max_n",
        "max pinion bearing force [N]",
        "largest |elastic force| in the pinion bearing along the line of action (`[system]` with a pinion bearing; empty otherwise)",
        |m| sys_cell(m, |s| s.pinion_bearing_force_max_n),
    ),
    num(
        "wheel_bearing_force_max_n",
        "max wheel bearing force [N]",
        "largest |elastic force| in the wheel bearing along the line of action (`[system]` with a wheel bearing; empty otherwise)",
        |m| sys_cell(m, |s| s.wheel_bearing_force_max_n),
    ),
    num(
        "input_shaft_torque_amp_nm",
        "input shaft torque amplitude [N·m]",
        "half the peak-to-peak elastic torque k·twist of the input shaft (`[system]` with an input shaft; empty otherwise)",
        |m| sys_cell(m, |s| s.input_shaft_torque_amp_nm),
    ),
    num(
        "output_shaft_torque_amp_nm",
        "output shaft torque amplitude [N·m]",
        "half the peak-to-peak elastic torque of the output shaft (`[system]` with an output shaft; empty otherwise)",
        |m| sys_cell(m, |s| s.output_shaft_torque_amp_nm),
    ),
    MetricColumn {
        info: ColumnInfo {
            name: "pinion_bearing_regime",
            label: "pinion bearing contact",
            kind: ColumnKind::Categorical(BEARING_REGIME_NAMES),
            doc: "`loaded` (contact kept on one side), `lift_off` (entered the clearance) or `double_sided` (hit both sides): pinion bearings with a clearance; empty otherwise",
        },
        response: true,
        read: |m| bearing_cell(m.system.and_then(|s| s.pinion_bearing_regime)),
    },
    MetricColumn {
        info: ColumnInfo {
            name: "wheel_bearing_regime",
            label: "wheel bearing contact",
            kind: ColumnKind::Categorical(BEARING_REGIME_NAMES),
            doc: "the same for the wheel bearing",
        },
        response: true,
        read: |m| bearing_cell(m.system.and_then(|s| s.wheel_bearing_regime)),
    },
    MetricColumn {
        response: false,
        ..num(
            "mesh_mode_energy_fraction",
            "mesh energy fraction of the f_n mode",
            "share of the mesh spring in the strain energy of the mode at f_n (the mesh-dominant mode of a `[system]`; 1 for the SDOF, whose one mode is the mesh's)",
            |m| Cell::Num(m.system.map_or(1.0, |s| s.mesh_mode_energy_fraction)),
        )
    },
];

fn bearing_cell(r: Option<BearingRegime>) -> Cell {
    r.map_or(Cell::Empty, |r| Cell::Text(r.as_str().to_string()))
}

fn sys_cell(m: &Metrics, f: impl Fn(&SystemMetrics) -> Option<f64>) -> Cell {
    m.system.as_ref().and_then(f).map_or(Cell::Empty, Cell::Num)
}

/// The metric column named `name`.
pub fn metric(name: &str) -> Option<&'static MetricColumn> {
    METRICS
        .iter()
        .chain(super::spectrum::EXTRA_ORDER_COLUMNS.iter())
        .find(|c| c.info.name == name)
}

/// True for a response metric (empty when the lane diverged).
pub fn is_response_metric(name: &str) -> bool {
    metric(name).is_some_and(|c| c.response)
}

impl Regime {
    /// All regimes, in [`REGIME_NAMES`] order.
    pub const ALL: [Regime; 3] = [Regime::NoImpact, Regime::SingleSided, Regime::DoubleSided];
}

/// The README's metric table (column, unit-bearing label, meaning), generated from
/// [`METRICS`]; a test checks that the README holds exactly this text.
pub fn metrics_markdown() -> String {
    let mut s = String::from("| column | plot label | meaning |\n|---|---|---|\n");
    for c in METRICS {
        s += &format!(
            "| `{}` | {} | {} |\n",
            c.info.name, c.info.label, c.info.doc
        );
    }
    s
}

impl Metrics {
    /// The metrics as a JSON object (the registry's names and order); a diverged lane's
    /// response metrics are null, never numbers.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::Value::Object(
            metric_columns(&self.spectrum_orders)
                .iter()
                .map(|c| (c.info.name.to_string(), c.cell(self).json()))
                .collect(),
        )
    }
}

/// Relative Poincaré tolerance for period detection (of the peak-to-peak amplitude).
pub const PERIOD_REL_TOL: f64 = 1e-3;

/// Builds the metrics from a lane's final state.
pub fn finalize(
    s: &LaneState<f64>,
    p: &LaneParams<f64>,
    sched: &Schedule,
    mesh_frequency_hz: f64,
    natural_frequency_hz: f64,
) -> Metrics {
    let n = sched.record_steps() as f64;
    let mean_shifted = s.sum / n;
    let var = (s.sumsq / n - mean_shifted * mean_shifted).max(0.0);
    let mean = s.shift + mean_shifted;
    let pp = s.max_um - s.min_um;
    let regime = if s.n_back > 0 {
        Regime::DoubleSided
    } else if s.n_separated > 0 {
        Regime::SingleSided
    } else {
        Regime::NoImpact
    };
    let tol = PERIOD_REL_TOL * pp + 1e-5 * mean.abs() + 1e-9;
    let samples = s.poincare as usize;
    let period = (1..=MAX_PERIOD)
        .find(|&p| samples > 2 * p && s.maxdiff[p - 1] <= tol)
        .unwrap_or(0) as u32;
    let converged = s.status == status::OK && mean.is_finite() && pp.is_finite();
    Metrics {
        dte_mean_um: mean,
        dte_rms_um: var.sqrt(),
        dte_pp_um: pp,
        dte_min_um: s.min_um,
        dte_max_um: s.max_um,
        dynamic_factor: s.max_force / p.load_um,
        separation_fraction: s.n_separated as f64 / n,
        backside_fraction: s.n_back as f64 / n,
        impacts_per_cycle: s.n_impacts as f64 / sched.record_mesh_cycles as f64,
        regime,
        period,
        mesh_frequency_hz,
        natural_frequency_hz,
        speed_ratio: mesh_frequency_hz / natural_frequency_hz,
        converged,
        dte_amp_order_um: std::array::from_fn(|i| {
            2.0 / n * s.fourier[2 * i].hypot(s.fourier[2 * i + 1])
        }),
        spectrum_orders: SpectrumOrders::DEFAULT,
        pinion_speed_rpm: f64::NAN,
        pitch_line_velocity_m_s: f64::NAN,
        max_tooth_force_n: f64::NAN,
        iso6336: None,
        system: None,
        friction: None,
    }
}

/// True for the metrics the spectrum group ([`MetricGroups::spectrum`]) computes.
pub fn needs_spectrum(name: &str) -> bool {
    name.starts_with("dte_amp_order")
}

impl Metrics {
    /// Blanks the metrics of the groups not integrated (NaN: an empty CSV cell, JSON null), so
    /// that no column shows a value the lanes did not compute.
    /// The amplitudes are those of the groups' orders (`[output] spectrum_orders`).
    pub fn keep_groups(&mut self, groups: MetricGroups) {
        self.spectrum_orders = groups.orders;
        if !groups.spectrum {
            self.dte_amp_order_um = [f64::NAN; MAX_SPECTRUM_ORDERS];
        }
    }

    /// The amplitude at half-order index `h` (order h/2) \[µm\]; NaN when the run's orders
    /// do not include it.
    pub fn order_amp(&self, h: u8) -> f64 {
        self.spectrum_orders
            .position(h)
            .map_or(f64::NAN, |i| self.dte_amp_order_um[i])
    }
}

/// Default of `integration.poincare_samples`.
pub const DEFAULT_POINCARE_SAMPLES: usize = 32;
/// Largest `integration.poincare_samples` (the ring length).
pub const MAX_POINCARE_SAMPLES: usize = POINCARE_RING;

/// The last `count` (≤ [`MAX_POINCARE_SAMPLES`]) Poincaré samples x_d \[µm\] of a lane's record
/// window, oldest first (fewer when the window had fewer mesh-cycle starts).
pub fn poincare_samples(s: &LaneState<f64>, count: usize) -> Vec<f64> {
    let pc = s.poincare as usize;
    let n = count.min(POINCARE_RING).min(pc);
    (pc - n..pc).map(|i| s.ring[i % POINCARE_RING]).collect()
}

impl Metrics {
    /// Fills the columns that need the operating point: pinion speed, pitch-line velocity,
    /// the maximum tooth force and ISO 6336-1 K_v (when the pair has `[iso6336]`).
    pub fn set_operating(
        &mut self,
        pinion_speed_rad_s: f64,
        pair: &super::PairModel,
        normal_load_n: f64,
    ) {
        let rpm = pinion_speed_rad_s * 60.0 / (2.0 * std::f64::consts::PI);
        self.pinion_speed_rpm = rpm;
        self.pitch_line_velocity_m_s = pinion_speed_rad_s * pair.geometry.reference_radius_m[0];
        self.max_tooth_force_n = self.dynamic_factor * normal_load_n;
        self.iso6336 = pair.iso6336.map(|i| i.kv(rpm, normal_load_n));
    }

    /// Fills [`Metrics::friction`] (issue 23) from a lane's final state `s` on `pair` at `op`:
    /// with the window means N̄ = ⟨Σ κ_j g_j⟩, Ā = ⟨Σ |g_j| A_j⟩, B̄ = ⟨Σ |g_j| B_j⟩ (µm of k_m
    /// deflection), the pinion torque T1/r_b1 = N̄ + μ tan α_wt Ā + μ B̄, the input power
    /// P_in = ω1 T1, the friction power P_fr = μ ω1 r_b1 (1 + r_b1/r_b2) B̄ and
    /// η = 1 − P_fr/P_in. Without friction (μ = 0) η = 1 and P_fr = 0.
    pub fn set_friction(
        &mut self,
        s: &LaneState<f64>,
        sched: &Schedule,
        pair: &super::PairModel,
        op: &super::OperatingPoint,
    ) {
        let mu = op.friction_coefficient(pair);
        let g = &pair.geometry;
        let [rb1, rb2] = g.base_radius_m;
        let w1 = op.pinion_speed_rad_s(pair);
        let (eff, loss) = if mu > 0.0 {
            let n = sched.record_steps() as f64;
            let to_n = pair.mean_stiffness_n_per_m * 1e-6 / n;
            let [nf, a, b] = s.friction.map(|x| x * to_n);
            let t1 = nf + mu * g.working_pressure_angle_rad.tan() * a + mu * b;
            let loss = mu * w1 * rb1 * (1.0 + rb1 / rb2) * b;
            (1.0 - loss / (w1 * rb1 * t1), loss)
        } else {
            (1.0, 0.0)
        };
        self.friction = Some(FrictionMetrics {
            pinion_torque_nm: op.pinion_torque_nm(pair),
            power_kw: op.power_kw(pair),
            friction_coefficient: mu,
            mesh_efficiency: eff,
            friction_power_loss_w: loss,
        });
    }

    /// Fills [`Metrics::system`] from a system lane's final state (φ in µm of k_m deflection
    /// back to N and N·m).
    pub fn set_system(
        &mut self,
        sys: &super::SystemResolution,
        state: &super::layout::SystemState<f64>,
    ) {
        use super::system::Element;
        let km = sys.model.elements[0].stiffness;
        let mut out = SystemMetrics {
            mesh_mode_energy_fraction: sys.modes.mesh_dominant().mesh_energy_fraction,
            ..Default::default()
        };
        for (e, el) in sys.model.elements.iter().enumerate().skip(1) {
            let to = el.to_um * km / 1e12;
            let (lo, hi) = (state.force_min[e] * to, state.force_max[e] * to);
            match el.element {
                Element::PinionBearing => {
                    out.pinion_bearing_force_max_n = Some(lo.abs().max(hi.abs()));
                    out.pinion_bearing_regime =
                        (el.clearance_um > 0.0).then(|| BearingRegime::of(lo, hi));
                }
                Element::WheelBearing => {
                    out.wheel_bearing_force_max_n = Some(lo.abs().max(hi.abs()));
                    out.wheel_bearing_regime =
                        (el.clearance_um > 0.0).then(|| BearingRegime::of(lo, hi));
                }
                Element::InputShaft => out.input_shaft_torque_amp_nm = Some(0.5 * (hi - lo)),
                Element::OutputShaft => out.output_shaft_torque_amp_nm = Some(0.5 * (hi - lo)),
                Element::Mesh => {}
            }
        }
        self.system = Some(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The README's metric table is [`metrics_markdown`] (regenerate: GEARSWEEP_BLESS=1).
    #[test]
    fn readme_metric_table_is_the_registry() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
        let text = std::fs::read_to_string(&path).unwrap();
        let (begin, end) = ("<!-- metrics:begin -->\n", "<!-- metrics:end -->");
        let a = text
            .find(begin)
            .expect("README has the metrics:begin marker")
            + begin.len();
        let b = a + text[a..]
            .find(end)
            .expect("README has the metrics:end marker");
        let want = metrics_markdown();
        if std::env::var_os("GEARSWEEP_BLESS").is_some() && text[a..b] != want {
            std::fs::write(&path, format!("{}{want}{}", &text[..a], &text[b..])).unwrap();
            return;
        }
        assert_eq!(
            &text[a..b],
            want,
            "README's metric table differs from METRICS (GEARSWEEP_BLESS=1 cargo test readme_metric)"
        );
    }

    #[test]
    fn metric_names_are_unique_and_regimes_match() {
        for (i, a) in METRICS.iter().enumerate() {
            for b in &METRICS[i + 1..] {
                assert_ne!(a.info.name, b.info.name);
            }
        }
        for (r, n) in Regime::ALL.iter().zip(REGIME_NAMES) {
            assert_eq!(r.as_str(), *n);
            assert_eq!(Regime::parse(n), Some(*r));
        }
    }
}
