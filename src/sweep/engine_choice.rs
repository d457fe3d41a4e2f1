//! The engine a sweep runs on. `--backend cpu|gpu` is taken as asked. `--backend auto` runs a
//! real GPU (discrete, integrated, virtual) or a named adapter without asking, and otherwise
//! decides by measurement: where the only adapter is CPU-type (Mesa's lavapipe), both engines
//! integrate the plan's own calibration lanes ([`estimate`]: up to 1 024 of the sweep's lanes,
//! a few mesh cycles) and the faster per lane-step runs. Which is faster depends on the lanes:
//! the CPU engine wins on SDOF lanes, lavapipe on lumped-system lanes. Both throughputs are in
//! the note printed with the engine.
//!
//! A real GPU is not calibrated: 1 024 lanes fill a fraction of it, so its measured rate would
//! understate what it does on the sweep's full batches.

use super::plan::Plan;
use super::run::{estimate, Estimate};
use crate::error::Result;
use crate::integrators::backend::{open_engine, Backend};
use crate::integrators::cpu::CpuEngine;
use crate::integrators::gpu::context::{self, GpuContext, ADAPTER_ENV};
use crate::integrators::gpu::{GpuEngine, GpuOptions};
use crate::integrators::Engine;

/// The engine a sweep runs on, the note saying which and why, and its estimate of the shard.
pub struct EngineChoice {
    /// The engine.
    pub engine: Box<dyn Engine>,
    /// Which engine and why (for `auto` by calibration: both throughputs).
    pub note: String,
    /// The chosen engine's estimate of the shard (its calibration run).
    pub estimate: Estimate,
}

/// Opens the engine for `backend` (`adapter`: `--adapter NAME`) and estimates shard
/// `(k, n)` of `plan` on it; `auto` calibrates both engines where the only adapter is CPU-type.
pub fn open_for_plan(
    plan: &Plan,
    backend: Backend,
    adapter: Option<&str>,
    shard: (usize, usize),
) -> Result<EngineChoice> {
    let named = adapter.is_some() || std::env::var(ADAPTER_ENV).is_ok_and(|v| !v.is_empty());
    let software = || {
        let instance = context::instance();
        context::select_adapter(&instance, adapter)
            .ok()
            .filter(|a| a.get_info().device_type == wgpu::DeviceType::Cpu)
    };
    let calibrate = if backend == Backend::Auto && !named {
        software()
    } else {
        None
    };
    let Some(a) = calibrate else {
        let (mut engine, note) = open_engine(backend, adapter)?;
        let estimate = estimate(plan, engine.as_mut(), shard)?;
        return Ok(EngineChoice {
            engine,
            note,
            estimate,
        });
    };
    let name = a.get_info().name;
    let mut cpu: Box<dyn Engine> = Box::new(CpuEngine::default());
    let cpu_est = estimate(plan, cpu.as_mut(), shard)?;
    let gpu = GpuContext::on_adapter(a).and_then(|c| GpuEngine::new(c, GpuOptions::default()));
    let mut gpu: Box<dyn Engine> = match gpu {
        Ok(g) => Box::new(g),
        Err(err) => {
            return Ok(EngineChoice {
                engine: cpu,
                note: format!("cpu (auto: the GPU engine did not start on {name}: {err})"),
                estimate: cpu_est,
            })
        }
    };
    let gpu_est = match estimate(plan, gpu.as_mut(), shard) {
        Ok(e) => e,
        Err(err) => {
            return Ok(EngineChoice {
                engine: cpu,
                note: format!("cpu (auto: the GPU engine failed its calibration on {name}: {err})"),
                estimate: cpu_est,
            })
        }
    };
    let (c, g) = (cpu_est.lane_steps_per_s, gpu_est.lane_steps_per_s);
    let rates = format!(
        "calibrated on this sweep's lanes: cpu {c:.3e}, gpu on {name} (CPU-type) {g:.3e} lane-steps/s"
    );
    Ok(if g > c {
        let d = gpu.describe();
        EngineChoice {
            engine: gpu,
            note: format!(
                "{d} (auto: {rates}; the GPU engine is {:.2}× faster)",
                g / c
            ),
            estimate: gpu_est,
        }
    } else {
        EngineChoice {
            engine: cpu,
            note: format!("cpu (auto: {rates}; the CPU engine is {:.2}× faster; --backend gpu runs the GPU engine anyway)", c / g),
            estimate: cpu_est,
        }
    })
}
