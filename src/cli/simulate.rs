//! `gearsweep simulate CASE.toml [--json] [--out DIR] [--set key=value ...] [--backend ...]`

use gearsweep::error::Error;
use gearsweep::export::dte_plot::{self, DtePoint};
use gearsweep::export::spectrum_plot;
use gearsweep::integrators::backend::{open_engine, Backend};
use gearsweep::integrators::cpu::{trajectory, Sample};
use gearsweep::integrators::Control;
use gearsweep::model::{Case, CaseFile, Metrics};
use gearsweep::report::{normal_load, simulate_report, spectrum, state_name, SimulateReport};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `gearsweep simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Case file (TOML).
    pub file: PathBuf,
    /// Print exactly one JSON object with the metrics on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write timeseries.csv, metrics.json, dte.png, spectrum.csv (FFT of x_d over the record
    /// window, amplitude against mesh order) and spectrum.png into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override an input value, e.g. `--set operating.backlash_um=40`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Engine for the metrics: auto (GPU if an adapter exists), gpu or cpu.
    #[arg(long, value_enum, default_value_t = Backend::Cpu)]
    pub backend: Backend,
    /// GPU adapter name (substring, case-insensitive).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Time-series decimation: keep every N-th step (default: ≥ 16 samples per natural period).
    #[arg(long)]
    pub every: Option<u32>,
    /// Mesh cycles from t = 0 covered by timeseries.csv and dte.png (0: the whole run). The
    /// metrics always cover the record window.
    #[arg(long, default_value_t = 10)]
    pub timeseries_cycles: u32,
}

/// Runs `gearsweep simulate`.
pub fn run(args: Args) -> anyhow::Result<super::Outcome> {
    if let Some(dir) = &args.out {
        refuse_sweep_dir(dir)?;
    }
    let case = Case::resolve(CaseFile::load_with(
        &args.file,
        &args.sets,
        &gearsweep::sweep::keys::bare_set_key,
    )?)?;
    let (mut engine, note) = open_engine(args.backend, args.adapter.as_deref())?;
    let states = engine.run(&case.batch(), &Control::default())?;
    let m = case.metrics(&states[0]);
    let report = simulate_report(&case, &states[0], &m, &note)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(dir) = &args.out {
        write_outputs(&case, dir, args.every, args.timeseries_cycles, &report)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else if m.converged {
        print!("{}", summary(&case, &m, &note));
        if let Some(dir) = &args.out {
            println!(
                "wrote {}/{{timeseries.csv, metrics.json, dte.png, spectrum.csv, spectrum.png}}",
                dir.display()
            );
        }
    }
    if !m.converged {
        eprintln!(
            "warning: the integration diverged (|x_d| beyond 1e4 times the lane's scale max(static deflection, backlash, STE amplitude, 1 µm), or NaN): the response metrics are null"
        );
        return Ok(super::Outcome::Diverged { rows: 1, of: 1 });
    }
    Ok(super::Outcome::Done)
}

/// Refuses (exit 2) an `--out` that holds a sweep run, or is a folder of one (`maps/`): the
/// files of simulate would mix with the sweep's.
fn refuse_sweep_dir(dir: &std::path::Path) -> gearsweep::Result<()> {
    let abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    for d in abs.ancestors().take(2) {
        if gearsweep::sweep::output::MARKERS
            .iter()
            .any(|m| d.join(m).is_file())
        {
            return Err(Error::input(
                "--out",
                dir.display(),
                format!(
                    "{} holds a sweep run ({}): simulate writes timeseries.csv, metrics.json, dte.png, spectrum.csv and spectrum.png, which must not mix with a sweep's files; choose another directory",
                    d.display(),
                    gearsweep::sweep::output::MARKERS
                        .iter()
                        .filter(|m| d.join(m).is_file())
                        .copied()
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
    }
    Ok(())
}

fn summary(case: &Case, m: &Metrics, note: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "case: {}   engine: {note}", case.file.path.display());
    let _ = writeln!(
        s,
        "f_n = {:.1} Hz   f_mesh = {:.2} Hz   Ω = {:.4}   k_m = {:.2} N/µm   m_e = {:.4} kg",
        m.natural_frequency_hz,
        m.mesh_frequency_hz,
        m.speed_ratio,
        case.pair.mean_stiffness_n_per_m * 1e-6,
        case.pair.mass.equivalent_mass_kg
    );
    let _ = writeln!(
        s,
        "F_n/b = {} N/mm   δ = {} µm   ξ = {}   STE = {} µm   M = {} steps/mesh, {} + {} cycles",
        case.point.load_n_per_mm,
        case.point.backlash_um,
        case.point.damping_ratio,
        case.point.ste_amplitude_um,
        case.schedule.steps_per_mesh,
        case.schedule.transient_mesh_cycles,
        case.schedule.record_mesh_cycles
    );
    if let Some(f) = normal_load(case) {
        let g = &case.pair.geometry;
        let _ = writeln!(
            s,
            "helical β = {}° (β_b = {:.4}°): F_bt/b = {} N/mm along the transverse line of action, \
             normal force F_bn/b = F_bt/(b cos β_b) = {f:.4} N/mm",
            g.spec.helix_angle_deg,
            g.base_helix_angle_rad.to_degrees(),
            case.point.load_n_per_mm
        );
    }
    let _ = writeln!(
        s,
        "x_d: mean {:.4} µm  rms {:.4} µm  pp {:.4} µm  [min {:.4}, max {:.4}]",
        m.dte_mean_um, m.dte_rms_um, m.dte_pp_um, m.dte_min_um, m.dte_max_um
    );
    let _ = writeln!(
        s,
        "dynamic factor {:.4}   separation {:.4}   back side {:.4}   impacts/cycle {:.3}   regime {}   period {}",
        m.dynamic_factor,
        m.separation_fraction,
        m.backside_fraction,
        m.impacts_per_cycle,
        m.regime.as_str(),
        m.period
    );
    s
}

fn write_outputs(
    case: &Case,
    dir: &std::path::Path,
    every: Option<u32>,
    cycles: u32,
    report: &SimulateReport,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let sched = case.schedule;
    let f_mesh = case.point.mesh_frequency_hz(&case.pair);
    let omega = case.point.speed_ratio(&case.pair);
    let every = every
        .unwrap_or_else(|| ((sched.steps_per_mesh as f64 * omega / 16.0).floor() as u32).max(1));
    let mut samples: Vec<Sample> = Vec::new();
    let steps = match cycles {
        0 => sched.total_steps(),
        c => sched
            .total_steps()
            .min(c as u64 * sched.steps_per_mesh as u64),
    };
    trajectory(
        &case.lane(),
        &case.nodes.data,
        sched.steps_per_mesh,
        steps as u32,
        every,
        |s| samples.push(s),
    );
    let km = case.pair.mean_stiffness_n_per_m;
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "time_s",
        "mesh_phase",
        "dte_um",
        "dte_velocity_mm_s",
        "tooth_force_n",
        "mesh_stiffness_n_per_um",
        "contact_state",
    ])?;
    let mut pts = Vec::with_capacity(samples.len());
    for s in &samples {
        let t = s.step as f64 / (sched.steps_per_mesh as f64 * f_mesh);
        let phase = (s.step % sched.steps_per_mesh) as f64 / sched.steps_per_mesh as f64;
        w.write_record([
            format!("{t:.9e}"),
            format!("{phase:.6}"),
            format!("{:.6}", s.q),
            format!("{:.6}", s.v * f_mesh * 1e-3),
            format!("{:.6}", s.force * km * 1e-6),
            format!("{:.6}", s.stiffness * km * 1e-6),
            state_name(s.contact).to_string(),
        ])?;
        pts.push(DtePoint {
            t_ms: t * 1e3,
            dte_um: s.q,
            contact: s.contact,
        });
    }
    gearsweep::io::write_atomic(&dir.join("timeseries.csv"), &w.into_inner()?)?;
    gearsweep::io::write_atomic(
        &dir.join("metrics.json"),
        serde_json::to_string_pretty(report)?.as_bytes(),
    )?;
    let title = format!(
        "{}: F_n/b = {} N/mm, ω1 = {:.1} rad/s, δ = {} µm",
        case.file
            .path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("case"),
        case.point.load_n_per_mm,
        case.point.pinion_speed_rad_s(&case.pair),
        case.point.backlash_um
    );
    dte_plot::draw(&dir.join("dte.png"), &title, &pts, case.point.backlash_um)?;
    let sp = spectrum(case);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["mesh_order", "frequency_hz", "amplitude_um"])?;
    for ((o, f), a) in sp.order.iter().zip(&sp.frequency_hz).zip(&sp.amplitude_um) {
        w.write_record([format!("{o}"), format!("{f:.6}"), format!("{a:e}")])?;
    }
    gearsweep::io::write_atomic(&dir.join("spectrum.csv"), &w.into_inner()?)?;
    spectrum_plot::draw(&dir.join("spectrum.png"), &title, &sp, false)?;
    Ok(())
}
