//! The integration schedule: steps per mesh period and the transient / record windows.

use super::spec::IntegrationSpec;
use crate::error::{Error, Result};
use serde::Serialize;

/// Least number of discarded mesh cycles by default (and the whole default wherever the
/// free response decays within it, as it does at every speed ratio Ω < 1.7 with ξ = 0.12).
pub const DEFAULT_TRANSIENT_CYCLES: u32 = 200;
/// E-folds of the run's slowest free decay that the default transient covers: e^−14 ≈ 8.3e-7,
/// so a start-up transient is down to below 1e-6 of its size when recording starts.
pub const TRANSIENT_E_FOLDS: f64 = 14.0;

/// Most discarded mesh cycles by default: a run whose slowest decay needs more (ξ → 0) is
/// given this many and a warning ([`Schedule::transient_warning`]), not an unbounded run.
pub const MAX_DEFAULT_TRANSIENT_CYCLES: u32 = 100_000;

/// Mesh cycles per e-fold of the free response at speed ratio Ω and damping ratio ξ: it decays
/// as exp(−2πξ·f_n·t) and a mesh cycle lasts 1/(Ω·f_n), so one e-fold takes Ω/(2πξ) mesh
/// cycles (infinite for ξ = 0).
pub fn e_fold_cycles(speed_ratio: f64, damping_ratio: f64) -> f64 {
    speed_ratio / (2.0 * std::f64::consts::PI * damping_ratio)
}

/// Mesh cycles the transient needs for [`TRANSIENT_E_FOLDS`] e-folds of a decay of
/// `e_fold_cycles` per e-fold (infinite for an undamped lane).
pub fn transient_needed(e_fold_cycles: f64) -> f64 {
    (TRANSIENT_E_FOLDS * e_fold_cycles).ceil()
}
/// Default number of recorded mesh cycles.
pub const DEFAULT_RECORD_CYCLES: u32 = 100;
/// RK4 steps per natural period that the default step count guarantees.
pub const STEPS_PER_NATURAL_PERIOD: f64 = 64.0;

/// Fixed-step RK4 schedule shared by all lanes of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Schedule {
    /// RK4 steps per mesh period M.
    pub steps_per_mesh: u32,
    /// Discarded mesh cycles before the record window.
    pub transient_mesh_cycles: u32,
    /// Recorded mesh cycles.
    pub record_mesh_cycles: u32,
}

/// Default steps per mesh period for the smallest speed ratio Ω of a run: at least 256 per mesh
/// period and at least 64 per natural period (64/Ω), rounded up to a power of two.
/// RK4 at 64 steps per period has a phase error of about (2π/64)⁵/120 ≈ 7.6e-8 rad per step
/// (≈ 4.9e-6 rad per period).
/// The result may exceed [`MAX_STEPS_PER_MESH`]; [`Schedule::validate`] then rejects it.
pub fn default_steps_per_mesh(min_speed_ratio: f64) -> u32 {
    let need =
        (STEPS_PER_NATURAL_PERIOD / min_speed_ratio).clamp(256.0, 2.0 * MAX_STEPS_PER_MESH as f64);
    (need.ceil() as u32).next_power_of_two()
}

/// Largest steps per mesh period (2²⁰): keeps table indices and step counters in 32 bits.
pub const MAX_STEPS_PER_MESH: u32 = 1 << 20;

