//! `gearsweep stiffness PAIR.toml [--json] [--table OUT.csv] [--plot OUT.png|OUT.svg]
//! [--load N_PER_MM]`

use gearsweep::case::StiffnessReport;
use gearsweep::error::Result;
use gearsweep::export::stiffness_plot::{draw_stiffness_plot_with_lte, plot_format};
use gearsweep::stiffness::MAX_PAIRS;
use std::path::PathBuf;

/// Arguments of `gearsweep stiffness`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Pair (or case) file, TOML.
    pub file: PathBuf,
    /// Print exactly one JSON object on stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Write the sampled cycle as CSV.
    #[arg(long, value_name = "OUT.csv")]
    pub table: Option<PathBuf>,
    /// Draw the per-pair and total stiffness over a mesh cycle (PNG or SVG by extension).
    #[arg(long, value_name = "OUT.png|OUT.svg")]
    pub plot: Option<PathBuf>,
    /// Samples per mesh cycle.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1024)]
    pub samples: usize,
    /// Normal load per face width F_n/b \[N/mm\]: adds the loaded transmission error (with the
    /// pair's `[modification]`) to the summary, the JSON, `--table` and `--plot`.
    #[arg(long, allow_negative_numbers = true, value_name = "N_PER_MM")]
    pub load: Option<f64>,
    /// Constant coefficient of tooth friction μ (with `--load`): adds the quasi-static mesh
    /// efficiency and Ohlendorf's μ·H_V (issue 23).
    #[arg(long, allow_negative_numbers = true, value_name = "MU")]
    pub friction: Option<f64>,
    /// Override an input value, e.g. `--set pair.face_width_mm=20`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// Loads the file and computes geometry, table, ISO values, m_e/f_n and, with `--load`, the
/// loaded TE (no output): [`gearsweep::case::stiffness`].
pub fn compute(args: &Args) -> Result<StiffnessReport> {
    gearsweep::case::stiffness(&args.file, &args.sets, args.samples, args.load)
}

/// The human-readable summary.
pub fn summary(r: &StiffnessReport) -> String {
    let g = &r.geometry;
    let l = g.line_of_action;
    let s = &g.spec;
    let mm = |v: f64| v * 1e3;
    let mut o = String::new();
    use std::fmt::Write;
    if g.is_helical() {
        let _ = writeln!(
            o,
            "helical pair z = {}/{}, m_n = {} mm, x = {}/{}, b = {} mm, α_n = {}°, β = {}°",
            s.teeth[0],
            s.teeth[1],
            s.module_mm,
            s.profile_shift[0],
            s.profile_shift[1],
            s.face_width_mm,
            s.pressure_angle_deg,
            s.helix_angle_deg
        );
        let _ = writeln!(
            o,
            "  transverse            m_t = {:.4} mm, α_t = {:.4}°, β_b = {:.4}°; ε_β = {:.4}, ε_γ = {:.4}",
            mm(g.transverse_module_m),
            g.transverse_pressure_angle_rad.to_degrees(),
            g.base_helix_angle_rad.to_degrees(),
            g.overlap_ratio,
            g.total_contact_ratio
        );
    } else {
        let _ = writeln!(
            o,
            "spur pair z = {}/{}, m = {} mm, x = {}/{}, b = {} mm, α = {}°",
            s.teeth[0],
            s.teeth[1],
            s.module_mm,
            s.profile_shift[0],
            s.profile_shift[1],
            s.face_width_mm,
            s.pressure_angle_deg
        );
    }
    let _ = writeln!(
        o,
        "  centre distance a_w   {:.4} mm (zero-backlash {:.4} mm), α_w = {:.4}°, backlash {:.2} µm",
        mm(g.center_distance_m),
        mm(g.zero_backlash_center_distance_m),
        g.working_pressure_angle_rad.to_degrees(),
        g.backlash_m * 1e6
    );
    let _ = writeln!(
        o,
        "  base / tip / root radii  {:.3}/{:.3}/{:.3} mm, {:.3}/{:.3}/{:.3} mm",
        mm(g.base_radius_m[0]),
        mm(g.tip_radius_m[0]),
        mm(g.root_radius_m[0]),
        mm(g.base_radius_m[1]),
        mm(g.tip_radius_m[1]),
        mm(g.root_radius_m[1])
    );
    let _ = writeln!(
        o,
        "  base pitch p_b         {:.4} mm, contact ratio ε_α = {:.4}",
        mm(g.base_pitch_m),
        g.contact_ratio
    );
    let _ = writeln!(
        o,
        "  line of action from T1 A {:.3}  B {:.3}  C {:.3}  D {:.3}  E {:.3} mm",
        mm(l.a),
        mm(l.b),
        mm(l.c),
        mm(l.d),
        mm(l.e)
    );
    let _ = writeln!(
        o,
        "  mesh stiffness         mean k_m {:.1}, max {:.1}, min {:.1} N/µm ({} samples)",
        r.table.mean() * 1e-6,
        r.table.max() * 1e-6,
        r.table.min() * 1e-6,
        r.table.len()
    );
    let _ = writeln!(
        o,
        "  ISO 6336-1 Method B    c'_th {:.3}, c' {:.3}, c_γα {:.3} N/(mm·µm); c_γα·b = {:.1} N/µm{}",
        r.iso.theoretical_single_n_per_mm_um,
        r.iso.single_stiffness_n_per_mm_um,
        r.iso.mesh_stiffness_n_per_mm_um,
        r.iso.mesh_stiffness_n_per_um,
        if r.iso.within_fit_range { "" } else { " (outside the q' fit range)" }
    );
    let _ = writeln!(
        o,
        "  equivalent mass m_e    {:.5} kg ({:?}), meshing resonance f_n = {:.0} Hz",
        r.mass.equivalent_mass_kg, r.mass.source, r.mass.natural_frequency_hz
    );
    if r.modified {
        let t = &r.relief.tip;
        let f = &r.relief.root;
        let _ = writeln!(
            o,
            "  profile relief         tip C_a {}/{} µm over {:.3}/{:.3} mm, root C_f {}/{} µm over {:.3}/{:.3} mm ({})",
            t[0].amount_um,
            t[1].amount_um,
            mm(t[0].length_m),
            mm(t[1].length_m),
            f[0].amount_um,
            f[1].amount_um,
            mm(f[0].length_m),
            mm(f[1].length_m),
            if t[0].exponent == 2 { "parabolic" } else { "linear" }
        );
    }
    if let Some((lte, load)) = &r.lte {
        let s = lte.summary();
        let _ = writeln!(
            o,
            "  loaded TE at {load} N/mm  mean {:.4}, min {:.4}, max {:.4}, pp {:.4} µm; effective contact ratio {:.4}{}",
            s.mean,
            s.min,
            s.max,
            s.pp,
            lte.effective_contact_ratio(),
            if lte.continuous { "" } else { " (jumps where a loaded pair leaves or enters)" }
        );
    }
    o
}

