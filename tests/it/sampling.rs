//! Sampled designs (`method = "sobol" | "saltelli" | …`), `gearsweep stats` and
//! `gearsweep sensitivity`, end to end through the binary: the values in results.csv are the
//! design's (recomputed here from the library's design and the distributions' inverse CDFs),
//! each sample runs at every speed, shards merge to the unsharded bytes, and the statistics and
//! indices agree with independent computations from results.csv.

use super::common::{fixture, gearsweep, run_ok, sweep_cpu};
use gearsweep::sweep::sampling::{unit_design, Distribution, Method};
use std::collections::BTreeMap;
use std::path::Path;

/// results.csv as (header, rows of cells).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (h, rows)
}

fn col(h: &[String], name: &str) -> usize {
    h.iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no {name} in {h:?}"))
}

#[test]
fn sampled_values_are_the_designs_and_run_at_every_speed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    sweep_cpu(&fixture("sampled.toml"), &out, &[]);
    let (h, rows) = read_csv(&out.join("results.csv"));
    assert_eq!(rows.len(), 6 * 3, "6 samples × 3 speeds");
    // The design: keys in [sweep] order as the TOML reader gives them (backlash, load, teeth).
    let d = unit_design(Method::Sobol, 6, 3, 3).unwrap();
    let backlash = Distribution::Uniform { lo: 6.0, hi: 14.0 };
    let load = Distribution::Normal {
        mean: 30.0,
        sd: 8.0,
        min: Some(15.0),
        max: None,
    };
    let (sid, b, l, zp, sp) = (
        col(&h, "sample_id"),
        col(&h, "backlash_um"),
        col(&h, "load_n_per_mm"),
        col(&h, "pinion_teeth"),
        col(&h, "speed_ratio"),
    );
    let rj: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    let keys: Vec<&str> = rj["sweep"]["design"]["keys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["key"].as_str().unwrap())
        .collect();
    assert_eq!(rj["sweep"]["design"]["seed"], 3);
    assert_eq!(rj["sweep"]["design"]["method"], "sobol");
    let dim = |k: &str| keys.iter().position(|x| *x == k).unwrap();
    for (i, r) in rows.iter().enumerate() {
        let s: usize = r[sid].parse().unwrap();
        // Sample-major, speed fastest: each sample at every speed, speeds ascending.
        assert_eq!(s, i / 3);
        assert_eq!(r[sp].parse::<f64>().unwrap(), [0.6, 0.9, 1.2][i % 3]);
        let want_b = backlash.at(d.get(s, dim("backlash_um")));
        let want_l = load.at(d.get(s, dim("load_n_per_mm")));
        assert_eq!(
            r[b].parse::<f64>().unwrap(),
            want_b,
            "exact backlash of sample {s}"
        );
        assert_eq!(
            r[l].parse::<f64>().unwrap(),
            want_l,
            "exact load of sample {s}"
        );
        assert!(want_l >= 15.0 && (6.0..=14.0).contains(&want_b));
        let z = if d.get(s, dim("teeth")) < 0.5 {
            "18"
        } else {
            "19"
        };
        assert_eq!(r[zp], z);
    }
    // Both choices occur in 6 Sobol points.
    assert!(rows.iter().any(|r| r[zp] == "18") && rows.iter().any(|r| r[zp] == "19"));
}

#[test]
fn sampled_shards_merge_to_the_unsharded_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    sweep_cpu(&fixture("sampled.toml"), &whole, &[]);
    let mut shards = vec![];
    for k in 0..3 {
        let o = dir.path().join(format!("s{k}"));
        sweep_cpu(
            &fixture("sampled.toml"),
            &o,
            &["--shard", &format!("{k}/3")],
        );
        shards.push(o);
    }
    let merged = dir.path().join("merged");
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().map(|p| p.display().to_string()));
    args.extend(["--out".into(), merged.display().to_string()]);
    run_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(
        std::fs::read(whole.join("results.csv")).unwrap(),
        std::fs::read(merged.join("results.csv")).unwrap()
    );
}