impl Schedule {
    /// Resolves `[integration]` given the smallest speed ratio of the run and its slowest free
    /// decay, in mesh cycles per e-fold ([`e_fold_cycles`] of the lane with the largest Ω/ξ).
    ///
    /// The default transient is max([`DEFAULT_TRANSIENT_CYCLES`], [`transient_needed`]): it
    /// covers [`TRANSIENT_E_FOLDS`] e-folds of the slowest decay, at most
    /// [`MAX_DEFAULT_TRANSIENT_CYCLES`] and as many as fit the 32-bit step count
    /// ([`Schedule::transient_warning`] says when that is short of the need).
    pub fn resolve(
        spec: &IntegrationSpec,
        min_speed_ratio: f64,
        slowest_e_fold_cycles: f64,
    ) -> Result<Self> {
        let steps_per_mesh = spec
            .steps_per_mesh
            .unwrap_or_else(|| default_steps_per_mesh(min_speed_ratio));
        let record_mesh_cycles = spec.record_mesh_cycles.unwrap_or(DEFAULT_RECORD_CYCLES);
        let transient_mesh_cycles = spec.transient_mesh_cycles.unwrap_or_else(|| {
            let fit = (u32::MAX as u64 / steps_per_mesh.max(1) as u64)
                .saturating_sub(record_mesh_cycles as u64);
            let need = transient_needed(slowest_e_fold_cycles);
            // ξ = 0 never decays: no transient helps, so it gets the minimum (and a warning).
            let need = if need.is_finite() { need } else { 0.0 };
            let cap = fit.min(MAX_DEFAULT_TRANSIENT_CYCLES as u64) as f64;
            need.min(cap).max(DEFAULT_TRANSIENT_CYCLES as f64) as u32
        });
        let s = Schedule {
            steps_per_mesh,
            transient_mesh_cycles,
            record_mesh_cycles,
        };
        s.validate()?;
        Ok(s)
    }

    /// A note when `integration.poincare_samples` asks for more samples than the record window
    /// holds: a lane keeps one per mesh cycle of the window and one at its start (R + 1).
    pub fn poincare_note(&self, asked: Option<u32>) -> Option<String> {
        let have = self.record_mesh_cycles as usize + 1;
        match asked {
            Some(n) if n as usize > have => Some(format!(
                "integration.poincare_samples = {n}, but the record window of {} mesh cycles holds {have} Poincaré samples (one per cycle and its start): {have} are reported; lengthen integration.record_mesh_cycles for more",
                self.record_mesh_cycles
            )),
            _ => None,
        }
    }

    /// A warning when the transient is shorter than [`TRANSIENT_E_FOLDS`] e-folds of the
    /// run's slowest free decay: the recorded window may then hold undecayed start-up.
    pub fn transient_warning(&self, slowest_e_fold_cycles: f64) -> Option<String> {
        let need = transient_needed(slowest_e_fold_cycles);
        if (self.transient_mesh_cycles as f64) >= need {
            return None;
        }
        let left = (-(self.transient_mesh_cycles as f64) / slowest_e_fold_cycles).exp();
        Some(if need.is_finite() {
            format!(
                "transient_mesh_cycles = {} is shorter than the {need} mesh cycles ({TRANSIENT_E_FOLDS} e-folds of {:.4} cycles each, Ω/(2πξ) of the slowest-decaying lane) the start-up needs to decay below 1e-6: up to {left:.1e} of it is left in the record window; raise [integration] transient_mesh_cycles (or leave it out for the default)",
                self.transient_mesh_cycles, slowest_e_fold_cycles
            )
        } else {
            format!(
                "transient_mesh_cycles = {}: a lane has damping ratio 0, so its start-up never decays; the record window holds it",
                self.transient_mesh_cycles
            )
        })
    }

    /// Checks the schedule's rules.
    pub fn validate(&self) -> Result<()> {
        if self.steps_per_mesh < 4 {
            return Err(Error::input(
                "integration.steps_per_mesh",
                self.steps_per_mesh,
                "must be >= 4",
            ));
        }
        if self.steps_per_mesh > MAX_STEPS_PER_MESH {
            return Err(Error::input(
                "integration.steps_per_mesh",
                self.steps_per_mesh,
                format!(
                    "must be <= {MAX_STEPS_PER_MESH} (the default takes 64 steps per natural period, \
                     so a speed ratio below {:.1e} needs more than that)",
                    STEPS_PER_NATURAL_PERIOD / MAX_STEPS_PER_MESH as f64
                ),
            ));
        }
        if self.record_mesh_cycles < 1 {
            return Err(Error::input(
                "integration.record_mesh_cycles",
                self.record_mesh_cycles,
                "must be >= 1",
            ));
        }
        if self.total_steps() > u32::MAX as u64 {
            return Err(Error::input(
                "integration",
                format!("{} steps", self.total_steps()),
                "(transient + record cycles) × steps_per_mesh must fit in 32 bits (< 4.29e9)",
            ));
        }
        Ok(())
    }

