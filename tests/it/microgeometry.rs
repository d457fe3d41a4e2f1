//! Profile modifications: the relief gaps, the loaded-TE solver against exact tables, the
//! stiffness command's LTE outputs, per-pair continuity of tables across φ = 1 → 0, the
//! quasi-static limit of the dynamics on both engines, and relief as a sweep axis.

use gearsweep::model::{CaseFile, NodeTable, PairModel};
use gearsweep::stiffness::modification::Relief;
use gearsweep::stiffness::{LoadedTe, ReliefProfile, MAX_PAIRS};
use std::collections::HashMap;
use std::path::Path;

use super::common::{gearsweep as run, repo};

const GP1: &str = r#"
[pair]
teeth = [18, 29]
module_mm = 3.0
profile_shift = [0.8, -0.66]
pressure_angle_deg = 20.0
face_width_mm = 12.0
"#;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// A constant per-pair stiffness k = 1 (as 1e6 N/m, so x is in "µm" = W/k), ε_α = 1.6, p_b = 1,
/// both tips relieved by C = 1 over `length`.
fn constant_k_pp(load: f64, length: f64, amount: f64) -> f64 {
    let relief = Relief {
        amount_um: amount,
        length_m: length,
        exponent: 1,
    };
    let profile = ReliefProfile {
        tip: [relief; 2],
        root: [Relief {
            amount_um: 0.0,
            length_m: 0.0,
            exponent: 1,
        }; 2],
        path_length_m: 1.6,
        base_pitch_m: 1.0,
    };
    let k = |phase: f64| -> [f64; MAX_PAIRS] {
        let p = phase.rem_euclid(1.0);
        [1e6, if p < 0.6 { 1e6 } else { 0.0 }, 0.0]
    };
    let e = |phase: f64| profile.slot_gaps_um(phase);
    LoadedTe::solve(&k, &e, load, 4000, 1.6).summary().pp
}

#[test]
fn long_and_short_relief_match_the_exact_constant_stiffness_tables() {
    let loads = [0.0, 0.25, 0.5, 1.0, 1.5, 2.0];
    let long = [0.5, 0.375, 0.25, 0.0, 0.25, 0.5];
    let plain = [0.0, 0.125, 0.25, 0.5, 0.75, 1.0];
    for i in 0..loads.len() {
        let w = loads[i];
        let pl = constant_k_pp(w, 0.6, 1.0);
        let ps = constant_k_pp(w, 0.3, 1.0);
        let pu = constant_k_pp(w, 0.6, 0.0);
        assert!((pl - long[i]).abs() < 1e-9, "long W={w}: {pl}");
        assert!((ps - plain[i]).abs() < 1e-9, "short W={w}: {ps}");
        assert!((pu - plain[i]).abs() < 1e-9, "unmodified W={w}: {pu}");
    }
}

#[test]
fn zero_relief_lte_is_the_load_over_the_mesh_stiffness_at_every_sample() {
    let dir = tempfile::tempdir().unwrap();
    for extra in [
        "",
        "[modification]\ntip_relief_um = 0\nroot_relief_um = [0, 0]\n",
    ] {
        let f = write(dir.path(), "p.toml", &format!("{GP1}{extra}"));
        let pair = PairModel::from_case(&CaseFile::load(&f, &[]).unwrap()).unwrap();
        let lte = pair.loaded_te(250.0, 1024).unwrap();
        let k = pair.stiffness_cycle(1024).unwrap();
        let force = 250.0 * 12.0;
        let mut worst = 0.0f64;
        for (i, kt) in k.total().enumerate() {
            let exact = force / kt * 1e6;
            worst = worst.max((lte.lte_um[i] - exact).abs() / exact);
        }
        assert!(worst <= 1e-9, "{extra:?}: worst relative error {worst:e}");
        assert!((lte.effective_contact_ratio() - pair.geometry.contact_ratio).abs() < 2.0 / 1024.0);
    }
}