#[test]
fn sampled_design_errors_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(fixture("sampled.toml")).unwrap();
    for (from, to, want) in [
        ("method = \"sobol\"\n", "", "sweep.backlash_um"),
        ("samples = 6\n", "", "sweep.samples"),
        ("seed = 3\n", "seed = -1\n", "sweep.seed"),
        ("method = \"sobol\"", "method = \"halton\"", "sweep.method"),
        ("{ nominal = 10, tol = 4 }", "{ nominal = 10 }", "tol"),
        (
            "speed_ratio = [0.6, 0.9, 1.2]",
            "speed_ratio = { uniform = [0.6, 1.2] }",
            "grid axis",
        ),
        (
            "{ normal = [30, 8], min = 15 }",
            "{ normal = [0, 30] }",
            "sweep.load_n_per_mm",
        ),
        (
            "teeth = { choice = [[18, 29], [19, 29]] }",
            "teeth = { uniform = [18, 19] }",
            "choice",
        ),
    ] {
        assert!(src.contains(from), "{from}");
        let f = dir.path().join("bad.toml");
        std::fs::write(&f, src.replacen(from, to, 1)).unwrap();
        let out = dir.path().join("out");
        let o = gearsweep(&[
            "sweep",
            f.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{to}: {err}");
        assert!(err.contains(want), "{to}: {err}");
        assert!(!out.join("results.csv").exists());
    }
}

#[test]
fn stats_match_an_independent_count_of_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    sweep_cpu(&fixture("sampled.toml"), &out, &[]);
    let (h, rows) = read_csv(&out.join("results.csv"));
    let (m, sp) = (col(&h, "dte_pp_um"), col(&h, "speed_ratio"));
    let vals: Vec<f64> = rows.iter().map(|r| r[m].parse().unwrap()).collect();
    let mut sorted = vals.clone();
    sorted.sort_by(f64::total_cmp);
    let x = sorted[sorted.len() / 2];
    let o = run_ok(&[
        "stats",
        out.to_str().unwrap(),
        "--metric",
        "dte_pp_um",
        "--exceed",
        &x.to_string(),
        "--by",
        "speed_ratio",
        "--json",
    ]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["n"], 18);
    assert_eq!(j["diverged"], 0);
    let mean = vals.iter().sum::<f64>() / 18.0;
    assert!((j["mean"].as_f64().unwrap() - mean).abs() < 1e-9 * mean.abs().max(1.0));
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    assert!(close(
        j["quantiles"]["p50"].as_f64().unwrap(),
        (sorted[8] + sorted[9]) / 2.0
    ));
    assert!(close(
        j["quantiles"]["p01"].as_f64().unwrap(),
        sorted[0] + 0.17 * (sorted[1] - sorted[0])
    ));
    let k = vals.iter().filter(|v| **v > x).count();
    assert_eq!(j["p_exceed"].as_f64().unwrap(), k as f64 / 18.0);
    // Wilson by its textbook form.
    let (n, p, z) = (18.0, k as f64 / 18.0, 1.959_963_984_540_054f64);
    let c = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let hw = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    let ci = j["p_exceed_ci"].as_array().unwrap();
    assert!((ci[0].as_f64().unwrap() - (c - hw)).abs() < 1e-12);
    assert!((ci[1].as_f64().unwrap() - (c + hw)).abs() < 1e-12);
    let by = j["by"].as_array().unwrap();
    assert_eq!(by.len(), 3);
    for e in by {
        let s = e["speed_ratio"].as_f64().unwrap();
        assert_eq!(e["n"], 6);
        let kk = rows
            .iter()
            .filter(|r| r[sp].parse::<f64>().unwrap() == s && r[m].parse::<f64>().unwrap() > x)
            .count();
        assert_eq!(e["p_exceed"].as_f64().unwrap(), kk as f64 / 6.0);
    }
    for f in ["stats_dte_pp_um.png", "stats_dte_pp_um.svg"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
    // A histogram without --by; a categorical metric and a sampled --by are refused.
    run_ok(&["stats", out.to_str().unwrap(), "--metric", "dynamic_factor"]);
    for (args, want) in [
        (vec!["--metric", "regime"], "categorical"),
        (
            vec!["--metric", "dte_pp_um", "--by", "backlash_um"],
            "sampled key",
        ),
        (vec!["--metric", "no_such"], "no such column"),
    ] {
        let mut a = vec!["stats", out.to_str().unwrap()];
        a.extend(args);
        let o = gearsweep(&a);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(want), "{a:?}");
    }
    // sensitivity needs a saltelli run.
    let o = gearsweep(&[
        "sensitivity",
        out.to_str().unwrap(),
        "--metric",
        "dte_pp_um",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("saltelli"));
}

/// Var(E[Y | X_i]) / Var(Y) on a full grid of bin midpoints.
fn brute_force_first_order(y: &BTreeMap<(u64, u64), f64>, which: usize) -> f64 {
    let all: Vec<f64> = y.values().copied().collect();
    let n = all.len() as f64;
    let m = all.iter().sum::<f64>() / n;
    let v = all.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    let mut cond: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
    for (k, x) in y {
        let key = if which == 0 { k.0 } else { k.1 };
        let e = cond.entry(key).or_default();
        e.0 += x;
        e.1 += 1;
    }
    let means: Vec<f64> = cond.values().map(|(s, c)| s / *c as f64).collect();
    means.iter().map(|c| (c - m).powi(2)).sum::<f64>() / means.len() as f64 / v
}

#[test]
fn saltelli_first_order_matches_brute_force_on_the_gear_model() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("saltelli");
    sweep_cpu(&fixture("saltelli_small.toml"), &out, &[]);
    let o = run_ok(&[
        "sensitivity",
        out.to_str().unwrap(),
        "--metric",
        "dte_pp_um",
        "--json",
    ]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["n_base"], 1024);
    assert!(out.join("sensitivity_dte_pp_um.png").is_file());
    // The same response on a 16 × 16 grid of bin midpoints.
    let mid = |lo: f64, hi: f64| -> Vec<String> {
        (0..16)
            .map(|i| format!("{}", lo + (i as f64 + 0.5) * (hi - lo) / 16.0))
            .collect()
    };
    let src = std::fs::read_to_string(fixture("saltelli_small.toml")).unwrap();
    let grid = src
        .replace("method = \"saltelli\"\nsamples = 1024\n", "")
        .replace(
            "{ uniform = [10, 50] }",
            &format!("[{}]", mid(10.0, 50.0).join(", ")),
        )
        .replace(
            "{ uniform = [0.5, 3.0] }",
            &format!("[{}]", mid(0.5, 3.0).join(", ")),
        );
    let f = dir.path().join("grid.toml");
    std::fs::write(&f, grid).unwrap();
    let gout = dir.path().join("grid");
    sweep_cpu(&f, &gout, &[]);
    let (h, rows) = read_csv(&gout.join("results.csv"));
    let (l, s, m) = (
        col(&h, "load_n_per_mm"),
        col(&h, "ste_amplitude_um"),
        col(&h, "dte_pp_um"),
    );
    let y: BTreeMap<(u64, u64), f64> = rows
        .iter()
        .map(|r| {
            (
                (
                    r[l].parse::<f64>().unwrap().to_bits(),
                    r[s].parse::<f64>().unwrap().to_bits(),
                ),
                r[m].parse().unwrap(),
            )
        })
        .collect();
    assert_eq!(y.len(), 256);
    for (i, key) in ["load_n_per_mm", "excitation.ste_amplitude_um"]
        .iter()
        .enumerate()
    {
        let want = brute_force_first_order(&y, i);
        let idx = &j["indices"][key];
        let (s1, lo, hi) = (
            idx["first"].as_f64().unwrap(),
            idx["first_ci"][0].as_f64().unwrap(),
            idx["first_ci"][1].as_f64().unwrap(),
        );
        assert!(
            lo <= want && want <= hi,
            "{key}: brute force {want}, saltelli {s1} [{lo}, {hi}]"
        );
        assert!(
            hi - lo < 0.45,
            "{key}: interval [{lo}, {hi}] too wide to test anything"
        );
        let st = idx["total"].as_f64().unwrap();
        assert!(st + 0.05 >= s1, "{key}: total {st} below first {s1}");
    }
}

