//! `gearsweep simulate` through the binary: JSON keys, overrides, outputs, and clear errors
//! (field, value, rule; exit code 2; nothing written) for bad inputs.

use super::common::gearsweep;
use std::path::Path;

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
speed_ratio = 0.5
load_n_per_mm = 10.0
backlash_um = 20.0
[integration]
steps_per_mesh = 128
transient_mesh_cycles = 100
record_mesh_cycles = 20
"#;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn json_has_the_metrics_and_static_deflection_is_right() {
    let dir = tempfile::tempdir().unwrap();
    let case = write(dir.path(), "c.toml", CASE);
    let out = gearsweep(&["simulate", &case, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for key in [
        "dte_mean_um",
        "dte_rms_um",
        "dte_pp_um",
        "dte_min_um",
        "dte_max_um",
        "dynamic_factor",
        "separation_fraction",
        "backside_fraction",
        "impacts_per_cycle",
        "regime",
        "period",
        "mesh_frequency_hz",
        "natural_frequency_hz",
        "speed_ratio",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    // F_n/k = 10 N/mm × 12 mm / 200 N/µm = 0.6 µm.
    assert!((v["dte_mean_um"].as_f64().unwrap() - 0.6).abs() < 1e-9);
    assert_eq!(v["regime"], "no_impact");
    assert!((v["speed_ratio"].as_f64().unwrap() - 0.5).abs() < 1e-12);
}

#[test]
fn set_overrides_any_value() {
    let dir = tempfile::tempdir().unwrap();
    let case = write(dir.path(), "c.toml", CASE);
    let out = gearsweep(&[
        "simulate",
        &case,
        "--json",
        "--set",
        "operating.load_n_per_mm=20",
        "--set",
        "operating.backlash_um=40",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["dte_mean_um"].as_f64().unwrap() - 1.2).abs() < 1e-9);
    assert_eq!(v["backlash_um"].as_f64().unwrap(), 40.0);
}

#[test]
fn out_writes_timeseries_metrics_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let case = write(dir.path(), "c.toml", CASE);
    let od = dir.path().join("o");
    let out = gearsweep(&[
        "simulate",
        &case,
        "--out",
        od.to_str().unwrap(),
        "--set",
        "excitation.ste_amplitude_um=0.2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ts = std::fs::read_to_string(od.join("timeseries.csv")).unwrap();
    let header = ts.lines().next().unwrap();
    assert_eq!(header, "time_s,mesh_phase,dte_um,dte_velocity_mm_s,tooth_force_n,mesh_stiffness_n_per_um,contact_state");
    assert!(ts.lines().count() > 100);
    let png = std::fs::read(od.join("dte.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(od.join("metrics.json")).unwrap()).unwrap();
    assert!(m["dte_pp_um"].as_f64().unwrap() > 0.0);
}

fn expect_input_error(case_text: &str, sets: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let case = write(dir.path(), "c.toml", case_text);
    let od = dir.path().join("o");
    let mut args = vec!["simulate", case.as_str(), "--out", od.to_str().unwrap()];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let out = gearsweep(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    assert!(!od.exists(), "a failed run must not write outputs");
}

#[test]
fn bad_inputs_name_the_field_value_and_rule() {
    expect_input_error(
        CASE,
        &["operating.backlash_um=-3"],
        &["operating.backlash_um", "-3", ">= 0"],
    );
    expect_input_error(
        CASE,
        &["operating.load_n_per_mm=0"],
        &["operating.load_n_per_mm", "> 0"],
    );
    expect_input_error(
        CASE,
        &["dynamics.damping_ratio=1.5"],
        &["dynamics.damping_ratio", "1.5", "< 1"],
    );
    // Two speeds in the file (a `--set` of a speed replaces the file's instead: issue 10 item 8).
    expect_input_error(
        &CASE.replace(
            "speed_ratio = 0.5",
            "speed_ratio = 0.5\npinion_speed_rad_s = 50",
        ),
        &[],
        &["operating", "only one of"],
    );
    expect_input_error(CASE, &["operating.backlash_mm=3"], &["backlash_mm"]);
    expect_input_error(
        CASE,
        &["integration.steps_per_mesh=2"],
        &["integration.steps_per_mesh", ">= 4"],
    );
    expect_input_error(
        CASE,
        &["stiffness.mean_n_per_um=-1"],
        &["stiffness.mean_n_per_um", "> 0"],
    );
    expect_input_error(
        CASE,
        &[
            "pair.module_mm=-3",
            "stiffness.model=\"analytical\"",
            "stiffness.mean_n_per_um=1",
        ],
        &["module"],
    );
    expect_input_error(CASE, &["bogus"], &["--set", "key=value"]);
}

#[test]
fn paper_case_fig06_is_quasi_static() {
    // Fig. 6: GP1 at ω1 = 50 rad/s, Ω = f_mesh/f_n ≈ 0.03: far below resonance, so after the
    // start-up impacts die out the mean DTE is the quasi-static transmission error
    // mean over the cycle of F_n/k(φ), computed here from the stiffness command's table
    // (an independent path: no integration).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let case = root.join("sweeps/paper/fig06.toml");
    let out = gearsweep(&["simulate", case.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["natural_frequency_hz"].as_f64().unwrap() - 4419.0).abs() < 1e-6);
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("k.csv");
    let pair = root.join("sweeps/pairs/gp1.toml");
    let o = gearsweep(&[
        "stiffness",
        pair.to_str().unwrap(),
        "--table",
        table.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_path(&table).unwrap();
    let col = r
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "total_n_per_um")
        .unwrap();
    let f_n = 10.0 * 12.0; // F_n/b = 10 N/mm, b = 12 mm
    let te: Vec<f64> = r
        .records()
        .map(|x| f_n / x.unwrap()[col].parse::<f64>().unwrap())
        .collect();
    let quasi_static = te.iter().sum::<f64>() / te.len() as f64;
    let mean = v["dte_mean_um"].as_f64().unwrap();
    assert!(
        (mean - quasi_static).abs() / quasi_static < 5e-3,
        "mean DTE {mean} µm vs quasi-static mean F_n/k = {quasi_static} µm"
    );
    assert_eq!(
        v["regime"], "no_impact",
        "the start-up impacts have died out"
    );
    assert_eq!(v["period"], 1, "a steady mesh-periodic response");
}

#[test]
fn tabulated_stiffness_and_ste_are_read_from_csv() {
    let dir = tempfile::tempdir().unwrap();
    // A tabulated constant 200 N/µm cycle must reproduce `model = "constant"` exactly.
    let mut k = String::from(
        "mesh_phase,position_mm,pair1_n_per_um,pair2_n_per_um,pair3_n_per_um,total_n_per_um\n",
    );
    let mut e = String::from("mesh_phase,pair1_um\n");
    for i in 0..16 {
        k.push_str(&format!("{},,200,0,0,200\n", i as f64 / 16.0));
        e.push_str(&format!("{},0.25\n", i as f64 / 16.0));
    }
    write(dir.path(), "k.csv", &k);
    write(dir.path(), "e.csv", &e);
    let constant = write(dir.path(), "c.toml", CASE);
    let tabulated = write(
        dir.path(),
        "t.toml",
        &CASE.replace(
            "model = \"constant\"\nmean_n_per_um = 200.0",
            "model = \"table\"\ntable = \"k.csv\"",
        ),
    );
    let run = |case: &str, sets: &[&str]| -> serde_json::Value {
        let mut args = vec!["simulate", case, "--json"];
        for s in sets {
            args.extend(["--set", s]);
        }
        let out = gearsweep(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let table = run(&tabulated, &[]);
    assert!(
        (table["dte_mean_um"].as_f64().unwrap() - 0.6).abs() < 1e-9,
        "{table}"
    );
    // A constant STE e = 0.25 µm on the only pair shifts the equilibrium: k (x + e) = F → x = F/k − e.
    let ste = run(&constant, &["excitation.ste_table=\"e.csv\""]);
    assert!(
        (ste["dte_mean_um"].as_f64().unwrap() - 0.35).abs() < 1e-9,
        "{ste}"
    );
}

#[test]
fn a_diverged_case_reports_null_metrics_and_exits_3() {
    // GP1 without damping or backlash at Ω = 2 (principal parametric resonance of the
    // time-varying stiffness): the linear response grows without bound.
    let dir = tempfile::tempdir().unwrap();
    let gp1 = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/pairs/gp1.toml");
    let case = write(
        dir.path(),
        "d.toml",
        &format!(
            "pair = {:?}\n[dynamics]\ndamping_ratio = 0.0\nnatural_frequency_hz = 4419.0\n[operating]\nspeed_ratio = 2.0\nbacklash_um = 0.0\n",
            gp1.to_str().unwrap()
        ),
    );
    let out = gearsweep(&["simulate", &case, "--json"]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "finished, but the point diverged"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("diverged"));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["converged"], false);
    // Every response metric of the registry is null; the others locate the point.
    // (The ISO 6336 columns are empty without an `[iso6336]` table, diverged or not.)
    for c in gearsweep::model::METRICS {
        if c.info.name.contains("iso6336") {
            continue;
        }
        assert_eq!(
            v[c.info.name].is_null(),
            c.response,
            "{} = {}",
            c.info.name,
            v[c.info.name]
        );
    }
    assert_eq!(v["speed_ratio"], 2.0);
}

#[test]
fn the_stiffness_commands_table_drives_the_same_dynamics_as_the_analytical_model() {
    let dir = tempfile::tempdir().unwrap();
    let gp1 = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/pairs/gp1.toml");
    let csv = dir.path().join("gp1.csv");
    let out = gearsweep(&[
        "stiffness",
        gp1.to_str().unwrap(),
        "--table",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let base = format!(
        "pair = {:?}\n[dynamics]\nnatural_frequency_hz = 4419.0\n[operating]\nspeed_ratio = 0.7\nbacklash_um = 20.0\n\
         [integration]\ntransient_mesh_cycles = 100\nrecord_mesh_cycles = 50\n",
        gp1.to_str().unwrap()
    );
    let analytical = write(dir.path(), "a.toml", &base);
    let tabulated = write(
        dir.path(),
        "t.toml",
        &format!("{base}[stiffness]\nmodel = \"table\"\ntable = \"gp1.csv\"\n"),
    );
    let run = |case: &str| -> serde_json::Value {
        let out = gearsweep(&["simulate", case, "--json"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let (a, t) = (run(&analytical), run(&tabulated));
    // The 1024-sample table smears the contact jumps over 1/1024 of a cycle: 1 % is generous.
    for k in [
        "dte_mean_um",
        "dte_rms_um",
        "dte_pp_um",
        "dynamic_factor",
        "mean_mesh_stiffness_n_per_um",
    ] {
        let (x, y) = (a[k].as_f64().unwrap(), t[k].as_f64().unwrap());
        assert!(
            (x - y).abs() < 1e-2 * x.abs(),
            "{k}: analytical {x}, table {y}"
        );
    }
    assert_eq!(a["regime"], t["regime"]);
}
