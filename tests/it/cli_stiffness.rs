//! End-to-end tests of `gearsweep stiffness` (the real binary on tiny inputs).

use gearsweep::stiffness::MeshStiffnessTable;
use std::path::PathBuf;
use std::process::Output;

use super::common::gearsweep as run;

fn pair_file(name: &str) -> PathBuf {
    super::common::repo("sweeps/pairs").join(name)
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn json_has_the_documented_keys() {
    let f = pair_file("gp1.toml");
    let o = run(&[
        "stiffness",
        f.to_str().unwrap(),
        "--json",
        "--samples",
        "128",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("exactly one JSON object");
    for k in [
        "contact_ratio",
        "working_pressure_angle_deg",
        "center_distance_mm",
        "base_pitch_mm",
        "backlash_um",
        "equivalent_mass_kg",
        "natural_frequency_hz",
    ] {
        assert!(v[k].is_number(), "{k}");
    }
    for k in ["A", "B", "C", "D", "E"] {
        assert!(v["line_of_action_mm"][k].is_number(), "{k}");
    }
    for k in ["mean", "max", "min"] {
        assert!(v["mesh_stiffness_n_per_um"][k].is_number(), "{k}");
    }
    for k in ["single_stiffness_n_per_mm_um", "mesh_stiffness_n_per_mm_um"] {
        assert!(v["iso6336"][k].is_number(), "{k}");
    }
    // GP1 at its zero-backlash centre distance (independent: a_w0 = 70.911 mm, p_b = 3π cos 20°).
    assert!((v["center_distance_mm"].as_f64().unwrap() - 70.911).abs() < 1e-3);
    let pb = 3.0 * std::f64::consts::PI * 20f64.to_radians().cos();
    assert!((v["base_pitch_mm"].as_f64().unwrap() - pb).abs() < 1e-9);
    let m = &v["mesh_stiffness_n_per_um"];
    assert!(m["min"].as_f64() < m["mean"].as_f64() && m["mean"].as_f64() < m["max"].as_f64());
}

#[test]
fn summary_table_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("k.csv");
    let png = dir.path().join("k.png");
    let svg = dir.path().join("k.svg");
    let f = pair_file("gp2.toml");
    let o = run(&[
        "stiffness",
        f.to_str().unwrap(),
        "--samples",
        "256",
        "--table",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("contact ratio") && out.contains("ISO 6336") && out.contains("f_n"),
        "{out}"
    );
    let t = MeshStiffnessTable::read_csv(&csv).unwrap();
    assert_eq!(t.len(), 256);
    assert_eq!(t.pairs(), 2);
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    let o = run(&[
        "stiffness",
        f.to_str().unwrap(),
        "--samples",
        "64",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    // No temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");
}

#[test]
fn set_overrides_and_explicit_centre_distance() {
    let f = pair_file("gp1.toml");
    let o = run(&[
        "stiffness",
        f.to_str().unwrap(),
        "--json",
        "--samples",
        "32",
        "--set",
        "pair.center_distance_mm=71.0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!((v["center_distance_mm"].as_f64().unwrap() - 71.0).abs() < 1e-9);
    // j_bn ≈ 2 Δa sin α_w = 2·0.0889 mm·sin 20.89° ≈ 63 µm.
    let j = v["backlash_um"].as_f64().unwrap();
    assert!(
        (j - 2.0 * 88.87 * 20.8936f64.to_radians().sin()).abs() < 1.0,
        "{j}"
    );
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("k.csv");
    let png = dir.path().join("k.png");
    let f = pair_file("gp1.toml");
    // The paper's a = 70 mm: tooth interference.
    let o = run(&[
        "stiffness",
        f.to_str().unwrap(),
        "--set",
        "pair.center_distance_mm=70",
        "--table",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("pair.center_distance_mm") && e.contains("tooth interference"),
        "{e}"
    );
    assert!(!csv.exists() && !png.exists());
    // Unknown field (deny_unknown_fields), bad plot extension, too few samples.
    let o = run(&[
        "stiffness",
        f.to_str().unwrap(),
        "--set",
        "pair.teeth_count=3",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = run(&[
        "stiffness",
        f.to_str().unwrap(),
        "--plot",
        dir.path().join("k.jpg").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains(".png or .svg"));
    let o = run(&[
        "stiffness",
        f.to_str().unwrap(),
        "--samples",
        "1",
        "--table",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--samples"));
    assert!(!csv.exists());
    // Missing file: an input error (exit 2), like every other bad input.
    let o = run(&["stiffness", dir.path().join("nope.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
