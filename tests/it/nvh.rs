//! Issue 25 (NVH views): configurable spectrum orders on both engines against the closed-form
//! linear response, Campbell diagrams and order maps.

use super::common::{gearsweep, have_gpu, sweep_cpu};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Constant stiffness, a heavy load and a wide backlash (linear, no impacts), and an STE table
/// that is a sum of harmonics at the orders 5, 6 and 8 (amplitudes below).
const CASE: &str = r#"
[pair]
teeth = [18, 29]
module_mm = 3.0
face_width_mm = 12.0
[stiffness]
model = "constant"
mean_n_per_um = 200.0
[dynamics]
natural_frequency_hz = 4000.0
damping_ratio = 0.05
[operating]
load_n_per_mm = 50.0
backlash_um = 20.0
[excitation]
ste_table = "ste.csv"
[integration]
steps_per_mesh = 256
transient_mesh_cycles = 400
record_mesh_cycles = 20
"#;

/// (order, STE amplitude [µm]) of the table's harmonics.
const HARMONICS: [(f64, f64); 3] = [(5.0, 0.3), (6.0, 0.2), (8.0, 0.1)];

/// Writes the case with `output` (the `[sweep]`/`[output]` part) and its STE table into `dir`.
fn write_case(dir: &Path, output: &str) -> PathBuf {
    let n = 512; // = 2M: the table nodes fall on the rows
    let mut csv = String::from("mesh_phase,pair1_um\n");
    for i in 0..n {
        let phi = i as f64 / n as f64;
        let e: f64 = HARMONICS
            .iter()
            .map(|(k, a)| a * (2.0 * std::f64::consts::PI * k * phi).cos())
            .sum();
        csv += &format!("{phi},{e}\n");
    }
    std::fs::write(dir.join("ste.csv"), csv).unwrap();
    let file = dir.join("s.toml");
    std::fs::write(&file, format!("{CASE}\n{output}")).unwrap();
    file
}

/// results.csv as a header and rows of name → cell.
fn results(out: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let mut r = csv::Reader::from_path(out.join("results.csv")).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| {
            let x = x.unwrap();
            h.iter().cloned().zip(x.iter().map(String::from)).collect()
        })
        .collect();
    (h, rows)
}

const SWEEP: &str = r#"
[sweep]
speed_ratio = [0.07, 0.1, 0.13]
[output]
spectrum_orders = [5, 6, 8, 1.5]
"#;

fn num(row: &BTreeMap<String, String>, c: &str) -> f64 {
    row[c]
        .parse()
        .unwrap_or_else(|_| panic!("{c} = {:?}", row[c]))
}

#[test]
fn orders_beyond_four_match_the_closed_form_linear_response() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_case(dir.path(), SWEEP);
    let out = dir.path().join("out");
    sweep_cpu(&file, &out, &[]);
    let (h, rows) = results(&out);
    let orders: Vec<&str> = h
        .iter()
        .filter(|c| c.starts_with("dte_amp_order"))
        .map(String::as_str)
        .collect();
    assert_eq!(
        orders,
        [
            "dte_amp_order5_um",
            "dte_amp_order6_um",
            "dte_amp_order8_um",
            "dte_amp_order1p5_um"
        ]
    );
    let xi = 0.05;
    for row in &rows {
        assert_eq!(row["separation_fraction"], "0", "linear: no contact loss");
        let w = num(row, "speed_ratio");
        for (k, e) in HARMONICS {
            // x'' + 2ξ x' + x = −e(t) at frequency ratio r = kΩ.
            let r = k * w;
            let want = e / ((1.0 - r * r).powi(2) + (2.0 * xi * r).powi(2)).sqrt();
            let got = num(row, &format!("dte_amp_order{k}_um"));
            let rel = (got - want).abs() / want;
            println!("Ω = {w}, order {k}: {got:.6e} µm vs closed form {want:.6e} (rel {rel:.1e})");
            assert!(rel < 2e-3, "Ω = {w}, order {k}: {got} vs {want}");
        }
        // No excitation at order 1.5 (an integer count of mesh cycles: exactly orthogonal).
        assert!(num(row, "dte_amp_order1p5_um") < 1e-6 * 0.3);
    }
}

