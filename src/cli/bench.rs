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
    /// Accumulator groups: all (every metric column, the default) or core (no spectrum sums).
    #[arg(long, value_enum, default_value_t = MetricsArg::All)]
    pub metrics: MetricsArg,
    /// Mesh orders of the spectrum sums, comma-separated (default 0.5,1,2,3,4; up to 16
    /// multiples of 0.5): the cost of more orders (`[output] spectrum_orders`).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "K,K,…",
        allow_negative_numbers = true
    )]
    pub spectrum_orders: Option<Vec<f64>>,
    /// Write the SDOF workload (table, lanes, schedule) and this engine's f64 results into DIR
    /// for the peers in `benches/peers/`, then exit without timing.
    #[arg(long, value_name = "DIR")]
    pub export_workload: Option<std::path::PathBuf>,
}

/// `--metrics`: the accumulator groups the benchmark lanes integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MetricsArg {
    /// Every group (today's columns).
    All,
    /// The core group only (no spectrum sums).
    Core,
}

/// Runs the benchmark and prints the median throughput.
pub fn run(args: Args) -> anyhow::Result<()> {
    gearsweep::bench::check_args(args.lanes, args.steps, args.repeat)?;
    let mut batch = if args.system {
        gearsweep::bench::system_workload(args.lanes, args.steps)?
    } else {
        gearsweep::bench::standard_workload(args.lanes, args.steps, None)
    };
    batch.groups = match args.metrics {
        MetricsArg::All => gearsweep::model::layout::MetricGroups::ALL,
        MetricsArg::Core => gearsweep::model::layout::MetricGroups::CORE,
    };
    if let Some(k) = &args.spectrum_orders {
        batch.groups.orders =
            gearsweep::model::layout::SpectrumOrders::new("--spectrum-orders", k)?;
    }
    if let Some(dir) = &args.export_workload {
        if args.system {
            anyhow::bail!(
                "--export-workload: the peers integrate the SDOF workload only (drop --system)"
            );
        }
        gearsweep::bench::export_workload(&batch, dir)?;
        println!(
            "wrote the workload and its f64 results to {}",
            dir.display()
        );
        return Ok(());
    }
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
    let mut cpu_times = Vec::new();
    for _ in 0..args.repeat {
        let (t, c) = (Instant::now(), gearsweep::bench::process_cpu_seconds());
        let out = engine.run(&batch, &Control::default())?;
        times.push(t.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (c, gearsweep::bench::process_cpu_seconds()) {
            cpu_times.push(b - a);
        }
        if out
            .iter()
            .any(|s| s.status != gearsweep::model::layout::status::OK)
        {
            anyhow::bail!("a benchmark lane diverged: the workload is broken");
        }
        std::hint::black_box(out);
    }
    times.sort_by(f64::total_cmp);
    cpu_times.sort_by(f64::total_cmp);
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
    // On a shared machine the wall clock counts other jobs' time too: the process's CPU time
    // over the cores it used counts only this engine's (the CPU engine keeps every core busy).
    if engine.describe().starts_with("cpu") && cpu_times.len() == times.len() {
        let cpu = cpu_times[cpu_times.len() / 2] / rayon::current_num_threads() as f64;
        if cpu > 0.0 {
            println!(
                "throughput by CPU time: {:.3e} lane-steps/s ({:.4} CPU-s per core, median)",
                ls / cpu,
                cpu
            );
        }
    }
    // The roofline: the work counted from the kernel against this machine's FMA peak.
    if engine.describe().starts_with("cpu") {
        let cost = gearsweep::bench::batch_step_cost(&batch);
        let flops = cost.arith as f64 * ls / med;
        let (p64, p32) = gearsweep::bench::measured_fma_peak(0.25);
        let peak = if args.f32 { p32 } else { p64 };
        let prec = if args.f32 { "f32" } else { "f64" };
        println!(
            "work: {} flops + {} other vector ops per lane-step (counted from the kernel); {:.1} GFLOP/s = {:.0} % of this machine's {prec} FMA peak ({:.1} GFLOP/s measured{})",
            cost.arith,
            cost.minmax + cost.logic,
            flops / 1e9,
            100.0 * flops / peak,
            peak / 1e9,
            gearsweep::bench::nominal_fma_peak(args.f32)
                .map_or(String::new(), |n| format!(", {:.1} nominal", n / 1e9))
        );
    }
    Ok(())
}
