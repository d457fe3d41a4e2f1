//! End-to-end tests of `gearsweep sweep` through the real binary, plus library tests of the
//! plan (shards, structural axes) and of continuation against single-case runs.

use gearsweep::case::Case;
use gearsweep::integrators::cpu::CpuEngine;
use gearsweep::integrators::{Control, Engine};
use gearsweep::model::{apply_overrides, read_toml_value, CaseFile, Regime};
use gearsweep::sweep::{Plan, SweepFile};
use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output};

use super::common::BIN;

use super::common::fixture;

fn sweep(file: &Path, out: &Path, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(BIN);
    c.arg("sweep").arg(file).arg("--out").arg(out).args(extra);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run gearsweep")
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// results.csv as (header, rows of cells).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

fn rows_as_maps(path: &Path) -> Vec<HashMap<String, String>> {
    let (h, rows) = read_csv(path);
    rows.into_iter()
        .map(|r| h.iter().cloned().zip(r).collect())
        .collect()
}

#[test]
fn small_sweep_writes_one_row_per_point_with_inputs_and_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = sweep(&fixture("small.toml"), &out, &["--backend", "cpu"], &[]);
    ok(&o);
    let (h, rows) = read_csv(&out.join("results.csv"));
    assert_eq!(rows.len(), 5 * 2 * 2);
    let want = [
        "point_id",
        "backlash_um",
        "load_n_per_mm",
        "pinion_speed_rad_s",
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
        "converged",
        "dte_amp_order0p5_um",
        "dte_amp_order1_um",
        "dte_amp_order2_um",
        "dte_amp_order3_um",
        "dte_amp_order4_um",
        "pinion_speed_rpm",
        "pitch_line_velocity_m_s",
        "max_tooth_force_n",
        "kv_iso6336",
        "iso6336_resonance_ratio",
        "iso6336_speed_range",
        "pinion_bearing_force_max_n",
        "wheel_bearing_force_max_n",
        "input_shaft_torque_amp_nm",
        "output_shaft_torque_amp_nm",
        "pinion_bearing_regime",
        "wheel_bearing_regime",
        "mesh_mode_energy_fraction",
    ];
    assert_eq!(h, want);
    assert!(rows.iter().all(|r| r.len() == want.len()));
    // Point ids are 0..N in order; every (speed, backlash, load) combination appears once.
    let ids: Vec<usize> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(ids, (0..20).collect::<Vec<_>>());
    let mut keys: Vec<(String, String, String)> = rows
        .iter()
        .map(|r| (r[1].clone(), r[2].clone(), r[17].clone()))
        .collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), 20);
    let speeds: Vec<&str> = rows[..5].iter().map(|r| r[17].as_str()).collect();
    assert_eq!(speeds, ["0.5", "0.7", "0.9", "1.1", "1.3"]);
    assert!(rows.iter().all(|r| r[18] == "true"));
    // Provenance.
    let run: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["gearsweep_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(run["input_sha256"].as_str().unwrap().len(), 64);
    assert_eq!(run["lanes"], 20);
    assert_eq!(run["steps_per_lane"], (40 + 20) * 128);
    assert_eq!(run["lane_steps"], 20 * 60 * 128);
    assert!(run["lane_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(run["engine"].as_str().unwrap().starts_with("cpu"));
    assert_eq!(run["sweep"]["axes"].as_array().unwrap().len(), 3);
    // The file's [[output.map]]: PNG, SVG and the matrix as CSV.
    let mut maps: Vec<String> = std::fs::read_dir(out.join("maps"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    maps.sort();
    let stem = "speed_ratio_backlash_um_dte_pp_um_load_n_per_mm-10";
    assert_eq!(
        maps,
        [
            format!("{stem}.csv"),
            format!("{stem}.png"),
            format!("{stem}.svg")
        ]
    );
    // Chunk files are gone once results.csv is complete; nothing temporary is left.
    assert!(!out.join("chunks").exists());
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
    // The same sweep through the library gives the same number of rows.
    let plan = Plan::new(SweepFile::load(&fixture("small.toml"), &[]).unwrap()).unwrap();
    assert_eq!(plan.rows(), 20);
    assert_eq!(plan.chunks(0..plan.units()).len(), 5);
}

#[test]
fn killed_and_resumed_sweep_equals_an_uninterrupted_one_row_for_row() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    ok(&sweep(
        &fixture("small.toml"),
        &whole,
        &["--backend", "cpu"],
        &[],
    ));

    let cut = dir.path().join("cut");
    let o = sweep(
        &fixture("small.toml"),
        &cut,
        &["--backend", "cpu", "--stop-after-chunks", "2"],
        &[],
    );
    assert!(!o.status.success());
    assert!(!cut.join("results.csv").exists());
    let done: Vec<_> = std::fs::read_dir(cut.join("chunks")).unwrap().collect();
    assert_eq!(done.len(), 2, "two chunks on disk after the kill");

    // Without --resume the directory is refused (exit 2), and left as it was.
    let o = sweep(&fixture("small.toml"), &cut, &["--backend", "cpu"], &[]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    // A different sweep cannot resume into it.
    let o = sweep(
        &fixture("small.toml"),
        &cut,
        &[
            "--backend",
            "cpu",
            "--resume",
            "--set",
            "excitation.ste_amplitude_um=1.0",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different sweep"));

    // A second interruption, then the rest.
    let o = sweep(
        &fixture("small.toml"),
        &cut,
        &["--backend", "cpu", "--resume", "--stop-after-chunks", "1"],
        &[],
    );
    assert!(!o.status.success());
    let o = sweep(
        &fixture("small.toml"),
        &cut,
        &["--backend", "cpu", "--resume"],
        &[],
    );
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("3 chunk(s) reused"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let a = std::fs::read(whole.join("results.csv")).unwrap();
    let b = std::fs::read(cut.join("results.csv")).unwrap();
    assert_eq!(String::from_utf8(a).unwrap(), String::from_utf8(b).unwrap());
    let run: serde_json::Value =
        serde_json::from_slice(&std::fs::read(cut.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["chunks_reused"], 3);
    // Resuming a finished run does nothing and succeeds.
    ok(&sweep(
        &fixture("small.toml"),
        &cut,
        &["--backend", "cpu", "--resume"],
        &[],
    ));
    assert_eq!(
        std::fs::read(whole.join("results.csv")).unwrap(),
        std::fs::read(cut.join("results.csv")).unwrap()
    );
}

#[test]
fn bad_sweep_files_are_rejected_with_the_key_and_value_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let head = std::fs::read_to_string(fixture("small.toml")).unwrap();
    let head =
        head.split("[sweep]").next().unwrap().to_string() + "[operating]\nspeed_ratio = 0.8\n\n";
    let cases: &[(&str, &str, &[&str])] = &[
        ("unknown key", "backlash_mm = [1, 2]", &["sweep.backlash_mm", "unknown sweep key"]),
        ("empty list", "backlash_um = []", &["sweep.backlash_um", "empty axis"]),
        ("empty range", "speed_ratio = { from = 0.5, to = 1.0, steps = 0 }", &["sweep.speed_ratio", "empty axis"]),
        ("negative backlash", "backlash_um = [10, -5]", &["sweep.backlash_um", "-5", ">= 0"]),
        ("damping >= 1", "damping_ratio = [0.1, 1.5]", &["sweep.damping_ratio", "1.5", "< 1"]),
        ("zero speed", "speed_ratio = [0, 1]", &["sweep.speed_ratio", "0", "> 0"]),
        ("negative load", "load_n_per_mm = { from = -10, to = 10, steps = 3 }", &["sweep.load_n_per_mm", "-10"]),
        ("bad geometry", "module_mm = [3, -1]", &["sweep.module_mm", "-1"]),
        ("log of zero", "backlash_um = { from = 0, to = 10, steps = 3, scale = \"log\" }", &["sweep.backlash_um", "log"]),
        ("ambiguous bare name", "profile_shift = [0.5, 0.6]", &["sweep.profile_shift", "ambiguous", "pair.profile_shift[0]"]),
        ("bad continuation", "speed_ratio = [0.5, 1]\ncontinuation = \"sideways\"", &["sweep.continuation", "sideways"]),
        ("continuation without speed", "backlash_um = [5, 10]\ncontinuation = \"up\"", &["sweep.continuation", "speed"]),
        ("schedule key", "steps_per_mesh = [64, 128]", &["sweep.steps_per_mesh", "[integration]"]),
        ("two speeds", "speed_ratio = [0.5]\npinion_speed_rpm = [1000]", &["one speed axis"]),
        ("map column", "backlash_um = [5]\n[[output.map]]\nx = \"speed\"\ny = \"backlash_um\"\nmetric = \"dte_pp_um\"", &["output.map[0].x", "speed"]),
    ];
    for (what, sweep_table, want) in cases {
        let file = dir.path().join("bad.toml");
        let body = if sweep_table.contains("[[output.map]]") {
            sweep_table.replacen("[[output.map]]", "speed_ratio = [0.5]\n[[output.map]]", 1)
        } else {
            sweep_table.to_string()
        };
        std::fs::write(&file, format!("{head}[sweep]\n{body}\n")).unwrap();
        let out = dir.path().join("out");
        let o = sweep(&file, &out, &["--backend", "cpu"], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{what}: exit {:?}, stderr {err}",
            o.status.code()
        );
        for w in *want {
            assert!(err.contains(w), "{what}: `{w}` not in: {err}");
        }
        assert!(!out.exists(), "{what}: wrote {}", out.display());
    }
}

/// Speed ratio of a branch's jump: the midpoint of the consecutive pair of points (in the
/// branch's own march order) with the largest change of peak-to-peak DTE.
fn jump(rows: &[&HashMap<String, String>]) -> f64 {
    let f = |r: &HashMap<String, String>, c: &str| r[c].parse::<f64>().unwrap();
    let w = rows
        .windows(2)
        .max_by(|a, b| {
            let d = |w: &[&HashMap<String, String>]| {
                (f(w[1], "dte_pp_um") - f(w[0], "dte_pp_um")).abs()
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    0.5 * (f(w[0], "speed_ratio") + f(w[1], "speed_ratio"))
}

#[test]
fn continuation_jumps_at_different_speeds_up_and_down_and_matches_single_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let file = fixture("hysteresis.toml");
    ok(&sweep(&file, &out, &["--backend", "cpu"], &[]));
    let rows = rows_as_maps(&out.join("results.csv"));
    assert_eq!(rows.len(), 2 * 31);
    let up: Vec<_> = rows.iter().filter(|r| r["direction"] == "up").collect();
    let mut down: Vec<_> = rows.iter().filter(|r| r["direction"] == "down").collect();
    down.reverse(); // march order: high speed first
    let (ju, jd) = (jump(&up), jump(&down));
    eprintln!("jump up at Ω ≈ {ju:.3}, down at Ω ≈ {jd:.3}");
    assert!(
        ju > jd + 0.05,
        "up {ju} should jump above down {jd}: hysteresis"
    );
    // Inside the hysteresis band the branches differ: contact kept on the way up, lost on the way down.
    let mid = up.iter().zip(down.iter().rev()).find(|(u, _)| {
        let r: f64 = u["speed_ratio"].parse().unwrap();
        r > jd + 0.01 && r < ju - 0.01
    });
    let (u, d) = mid.expect("a point inside the band");
    assert_eq!(u["regime"], "no_impact");
    assert_eq!(d["regime"], "single_sided");
    let (ppu, ppd): (f64, f64) = (
        u["dte_pp_um"].parse().unwrap(),
        d["dte_pp_um"].parse().unwrap(),
    );
    assert!(ppd > 1.5 * ppu, "down-branch amplitude {ppd} vs up {ppu}");

    // Each branch point equals a single simulate-equivalent run started from the state the
    // sweep carried into it (the start_* columns).
    let mut doc = read_toml_value(&file).unwrap();
    doc.as_table_mut().unwrap().remove("sweep");
    let mut engine = CpuEngine::default();
    for r in rows.iter().filter(|r| {
        ["0.72", "0.76", "0.8", "0.84", "1", "0.6"].contains(&r["speed_ratio"].as_str())
    }) {
        let mut d = doc.clone();
        let sets = [
            format!("operating.speed_ratio={}", r["speed_ratio"]),
            format!("initial.dte_um={}", r["start_dte_um"]),
            format!("initial.dte_velocity_mm_s={}", r["start_dte_velocity_mm_s"]),
        ];
        apply_overrides(&mut d, &sets).unwrap();
        let case = Case::resolve(CaseFile::from_value(d, &file).unwrap()).unwrap();
        let st = engine.run(&case.batch(), &Control::default()).unwrap();
        let m = case.metrics(&st[0], None);
        let close = |col: &str, x: f64| {
            let want: f64 = r[col].parse().unwrap();
            assert!(
                (x - want).abs() <= 1e-6 * want.abs().max(1.0),
                "{} Ω={} {col}: single run {x} vs sweep {want}",
                r["direction"],
                r["speed_ratio"]
            );
        };
        close("dte_pp_um", m.dte_pp_um);
        close("dte_mean_um", m.dte_mean_um);
        close("dynamic_factor", m.dynamic_factor);
        assert_eq!(Regime::parse(&r["regime"]), Some(m.regime));
    }
    // The first point of each line starts from the static deflection (at rest).
    assert_eq!(up[0]["start_dte_velocity_mm_s"], "0");
}

#[test]
fn structural_axes_resolve_each_pair_once_and_share_identical_tables() {
    let plan = Plan::new(SweepFile::load(&fixture("pairs_geometry.toml"), &[]).unwrap()).unwrap();
    assert_eq!(plan.combos.len(), 4, "2 pair files × 2 profile shifts");
    assert_eq!(
        plan.tables.len(),
        1,
        "constant stiffness: one node table for all pairs"
    );
    let fns: Vec<f64> = plan
        .combos
        .iter()
        .map(|c| c.pair.natural_frequency_hz())
        .collect();
    for i in 0..4 {
        for j in 0..i {
            assert!((fns[i] - fns[j]).abs() > 1.0, "{fns:?}");
        }
    }
    assert_eq!(plan.combos[2].pair.geometry.spec.teeth, [18, 76]);
    assert_eq!(
        plan.combos[1].pair.geometry.spec.profile_shift,
        [0.7, -0.66]
    );
    let dir = tempfile::tempdir().unwrap();
    ok(&sweep(
        &fixture("pairs_geometry.toml"),
        &dir.path().join("o"),
        &["--backend", "cpu"],
        &[],
    ));
    let rows = rows_as_maps(&dir.path().join("o/results.csv"));
    assert_eq!(rows.len(), 8);
    assert_eq!(rows[4]["pair"], "pairs/gp2_like.toml");
    assert_eq!(rows[2]["pinion_profile_shift"], "0.7");
}

#[test]
fn shards_keep_continuation_lines_whole_and_cover_every_unit_once() {
    let mut sf = SweepFile::load(
        &fixture("hysteresis.toml"),
        &[
            "sweep.damping_ratio=[0.04, 0.05, 0.06]".into(),
            "sweep.backlash_um=[10, 20]".into(),
        ],
    )
    .unwrap();
    sf.chunk_lanes = Some(2);
    let plan = Plan::new(sf).unwrap();
    assert_eq!(plan.units(), 2 * 6, "6 lines, up and down");
    for n in 1..=7 {
        let parts: Vec<_> = (0..n).map(|k| plan.shard(k, n).unwrap()).collect();
        assert_eq!(parts[0].start, 0);
        assert_eq!(parts[n - 1].end, plan.units());
        let sizes: Vec<usize> = parts.iter().map(|p| p.len()).collect();
        assert!(
            sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1,
            "n={n}: {sizes:?}"
        );
        for p in &parts {
            for u in p.clone() {
                let unit = plan.unit(u);
                assert_eq!(unit.points, 31, "a unit is a whole line");
                assert_eq!(unit.first_point % 31, 0);
            }
        }
        // Chunks tile the shard.
        for p in &parts {
            let c = plan.chunks(p.clone());
            assert_eq!(c.iter().map(|r| r.len()).sum::<usize>(), p.len());
        }
    }
    assert!(plan.shard(3, 3).is_err());
}

/// GPU vs CPU through the binary; skipped (with a note) when no adapter is found, unless
/// GEARSWEEP_REQUIRE_GPU=1.
#[test]
fn gpu_and_cpu_backends_give_matching_metrics() {
    if !super::common::have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (c, g) = (dir.path().join("cpu"), dir.path().join("gpu"));
    ok(&sweep(
        &fixture("small.toml"),
        &c,
        &["--backend", "cpu"],
        &[],
    ));
    ok(&sweep(
        &fixture("small.toml"),
        &g,
        &["--backend", "gpu"],
        &[],
    ));
    let (rc, rg) = (
        rows_as_maps(&c.join("results.csv")),
        rows_as_maps(&g.join("results.csv")),
    );
    assert_eq!(rc.len(), rg.len());
    let (mut regime_mismatch, mut compared) = (0, 0);
    for (a, b) in rc.iter().zip(&rg) {
        assert_eq!(a["point_id"], b["point_id"]);
        if a["regime"] != b["regime"] {
            regime_mismatch += 1;
            continue; // f32 vs f64 on either side of a grazing boundary
        }
        if a["period"] == "0" {
            continue; // no periodic attractor: f32 and f64 trajectories part ways
        }
        compared += 1;
        let scale = a["dte_pp_um"]
            .parse::<f64>()
            .unwrap()
            .max(a["dte_mean_um"].parse::<f64>().unwrap().abs())
            .max(1e-3);
        for col in ["dte_mean_um", "dte_pp_um", "dte_rms_um", "dte_max_um"] {
            let (x, y): (f64, f64) = (a[col].parse().unwrap(), b[col].parse().unwrap());
            assert!(
                (x - y).abs() < 2e-3 * scale,
                "point {} {col}: cpu {x} gpu {y}",
                a["point_id"]
            );
        }
    }
    assert!(
        regime_mismatch <= rc.len() / 10,
        "{regime_mismatch} regime mismatches"
    );
    assert!(
        compared >= rc.len() / 2,
        "only {compared} periodic points compared"
    );
}

/// The shipped sweeps parse; where their pair files exist they also plan (with a constant
/// stiffness, so the check does not depend on the analytical model) and name real columns.
#[test]
fn shipped_sweeps_parse_and_plan() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().and_then(|x| x.to_str()) != Some("toml") {
            continue;
        }
        n += 1;
        let f = SweepFile::load(&p, &[]).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(!f.axes.is_empty());
        if !dir.join("pairs/gp1.toml").exists() {
            eprintln!(
                "{}: parsed; sweeps/pairs/ not present, planning skipped",
                p.display()
            );
            continue;
        }
        let sets = [
            "stiffness.model=\"constant\"".to_string(),
            "stiffness.mean_n_per_um=216.4".to_string(),
        ];
        let plan = Plan::new(SweepFile::load(&p, &sets).unwrap())
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let cols = gearsweep::sweep::output::columns(&plan);
        let specs = gearsweep::export::outputs::OutputSpecs::of(&plan)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        gearsweep::export::outputs::check_header(&specs, &cols)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(plan.rows() >= 100, "{}", p.display());
    }
    assert!(n >= 5, "expected the shipped sweeps in {}", dir.display());
}

/// A diverged lane is flagged and its response metrics are empty cells, never numbers; the
/// cells that place the point (frequencies, speed ratio) stay filled.
#[test]
fn diverged_lanes_have_empty_metrics() {
    use gearsweep::model::layout::{status, LaneState};
    let plan = Plan::new(SweepFile::load(&fixture("small.toml"), &[]).unwrap()).unwrap();
    let cols = gearsweep::sweep::output::columns(&plan);
    let state = LaneState::<f64> {
        status: status::DIVERGED,
        q: f64::NAN,
        min_um: f64::NAN,
        max_um: f64::NAN,
        ..Default::default()
    };
    let cells = gearsweep::sweep::output::row(&plan, 3, None, &plan.lane(3), &state, None);
    let cell: HashMap<&str, &str> = cols
        .iter()
        .map(|c| c.as_str())
        .zip(cells.iter().map(|c| c.as_str()))
        .collect();
    assert_eq!(cell["converged"], "false");
    for m in gearsweep::model::METRICS.iter().filter(|m| m.response) {
        assert_eq!(cell[m.info.name], "", "{}", m.info.name);
    }
    assert_eq!(cell["speed_ratio"], "1.1");
    assert!(cell["mesh_frequency_hz"].parse::<f64>().unwrap() > 0.0);
}

#[test]
fn resume_refuses_a_changed_pair_file() {
    let dir = tempfile::tempdir().unwrap();
    let pair = |density: f64| {
        format!(
            "[pair]\nteeth = [18, 29]\nmodule_mm = 3.0\nface_width_mm = 12.0\n[material]\ndensity_kg_m3 = {density}\n"
        )
    };
    std::fs::write(dir.path().join("p.toml"), pair(7850.0)).unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(
        &file,
        "pair = \"p.toml\"\n[stiffness]\nmodel = \"constant\"\nmean_n_per_um = 200.0\n\
         [integration]\nsteps_per_mesh = 64\ntransient_mesh_cycles = 10\nrecord_mesh_cycles = 5\n\
         [sweep]\nspeed_ratio = { from = 0.5, to = 1.5, steps = 8 }\nbacklash_um = [1.0, 10.0]\nchunk_lanes = 4\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = sweep(
        &file,
        &out,
        &["--backend", "cpu", "--stop-after-chunks", "1"],
        &[],
    );
    assert!(!o.status.success());
    // The sweep file is unchanged, but the pair file it names now gives another f_n.
    std::fs::write(dir.path().join("p.toml"), pair(3925.0)).unwrap();
    let o = sweep(&file, &out, &["--backend", "cpu", "--resume"], &[]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("different sweep"));
    assert!(!out.join("results.csv").exists());
}

#[test]
fn chunks_without_a_manifest_are_not_reused() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    ok(&sweep(
        &fixture("small.toml"),
        &whole,
        &["--backend", "cpu"],
        &[],
    ));
    let cut = dir.path().join("cut");
    let o = sweep(
        &fixture("small.toml"),
        &cut,
        &[
            "--backend",
            "cpu",
            "--set",
            "excitation.ste_amplitude_um=1.0",
            "--stop-after-chunks",
            "2",
        ],
        &[],
    );
    assert!(!o.status.success());
    // Another sweep's chunks stay behind without their manifest: a new run must not take them.
    std::fs::remove_file(cut.join("manifest.json")).unwrap();
    ok(&sweep(
        &fixture("small.toml"),
        &cut,
        &["--backend", "cpu"],
        &[],
    ));
    let run: serde_json::Value =
        serde_json::from_slice(&std::fs::read(cut.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["chunks_reused"], 0);
    assert_eq!(
        std::fs::read(whole.join("results.csv")).unwrap(),
        std::fs::read(cut.join("results.csv")).unwrap()
    );
}

#[test]
fn resuming_a_finished_run_checks_its_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    ok(&sweep(
        &fixture("small.toml"),
        &out,
        &["--backend", "cpu"],
        &[],
    ));
    let results = out.join("results.csv");
    let text = std::fs::read_to_string(&results).unwrap();
    // Truncate the finished results: --resume must not report the run complete.
    let cut: String = text.lines().take(3).map(|l| format!("{l}\n")).collect();
    std::fs::write(&results, cut).unwrap();
    let o = sweep(
        &fixture("small.toml"),
        &out,
        &["--backend", "cpu", "--resume"],
        &[],
    );
    assert!(!o.status.success());
    // Refused by the rows check or, first, by the digest the manifest records.
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("rows") || e.contains("not the file the run wrote"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `"pair.profile_shift[0]"` and `"pair.profile_shift[1]"` are two inputs: a pinion × wheel
/// grid, each point's pair built with both values (distinct geometries, distinct centre
/// distances).
#[test]
fn pinion_and_wheel_elements_are_two_axes() {
    let text = std::fs::read_to_string(fixture("small.toml")).unwrap();
    let text = text.replace(
        "backlash_um = [5, 20]\nload_n_per_mm = [10, 50]\n",
        "\"pair.profile_shift[0]\" = [0.7, 0.8]\n\"pair.profile_shift[1]\" = [-0.6, -0.66]\n",
    );
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(&f, text).unwrap();
    let plan = Plan::new(SweepFile::load(&f, &[]).unwrap()).unwrap();
    assert_eq!(plan.combos.len(), 4, "2 pinion × 2 wheel shifts");
    let mut shifts: Vec<[f64; 2]> = plan
        .combos
        .iter()
        .map(|c| c.pair.geometry.spec.profile_shift)
        .collect();
    shifts.dedup();
    assert_eq!(shifts.len(), 4, "{shifts:?}");
    let aw: Vec<f64> = plan
        .combos
        .iter()
        .map(|c| c.pair.geometry.center_distance_m)
        .collect();
    assert!(aw.windows(2).all(|w| w[0] != w[1]), "{aw:?}");
}

#[test]
fn metrics_core_leaves_the_spectrum_empty_and_every_other_column_equal() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(fixture("small.toml")).unwrap();
    let with = |metrics: &str| {
        src.replace(
            "[[output.map]]",
            &format!("[output]\nmetrics = {metrics}\n\n[[output.map]]"),
        )
    };
    let core_file = dir.path().join("core.toml");
    std::fs::write(&core_file, with("\"core\"")).unwrap();
    let (all_out, core_out) = (dir.path().join("all"), dir.path().join("core"));
    ok(&sweep(
        &fixture("small.toml"),
        &all_out,
        &["--backend", "cpu"],
        &[],
    ));
    ok(&sweep(&core_file, &core_out, &["--backend", "cpu"], &[]));
    let all = rows_as_maps(&all_out.join("results.csv"));
    let core = rows_as_maps(&core_out.join("results.csv"));
    assert_eq!(all.len(), core.len());
    for (a, c) in all.iter().zip(&core) {
        assert_eq!(a.len(), c.len(), "the same columns");
        for (k, v) in a {
            if k.starts_with("dte_amp_order") {
                assert!(!v.is_empty(), "all: {k} filled");
                assert_eq!(c[k], "", "core: {k} empty");
            } else {
                assert_eq!(&c[k], v, "{k}");
            }
        }
    }
    // A name that is no metric is refused, naming the key and the value; nothing is written.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, with("[\"dte_pp_um\", \"bogus\"]")).unwrap();
    let bad_out = dir.path().join("bad");
    let o = sweep(&bad, &bad_out, &["--backend", "cpu"], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("output.metrics[1]") && err.contains("bogus"),
        "{err}"
    );
    assert!(!bad_out.join("results.csv").exists());
}

/// A `pinion_speed_rpm` axis: one `pinion_speed_rpm` column holding the speeds as given (the
/// metric column carries the axis value, as `speed_ratio` does), and every row as wide as the
/// header (the column used to be written twice, and the run failed).
#[test]
fn an_rpm_axis_writes_one_column_with_the_given_speeds() {
    let d = tempfile::tempdir().unwrap();
    let small = std::fs::read_to_string(super::common::fixture("small.toml")).unwrap();
    let body: String = small
        .lines()
        .take_while(|l| !l.starts_with("[[output"))
        .map(|l| {
            if l.starts_with("speed_ratio =") {
                "pinion_speed_rpm = [3000, 4000.5]".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let f = d.path().join("rpm.toml");
    std::fs::write(&f, body).unwrap();
    let out = d.path().join("run");
    super::common::sweep_cpu(&f, &out, &[]);
    let mut r = csv::Reader::from_path(out.join("results.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    assert_eq!(
        h.iter().filter(|c| *c == "pinion_speed_rpm").count(),
        1,
        "{h:?}"
    );
    let i = h.iter().position(|c| c == "pinion_speed_rpm").unwrap();
    let mut speeds = std::collections::BTreeSet::new();
    let mut n = 0;
    for row in r.records() {
        let row = row.unwrap();
        assert_eq!(row.len(), h.len());
        speeds.insert(row[i].to_string());
        n += 1;
    }
    assert_eq!(n, 8);
    assert_eq!(
        speeds.into_iter().collect::<Vec<_>>(),
        vec!["3000".to_string(), "4000.5".to_string()]
    );
}
