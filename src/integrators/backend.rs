//! Backend selection: `--backend auto|gpu|cpu` and `--adapter NAME`.
//!
//! `auto` runs the GPU engine on a real GPU (discrete, integrated or virtual) and the CPU
//! engine otherwise: when there is no adapter, and when the best adapter is a CPU-type one
//! (`wgpu::DeviceType::Cpu`: software rasterisers such as Mesa's lavapipe/llvmpipe), which runs
//! the f32 shader 2–4× slower than the CPU engine runs f64. An adapter named with `--adapter`
//! or `GEARSWEEP_ADAPTER` is used whatever its type; `--backend gpu` always uses the GPU engine.

use super::cpu::CpuEngine;
use super::gpu::context::{self, GpuContext, ADAPTER_ENV};
use super::gpu::{GpuEngine, GpuOptions};
use super::Engine;
use crate::error::Result;

/// Which engine runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The GPU engine on a real GPU adapter, else the CPU engine (the choice is reported).
    #[default]
    Auto,
    /// The WGSL compute shader (f32), on any adapter (lavapipe too); fails when there is none.
    Gpu,
    /// The CPU engine (f64 reference, rayon).
    Cpu,
}

/// What `auto` decided: the adapter to run the GPU engine on, or why the CPU engine runs.
pub enum AutoChoice {
    /// Run the GPU engine on this adapter; the reason in words.
    Gpu(wgpu::Adapter, String),
    /// Run the CPU engine; the reason in words.
    Cpu(String),
}

/// `auto`'s choice of engine (`adapter`: `--adapter NAME`).
pub fn auto_choice(adapter: Option<&str>) -> AutoChoice {
    let named = adapter.is_some() || std::env::var(ADAPTER_ENV).is_ok_and(|v| !v.is_empty());
    let instance = context::instance();
    match context::select_adapter(&instance, adapter) {
        Err(e) => AutoChoice::Cpu(format!("no GPU adapter: {e}")),
        Ok(a) => {
            let info = a.get_info();
            if info.device_type == wgpu::DeviceType::Cpu && !named {
                AutoChoice::Cpu(format!(
                    "the only GPU adapter is CPU-type ({}, software rendering), slower than the CPU engine; --backend gpu runs it anyway",
                    info.name
                ))
            } else if named {
                AutoChoice::Gpu(a, format!("adapter {} named", info.name))
            } else {
                AutoChoice::Gpu(a, format!("{:?} adapter found", info.device_type))
            }
        }
    }
}

/// Opens the engine for `backend`; `adapter` selects a GPU adapter by (sub)name.
/// Returns the engine and a note saying which one runs and why.
pub fn open_engine(backend: Backend, adapter: Option<&str>) -> Result<(Box<dyn Engine>, String)> {
    match backend {
        Backend::Cpu => Ok((Box::new(CpuEngine::default()), "cpu (requested)".into())),
        Backend::Gpu => super::gpu::open(adapter).map(|e| {
            let d = e.describe();
            (Box::new(e) as Box<dyn Engine>, format!("{d} (requested)"))
        }),
        Backend::Auto => match auto_choice(adapter) {
            AutoChoice::Cpu(why) => {
                Ok((Box::new(CpuEngine::default()), format!("cpu (auto: {why})")))
            }
            AutoChoice::Gpu(a, why) => {
                match GpuContext::on_adapter(a)
                    .and_then(|c| GpuEngine::new(c, GpuOptions::default()))
                {
                    Ok(e) => {
                        let d = e.describe();
                        Ok((Box::new(e), format!("{d} (auto: {why})")))
                    }
                    Err(err) => Ok((
                        Box::new(CpuEngine::default()),
                        format!("cpu (auto: the GPU engine did not start: {err})"),
                    )),
                }
            }
        },
    }
}