/// The quickstart map (GP1, speed × backlash, regime) with a shorter schedule (the comparison
/// is refined vs full at the same schedule): refined from 25 × 13 by 2 levels to 97 × 49.
fn quickstart_refined(dir: &Path, refine: bool) -> String {
    let src = format!(
        "pair = \"{}\"\n[dynamics]\nnatural_frequency_hz = 4419.0\ndamping_ratio = 0.12\n[operating]\nload_n_per_mm = 10.0\n\
         [integration]\nsteps_per_mesh = 64\ntransient_mesh_cycles = 40\nrecord_mesh_cycles = 10\n[sweep]\n{}\n{}\n{}",
        super::common::repo("sweeps/pairs/gp1.toml").display(),
        if refine { "speed_ratio = { from = 0.3, to = 1.5, steps = 25 }" } else { "speed_ratio = { from = 0.3, to = 1.5, steps = 97 }" },
        if refine { "backlash_um = { from = 0.05, to = 50, steps = 13, scale = \"log\" }" } else { "backlash_um = { from = 0.05, to = 50, steps = 49, scale = \"log\" }" },
        if refine { "[sweep.refine]\naxes = [\"speed_ratio\", \"backlash_um\"]\non = \"regime\"\nlevels = 2\n" } else { "" },
    );
    let f = dir.join(if refine { "refined.toml" } else { "full.toml" });
    std::fs::write(&f, src).unwrap();
    f.display().to_string()
}

