//! `gearsweep bench [--backend cpu|gpu|auto] [--lanes N] [--steps S] [--wg N]`: lane-RK4-steps
//! per second on the standard workload.

use gearsweep::integrators::backend::Backend;
use gearsweep::integrators::cpu::{CpuEngine, Precision};
use gearsweep::integrators::gpu::context::GpuContext;
use gearsweep::integrators::gpu::{GpuEngine, GpuOptions};
use gearsweep::integrators::{Control, Engine};
use std::time::Instant;

/// Arguments of `gearsweep bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Lanes (1 to 4194304).
    #[arg(long, allow_negative_numbers = true, default_value_t = 4096)]
    pub lanes: usize,
    /// RK4 steps per lane: a multiple of 250 (steps per mesh period), 250 to 100000000.
    #[arg(long, allow_negative_numbers = true, default_value_t = 20000)]
    pub steps: u32,
    /// Repetitions, 1 to 1000 (the median is reported).
    #[arg(long, allow_negative_numbers = true, default_value_t = 5)]
    pub repeat: usize,
    /// Run the CPU engine in f32 instead of f64.
    #[arg(long)]
    pub f32: bool,
    /// Engine: cpu (default), gpu, or auto (the GPU engine on a real GPU, else the CPU engine).
    #[arg(long, value_enum, default_value_t = Backend::Cpu)]
    pub backend: Backend,
    /// GPU adapter name (substring, case-insensitive).
    #[arg(long)]
    pub adapter: Option<String>,
    /// GPU workgroup size (lanes per workgroup; the shader's `WG` override constant).
    #[arg(long, allow_negative_numbers = true, value_name = "N")]
    pub wg: Option<u32>,
    /// Lanes with the 6-degree-of-freedom `[system]` (motor, shafts, load, bearings: 5
    /// integrated coordinates; `gearsweep::bench::SYSTEM_TOML`) instead of the SDOF.
    #[arg(long)]
    pub system: bool,
}

/// Runs the benchmark and prints the median throughput.
pub fn run(args: Args) -> anyhow::Result<()> {
    gearsweep::bench::check_args(args.lanes, args.steps, args.repeat)?;
    let batch = if args.system {
        gearsweep::bench::system_workload(args.lanes, args.steps)?
    } else {
        gearsweep::bench::standard_workload(args.lanes, args.steps, None)
    };
    let cpu = || -> Box<dyn Engine> {
        Box::new(CpuEngine {
            precision: if args.f32 {
                Precision::F32
            } else {
                Precision::F64
            },
        })
    };
    let gpu = || -> gearsweep::Result<Box<dyn Engine>> {
        let opts = GpuOptions {
            workgroup_size: args.wg.unwrap_or(GpuOptions::default().workgroup_size),
            ..Default::default()
        };
        Ok(Box::new(GpuEngine::new(
            GpuContext::open(args.adapter.as_deref())?,
            opts,
        )?))
    };
    let mut engine: Box<dyn Engine> = match args.backend {
        Backend::Cpu => cpu(),
        Backend::Gpu => gpu()?,
        Backend::Auto => {
            match gearsweep::integrators::backend::auto_choice(args.adapter.as_deref()) {
                gearsweep::integrators::backend::AutoChoice::Cpu(why) => {
                    eprintln!("auto: {why}; benchmarking the CPU engine");
                    cpu()
                }
                gearsweep::integrators::backend::AutoChoice::Gpu(..) => match gpu() {
                    Ok(e) => e,
                    Err(e) => {
                        eprintln!(
                            "auto: the GPU engine did not start ({e}); benchmarking the CPU engine"
                        );
                        cpu()
                    }
                },
            }
        }
    };
    // One untimed warm-up run for the GPU (pipeline compilation, buffer allocation).
    if args.backend != Backend::Cpu && engine.describe().starts_with("gpu") {
        std::hint::black_box(engine.run(&batch, &Control::default())?);
    }
    let mut times = Vec::new();
    for _ in 0..args.repeat {
        let t = Instant::now();
        let out = engine.run(&batch, &Control::default())?;
        times.push(t.elapsed().as_secs_f64());
        if out
            .iter()
            .any(|s| s.status != gearsweep::model::layout::status::OK)
        {
            anyhow::bail!("a benchmark lane diverged: the workload is broken");
        }
        std::hint::black_box(out);
    }
    times.sort_by(f64::total_cmp);
    let med = times[times.len() / 2];
    let ls = batch.lane_steps() as f64;
    println!(
        "backend: {}{}\nlanes: {}  steps/lane: {}  runs: {}\nmedian wall: {:.4} s  (min {:.4}, max {:.4})\nthroughput: {:.3e} lane-steps/s",
        engine.describe(),
        if args.system {
            "  (6-DOF [system] lanes: 5 coordinates)"
        } else {
            ""
        },
        batch.lanes.len(),
        batch.schedule.total_steps(),
        times.len(),
        med,
        times[0],
        times[times.len() - 1],
        ls / med
    );
    Ok(())
}
