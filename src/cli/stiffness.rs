//! `gearsweep stiffness PAIR.toml [--json] [--table OUT.csv] [--plot OUT.png|OUT.svg]`

use gearsweep::error::{Error, Result};
use gearsweep::export::stiffness_plot::{draw_stiffness_plot, plot_format};
use gearsweep::geometry::{validate_material, PairGeometry};
use gearsweep::model::{resolve_mass, CaseFile, MassResolution};
use gearsweep::stiffness::{
    analytical_table, iso6336_method_b, Iso6336Stiffness, MeshStiffnessTable,
};
use serde_json::json;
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
    #[arg(long, default_value_t = 1024)]
    pub samples: usize,
    /// Override an input value, e.g. `--set pair.face_width_mm=20`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// Largest `--samples` accepted (a cycle table of 16 MiB of f64).
pub const MAX_SAMPLES: usize = 1 << 20;

/// Everything the command computes.
#[derive(Debug, Clone)]
pub struct StiffnessReport {
    /// The pair geometry.
    pub geometry: PairGeometry,
    /// The sampled cycle.
    pub table: MeshStiffnessTable,
    /// ISO 6336-1 Method B cross-check.
    pub iso: Iso6336Stiffness,
    /// m_e and f_n.
    pub mass: MassResolution,
}

/// Loads the file and computes geometry, table, ISO values and m_e/f_n (no output).
pub fn compute(args: &Args) -> Result<StiffnessReport> {
    if !(2..=MAX_SAMPLES).contains(&args.samples) {
        return Err(Error::input(
            "--samples",
            args.samples,
            format!("must be between 2 and {MAX_SAMPLES}"),
        ));
    }
    let case = CaseFile::load_with(
        &args.file,
        &args.sets,
        &gearsweep::sweep::keys::bare_set_key,
    )?;
    let (pair, material) = case.pair_and_material()?;
    validate_material(&material)?;
    let geometry = PairGeometry::new(&pair)?;
    let table = analytical_table(&geometry, &material, args.samples)?;
    let iso = iso6336_method_b(&geometry, &material);
    let mass = resolve_mass(
        &case.spec.dynamics,
        table.mean(),
        geometry.base_radius_m,
        || geometry.solid_blank_inertia_kg_m2(&material),
    )?;
    Ok(StiffnessReport {
        geometry,
        table,
        iso,
        mass,
    })
}

/// The `--json` object.
pub fn to_json(r: &StiffnessReport) -> serde_json::Value {
    let g = &r.geometry;
    let l = g.line_of_action;
    let mm = |v: f64| v * 1e3;
    let pair2 = |v: [f64; 2]| [mm(v[0]), mm(v[1])];
    json!({
        "teeth": g.spec.teeth,
        "module_mm": g.spec.module_mm,
        "profile_shift": g.spec.profile_shift,
        "face_width_mm": g.spec.face_width_mm,
        "contact_ratio": g.contact_ratio,
        "working_pressure_angle_deg": g.working_pressure_angle_rad.to_degrees(),
        "center_distance_mm": mm(g.center_distance_m),
        "zero_backlash_center_distance_mm": mm(g.zero_backlash_center_distance_m),
        "backlash_um": g.backlash_m * 1e6,
        "base_pitch_mm": mm(g.base_pitch_m),
        "base_radius_mm": pair2(g.base_radius_m),
        "tip_radius_mm": pair2(g.tip_radius_m),
        "root_radius_mm": pair2(g.root_radius_m),
        "form_radius_mm": pair2(g.form_radius_m),
        "bore_radius_mm": pair2(g.bore_radius_m),
        "tip_thickness_mm": pair2(g.tip_thickness_m),
        "tip_shortening_coeff": g.tip_shortening_coeff,
        "tip_shortening_applied": g.tip_shortening_applied,
        "line_of_action_mm": { "A": mm(l.a), "B": mm(l.b), "C": mm(l.c), "D": mm(l.d), "E": mm(l.e) },
        "samples": r.table.len(),
        "mesh_stiffness_n_per_um": {
            "mean": r.table.mean() * 1e-6,
            "max": r.table.max() * 1e-6,
            "min": r.table.min() * 1e-6,
        },
        "iso6336": {
            "theoretical_single_n_per_mm_um": r.iso.theoretical_single_n_per_mm_um,
            "single_stiffness_n_per_mm_um": r.iso.single_stiffness_n_per_mm_um,
            "mesh_stiffness_n_per_mm_um": r.iso.mesh_stiffness_n_per_mm_um,
            "mesh_stiffness_n_per_um": r.iso.mesh_stiffness_n_per_um,
            "within_fit_range": r.iso.within_fit_range,
        },
        "equivalent_mass_kg": r.mass.equivalent_mass_kg,
        "natural_frequency_hz": r.mass.natural_frequency_hz,
        "mass_source": r.mass.source,
    })
}

/// The human-readable summary.
pub fn summary(r: &StiffnessReport) -> String {
    let g = &r.geometry;
    let l = g.line_of_action;
    let s = &g.spec;
    let mm = |v: f64| v * 1e3;
    let mut o = String::new();
    use std::fmt::Write;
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
    o
}

/// Runs `gearsweep stiffness`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // Check the output paths before any work, so a bad one writes nothing.
    if let Some(p) = &args.plot {
        plot_format("--plot", p)?;
    }
    let report = compute(&args)?;
    if let Some(p) = &args.table {
        report.table.write_csv(p)?;
    }
    if let Some(p) = &args.plot {
        draw_stiffness_plot(p, &report.geometry, &report.table)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&to_json(&report))?);
    } else {
        print!("{}", summary(&report));
    }
    Ok(())
}