    /// Total RK4 steps per lane.
    pub fn total_steps(&self) -> u64 {
        (self.transient_mesh_cycles as u64 + self.record_mesh_cycles as u64)
            * self.steps_per_mesh as u64
    }

    /// Global step index where the record window starts.
    pub fn record_begin(&self) -> u32 {
        self.transient_mesh_cycles * self.steps_per_mesh
    }

    /// Steps in the record window.
    pub fn record_steps(&self) -> u64 {
        self.record_mesh_cycles as u64 * self.steps_per_mesh as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_transient_covers_the_slowest_decay() {
        let d = IntegrationSpec::default();
        // Fast decay: the 200-cycle minimum, no warning.
        let s = Schedule::resolve(&d, 1.0, e_fold_cycles(1.5, 0.12)).unwrap();
        assert_eq!(s.transient_mesh_cycles, DEFAULT_TRANSIENT_CYCLES);
        assert!(s.transient_warning(e_fold_cycles(1.5, 0.12)).is_none());
        // Ω = 194, ξ = 0.12: 257.3 cycles per e-fold, 14 e-folds.
        let e = e_fold_cycles(194.0, 0.12);
        let s = Schedule::resolve(&d, 1.0, e).unwrap();
        assert_eq!(s.transient_mesh_cycles as f64, (14.0 * e).ceil());
        assert!(s.transient_warning(e).is_none());
        // A user-set transient that is too short is kept, with a warning.
        let user = IntegrationSpec {
            transient_mesh_cycles: Some(200),
            ..d.clone()
        };
        let s = Schedule::resolve(&user, 1.0, e).unwrap();
        assert_eq!(s.transient_mesh_cycles, 200);
        let w = s.transient_warning(e).unwrap();
        assert!(
            w.contains("transient_mesh_cycles = 200") && w.contains("3603"),
            "{w}"
        );
        // Undamped: the minimum, and a warning that the transient never decays.
        let s = Schedule::resolve(&d, 1.0, f64::INFINITY).unwrap();
        assert_eq!(s.transient_mesh_cycles, DEFAULT_TRANSIENT_CYCLES);
        // A need beyond the cap: the cap, and a warning.
        let e = e_fold_cycles(1.0, 1e-6);
        let s = Schedule::resolve(&d, 1.0, e).unwrap();
        assert_eq!(s.transient_mesh_cycles, MAX_DEFAULT_TRANSIENT_CYCLES);
        assert!(s.transient_warning(e).is_some());
        assert!(s
            .transient_warning(f64::INFINITY)
            .unwrap()
            .contains("never decays"));
    }

    #[test]
    fn default_steps_resolve_both_periods() {
        assert_eq!(default_steps_per_mesh(1.0), 256);
        assert_eq!(default_steps_per_mesh(0.0323), 2048);
        for om in [0.01, 0.03, 0.2, 1.0, 3.0] {
            let m = default_steps_per_mesh(om) as f64;
            assert!(m >= 256.0 && m * om >= 64.0, "Ω={om}: M={m}");
        }
        // Too slow to resolve within the step limit: an error, not a silently coarser step.
        let e = Schedule::resolve(&IntegrationSpec::default(), 1e-5, 1.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("integration.steps_per_mesh") && e.contains("speed ratio"),
            "{e}"
        );
    }
}