/// Runs `gearsweep stiffness`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // Check the output paths before any work, so a bad one writes nothing.
    if let Some(p) = &args.plot {
        plot_format("--plot", p)?;
        gearsweep::io::guard_output("--plot", p, &[&args.file])?;
    }
    if let Some(p) = &args.table {
        gearsweep::io::guard_output("--table", p, &[&args.file])?;
    }
    if let (Some(p), Some(t)) = (&args.plot, &args.table) {
        gearsweep::io::guard_output("--plot", p, &[t])?;
    }
    let friction = match (args.friction, args.load) {
        (None, _) => None,
        (Some(mu), Some(w)) => Some(gearsweep::case::quasi_static_friction(
            &args.file,
            &args.sets,
            w,
            mu,
            args.samples,
        )?),
        (Some(mu), None) => {
            return Err(gearsweep::Error::input("--friction", mu, "needs --load N_PER_MM").into())
        }
    };
    let report = compute(&args)?;
    if let Some(p) = &args.table {
        let mut extra: Vec<(&str, Vec<f64>)> = vec![];
        if report.modified || report.lte.is_some() {
            let names = ["pair1_gap_um", "pair2_gap_um", "pair3_gap_um"];
            for (j, name) in names.into_iter().enumerate().take(MAX_PAIRS) {
                let col = report
                    .table
                    .phase
                    .iter()
                    .map(|&ph| report.relief.slot_gaps_um(ph)[j])
                    .collect();
                extra.push((name, col));
            }
        }
        if let Some((lte, _)) = &report.lte {
            extra.push(("lte_um", lte.lte_um.clone()));
        }
        report.table.write_csv_with(p, &extra)?;
    }
    if let Some(p) = &args.plot {
        draw_stiffness_plot_with_lte(
            p,
            &report.geometry,
            &report.table,
            report.lte.as_ref().map(|(l, w)| (l, *w)),
        )?;
    }
    if args.json {
        let mut o = gearsweep::case::stiffness_json(&report);
        if let Some(f) = &friction {
            o["friction"] = serde_json::to_value(f)?;
        }
        println!("{}", serde_json::to_string_pretty(&o)?);
    } else {
        print!("{}", summary(&report));
        if let Some(f) = &friction {
            println!(
                "  friction μ = {} at {} N/mm: quasi-static mesh efficiency {:.6} (1 − η = {:.6}; \
                 equal sharing {:.6}); Ohlendorf μ·H_V = {:.6} (H_V = {:.5})",
                f.coefficient,
                f.load_n_per_mm,
                f.mesh_efficiency,
                1.0 - f.mesh_efficiency,
                1.0 - f.mesh_efficiency_equal_sharing,
                f.coefficient * f.ohlendorf_loss_factor,
                f.ohlendorf_loss_factor
            );
        }
    }
    Ok(())
}