#[test]
fn stiffness_load_reports_the_lte_table_columns_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "p.toml",
        &format!("{GP1}[modification]\ntip_relief_um = 26\ntip_relief_length_mm = \"long\"\n"),
    );
    let (table, plot) = (dir.path().join("k.csv"), dir.path().join("k.svg"));
    let v = json(&[
        "stiffness",
        f.to_str().unwrap(),
        "--json",
        "--load",
        "200",
        "--table",
        table.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    let lte = &v["loaded_transmission_error_um"];
    let (mean, min, max, pp) = (
        lte["mean"].as_f64().unwrap(),
        lte["min"].as_f64().unwrap(),
        lte["max"].as_f64().unwrap(),
        lte["pp"].as_f64().unwrap(),
    );
    assert!(min < mean && mean < max && (pp - (max - min)).abs() < 1e-9);
    // The relief lets the pair at the ends carry less: the loaded contact is shorter than ε_α.
    let eff = v["effective_contact_ratio"].as_f64().unwrap();
    assert!(
        eff > 1.0 && eff < v["contact_ratio"].as_f64().unwrap() - 0.02,
        "{eff}"
    );
    assert_eq!(v["loaded_transmission_error_continuous"], true);
    let text = std::fs::read_to_string(&table).unwrap();
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for c in ["pair1_gap_um", "pair2_gap_um", "pair3_gap_um", "lte_um"] {
        assert!(head.contains(&c), "{head:?}");
    }
    // At phase 0 pair 1 enters at A: the wheel's full tip relief.
    let row0: Vec<f64> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap_or(f64::NAN))
        .collect();
    let gi = head.iter().position(|c| *c == "pair1_gap_um").unwrap();
    assert!((row0[gi] - 26.0).abs() < 1e-6, "{}", row0[gi]);
    let li = head.iter().position(|c| *c == "lte_um").unwrap();
    assert!((row0[li] - min).abs() < 1e-3 * pp || row0[li] >= min);
    // The table stays readable as a stiffness table.
    gearsweep::stiffness::MeshStiffnessTable::read_csv(&table).unwrap();
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.contains("Loaded TE at 200 N/mm"),
        "the LTE panel is drawn"
    );
}

