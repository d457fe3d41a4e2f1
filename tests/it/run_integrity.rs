//! Issue 21, hardening round 2: no command overwrites its inputs (one output-path guard), merge
//! and `--resume` verify the final files against the SHA-256 in the shard's manifest,
//! `--break-lock` never breaks the lock of a live holder on this host, validity ranges of the
//! inputs, output specs checked at plan time, and the smaller items.

use super::common::{gearsweep, repo};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Exit 2 with every `want` in stderr; returns stderr.
fn refused(o: &Output, want: &[&str]) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "want exit 2: {e}");
    for w in want {
        assert!(e.contains(w), "want {w:?} in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    e
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

/// A small sweep with Poincaré samples: 4 speeds, one unit each.
fn poincare_sweep(dir: &Path) -> PathBuf {
    let pair = repo("sweeps/pairs/gp1.toml");
    let text = format!(
        "pair = {pair:?}\n[stiffness]\nmodel = \"constant\"\nmean_n_per_um = 216.4\n\
         [dynamics]\nnatural_frequency_hz = 4419.0\ndamping_ratio = 0.05\n\
         [operating]\nload_n_per_mm = 18.0\nbacklash_um = 2.0\n\
         [excitation]\nste_amplitude_um = 1.2\n\
         [integration]\nsteps_per_mesh = 64\ntransient_mesh_cycles = 40\nrecord_mesh_cycles = 16\npoincare_samples = 8\n\
         [sweep]\nspeed_ratio = [0.6, 0.9, 1.2, 1.5]\nchunk_lanes = 1\n"
    );
    let p = dir.join("pc.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> Output {
    super::common::sweep_cpu_output(file, out, extra)
}

// ------------------------------------------------------------ item 1: one output-path guard

/// `curve`, `bifurcation`, `map`, `stiffness --table/--plot`, `simulate --out` and `merge
/// --file` refuse to write onto their own inputs or a run's own files; nothing changes on disk.
#[test]
fn no_command_overwrites_its_inputs_or_a_runs_files() {
    let d = tempfile::tempdir().unwrap();
    let f = poincare_sweep(d.path());
    let run = d.path().join("run");
    ok(&sweep(&f, &run, &[]));
    assert!(run.join("poincare.csv").is_file());
    let before = snapshot(&run);
    let res = run.join("results.csv");
    let curve = |out: &Path| {
        gearsweep(&[
            "curve",
            s(&res),
            "--x",
            "speed_ratio",
            "--metric",
            "dte_pp_um",
            "--out",
            s(out),
        ])
    };
    for target in ["results.csv", "poincare.csv", "chunks/x.csv", "c.csv"] {
        refused(&curve(&run.join(target)), &["`--out`", target]);
        let b = gearsweep(&[
            "bifurcation",
            s(&run),
            "--x",
            "speed_ratio",
            "--out",
            s(&run.join(target)),
        ]);
        refused(&b, &["`--out`", target]);
        let m = gearsweep(&[
            "map",
            s(&res),
            "--x",
            "speed_ratio",
            "--y",
            "load_n_per_mm",
            "--metric",
            "dte_pp_um",
            "--out",
            s(&run.join(target)),
        ]);
        refused(&m, &["`--out`"]);
    }
    // Another spelling of the same file.
    let dotted = run.join("maps").join("..").join("results.csv");
    refused(&curve(&dotted), &["`--out`"]);
    assert_eq!(
        snapshot(&run),
        before,
        "nothing in the run directory changed"
    );
    // maps/ is the place for them.
    ok(&curve(&run.join("maps").join("c.csv")));

    // stiffness: --table / --plot onto the pair file, or into a run.
    let pair = d.path().join("pair.toml");
    std::fs::copy(repo("sweeps/pairs/gp1.toml"), &pair).unwrap();
    let pair_bytes = std::fs::read(&pair).unwrap();
    refused(
        &gearsweep(&["stiffness", s(&pair), "--table", s(&pair)]),
        &["`--table`", "is an input of this command"],
    );
    refused(
        &gearsweep(&["stiffness", s(&pair), "--table", s(&res)]),
        &["`--table`", "outside its maps/"],
    );
    let svg = d.path().join("pair.svg");
    std::fs::write(&svg, "<svg/>").unwrap();
    refused(
        &gearsweep(&["stiffness", s(&svg), "--plot", s(&svg)]),
        &["`--plot`", "is an input"],
    );
    assert_eq!(std::fs::read(&pair).unwrap(), pair_bytes);

    // simulate --out DIR whose metrics.json is the case file itself.
    let sim = d.path().join("sim");
    std::fs::create_dir_all(&sim).unwrap();
    let case = sim.join("metrics.json");
    std::fs::copy(repo("sweeps/paper/fig06.toml"), &case).unwrap();
    let case_bytes = std::fs::read(&case).unwrap();
    refused(
        &gearsweep(&["simulate", s(&case), "--out", s(&sim)]),
        &["`--out`", "metrics.json", "is an input"],
    );
    assert_eq!(std::fs::read(&case).unwrap(), case_bytes);
    assert_eq!(
        std::fs::read_dir(&sim).unwrap().count(),
        1,
        "nothing written"
    );

    // merge --file that is one of the files the merge writes.
    let merged = d.path().join("merged");
    std::fs::create_dir_all(&merged).unwrap();
    let inside = merged.join("run.json");
    std::fs::copy(&f, &inside).unwrap();
    refused(
        &gearsweep(&["merge", s(&run), "--out", s(&merged), "--file", s(&inside)]),
        &["`--out`", "run.json", "is an input"],
    );
    assert_eq!(std::fs::read(&inside).unwrap(), std::fs::read(&f).unwrap());
}

// ------------------------------------------------------------ item 2: merge verifies digests

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Rewrites cell `column` of the first data row of a CSV with `f`.
fn edit_cell(path: &Path, column: &str, f: impl Fn(&str) -> String) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let c = lines[0]
        .split(',')
        .position(|h| h == column)
        .unwrap_or_else(|| panic!("no {column} in {}", lines[0]));
    let mut cells: Vec<String> = lines[1].split(',').map(String::from).collect();
    let new = f(&cells[c]);
    assert_ne!(new, cells[c]);
    cells[c] = new;
    lines[1] = cells.join(",");
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

fn merge(dirs: &[&Path], out: &Path) -> Output {
    let mut a = vec!["merge"];
    a.extend(dirs.iter().map(|d| s(d)));
    a.extend(["--out", s(out)]);
    gearsweep(&a)
}

/// The final files' SHA-256 are in each shard's manifest; merge refuses (naming the shard and
/// the file, writing nothing) a value edited ×1.001, a changed regime, an edited poincare.csv,
/// one flipped bit of results.parquet, a missing poincare.csv, and a stray results.csv beside
/// a Parquet shard; `--resume` of a complete run refuses an edited results.csv.
#[test]
fn merge_and_resume_verify_the_final_files_against_their_digests() {
    let d = tempfile::tempdir().unwrap();
    let f = poincare_sweep(d.path());
    let sh = |k: usize, fmt: &str| {
        let dir = d.path().join(format!("{fmt}-{k}"));
        ok(&sweep(
            &f,
            &dir,
            &["--shard", &format!("{k}/2"), "--format", fmt],
        ));
        dir
    };
    let (c0, c1) = (sh(0, "csv"), sh(1, "csv"));
    let (p0, p1) = (sh(0, "parquet"), sh(1, "parquet"));
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(c1.join("manifest.json")).unwrap()).unwrap();
    for name in ["results.csv", "poincare.csv"] {
        let h = m["files"][name]
            .as_str()
            .unwrap_or_else(|| panic!("{name} in {m}"));
        assert_eq!(h.len(), 64, "{name}");
    }
    let mp: serde_json::Value =
        serde_json::from_slice(&std::fs::read(p1.join("manifest.json")).unwrap()).unwrap();
    assert!(mp["files"]["results.parquet"].is_string(), "{mp}");
    assert!(mp["files"].get("results.csv").is_none(), "{mp}");
    ok(&merge(&[&c0, &c1], &d.path().join("good")));
    ok(&merge(&[&p0, &p1], &d.path().join("good-pq")));

    let mut n = 0;
    let mut case = |make: &dyn Fn(&Path), pq: bool, want: &[&str]| {
        n += 1;
        let bad = d.path().join(format!("bad-{n}"));
        copy_dir(if pq { &p1 } else { &c1 }, &bad);
        make(&bad);
        let out = d.path().join(format!("out-{n}"));
        let first = if pq { &p0 } else { &c0 };
        let o = merge(&[first, &bad], &out);
        let e = refused(&o, want);
        assert!(e.contains("shard 1/2"), "{e}");
        assert!(!out.exists(), "nothing written on rejection: {e}");
    };
    case(
        &|b| {
            edit_cell(&b.join("results.csv"), "dte_pp_um", |v| {
                format!("{}", v.parse::<f64>().unwrap() * 1.001)
            })
        },
        false,
        &["results.csv", "edited or damaged"],
    );
    case(
        &|b| {
            edit_cell(&b.join("results.csv"), "regime", |v| {
                if v == "no_impact" {
                    "single_sided".into()
                } else {
                    "no_impact".into()
                }
            })
        },
        false,
        &["results.csv", "edited or damaged"],
    );
    case(
        &|b| {
            edit_cell(&b.join("poincare.csv"), "dte_um", |v| {
                format!("{}", v.parse::<f64>().unwrap() + 1e-3)
            })
        },
        false,
        &["poincare.csv", "edited or damaged"],
    );
    case(
        &|b| std::fs::remove_file(b.join("poincare.csv")).unwrap(),
        false,
        &["poincare.csv", "is missing"],
    );
    case(
        &|b| {
            let p = b.join("results.parquet");
            let mut bytes = std::fs::read(&p).unwrap();
            let i = bytes.len() / 2;
            bytes[i] ^= 0x10;
            std::fs::write(&p, bytes).unwrap();
        },
        true,
        &["results.parquet", "edited or damaged"],
    );
    case(
        &|b| {
            // A stray results.csv (edited) beside the Parquet results.
            std::fs::copy(c1.join("results.csv"), b.join("results.csv")).unwrap();
        },
        true,
        &["results.csv", "is not a file the run wrote"],
    );

    // --resume of a complete run verifies its files too.
    let whole = d.path().join("whole");
    ok(&sweep(&f, &whole, &[]));
    ok(&sweep(&f, &whole, &["--resume"]));
    edit_cell(&whole.join("results.csv"), "dte_pp_um", |v| {
        format!("{}", v.parse::<f64>().unwrap() * 1.001)
    });
    refused(
        &sweep(&f, &whole, &["--resume"]),
        &["results.csv", "edited or damaged", "--force"],
    );
}

// ------------------------------------------------------------ item 3: --break-lock and liveness

fn write_lock(dir: &Path, pid: u32, host: &str) {
    std::fs::create_dir_all(dir).unwrap();
    let l = serde_json::json!({
        "pid": pid, "host": host, "started": "2025-01-01 00:00:00 UTC",
        "started_unix": 1735689600u64, "command": "gearsweep sweep other.toml --out x",
    });
    std::fs::write(dir.join("gearsweep.lock"), l.to_string()).unwrap();
}

/// `--break-lock` is refused while the holder lives on this host (running or stopped), naming
/// its pid, and the lock stays; once the holder is gone it is taken over. Another host's lock is
/// broken with a message that says whose lock is overridden.
#[test]
fn break_lock_refuses_a_live_holder_on_this_host() {
    let d = tempfile::tempdir().unwrap();
    let small = super::common::fixture("small.toml");
    let host = gearsweep::sweep::lock::host_name();
    let out = d.path().join("x");
    let mut child = Command::new("sleep").arg("60").spawn().unwrap();
    let pid = child.id();
    write_lock(&out, pid, &host);
    let lock_bytes = std::fs::read(out.join("gearsweep.lock")).unwrap();
    let e = refused(
        &sweep(&small, &out, &["--break-lock"]),
        &[
            "--break-lock refused",
            &format!("pid {pid}"),
            "alive on this host",
        ],
    );
    assert!(e.contains(&format!("kill {pid}")), "{e}");
    assert_eq!(
        std::fs::read(out.join("gearsweep.lock")).unwrap(),
        lock_bytes
    );
    assert!(!out.join("results.csv").exists() && !out.join("manifest.json").exists());
    // merge --break-lock too.
    refused(
        &gearsweep(&["merge", "nowhere", "--out", s(&out), "--break-lock"]),
        &["--break-lock refused"],
    );
    // A stopped holder is alive too.
    assert!(Command::new("kill")
        .args(["-STOP", &pid.to_string()])
        .status()
        .unwrap()
        .success());
    refused(
        &sweep(&small, &out, &["--break-lock"]),
        &["--break-lock refused"],
    );
    let _ = Command::new("kill")
        .args(["-CONT", &pid.to_string()])
        .status();
    child.kill().unwrap();
    child.wait().unwrap();
    // Gone: taken over (with or without --break-lock).
    let o = sweep(&small, &out, &["--break-lock"]);
    ok(&o);
    assert!(
        stderr(&o).contains("took over the stale lock"),
        "{}",
        stderr(&o)
    );

    // Another host: broken, saying what is overridden.
    let remote = d.path().join("remote");
    write_lock(&remote, 1, "node-elsewhere-17");
    let o = sweep(&small, &remote, &["--break-lock"]);
    ok(&o);
    let e = stderr(&o);
    assert!(
        e.contains("node-elsewhere-17") && e.contains("is overridden") && e.contains("pid 1"),
        "{e}"
    );
}

// ------------------------------------------------------------ validity ranges

/// A case from fig06 with `extra` appended to its tables (later keys of one table replace
/// nothing in TOML, so `extra` adds tables or keys the file does not have).
fn fig06_with(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(repo("sweeps/paper/fig06.toml")).unwrap();
    let text = text.replace(
        "pair = \"../pairs/gp1.toml\"",
        &format!("pair = {:?}", repo("sweeps/pairs/gp1.toml")),
    );
    let p = dir.join(name);
    std::fs::write(&p, edit(text)).unwrap();
    p
}

/// Inputs no physics can hold are refused before anything runs, naming the key, the value and
/// the range (issue 21 items 4–6); each of these was accepted (exit 0) before.
#[test]
fn inputs_outside_their_validity_range_are_refused_naming_key_value_and_range() {
    let d = tempfile::tempdir().unwrap();
    let fig06 = repo("sweeps/paper/fig06.toml");
    let fig06 = s(&fig06);
    let iso = "[iso6336]\npitch_deviation_um = 12\nprofile_deviation_um = 10\n";
    for (set, want) in [
        (
            "pair.face_width_mm=1e-9",
            [
                "pair.face_width_mm",
                "0.000000001",
                "0.1 <= face_width_mm <= 5000 mm",
            ],
        ),
        (
            "pair.face_width_mm=1e9",
            ["pair.face_width_mm", "1000000000", "<= 5000 mm"],
        ),
        (
            "material.youngs_modulus_gpa=1e-300",
            [
                "material.youngs_modulus_gpa",
                "1e-300",
                "0.001 <= youngs_modulus_gpa",
            ],
        ),
        (
            "material.density_kg_m3=1e-300",
            ["material.density_kg_m3", "1e-300", "10 <= density_kg_m3"],
        ),
        (
            "operating.load_n_per_mm=1e300",
            ["operating.load_n_per_mm", "1e300", "<= 100000 N/mm"],
        ),
        (
            "excitation.ste_amplitude_um=1e300",
            ["excitation.ste_amplitude_um", "1e300", "<= 10000"],
        ),
        (
            "initial.dte_um=1e300",
            ["initial.dte_um", "1e300", "validity range"],
        ),
    ] {
        let o = gearsweep(&["simulate", fig06, "--json", "--set", set]);
        refused(&o, &want);
    }
    // Constant stiffness and a k table row.
    let k = fig06_with(d.path(), "k.toml", |t| {
        t + "\n[stiffness]\nmodel = \"constant\"\nmean_n_per_um = 1e300\n"
    });
    refused(
        &gearsweep(&["simulate", s(&k), "--json"]),
        &["stiffness.mean_n_per_um", "1e300", "validity range"],
    );
    let table = d.path().join("k.csv");
    std::fs::write(
        &table,
        "mesh_phase,position_mm,pair1_n_per_um\n0,,200\n0.5,,1e30\n",
    )
    .unwrap();
    let kt = fig06_with(d.path(), "kt.toml", |t| {
        t + &format!("\n[stiffness]\nmodel = \"table\"\ntable = {table:?}\n")
    });
    refused(
        &gearsweep(&["simulate", s(&kt), "--json"]),
        &["row 2 pair1", "1e30", "validity range"],
    );
    // [iso6336]: negative, NaN, zero K_A, negative σ_Hlim, 1e9 µm.
    for (line, key) in [
        ("pitch_deviation_um = -5", "iso6336.pitch_deviation_um"),
        ("profile_deviation_um = nan", "iso6336.profile_deviation_um"),
        ("application_factor = 0", "iso6336.application_factor"),
        ("application_factor = -1", "iso6336.application_factor"),
        ("sigma_hlim_mpa = -1500", "iso6336.sigma_hlim_mpa"),
        ("tip_relief_um = -3", "iso6336.tip_relief_um"),
        ("pitch_deviation_um = 1e9", "iso6336.pitch_deviation_um"),
    ] {
        let k = line.split(' ').next().unwrap();
        let body: String = iso
            .lines()
            .filter(|l| !l.starts_with(k))
            .map(|l| format!("{l}\n"))
            .collect();
        let c = fig06_with(d.path(), "iso.toml", |t| format!("{t}\n{body}{line}\n"));
        refused(
            &gearsweep(&["simulate", s(&c), "--json"]),
            &[key, "validity range"],
        );
    }
    // Profile relief larger than the tooth; tip and root zones of one flank overlapping.
    let big = fig06_with(d.path(), "big.toml", |t| {
        t + "\n[modification]\ntip_relief_um = 1e6\n"
    });
    refused(
        &gearsweep(&["simulate", s(&big), "--json"]),
        &["modification.tip_relief_um[0]", "validity range"],
    );
    let deep = fig06_with(d.path(), "deep.toml", |t| {
        t + "\n[modification]\ntip_relief_um = 900\n"
    });
    // (m = 0.2 mm: the whole depth is 2.25 m = 450 µm.)
    refused(
        &gearsweep(&[
            "simulate",
            s(&deep),
            "--json",
            "--set",
            "pair.module_mm=0.2",
        ]),
        &[
            "modification.tip_relief_um[0]",
            "larger than the tooth",
            "450.0 µm",
        ],
    );
    let overlap = fig06_with(d.path(), "overlap.toml", |t| {
        t + "\n[modification]\ntip_relief_um = 20\ntip_relief_length_mm = 10\nroot_relief_um = 10\nroot_relief_length_mm = 10\n"
    });
    refused(
        &gearsweep(&["simulate", s(&overlap), "--json"]),
        &[
            "modification.root_relief_length_mm[0]",
            "overlap on the path of contact",
        ],
    );
    // A valid case next to them still runs.
    ok(&gearsweep(&["simulate", fig06, "--json"]));
}

/// The README's table of validity ranges is the one the code checks.
#[test]
fn readme_lists_every_validity_range() {
    let readme = std::fs::read_to_string(repo("README.md")).unwrap();
    for v in gearsweep::validity::RANGES {
        let row = format!(
            "| `{}` | {} {} … ≤ {} | {} |",
            v.key,
            gearsweep::error::num(v.min),
            if v.min_exclusive { "<" } else { "≤" },
            gearsweep::error::num(v.max),
            v.unit
        );
        assert!(readme.contains(&row), "README lacks {row}");
    }
}

/// Every shipped sweep plans, with its output specs checked on the planned table, and every
/// shipped case resolves: no validity range or plan-time check refuses a shipped input.
#[test]
fn every_shipped_sweep_and_case_passes_the_new_checks() {
    let mut n = 0;
    for dir in ["sweeps", "sweeps/paper"] {
        for e in std::fs::read_dir(repo(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            if text.contains("[sweep]") {
                let plan = gearsweep::sweep::Plan::new(
                    gearsweep::sweep::SweepFile::load(&p, &[]).unwrap(),
                )
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                let specs = gearsweep::export::outputs::OutputSpecs::of(&plan)
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                gearsweep::export::outputs::check_outputs_planned(&plan, &specs)
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            } else {
                let f = gearsweep::model::CaseFile::load_with(
                    &p,
                    &[],
                    &gearsweep::sweep::keys::bare_set_key,
                )
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                gearsweep::case::Case::resolve(f)
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            }
            n += 1;
        }
    }
    assert!(n >= 20, "{n} files checked");
}

// ------------------------------------------------------------ output specs at plan time

/// `[[output.*]]` specs that cannot be drawn are refused before any lane runs — nothing written
/// in --out, also with --dry-run — naming the spec's own table (`output.curve[0].where`, not
/// `map.where`).
#[test]
fn output_specs_are_checked_at_plan_time_and_nothing_is_written() {
    let d = tempfile::tempdir().unwrap();
    let small = std::fs::read_to_string(super::common::fixture("small.toml")).unwrap();
    let base = small[..small.find("[[output.map]]").unwrap()].to_string();
    let map_ok = "[[output.map]]\nx = \"speed_ratio\"\ny = \"backlash_um\"\nmetric = \"dte_pp_um\"\nwhere = { load_n_per_mm = 10 }\n";
    for (i, (extra, want)) in [
        (
            "[[output.curve]]\nx = \"speed_ratio\"\nmetric = \"dte_pp_um\"\nseries = \"backlash_um\"\nwhere = { load_n_per_mm = 33 }\n".to_string(),
            "output.curve[0].where",
        ),
        (
            "[[output.curve]]\nx = \"speed_ratio\"\nmetric = \"dte_pp_um\"\nseries = \"backlash_um\"\n".to_string(),
            "output.curve[0]",
        ),
        (
            format!("{map_ok}{map_ok}"),
            "output.map[1].name",
        ),
        (
            "[[output.map]]\nx = \"speed_ratio\"\ny = \"backlash_um\"\nmetric = \"regime\"\nwhere = { load_n_per_mm = 10 }\ncolor_min = 0\ncolor_max = 1\n".to_string(),
            "output.map[0]",
        ),
        (
            "[[output.bifurcation]]\nx = \"speed_ratio\"\nwhere = { load_n_per_mm = 33, backlash_um = 5 }\n".to_string(),
            "output.bifurcation[0].where",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let f = d.path().join(format!("s{i}.toml"));
        std::fs::write(&f, format!("{base}{extra}")).unwrap();
        let out = d.path().join(format!("out{i}"));
        let e = refused(&sweep(&f, &out, &["--dry-run"]), &[want]);
        assert!(!e.contains("`map.") && !e.contains("`map["), "{e}");
        let e = refused(&sweep(&f, &out, &[]), &[want]);
        assert!(!out.exists(), "{want}: --out written on rejection: {e}");
    }
    // poincare_samples = 0 with a bifurcation: refused before the first lane too.
    let f = d.path().join("p0.toml");
    std::fs::write(
        &f,
        base.replace("record_mesh_cycles = 20", "record_mesh_cycles = 20\npoincare_samples = 0")
            + "[[output.bifurcation]]\nx = \"speed_ratio\"\nwhere = { load_n_per_mm = 10, backlash_um = 5 }\n",
    )
    .unwrap();
    let out = d.path().join("p0");
    refused(&sweep(&f, &out, &[]), &["integration.poincare_samples"]);
    assert!(!out.exists());
    // A good spec still runs.
    let f = d.path().join("good.toml");
    std::fs::write(&f, format!("{base}{map_ok}")).unwrap();
    ok(&sweep(&f, &d.path().join("good"), &[]));
}

// ------------------------------------------------------------ smaller items and messages

/// A negative number given to an option names the option; `--every 0` and
/// `--stop-after-chunks 0` are refused; `--force` on a directory of a user's files is refused.
#[test]
fn option_values_are_checked_naming_the_option() {
    let d = tempfile::tempdir().unwrap();
    let gp1 = repo("sweeps/pairs/gp1.toml");
    let fig06 = repo("sweeps/paper/fig06.toml");
    let small = super::common::fixture("small.toml");
    for (args, want) in [
        (vec!["stiffness", s(&gp1), "--load", "-10"], "--load"),
        (vec!["bench", "--lanes", "-5"], "--lanes"),
        (vec!["stiffness", s(&gp1), "--samples", "-3"], "--samples"),
        (vec!["simulate", s(&fig06), "--every", "-2"], "--every"),
        (vec!["simulate", s(&fig06), "--every", "0"], "--every"),
    ] {
        let o = gearsweep(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(want), "{args:?}: want {want} in {e}");
        assert!(!e.contains("unexpected argument '-"), "{args:?}: {e}");
    }
    let out = d.path().join("o");
    for (extra, want) in [
        (vec!["--stop-after-chunks", "-1"], "--stop-after-chunks"),
        (vec!["--stop-after-chunks", "0"], "--stop-after-chunks"),
        (vec!["--shard", "-1/4"], "--shard"),
    ] {
        let o = sweep(&small, &out, &extra);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {e}");
        assert!(e.contains(want), "{extra:?}: {e}");
        assert!(!e.contains("unexpected argument '-"), "{extra:?}: {e}");
        assert!(!out.exists(), "{extra:?}");
    }
    // --force into a directory holding only a user's file.
    let user = d.path().join("user");
    std::fs::create_dir_all(&user).unwrap();
    std::fs::write(user.join("notes.txt"), "mine").unwrap();
    refused(
        &sweep(&small, &user, &["--force"]),
        &["--force", "notes.txt"],
    );
    assert_eq!(std::fs::read_dir(&user).unwrap().count(), 1);
}