#[test]
fn refined_regime_map_agrees_with_the_full_fine_grid() {
    let dir = tempfile::tempdir().unwrap();
    let (rf, ff) = (
        quickstart_refined(dir.path(), true),
        quickstart_refined(dir.path(), false),
    );
    let (ro, fo) = (dir.path().join("refined"), dir.path().join("full"));
    sweep_cpu(Path::new(&rf), &ro, &[]);
    sweep_cpu(Path::new(&ff), &fo, &[]);
    let (fh, full) = read_csv(&fo.join("results.csv"));
    let (rh, fine) = read_csv(&ro.join("results_fine.csv"));
    let (_, run) = read_csv(&ro.join("results.csv"));
    assert_eq!(full.len(), 97 * 49);
    assert_eq!(fine.len(), full.len(), "the finest grid's shape");
    assert!(rh.contains(&"refine_level".to_string()));
    let key = |h: &[String], r: &[String]| -> (String, String) {
        (
            r[col(h, "speed_ratio")].clone(),
            r[col(h, "backlash_um")].clone(),
        )
    };
    let want: BTreeMap<(String, String), String> = full
        .iter()
        .map(|r| (key(&fh, r), r[col(&fh, "regime")].clone()))
        .collect();
    let mut agree = 0;
    for r in &fine {
        let w = want
            .get(&key(&rh, r))
            .expect("a fine point of the full grid");
        agree += (*w == r[col(&rh, "regime")]) as usize;
    }
    let frac = agree as f64 / full.len() as f64;
    assert!(
        run.len() * 4 <= full.len(),
        "{} points run of {}",
        run.len(),
        full.len()
    );
    assert!(
        frac >= 0.98,
        "agreement {frac} with {} of {} points",
        run.len(),
        full.len()
    );
    // The evaluated points are the full grid's points, row for row.
    let full_by_id: BTreeMap<&str, &Vec<String>> =
        full.iter().map(|r| (r[0].as_str(), r)).collect();
    for r in &run {
        assert_eq!(
            &r[..r.len() - 1],
            &full_by_id[r[0].as_str()][..],
            "point {}",
            r[0]
        );
    }
    eprintln!(
        "refined: {} of {} points, agreement {frac}",
        run.len(),
        full.len()
    );
    // Refusals: the continuation axis, shards.
    let bad = std::fs::read_to_string(&rf)
        .unwrap()
        .replace("[sweep]\n", "[sweep]\ncontinuation = \"up\"\n");
    let bf = dir.path().join("bad.toml");
    std::fs::write(&bf, bad).unwrap();
    let o = gearsweep(&[
        "sweep",
        bf.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("continuation axis"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = gearsweep(&[
        "sweep",
        &rf,
        "--backend",
        "cpu",
        "--shard",
        "0/2",
        "--out",
        dir.path().join("y").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}