#[test]
fn impossible_modifications_are_rejected_with_the_rule_named() {
    let dir = tempfile::tempdir().unwrap();
    for (body, rule) in [
        ("tip_relief_um = [-1, 0]", "must be a finite number >= 0"),
        (
            "tip_relief_um = 10\ntip_relief_length_mm = 0",
            "must be a finite number > 0",
        ),
        (
            "tip_relief_um = 10\ntip_relief_length_mm = [1, 40]",
            "must not be longer than the path of contact",
        ),
        ("root_relief_um = -3", "root_relief_um[0]"),
        (
            "tip_relief = 3",
            "`modification.tip_relief` = 3: unknown key",
        ),
    ] {
        let f = write(
            dir.path(),
            "p.toml",
            &format!("{GP1}[modification]\n{body}\n"),
        );
        let o = run(&["stiffness", f.to_str().unwrap(), "--load", "100"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{body}: {err}");
        assert!(err.contains(rule), "{body}: {err}");
    }
}

/// Per-pair values that differ sharply at the cycle ends: the slot-0 pair ends the cycle at 5
/// where it is slot 1 at phase 0; the new slot-0 pair starts at 0.
#[test]
fn per_pair_tables_are_continuous_across_the_cycle_end() {
    let dir = tempfile::tempdir().unwrap();
    let mut ste = String::from("mesh_phase,pair1_um,pair2_um\n");
    let n = 16;
    for i in 0..n {
        let p = i as f64 / n as f64;
        // Slot 0: 5·φ (0 at A, 5 at the end of the cycle); slot 1 (the same pair one cycle
        // on): 5 + φ.
        ste.push_str(&format!("{p},{},{}\n", 5.0 * p, 5.0 + p));
    }
    write(dir.path(), "ste.csv", &ste);
    let mut kt = String::from("mesh_phase,pair1_n_per_um,pair2_n_per_um\n");
    for i in 0..n {
        let p = i as f64 / n as f64;
        // Slot 0 rises 100 → 300 over the cycle; slot 1 (the same pair one cycle on) is 300
        // until it leaves at φ = 0.4.
        let k1 = if p < 0.4 { 300.0 } else { 0.0 };
        kt.push_str(&format!("{p},{},{k1}\n", 100.0 + 200.0 * p));
    }
    write(dir.path(), "k.csv", &kt);
    let f = write(
        dir.path(),
        "case.toml",
        &format!(
            "{GP1}[stiffness]\nmodel = \"table\"\ntable = \"k.csv\"\n[excitation]\nste_table = \"ste.csv\"\n"
        ),
    );
    let pair = PairModel::from_case(&CaseFile::load(&f, &[]).unwrap()).unwrap();
    // Within the last interval slot 0 runs on into the same pair's phase-0 value (slot 1).
    let near_end = 1.0 - 0.25 / n as f64;
    let g = pair.slot_gaps_um(near_end);
    let expect = -(5.0 * (n - 1) as f64 / n as f64 * 0.25 + 5.0 * 0.75);
    assert!((g[0] - expect).abs() < 1e-12, "gap {} vs {expect}", g[0]);
    let k = pair.slot_stiffness_fn().unwrap()(near_end);
    let expect_k = (100.0 + 200.0 * (n - 1) as f64 / n as f64) * 0.25 + 300.0 * 0.75;
    assert!((k[0] * 1e-6 - expect_k).abs() < 1e-9, "{k:?}");
    assert!(
        k[1] == 0.0,
        "slot 1 must not ramp into the next pair: {k:?}"
    );
    // Node 0 of the dynamics table: κ_j belongs to the pair whose gap e_j(0) it holds.
    let t = NodeTable::build_per_pair(
        8,
        1.0,
        &|p: f64| {
            let p = p.rem_euclid(1.0);
            [1.0 + p, if p < 0.4 { 2.0 + p } else { 0.0 }, 0.0]
        },
        &|_| [0.0; MAX_PAIRS],
    );
    // Cell of node 0 is [-1/32, 1/32]: slot 0 is out of contact before φ = 0 (half the cell),
    // slot 1 is the old slot-0 pair (≈ 2) then itself (≈ 2).
    assert!(
        (t.data[0] - 0.5 * (1.0 + 1.0 / 64.0)).abs() < 1e-9,
        "{}",
        t.data[0]
    );
    assert!((t.data[1] - 2.0).abs() < 1e-9, "{}", t.data[1]);
    let old = NodeTable::build(
        8,
        1.0,
        &|p: f64| {
            let p = p.rem_euclid(1.0);
            [1.0 + p, if p < 0.4 { 2.0 + p } else { 0.0 }, 0.0]
        },
        &|_| [0.0; MAX_PAIRS],
    );
    assert!(
        (old.data[0] + old.data[1] - t.data[0] - t.data[1]).abs() < 1e-9,
        "same total stiffness"
    );
}

fn quasi_static_case(dir: &Path, relief: f64, load: f64) -> std::path::PathBuf {
    write(
        dir,
        &format!("q{relief}_{load}.toml"),
        &format!(
            "{GP1}[modification]\ntip_relief_um = {relief}\ntip_relief_length_mm = \"long\"\n\
             [dynamics]\ndamping_ratio = 0.12\n[operating]\nspeed_ratio = 0.05\n\
             load_n_per_mm = {load}\nbacklash_um = 20\n"
        ),
    )
}

fn lte_of(case: &Path, load: f64) -> serde_json::Value {
    json(&[
        "stiffness",
        case.to_str().unwrap(),
        "--json",
        "--load",
        &load.to_string(),
    ])
}

fn dte_pp(case: &Path, backend: &str) -> f64 {
    json(&[
        "simulate",
        case.to_str().unwrap(),
        "--json",
        "--backend",
        backend,
    ])["dte_pp_um"]
        .as_f64()
        .unwrap()
}

#[test]
fn quasi_static_dte_follows_the_lte_of_a_relieved_pair_on_both_engines() {
    let dir = tempfile::tempdir().unwrap();
    let case = quasi_static_case(dir.path(), 26.0, 200.0);
    let lte = lte_of(&case, 200.0);
    assert_eq!(lte["loaded_transmission_error_continuous"], true);
    let pp = lte["loaded_transmission_error_um"]["pp"].as_f64().unwrap();
    let mut backends = vec!["cpu"];
    if super::common::have_gpu() {
        backends.push("gpu");
    }
    for b in backends {
        let d = dte_pp(&case, b);
        assert!(
            (d - pp).abs() <= 0.03 * pp,
            "{b}: DTE pp {d} vs LTE pp {pp}"
        );
    }
}

#[test]
fn a_relief_smaller_than_the_tip_deflection_makes_the_lte_jump_and_the_mesh_ring() {
    let dir = tempfile::tempdir().unwrap();
    let case = quasi_static_case(dir.path(), 5.0, 300.0);
    let lte = lte_of(&case, 300.0);
    assert_eq!(lte["loaded_transmission_error_continuous"], false);
    let pp = lte["loaded_transmission_error_um"]["pp"].as_f64().unwrap();
    let d = dte_pp(&case, "cpu");
    // The step in load at E excites the mesh mode; its ringing adds to the quasi-static pp.
    assert!(d > 1.5 * pp, "DTE pp {d} vs LTE pp {pp}");
}

#[test]
fn zero_relief_dynamics_are_bit_identical_to_no_modification() {
    let dir = tempfile::tempdir().unwrap();
    let body = "[operating]\nspeed_ratio = 0.9\nload_n_per_mm = 50\nbacklash_um = 5\n\
                [excitation]\nste_amplitude_um = 1\n";
    let a = write(dir.path(), "a.toml", &format!("{GP1}{body}"));
    let b = write(
        dir.path(),
        "b.toml",
        &format!(
            "{GP1}{body}[modification]\ntip_relief_um = 0\ntip_relief_length_mm = \"short\"\n"
        ),
    );
    let (x, y) = (
        json(&[
            "simulate",
            a.to_str().unwrap(),
            "--json",
            "--backend",
            "cpu",
        ]),
        json(&[
            "simulate",
            b.to_str().unwrap(),
            "--json",
            "--backend",
            "cpu",
        ]),
    );
    for k in ["dte_pp_um", "dte_mean_um", "dte_rms_um", "dynamic_factor"] {
        assert_eq!(x[k], y[k], "{k}");
    }
}

fn relief_sweep(dir: &Path) -> std::path::PathBuf {
    write(
        dir,
        "gp1.toml",
        &format!("{GP1}[modification]\ntip_relief_length_mm = [3.0, 3.0]\n"),
    );
    write(
        dir,
        "sweep.toml",
        r#"pair = "gp1.toml"
[dynamics]
damping_ratio = 0.12
[operating]
load_n_per_mm = 200
backlash_um = 20
[integration]
steps_per_mesh = 64
transient_mesh_cycles = 60
record_mesh_cycles = 20
[sweep]
tip_relief_um = [0, 12, 24]
"pair.tip_relief_length_mm[1]" = [2.0, 3.0]
speed_ratio = { from = 0.6, to = 1.2, steps = 7 }
"#,
    )
}

fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    r.records()
        .map(|x| {
            let x = x.unwrap();
            h.iter()
                .zip(x.iter())
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect()
        })
        .collect()
}

#[test]
fn relief_axes_give_one_table_per_profile_and_the_static_te_columns() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = relief_sweep(dir.path());
    let out = dir.path().join("cpu");
    let o = run(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // 3 amounts × 2 wheel lengths; amount 0 makes both lengths the same table: 5 tables.
    assert!(err.contains("5 pair table(s)"), "{err}");
    let r = rows(&out.join("results.csv"));
    assert_eq!(r.len(), 42);
    for c in [
        "tip_relief_um",
        "wheel_tip_relief_length_mm",
        "static_te_pp_um",
        "static_te_mean_um",
    ] {
        assert!(r[0].contains_key(c), "{c}");
    }
    // The column equals the stiffness command's LTE for the same profile and load.
    let row = r
        .iter()
        .find(|x| x["tip_relief_um"] == "24" && x["wheel_tip_relief_length_mm"] == "2")
        .unwrap();
    let f = write(
        dir.path(),
        "one.toml",
        &format!("{GP1}[modification]\ntip_relief_um = 24\ntip_relief_length_mm = [3.0, 2.0]\n"),
    );
    let lte = lte_of(&f, 200.0);
    let pp: f64 = row["static_te_pp_um"].parse().unwrap();
    let want = lte["loaded_transmission_error_um"]["pp"].as_f64().unwrap();
    assert!((pp - want).abs() <= 1e-9 * want.max(1.0), "{pp} vs {want}");
    // Relief changes the static TE (and so the response).
    let pp0: f64 = r[0]["static_te_pp_um"].parse().unwrap();
    assert!((pp0 - pp).abs() > 0.5, "{pp0} {pp}");
}

#[test]
fn relief_by_speed_sweep_gpu_matches_cpu() {
    if !super::common::have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let sweep = relief_sweep(dir.path());
    let mut res = vec![];
    for b in ["cpu", "gpu"] {
        let out = dir.path().join(b);
        let o = run(&[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            b,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        res.push(rows(&out.join("results.csv")));
    }
    let (rc, rg) = (&res[0], &res[1]);
    assert_eq!(rc.len(), rg.len());
    let (mut mismatch, mut compared) = (0, 0);
    for (a, b) in rc.iter().zip(rg) {
        assert_eq!(a["point_id"], b["point_id"]);
        assert_eq!(a["static_te_pp_um"], b["static_te_pp_um"]);
        if a["regime"] != b["regime"] {
            mismatch += 1;
            continue;
        }
        if a["period"] == "0" {
            continue;
        }
        compared += 1;
        let f = |r: &HashMap<String, String>, c: &str| r[c].parse::<f64>().unwrap();
        let scale = f(a, "dte_pp_um").max(f(a, "dte_mean_um").abs()).max(1e-3);
        for col in ["dte_mean_um", "dte_pp_um", "dte_rms_um", "dte_max_um"] {
            let (x, y) = (f(a, col), f(b, col));
            assert!(
                (x - y).abs() < 2e-3 * scale,
                "point {} {col}: cpu {x} gpu {y}",
                a["point_id"]
            );
        }
    }
    assert!(mismatch <= rc.len() / 10, "{mismatch} regime mismatches");
    assert!(compared >= rc.len() / 2, "only {compared} periodic points");
}

#[test]
fn the_shipped_harris_map_plans() {
    let o = run(&[
        "sweep",
        repo("sweeps/harris_map_gp1.toml").to_str().unwrap(),
        "--out",
        "/nonexistent/harris",
        "--dry-run",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("21 pair table(s)"), "{err}");
}

/// ISO 6336-1 K_v's C_a comes from the pair's modelled tip relief when `[iso6336]` gives none
/// (issue 12 item 5): the same K_v as writing the amount into `[iso6336]`, and another K_v than
/// without relief (C_a = C_ay).
#[test]
fn iso_kv_takes_c_a_from_the_modelled_tip_relief() {
    let dir = tempfile::tempdir().unwrap();
    let case = |modification: &str, iso_ca: &str| {
        format!(
            "{GP1}{modification}[dynamics]\nnatural_frequency_hz = 4419.0\n[operating]\n\
             pinion_speed_rpm = 3000\nload_n_per_mm = 200\n\
             [iso6336]\npitch_deviation_um = 12\nprofile_deviation_um = 10\n{iso_ca}\
             [integration]\ntransient_mesh_cycles = 20\nrecord_mesh_cycles = 10\n"
        )
    };
    let kv = |text: String, name: &str| {
        let f = write(dir.path(), name, &text);
        let v = json(&["simulate", f.to_str().unwrap(), "--json"]);
        v["kv_iso6336"]
            .as_f64()
            .unwrap_or_else(|| panic!("no kv_iso6336 in {v}"))
    };
    let relief = "[modification]\ntip_relief_um = [30, 10]\n";
    let modelled = kv(case(relief, ""), "a.toml");
    let given = kv(case("", "tip_relief_um = 30\n"), "b.toml");
    let default = kv(case("", ""), "c.toml");
    assert!(
        (modelled - given).abs() <= 1e-12 * given,
        "modelled C_a = 30 µm: K_v {modelled} vs [iso6336] tip_relief_um = 30: {given}"
    );
    assert!(
        (modelled - default).abs() > 1e-6,
        "C_a from the relief must differ from C_ay: {modelled} vs {default}"
    );
}
