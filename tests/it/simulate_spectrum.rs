//! Issue 11, items 3 and 6 through `simulate --out`: spectrum.csv/png against the kernel's
//! Fourier sums and the linear closed form; the time-series window, the DTE plot's envelope and
//! legend layout.

use super::common::gearsweep;
use std::path::{Path, PathBuf};

/// Constant stiffness, harmonic STE, heavy load and a wide backlash: linear, no impacts.
const LINEAR: &str = r#"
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
speed_ratio = 0.8
load_n_per_mm = 50.0
backlash_um = 20.0
[excitation]
ste_amplitude_um = 0.3
[integration]
steps_per_mesh = 256
transient_mesh_cycles = 300
record_mesh_cycles = 20
"#;

fn simulate(dir: &Path, case: &str, extra: &[&str]) -> PathBuf {
    let file = dir.join("c.toml");
    std::fs::write(&file, case).unwrap();
    let out = dir.join("out");
    let mut args = vec![
        "simulate",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = gearsweep(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// (mesh_order, amplitude_um) rows of spectrum.csv.
fn spectrum_rows(out: &Path) -> Vec<(f64, f64)> {
    let mut r = csv::Reader::from_path(out.join("spectrum.csv")).unwrap();
    assert_eq!(
        r.headers().unwrap().iter().collect::<Vec<_>>(),
        ["mesh_order", "frequency_hz", "amplitude_um"]
    );
    r.records()
        .map(|x| {
            let x = x.unwrap();
            (x[0].parse().unwrap(), x[2].parse().unwrap())
        })
        .collect()
}

fn at(rows: &[(f64, f64)], order: f64) -> f64 {
    rows.iter()
        .find(|r| (r.0 - order).abs() < 1e-9)
        .unwrap_or_else(|| panic!("no bin at order {order}"))
        .1
}

fn metrics(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap()
}

#[test]
fn spectrum_order_one_is_the_device_metric_and_the_linear_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let out = simulate(dir.path(), LINEAR, &[]);
    let rows = spectrum_rows(&out);
    let m = metrics(&out);
    assert_eq!(
        m["separation_fraction"].as_f64().unwrap(),
        0.0,
        "no impacts"
    );
    // 20 record cycles: 20 bins per order, up to order 64 (Nyquist 128).
    assert_eq!(rows.len(), 64 * 20 + 1);
    let a1 = at(&rows, 1.0);
    let device = m["dte_amp_order1_um"].as_f64().unwrap();
    let rel_device = (a1 - device).abs() / device;
    let (w, xi, e) = (0.8f64, 0.05f64, 0.3f64);
    let want = e / ((1.0 - w * w).powi(2) + (2.0 * xi * w).powi(2)).sqrt();
    let rel_closed = (a1 - want).abs() / want;
    // DC: the mean x_d (the static deflection 50·12/200 = 3 µm).
    let dc = at(&rows, 0.0);
    let mean = m["dte_mean_um"].as_f64().unwrap();
    println!(
        "order 1: spectrum {a1:.9e} µm, dte_amp_order1_um {device:.9e} (rel {rel_device:.2e}), closed form {want:.9e} (rel {rel_closed:.2e}); DC {dc:.6} vs mean {mean:.6}; order 2 {:.2e}",
        at(&rows, 2.0)
    );
    assert!(rel_device < 1e-6, "{a1} vs {device}");
    assert!(rel_closed < 2e-3, "{a1} vs {want}");
    assert!((dc - mean).abs() < 1e-9 * mean.abs(), "{dc} vs {mean}");
    assert!(at(&rows, 2.0) < 1e-3 * a1);
    for k in [0.5, 3.0, 4.0] {
        let key = if k == 0.5 {
            "dte_amp_order0p5_um".to_string()
        } else {
            format!("dte_amp_order{k}_um")
        };
        let d = m[key.as_str()].as_f64().unwrap();
        assert!((at(&rows, k) - d).abs() <= 1e-6 * a1, "order {k}");
    }
    let png = std::fs::read(out.join("spectrum.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

/// An impacting case (light load, narrow backlash, time-varying stiffness): order 1 of the
/// spectrum is still the kernel's running Fourier sum.
#[test]
fn spectrum_matches_the_device_metrics_with_impacts() {
    let dir = tempfile::tempdir().unwrap();
    let case = LINEAR
        .replace(
            "model = \"constant\"\nmean_n_per_um = 200.0",
            "model = \"analytical\"",
        )
        .replace("load_n_per_mm = 50.0", "load_n_per_mm = 2.0")
        .replace("backlash_um = 20.0", "backlash_um = 5.0")
        .replace("speed_ratio = 0.8", "speed_ratio = 1.0");
    let out = simulate(dir.path(), &case, &[]);
    let rows = spectrum_rows(&out);
    let m = metrics(&out);
    for (k, key) in [
        (1.0, "dte_amp_order1_um"),
        (2.0, "dte_amp_order2_um"),
        (3.0, "dte_amp_order3_um"),
    ] {
        let d = m[key].as_f64().unwrap();
        let s = at(&rows, k);
        println!(
            "{key}: spectrum {s:.9e}, device {d:.9e}, rel {:.2e} (separation {})",
            (s - d).abs() / d,
            m["separation_fraction"]
        );
        assert!((s - d).abs() <= 1e-6 * d, "{key}: {s} vs {d}");
    }
}

/// time_s of timeseries.csv.
fn times(out: &Path) -> Vec<f64> {
    let mut r = csv::Reader::from_path(out.join("timeseries.csv")).unwrap();
    r.records()
        .map(|x| x.unwrap()[0].parse().unwrap())
        .collect()
}

#[test]
fn the_time_series_window_is_chosen_and_counted_from_its_end() {
    // f_n = 4000 Hz, Ω = 0.8: f_mesh = 3200 Hz; 300 transient + 20 record cycles.
    let f_mesh = 3200.0;
    let (t_rec, t_end) = (300.0 / f_mesh, 320.0 / f_mesh);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.max(1e-3);
    let dir = tempfile::tempdir().unwrap();
    for (extra, first, last) in [
        (
            vec!["--window", "record", "--timeseries-cycles", "0"],
            t_rec,
            t_end,
        ),
        (
            vec!["--window", "record", "--timeseries-cycles", "5"],
            315.0 / f_mesh,
            t_end,
        ),
        (
            vec!["--window", "transient", "--timeseries-cycles", "0"],
            0.0,
            t_rec,
        ),
        (
            vec!["--window", "transient", "--timeseries-cycles", "3"],
            297.0 / f_mesh,
            t_rec,
        ),
        // The default: the last 10 cycles of the whole run.
        (vec![], 310.0 / f_mesh, t_end),
        (
            vec!["--window", "all", "--timeseries-cycles", "0"],
            0.0,
            t_end,
        ),
        // More cycles than the window has: all of it.
        (
            vec!["--window", "record", "--timeseries-cycles", "50"],
            t_rec,
            t_end,
        ),
    ] {
        let sub = dir.path().join(extra.join("_"));
        std::fs::create_dir_all(&sub).unwrap();
        let out = simulate(&sub, LINEAR, &extra);
        let t = times(&out);
        println!(
            "{extra:?}: {} rows, {:.6e} … {:.6e} s",
            t.len(),
            t[0],
            t[t.len() - 1]
        );
        assert!(close(t[0], first), "{extra:?}: first {} vs {first}", t[0]);
        // The last sample: the window end, or the last decimated step before it.
        let l = t[t.len() - 1];
        assert!(
            l <= last + 1e-12 && l > last - 0.1 / f_mesh,
            "{extra:?}: last {l}"
        );
        assert!(out.join("dte.png").is_file());
    }
    let bad = gearsweep(&["simulate", "x.toml", "--window", "middle"]);
    assert_eq!(bad.status.code(), Some(2));
}
