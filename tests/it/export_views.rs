//! Issue 11, the views half: poincare.csv (chunked, resumable, merged), bifurcation diagrams,
//! frequency-response curves with up/down branches and ISO K_v, and reductions in maps and
//! curves.

use crate::common::{gearsweep, repo};
use std::collections::BTreeMap;
use std::path::Path;

fn ok(o: &std::process::Output) {
    assert!(
        o.status.success(),
        "status {:?}\nstdout {}\nstderr {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The period-2 case of docs/model.md, short: Ω = 1.80…1.95 in 4 steps, up and down, one line
/// per chunk (two chunks).
fn period2_sweep(dir: &Path) -> std::path::PathBuf {
    let pair = repo("sweeps/pairs/gp1.toml");
    let text = format!(
        "pair = {pair:?}\n[stiffness]\nmodel = \"constant\"\nmean_n_per_um = 216.4\n\
         [dynamics]\nnatural_frequency_hz = 4419.0\ndamping_ratio = 0.02\n\
         [operating]\nload_n_per_mm = 18.033333333333333\nbacklash_um = 2.0\n\
         [excitation]\nste_amplitude_um = 1.2\n\
         [integration]\nsteps_per_mesh = 128\ntransient_mesh_cycles = 400\nrecord_mesh_cycles = 16\npoincare_samples = 8\n\
         [sweep]\nspeed_ratio = [1.8, 1.85, 1.9, 1.95]\ncontinuation = \"both\"\nchunk_lanes = 1\n\
         [[output.bifurcation]]\nx = \"speed_ratio\"\nname = \"bif\"\n\
         [[output.curve]]\nx = \"speed_ratio\"\nmetric = \"dte_pp_um\"\nname = \"pp\"\n"
    );
    let p = dir.join("p2.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut a = vec![
        "sweep",
        file.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(extra);
    gearsweep(&a)
}

/// CSV as header + rows of strings.
fn csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

fn col(h: &[String], name: &str) -> usize {
    h.iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {h:?}"))
}

#[test]
fn poincare_csv_is_resumable_merged_and_drawn() {
    let d = tempfile::tempdir().unwrap();
    let file = period2_sweep(d.path());
    let whole = d.path().join("whole");
    ok(&sweep(&file, &whole, &[]));
    let (h, rows) = csv(&whole.join("poincare.csv"));
    assert_eq!(h, ["point_id", "direction", "sample", "dte_um"]);
    // 4 points × 2 directions × 8 samples (all converge).
    assert_eq!(rows.len(), 64);
    // Ω = 1.9 (point 2), up branch: period 2, the samples alternate between two values.
    let s: Vec<f64> = rows
        .iter()
        .filter(|r| r[0] == "2" && r[1] == "up")
        .map(|r| r[3].parse().unwrap())
        .collect();
    assert_eq!(s.len(), 8);
    assert!((s[0] - s[1]).abs() > 0.1, "two distinct values {s:?}");
    for i in 0..6 {
        assert!(
            (s[i] - s[i + 2]).abs() < 1e-3 * (s[0] - s[1]).abs(),
            "alternates {s:?}"
        );
    }
    // The results row of point 2 up says period 2.
    let (rh, rr) = csv(&whole.join("results.csv"));
    let r2 = rr.iter().find(|r| r[0] == "2" && r[1] == "up").unwrap();
    assert_eq!(r2[col(&rh, "period")], "2");

    // Interrupted after one chunk, then resumed: byte-identical.
    let cut = d.path().join("cut");
    let o = sweep(&file, &cut, &["--stop-after-chunks", "1"]);
    assert!(!o.status.success());
    let chunks: Vec<String> = std::fs::read_dir(cut.join("poincare-chunks"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        chunks.iter().any(|c| c.starts_with("poincare-units-")),
        "{chunks:?}"
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(cut.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["done"][0]["poincare_sha256"].as_str().unwrap().len(), 64);
    ok(&sweep(&file, &cut, &["--resume"]));
    for f in [
        "poincare.csv",
        "results.csv",
        "curves/bif.csv",
        "curves/pp.csv",
    ] {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(cut.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
    assert!(
        !cut.join("poincare-chunks").exists(),
        "removed once complete"
    );

    // A changed poincare chunk is not reused.
    let cut2 = d.path().join("cut2");
    assert!(!sweep(&file, &cut2, &["--stop-after-chunks", "1"])
        .status
        .success());
    let pc = std::fs::read_dir(cut2.join("poincare-chunks"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("poincare-")
        })
        .unwrap();
    let t = std::fs::read_to_string(&pc).unwrap();
    std::fs::write(&pc, t.replacen(",0,", ",0,9", 1)).unwrap();
    let r = sweep(&file, &cut2, &["--resume"]);
    ok(&r);
    assert!(String::from_utf8_lossy(&r.stderr).contains("Poincaré chunk"));
    assert_eq!(
        std::fs::read(whole.join("poincare.csv")).unwrap(),
        std::fs::read(cut2.join("poincare.csv")).unwrap()
    );

    // Two shards merged: the same poincare.csv.
    let (s0, s1, merged) = (d.path().join("s0"), d.path().join("s1"), d.path().join("m"));
    ok(&sweep(&file, &s0, &["--shard", "0/2"]));
    ok(&sweep(&file, &s1, &["--shard", "1/2"]));
    ok(&gearsweep(&[
        "merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]));
    assert_eq!(
        std::fs::read(whole.join("poincare.csv")).unwrap(),
        std::fs::read(merged.join("poincare.csv")).unwrap()
    );
    assert!(merged.join("curves/bif.png").is_file());

    // The bifurcation CSV: one row per sample with the point's speed ratio, both branches.
    let (bh, br) = csv(&whole.join("curves/bif.csv"));
    assert_eq!(bh, ["speed_ratio", "direction", "sample", "dte_um"]);
    assert_eq!(br.len(), 64);
    let at19: Vec<&Vec<String>> = br
        .iter()
        .filter(|r| r[0] == "1.9" && r[1] == "up")
        .collect();
    assert_eq!(at19.len(), 8);
    assert_eq!(at19[0][3].parse::<f64>().unwrap(), s[0]);
    assert!(br.iter().any(|r| r[1] == "down"));
    // The command re-draws it, filtered.
    let out = d.path().join("b.csv");
    ok(&gearsweep(&[
        "bifurcation",
        whole.to_str().unwrap(),
        "--x",
        "speed_ratio",
        "--where",
        "direction=down",
        "--out",
        out.to_str().unwrap(),
    ]));
    let (_, b2) = csv(&out);
    assert_eq!(b2.len(), 32);
    assert!(b2.iter().all(|r| r[1] == "down"));
    let png = d.path().join("b.png");
    ok(&gearsweep(&[
        "bifurcation",
        whole.to_str().unwrap(),
        "--x",
        "speed_ratio",
        "--out",
        png.to_str().unwrap(),
    ]));
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

/// A small frequency-response sweep with ISO K_v: GP1 constant stiffness (the hysteresis case).
fn response_sweep(dir: &Path, extra_axis: &str) -> std::path::PathBuf {
    let pair = repo("sweeps/pairs/gp1.toml");
    let text = format!(
        "pair = {pair:?}\n[stiffness]\nmodel = \"constant\"\nmean_n_per_um = 216.4\n\
         [dynamics]\nnatural_frequency_hz = 4419.0\ndamping_ratio = 0.03\n\
         [operating]\nload_n_per_mm = 10.0\nbacklash_um = 20.0\n\
         [excitation]\nste_amplitude_um = 0.3\n[iso6336]\naccuracy_grade = 6\n\
         [integration]\nsteps_per_mesh = 64\ntransient_mesh_cycles = 60\nrecord_mesh_cycles = 20\n\
         [sweep]\nspeed_ratio = {{ from = 0.5, to = 1.1, steps = 13 }}\n{extra_axis}continuation = \"both\"\n\
         [[output.curve]]\nx = \"speed_ratio\"\nmetric = \"dynamic_factor\"\nname = \"df\"\n"
    );
    let p = dir.join("fr.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn curves_have_both_branches_and_iso_beside_the_dynamic_factor() {
    let d = tempfile::tempdir().unwrap();
    let file = response_sweep(d.path(), "");
    let out = d.path().join("run");
    ok(&sweep(&file, &out, &[]));
    let (ch, cr) = csv(&out.join("curves/df.csv"));
    assert_eq!(
        ch,
        ["direction", "speed_ratio", "dynamic_factor", "kv_iso6336"]
    );
    assert_eq!(cr.len(), 26);
    // Each curve point is the results row of that direction and speed.
    let (rh, rr) = csv(&out.join("results.csv"));
    let (dc, xc, mc, kc) = (
        col(&rh, "direction"),
        col(&rh, "speed_ratio"),
        col(&rh, "dynamic_factor"),
        col(&rh, "kv_iso6336"),
    );
    for c in &cr {
        let r = rr.iter().find(|r| r[dc] == c[0] && r[xc] == c[1]).unwrap();
        assert_eq!(r[mc], c[2]);
        assert_eq!(r[kc], c[3]);
        assert!(c[3].parse::<f64>().unwrap() >= 1.0);
    }
    assert_eq!(cr.iter().filter(|c| c[0] == "up").count(), 13);
    assert_eq!(cr.iter().filter(|c| c[0] == "down").count(), 13);
    // The SVG has the ISO line's legend beside the simulated branches.
    let svg = std::fs::read_to_string(out.join("curves/df.svg")).unwrap();
    assert!(svg.contains("ISO 6336-1 K_v"), "no ISO legend");
    assert!(svg.contains(", up") && svg.contains(", down"));
    // The command: rpm axis, csv.
    let c = d.path().join("c.csv");
    ok(&gearsweep(&[
        "curve",
        out.join("results.csv").to_str().unwrap(),
        "--x",
        "speed_ratio",
        "--speed-axis",
        "rpm",
        "--metric",
        "dte_pp_um",
        "--where",
        "direction=up",
        "--out",
        c.to_str().unwrap(),
    ]));
    let (h2, r2) = csv(&c);
    assert_eq!(h2, ["direction", "pinion_speed_rpm", "dte_pp_um"]);
    assert_eq!(r2.len(), 13);
}

#[test]
fn reductions_in_curves_and_maps_equal_the_grid_reduction() {
    let d = tempfile::tempdir().unwrap();
    let file = response_sweep(
        d.path(),
        "backlash_um = [5, 20]\nload_n_per_mm = [5, 10, 20]\n",
    );
    let out = d.path().join("run");
    // The [[output.curve]] without reduce fails: backlash and load vary at one point.
    let o = sweep(&file, &out, &[]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("reduce") && e.contains("backlash_um"), "{e}");
    // Refused at plan time, so nothing was integrated: the same grid without the curve.
    assert!(!out.join("results.csv").exists());
    let text = std::fs::read_to_string(&file).unwrap();
    let cut = text.find("[[output.curve]]").unwrap();
    std::fs::write(&file, &text[..cut]).unwrap();
    ok(&sweep(&file, &out, &[]));
    let results = out.join("results.csv");
    let (rh, rr) = csv(&results);
    let (dc, xc, bc, lc, mc) = (
        col(&rh, "direction"),
        col(&rh, "speed_ratio"),
        col(&rh, "backlash_um"),
        col(&rh, "load_n_per_mm"),
        col(&rh, "dynamic_factor"),
    );
    let num = |s: &str| s.parse::<f64>().unwrap();
    // Curve: reduce over backlash × load at each (direction, speed).
    for (red, f) in [
        (
            "max",
            (|v: &[f64]| v.iter().cloned().fold(f64::MIN, f64::max)) as fn(&[f64]) -> f64,
        ),
        ("min", |v: &[f64]| {
            v.iter().cloned().fold(f64::MAX, f64::min)
        }),
        ("mean", |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64),
    ] {
        let c = d.path().join(format!("c_{red}.csv"));
        ok(&gearsweep(&[
            "curve",
            results.to_str().unwrap(),
            "--x",
            "speed_ratio",
            "--metric",
            "dynamic_factor",
            "--reduce",
            red,
            "--out",
            c.to_str().unwrap(),
        ]));
        let (_, cr) = csv(&c);
        assert_eq!(cr.len(), 26);
        for row in &cr {
            let v: Vec<f64> = rr
                .iter()
                .filter(|r| r[dc] == row[0] && r[xc] == row[1])
                .map(|r| num(&r[mc]))
                .collect();
            assert_eq!(v.len(), 6);
            let want = f(&v);
            assert!(
                (num(&row[2]) - want).abs() <= 1e-12 * want.abs(),
                "{red}: {row:?} vs {want}"
            );
        }
    }
    // Map: worst dynamic factor over speed (and direction) per backlash × load.
    let m = d.path().join("m.csv");
    ok(&gearsweep(&[
        "map",
        results.to_str().unwrap(),
        "--x",
        "backlash_um",
        "--y",
        "load_n_per_mm",
        "--metric",
        "dynamic_factor",
        "--reduce",
        "max",
        "--out",
        m.to_str().unwrap(),
    ]));
    let (mh, mr) = csv(&m);
    let mut want: BTreeMap<(String, String), f64> = BTreeMap::new();
    for r in &rr {
        let e = want
            .entry((r[bc].clone(), r[lc].clone()))
            .or_insert(f64::MIN);
        *e = e.max(num(&r[mc]));
    }
    assert_eq!(mr.len(), 3);
    for row in &mr {
        for (j, b) in mh.iter().enumerate().skip(1) {
            let w = want[&(b.clone(), row[0].clone())];
            assert_eq!(num(&row[j]), w, "cell backlash {b} load {}", row[0]);
        }
    }
    // The title says what was reduced over.
    let svg = d.path().join("m.svg");
    ok(&gearsweep(&[
        "map",
        results.to_str().unwrap(),
        "--x",
        "backlash_um",
        "--y",
        "load_n_per_mm",
        "--metric",
        "dynamic_factor",
        "--reduce",
        "max",
        "--out",
        svg.to_str().unwrap(),
    ]));
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.contains("max over"), "title names the reduction");
    // Without --reduce the map still refuses the cells.
    assert!(!gearsweep(&[
        "map",
        results.to_str().unwrap(),
        "--x",
        "backlash_um",
        "--y",
        "load_n_per_mm",
        "--metric",
        "dynamic_factor",
        "--out",
        m.to_str().unwrap(),
    ])
    .status
    .success());
}
