//! `gearsweep simulate CASE.toml [--json] [--out DIR] [--set key=value ...] [--backend ...]`

use gearsweep::case::Case;
use gearsweep::case::{
    normal_load, simulate_report, spectrum, state_name, timeseries_window, SimulateReport, Window,
};
use gearsweep::error::Error;
use gearsweep::export::dte_plot::{self, DtePoint};
use gearsweep::export::spectrum_plot;
use gearsweep::integrators::backend::{open_engine, Backend};
use gearsweep::integrators::Control;
use gearsweep::model::{CaseFile, Metrics};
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
    /// FILE is a sweep file: simulate its base case (the file without [sweep] and [output]),
    /// each swept key given by `--set` (the commands of a sweep's report.html reproduce a
    /// point this way).
    #[arg(long)]
    pub sweep_base: bool,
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
    #[arg(long, allow_negative_numbers = true)]
    pub every: Option<u32>,
    /// Part of the run in timeseries.csv and dte.png: record (the metrics' window), transient
    /// (t = 0 to the record start) or all (the whole run).
    #[arg(long, value_enum, default_value_t = Window::All)]
    pub window: Window,
    /// Mesh cycles covered by timeseries.csv and dte.png: the last N cycles of `--window` (0:
    /// all of it). The metrics and spectrum always cover the record window.
    #[arg(long, allow_negative_numbers = true, default_value_t = 10)]
    pub timeseries_cycles: u32,
}

/// Runs `gearsweep simulate`.
pub fn run(args: Args) -> anyhow::Result<super::Outcome> {
    if args.every == Some(0) {
        return Err(Error::input(
            "--every",
            0,
            "keep every N-th step: N must be >= 1 (leave --every out for the default)",
        )
        .into());
    }
    if let Some(dir) = &args.out {
        refuse_sweep_dir(dir)?;
        for f in OUT_FILES {
            gearsweep::io::guard_output("--out", &dir.join(f), &[&args.file])?;
        }
    }
    let load = if args.sweep_base {
        CaseFile::load_sweep_base
    } else {
        CaseFile::load_command
    };
    let case = Case::resolve(load(
        &args.file,
        &args.sets,
        &gearsweep::sweep::keys::bare_set_key,
    )?)?;
    let (mut engine, note) = open_engine(args.backend, args.adapter.as_deref())?;
    let (states, sys) = engine.run_systems(&case.batch(), &Control::default())?;
    let m = case.metrics(&states[0], sys.first());
    let report = simulate_report(&case, &states[0], &m, &note)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(dir) = &args.out {
        write_outputs(
            &case,
            dir,
            args.every,
            args.window,
            args.timeseries_cycles,
            &report,
        )?;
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
        for h in gearsweep::model::divergence::divergence_hints(
            &case.pair,
            case.point.speed_ratio(&case.pair),
            &case.schedule,
            &case.lane(),
        ) {
            eprintln!("  cause: {h}");
        }
        return Ok(super::Outcome::Diverged { rows: 1, of: 1 });
    }
    Ok(super::Outcome::Done)
}

/// The files `simulate --out DIR` writes in DIR.
const OUT_FILES: [&str; 5] = [
    "timeseries.csv",
    "metrics.json",
    "dte.png",
    "spectrum.csv",
    "spectrum.png",
];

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
    if let (Some(f), true) = (
        m.friction,
        case.point.friction.is_some()
            || !matches!(case.point.load, gearsweep::model::LoadInput::LinePerMm),
    ) {
        let _ = writeln!(
            s,
            "T1 = {:.4} N·m   P = {:.4} kW   μ = {:.5}   mesh efficiency {:.6}   friction loss {:.3} W",
            f.pinion_torque_nm,
            f.power_kw,
            f.friction_coefficient,
            f.mesh_efficiency,
            f.friction_power_loss_w
        );
    }
    s
}

fn write_outputs(
    case: &Case,
    dir: &std::path::Path,
    every: Option<u32>,
    window: Window,
    cycles: u32,
    report: &SimulateReport,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let ts = timeseries_window(case, every, window, cycles);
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
    let mut pts = Vec::with_capacity(ts.time_s.len());
    for i in 0..ts.time_s.len() {
        let t = ts.time_s[i];
        w.write_record([
            format!("{t:.9e}"),
            format!("{:.6}", ts.mesh_phase[i]),
            format!("{:.6}", ts.dte_um[i]),
            format!("{:.6}", ts.dte_velocity_mm_s[i]),
            format!("{:.6}", ts.tooth_force_n[i]),
            format!("{:.6}", ts.mesh_stiffness_n_per_um[i]),
            state_name(ts.contact[i]).to_string(),
        ])?;
        pts.push(DtePoint {
            t_ms: t * 1e3,
            dte_um: ts.dte_um[i],
            contact: ts.contact[i],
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