#[test]
fn custom_orders_on_the_gpu_match_the_cpu() {
    if !have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let file = write_case(dir.path(), SWEEP);
    let cpu = dir.path().join("cpu");
    sweep_cpu(&file, &cpu, &[]);
    let gpu = dir.path().join("gpu");
    let o = gearsweep(&[
        "sweep",
        file.to_str().unwrap(),
        "--backend",
        "gpu",
        "--out",
        gpu.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ((hc, rc), (hg, rg)) = (results(&cpu), results(&gpu));
    assert_eq!(hc, hg);
    for (c, g) in rc.iter().zip(&rg) {
        for col in hc.iter().filter(|c| c.starts_with("dte_amp_order")) {
            let (a, b) = (num(c, col), num(g, col));
            let scale = num(c, "dte_amp_order5_um");
            println!("{col}: cpu {a:.6e} gpu {b:.6e}");
            assert!((a - b).abs() <= 1e-3 * scale, "{col}: cpu {a} gpu {b}");
        }
    }
}

#[test]
fn default_orders_spelled_out_change_nothing_and_none_drops_the_columns() {
    let dir = tempfile::tempdir().unwrap();
    let base = "[sweep]\nspeed_ratio = [0.1, 0.9]\n";
    let runs: Vec<_> = [
        "",
        "[output]\nspectrum_orders = [0.5, 1, 2, 3, 4]\n",
        "[output]\nspectrum_orders = []\n",
    ]
    .iter()
    .enumerate()
    .map(|(i, extra)| {
        let d = dir.path().join(format!("r{i}"));
        std::fs::create_dir(&d).unwrap();
        let file = write_case(&d, &format!("{base}{extra}"));
        let out = d.join("out");
        sweep_cpu(&file, &out, &[]);
        out
    })
    .collect();
    let read = |o: &PathBuf| std::fs::read_to_string(o.join("results.csv")).unwrap();
    assert_eq!(read(&runs[0]), read(&runs[1]));
    let (h0, r0) = results(&runs[0]);
    let (h2, r2) = results(&runs[2]);
    assert!(h0.iter().any(|c| c == "dte_amp_order0p5_um"));
    assert!(!h2.iter().any(|c| c.starts_with("dte_amp_order")));
    // Every other column is the same.
    for (a, b) in r0.iter().zip(&r2) {
        for (k, v) in b {
            assert_eq!(&a[k], v, "{k}");
        }
    }
}

#[test]
fn bad_spectrum_orders_are_input_errors() {
    let dir = tempfile::tempdir().unwrap();
    for (list, needle) in [
        ("[0.25]", "output.spectrum_orders[0]"),
        ("[1, 1]", "output.spectrum_orders[1]"),
        ("[33]", "output.spectrum_orders[0]"),
        (
            "[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17]",
            "at most 16",
        ),
        ("\"all\"", "output.spectrum_orders"),
    ] {
        let file = write_case(
            dir.path(),
            &format!("[sweep]\nspeed_ratio = [0.5]\n[output]\nspectrum_orders = {list}\n"),
        );
        let out = dir.path().join("bad");
        let o = super::common::sweep_cpu_output(&file, &out, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{list}: {err}");
        assert!(err.contains(needle), "{list}: {err}");
        assert!(!out.join("results.csv").exists());
    }
}

/// The shipped drive case (sweeps/system_gp1_4419hz.toml) over a short speed sweep, at one
/// backlash, with orders up to 6 and a Campbell diagram and an order map.
fn drive_sweep(dir: &Path) -> PathBuf {
    let src =
        std::fs::read_to_string(super::common::repo("sweeps/system_gp1_4419hz.toml")).unwrap();
    let case = src.split("[integration]").next().unwrap().replace(
        "pair = \"pairs/gp1.toml\"",
        &format!(
            "pair = {:?}",
            super::common::repo("sweeps/pairs/gp1.toml").display()
        ),
    );
    let file = dir.join("drive.toml");
    std::fs::write(
        &file,
        format!(
            "{case}
[integration]
steps_per_mesh = 128
transient_mesh_cycles = 40
record_mesh_cycles = 20
[sweep]
speed_ratio = [0.4, 0.7, 1.0]
backlash_um = [5, 50]
[output]
spectrum_orders = [0.5, 1, 2, 3, 6]
[[output.campbell]]
where = {{ backlash_um = 50 }}
[[output.order_map]]
where = {{ backlash_um = 50 }}
log_color = true
"
        ),
    )
    .unwrap();
    let out = dir.join("run");
    sweep_cpu(&file, &out, &[]);
    out
}

#[test]
fn campbell_rows_are_the_order_rays_and_the_points_amplitudes() {
    let dir = tempfile::tempdir().unwrap();
    let run = drive_sweep(dir.path());
    for f in ["campbell", "order_map"] {
        for ext in ["png", "svg", "csv"] {
            let p = run.join("curves").join(format!("{f}.{ext}"));
            assert!(p.is_file(), "{}", p.display());
        }
    }
    // The CLI, redrawn: the same CSV.
    let out = dir.path().join("c.csv");
    super::common::run_ok(&[
        "campbell",
        run.to_str().unwrap(),
        "--where",
        "backlash_um=50",
        "--out",
        out.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(&out).unwrap();
    assert_eq!(
        csv,
        std::fs::read_to_string(run.join("curves/campbell.csv")).unwrap()
    );
    let (_, rows) = results(&run);
    let rows: Vec<_> = rows.iter().filter(|r| r["backlash_um"] == "50").collect();
    let mut r = csv::Reader::from_path(&out).unwrap();
    assert_eq!(
        r.headers().unwrap().iter().collect::<Vec<_>>(),
        ["pinion_speed_rpm", "order", "frequency_hz", "dte_amp_um"]
    );
    let z1 = 18.0; // GP1's pinion
    let mut n = 0;
    for rec in r.records() {
        let rec = rec.unwrap();
        let (rpm, k, f): (f64, f64, f64) = (
            rec[0].parse().unwrap(),
            rec[1].parse().unwrap(),
            rec[2].parse().unwrap(),
        );
        let want = k * z1 * rpm / 60.0;
        assert!((f - want).abs() <= 1e-12 * want, "{f} vs {want}");
        let row = rows
            .iter()
            .find(|x| x["pinion_speed_rpm"] == rec[0])
            .expect("a results row at this speed");
        let col = if k.fract() == 0.5 {
            format!("dte_amp_order{}p5_um", k.floor())
        } else {
            format!("dte_amp_order{k}_um")
        };
        assert_eq!(&rec[3], row[&col].as_str(), "{col} at {rpm}");
        n += 1;
    }
    assert_eq!(n, 3 * 5);
    // Another axis varying is refused.
    let o = gearsweep(&[
        "campbell",
        run.to_str().unwrap(),
        "--out",
        dir.path().join("x.png").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("backlash_um") && err.contains("--where"),
        "{err}"
    );
}

#[test]
fn campbell_natural_frequency_lines_are_the_modes() {
    let dir = tempfile::tempdir().unwrap();
    let run = drive_sweep(dir.path());
    let o = super::common::run_ok(&[
        "modes",
        dir.path().join("drive.toml").to_str().unwrap(),
        "--json",
    ]);
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let want: Vec<(f64, f64)> = m["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            (
                x["frequency_hz"].as_f64().unwrap(),
                x["mesh_energy_fraction"].as_f64().unwrap(),
            )
        })
        .collect();
    let t = gearsweep::export::maps::ResultsTable::read(&run.join("results.csv")).unwrap();
    let res = gearsweep::export::outputs::resonance_of_run(&run);
    let d = gearsweep::export::maps::campbell::NvhData::build(
        &t,
        &[("backlash_um".into(), "50".into())],
        &res,
        "campbell",
    )
    .unwrap();
    assert_eq!(d.modes.len(), want.len());
    for (line, (f, share)) in d.modes.iter().zip(&want) {
        println!(
            "{} at {} Hz (modes --json {f} Hz)",
            line.label, line.frequency_hz
        );
        assert!(
            (line.frequency_hz - f).abs() <= 1e-9 * f,
            "{} vs {f}",
            line.frequency_hz
        );
        let pct = format!("{:.0} % mesh", 100.0 * share);
        assert!(line.label.contains(&pct), "{} lacks {pct}", line.label);
    }
    // The order map marks a crossing where order k's ray meets a mode inside the speed range.
    let c = gearsweep::export::maps::order_map::crossings(&d);
    for x in &c {
        let f = x.order * 18.0 * x.rpm / 60.0;
        assert!(want.iter().any(|(w, _)| (w - f).abs() < 1e-9 * w));
    }
    assert!(c.iter().any(|x| x.order == 1.0), "Ω = 1 is swept: {c:?}");
}

#[test]
fn default_orders_fast_path_is_the_general_rule_bit_for_bit() {
    use gearsweep::integrators::kernel::{default_order_phasors, order_phasors};
    use gearsweep::model::layout::SpectrumOrders;
    let o = SpectrumOrders::DEFAULT;
    for j in 0..=1024 {
        let t = std::f64::consts::PI * j as f64 / 1024.0;
        let (a, b) = (
            default_order_phasors(t.cos(), t.sin()),
            order_phasors(t.cos(), t.sin(), &o),
        );
        assert!(
            a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "f64, j = {j}"
        );
        let (c, s) = (t.cos() as f32, t.sin() as f32);
        let (a, b) = (default_order_phasors(c, s), order_phasors(c, s, &o));
        assert!(
            a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "f32, j = {j}"
        );
    }
}
