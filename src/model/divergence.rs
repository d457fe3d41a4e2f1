//! Why a lane diverged, in terms of its inputs: the hints `simulate` prints with exit code 3.
//!
//! A diverged lane ([`crate::model::layout::DIVERGED_SCALES`] lane scales exceeded, or NaN) has
//! three usual causes, each tied to an input the user can change: an RK4 step too coarse for
//! the highest natural frequency (fixed-step RK4 on x'' + ω²x = 0 is unstable for ω·Δt above
//! 2√2 ≈ 2.83), an initial state already beyond the divergence limit, or a response that grows
//! by itself (a parametric instability with too little damping).

use super::layout::{LaneParams, DIVERGED_FLOOR_UM, DIVERGED_SCALES};
use super::{PairModel, Schedule, STEPS_PER_NATURAL_PERIOD};
use std::f64::consts::PI;

/// The RK4 stability limit on ω·Δt for an undamped oscillator: 2√2.
pub const RK4_STABILITY_LIMIT: f64 = 2.0 * std::f64::consts::SQRT_2;

/// The lane's divergence limit on |x_d| \[µm\]: [`DIVERGED_SCALES`] × max(|F_n/k_m|, |δ|, |A|,
/// [`DIVERGED_FLOOR_UM`]) (the kernels' `divergence_limit`).
pub fn divergence_limit_um(lane: &LaneParams<f64>) -> f64 {
    DIVERGED_SCALES
        * lane
            .load_um
            .abs()
            .max(lane.backlash_um.abs())
            .max(lane.ste_amplitude_um.abs())
            .max(DIVERGED_FLOOR_UM)
}

/// ω·Δt of the highest natural frequency at speed ratio Ω with `steps_per_mesh` steps:
/// 2π / (Ω_top · M), Ω_top = f_mesh / f_top ([`PairModel::step_speed_ratio`]).
pub fn omega_dt(pair: &PairModel, speed_ratio: f64, steps_per_mesh: u32) -> f64 {
    2.0 * PI / (pair.step_speed_ratio(speed_ratio) * steps_per_mesh as f64)
}

/// The inputs that explain a diverged lane, each naming the key and what to change; the last
/// resort says that no input is out of range and the response grew by itself.
pub fn divergence_hints(
    pair: &PairModel,
    speed_ratio: f64,
    schedule: &Schedule,
    lane: &LaneParams<f64>,
) -> Vec<String> {
    let mut hints = Vec::new();
    let wdt = omega_dt(pair, speed_ratio, schedule.steps_per_mesh);
    if wdt.is_nan() || wdt > 1.0 {
        let omega_top = pair.step_speed_ratio(speed_ratio);
        let need = (STEPS_PER_NATURAL_PERIOD / omega_top).ceil();
        let fix = if need <= super::MAX_STEPS_PER_MESH as f64 {
            format!(
                "raise integration.steps_per_mesh to at least {need:.0} (64 steps per natural period), or leave it out (the default resolves f_n)"
            )
        } else {
            format!(
                "that needs {need:.3e} steps per mesh period, more than the maximum {}: the speed is too low for a step-resolved run (raise the pinion speed, e.g. speed_ratio >= {:.3e})",
                super::MAX_STEPS_PER_MESH,
                STEPS_PER_NATURAL_PERIOD / super::MAX_STEPS_PER_MESH as f64 * speed_ratio / omega_top
            )
        };
        hints.push(format!(
            "integration.steps_per_mesh = {} resolves the highest natural frequency with ω·Δt = {wdt:.3} (speed ratio Ω = {speed_ratio:.4e}; RK4 is unstable above {RK4_STABILITY_LIMIT:.2}): {fix}",
            schedule.steps_per_mesh,
        ));
    }
    let limit = divergence_limit_um(lane);
    if lane.dte0_um.is_nan() || lane.dte0_um.abs() >= limit {
        hints.push(format!(
            "initial.dte_um = {} starts beyond the divergence limit {} µm (1e4 × the lane's scale max(static deflection, backlash, STE amplitude, 1 µm)): give an initial DTE within a few of those scales",
            crate::error::num(lane.dte0_um),
            crate::error::num(limit)
        ));
    }
    if lane.velocity0.is_nan() || lane.velocity0.abs() >= 1e3 * limit {
        hints.push(format!(
            "initial.dte_velocity_mm_s gives dx_d/dτ = {} µm per mesh period, beyond the limit {} (1e3 × the divergence limit): give a smaller initial velocity",
            crate::error::num(lane.velocity0),
            crate::error::num(1e3 * limit)
        ));
    }
    if hints.is_empty() {
        hints.push(format!(
            "no input is out of range for the step (ω·Δt = {wdt:.3}) or the start: the response grew by itself (a parametric instability); raise dynamics.damping_ratio or lower the STE / stiffness variation"
        ));
    }
    hints
}
