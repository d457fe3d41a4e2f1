//! Output directories of `gearsweep sweep`, `merge` and `map` through the real binary: the
//! writer's lock, chunk verification on resume, per-chunk engines, `--force`, signals, exit
//! codes, `--backend auto`, the plan estimate and `--dry-run`, and `bench`'s bounds.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use super::common::BIN;

use super::common::fixture;

fn small() -> PathBuf {
    fixture("small.toml")
}

fn cmd(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args);
    c
}

fn run(args: &[&str]) -> Output {
    cmd(args).output().expect("run gearsweep")
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> Output {
    sweep_env(file, out, extra, &[])
}

fn sweep_env(file: &Path, out: &Path, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(BIN);
    c.arg("sweep").arg(file).arg("--out").arg(out).args(extra);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run gearsweep")
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", text(o));
}

fn code(o: &Output, want: i32) {
    assert_eq!(o.status.code(), Some(want), "{}", text(o));
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

fn same_file(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(x == y, "{} and {} differ", a.display(), b.display());
}

/// Names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// A run of small.toml long enough to be signalled mid-way (about 1e8 lane-steps, one lane per
/// chunk so that chunks finish one by one).
const SLOW: [&str; 6] = [
    "--set",
    "integration.transient_mesh_cycles=20000",
    "--set",
    "sweep.chunk_lanes=1",
    "--backend",
    "cpu",
];

fn spawn_sweep(file: &Path, out: &Path, extra: &[&str]) -> Child {
    Command::new(BIN)
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn gearsweep")
}

fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, sig: &str) {
    let s = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(s.success());
}

fn host() -> String {
    gearsweep::sweep::lock::host_name()
}

fn write_lock(dir: &Path, pid: u32, host: &str) {
    std::fs::create_dir_all(dir).unwrap();
    let l = serde_json::json!({
        "pid": pid, "host": host, "started": "2025-01-01 00:00:00 UTC",
        "started_unix": 1735689600u64, "command": "gearsweep sweep other.toml --out x",
    });
    std::fs::write(dir.join("gearsweep.lock"), l.to_string()).unwrap();
}

/// A pid that is not running on this host (a child that has exited).
fn dead_pid() -> u32 {
    let mut c = Command::new("true").spawn().unwrap();
    let pid = c.id();
    c.wait().unwrap();
    pid
}

// ---------------------------------------------------------------- 1: the writer's lock

#[test]
fn a_second_writer_is_refused_naming_the_holder_and_stale_locks_are_handled() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("x");
    let mut a = spawn_sweep(&small(), &out, &SLOW);
    wait_for("the lock", || out.join("gearsweep.lock").exists());
    // The reproduction: another sweep (another --set) into the same directory.
    let b = sweep(
        &small(),
        &out,
        &["--backend", "cpu", "--set", "operating.load_n_per_mm=60"],
    );
    code(&b, 2);
    let e = stderr(&b);
    assert!(e.contains(&format!("pid {}", a.id())), "{e}");
    assert!(
        e.contains(&format!("host {}", host())) && e.contains("UTC"),
        "{e}"
    );
    // --resume is refused alike while the holder lives.
    let b = sweep(&small(), &out, &["--backend", "cpu", "--resume"]);
    code(&b, 2);
    assert!(stderr(&b).contains("is being written by"));
    // A merge into it too.
    let m = run(&["merge", "nowhere", "--out", out.to_str().unwrap()]);
    code(&m, 2);
    assert!(stderr(&m).contains("is being written by"), "{}", text(&m));
    signal(&a, "KILL");
    a.wait().unwrap();
    // Killed: the lock stays; same host and pid gone, so the resume takes it over and says so.
    assert!(out.join("gearsweep.lock").exists());
    let r = sweep(
        &small(),
        &out,
        &[&SLOW[..4], &["--backend", "cpu", "--resume"]].concat(),
    );
    ok(&r);
    assert!(
        stderr(&r).contains("took over the stale lock"),
        "{}",
        text(&r)
    );
    assert!(
        stderr(&r).contains(&format!("pid {}", a.id())),
        "{}",
        text(&r)
    );
    assert!(!out.join("gearsweep.lock").exists(), "released on exit");

    // A lock of this host whose pid is gone.
    let o2 = d.path().join("stale");
    write_lock(&o2, dead_pid(), &host());
    let r = sweep(&small(), &o2, &["--backend", "cpu"]);
    ok(&r);
    assert!(
        stderr(&r).contains("took over the stale lock"),
        "{}",
        text(&r)
    );

    // A lock of another host cannot be checked: refused with the way out, which works.
    let o3 = d.path().join("remote");
    write_lock(&o3, 1, "node-elsewhere-17");
    let refused = [
        sweep(&small(), &o3, &["--backend", "cpu", "--resume"]),
        run(&["merge", "nowhere", "--out", o3.to_str().unwrap()]),
    ];
    for r in &refused {
        code(r, 2);
        let e = stderr(r);
        assert!(
            e.contains("node-elsewhere-17") && e.contains("--break-lock"),
            "{e}"
        );
    }
    let r = sweep(&small(), &o3, &["--backend", "cpu", "--break-lock"]);
    ok(&r);
    assert!(
        stderr(&r).contains("--break-lock: removed the lock"),
        "{}",
        text(&r)
    );
    assert!(!o3.join("gearsweep.lock").exists());

    // Released on error too, and a refused run into a new directory leaves nothing.
    let o4 = d.path().join("refused");
    let r = sweep(
        &small(),
        &o4,
        &["--backend", "cpu", "--set", "integration.steps_per_mesh=0"],
    );
    code(&r, 2);
    assert!(!o4.exists());
    let r = run(&["merge", "nowhere", "--out", o4.to_str().unwrap()]);
    code(&r, 2);
    assert!(!o4.exists(), "a refused merge leaves no directory");
}

// ---------------------------------------------------------------- 3: chunk verification

#[test]
fn a_chunk_copied_over_another_is_recomputed_on_resume() {
    let d = tempfile::tempdir().unwrap();
    let whole = d.path().join("whole");
    ok(&sweep(&small(), &whole, &["--backend", "cpu"]));
    let cut = d.path().join("cut");
    let o = sweep_env(
        &small(),
        &cut,
        &["--backend", "cpu", "--stop-after-chunks", "3"],
        &[],
    );
    assert!(!o.status.success());
    let m = json(&cut.join("manifest.json"));
    let done = m["done"].as_array().unwrap();
    assert_eq!(done.len(), 3);
    assert_eq!(done[1]["units"], serde_json::json!([4, 8]));
    assert_eq!(done[1]["points"], serde_json::json!([4, 8]));
    assert_eq!(done[1]["rows"], 4);
    assert_eq!(done[1]["sha256"].as_str().unwrap().len(), 64);
    let chunks = cut.join("chunks");
    let c = names(&chunks);
    assert_eq!(c.len(), 3);
    // The reproduction: one chunk copied over another (same rows, same columns).
    std::fs::copy(chunks.join(&c[0]), chunks.join(&c[1])).unwrap();
    // And one chunk edited in place (a value changed).
    let t = std::fs::read_to_string(chunks.join(&c[2])).unwrap();
    let edited = t.replacen(",true", ",false", 1);
    assert_ne!(t, edited);
    std::fs::write(chunks.join(&c[2]), edited).unwrap();
    let r = sweep(&small(), &cut, &["--backend", "cpu", "--resume"]);
    ok(&r);
    let e = stderr(&r);
    for f in [&c[1], &c[2]] {
        assert!(
            e.lines().any(|l| l.contains(f.as_str())
                && l.contains("SHA-256")
                && l.contains("recomputed")),
            "no report line for {f}: {e}"
        );
    }
    assert!(!e.contains(&format!("{}: its", c[0])), "{e}");
    same_file(&whole.join("results.csv"), &cut.join("results.csv"));
    let rj = json(&cut.join("run.json"));
    assert_eq!(rj["chunks_reused"], 1);
    assert_eq!(rj["chunks_rejected"].as_array().unwrap().len(), 2);
}

// ---------------------------------------------------------------- 4: engines per chunk

#[test]
fn a_resume_on_another_engine_records_every_engine() {
    if !super::common::have_gpu() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("mixed");
    let o = sweep_env(
        &small(),
        &out,
        &["--backend", "gpu", "--stop-after-chunks", "2"],
        &[],
    );
    assert!(!o.status.success());
    ok(&sweep(&small(), &out, &["--backend", "cpu", "--resume"]));
    let m = json(&out.join("manifest.json"));
    let backends: Vec<&str> = m["done"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["backend"].as_str().unwrap())
        .collect();
    assert_eq!(backends, ["gpu", "gpu", "cpu", "cpu", "cpu"]);
    let rj = json(&out.join("run.json"));
    assert_eq!(rj["backend"], "mixed (cpu, gpu)", "{rj:#}");
    let engines = rj["engines"].as_array().unwrap();
    assert_eq!(engines.len(), 2, "{rj:#}");
    assert_eq!(engines[0]["backend"], "gpu");
    assert_eq!(engines[0]["chunks"], 2);
    assert_eq!(engines[1]["backend"], "cpu");
    assert_eq!(engines[1]["chunks"], 3);
    assert_eq!(engines[1]["rows"], 12);
    assert!(engines[1]["engine"]
        .as_str()
        .unwrap()
        .starts_with("cpu (f64"));
    // A single-engine run lists its one engine.
    let one = d.path().join("one");
    ok(&sweep(&small(), &one, &["--backend", "cpu"]));
    let rj = json(&one.join("run.json"));
    assert_eq!(rj["backend"], "cpu");
    assert_eq!(rj["engines"].as_array().unwrap().len(), 1);
    assert_eq!(rj["engines"][0]["chunks"], 5);
}

// ---------------------------------------------------------------- 5: map --out

#[test]
fn map_refuses_to_overwrite_its_input_or_a_run_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("q");
    ok(&sweep(&small(), &out, &["--backend", "cpu"]));
    let results = out.join("results.csv");
    let before = std::fs::read(&results).unwrap();
    let map = |dest: &Path| {
        let mut c = cmd(&["map"]);
        c.arg(&results).args([
            "--x",
            "speed_ratio",
            "--y",
            "backlash_um",
            "--metric",
            "dte_pp_um",
            "--where",
            "load_n_per_mm=10",
            "--out",
        ]);
        c.arg(dest).output().unwrap()
    };
    // The reproduction, and the same file by another spelling.
    for dest in [results.clone(), out.join("maps/../results.csv")] {
        let o = map(&dest);
        code(&o, 2);
        assert!(
            stderr(&o).contains("is the input results.csv")
                || stderr(&o).contains("is an input of this command"),
            "{}",
            text(&o)
        );
    }
    for dest in [
        out.join("new.csv"),
        out.join("chunks/x.csv"),
        out.join("run.png"),
    ] {
        let o = map(&dest);
        code(&o, 2);
        assert!(stderr(&o).contains("outside its maps/"), "{}", text(&o));
        assert!(!dest.exists());
    }
    assert_eq!(std::fs::read(&results).unwrap(), before);
    ok(&map(&out.join("maps/extra.png")));
    ok(&map(&d.path().join("elsewhere.svg")));
}

// ---------------------------------------------------------------- 6: bench bounds

#[test]
fn bench_refuses_out_of_range_arguments_without_panicking() {
    for (args, field) in [
        (&["--lanes", "4000000000"][..], "--lanes"),
        (&["--lanes", "0"][..], "--lanes"),
        (&["--repeat", "0"][..], "--repeat"),
        (&["--repeat", "100000"][..], "--repeat"),
        (&["--steps", "100"][..], "--steps"),
        (&["--steps", "0"][..], "--steps"),
        (&["--steps", "1001"][..], "--steps"),
    ] {
        let o = run(&[&["bench", "--backend", "cpu"][..], args].concat());
        code(&o, 2);
        let e = stderr(&o);
        assert!(
            e.contains(&format!("`{field}`")) && e.contains("must be"),
            "{args:?}: {e}"
        );
        assert!(!e.contains("panicked") && !e.contains("backtrace"), "{e}");
    }
    let o = run(&[
        "bench",
        "--backend",
        "cpu",
        "--lanes",
        "8",
        "--steps",
        "250",
        "--repeat",
        "1",
    ]);
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("lanes: 8  steps/lane: 250  runs: 1"),
        "{}",
        text(&o)
    );
}

// ---------------------------------------------------------------- 10: exit codes

#[test]
fn missing_or_unreadable_inputs_exit_2_and_output_failures_exit_1() {
    let d = tempfile::tempdir().unwrap();
    let missing = d.path().join("missing.toml");
    let out = d.path().join("out");
    let m = missing.to_str().unwrap();
    for args in [
        vec!["sweep", m, "--out", out.to_str().unwrap()],
        vec!["simulate", m],
        vec!["stiffness", m],
    ] {
        let o = run(&args);
        code(&o, 2);
        assert!(stderr(&o).contains("missing.toml"), "{}", text(&o));
    }
    assert!(!out.exists());
    // A referenced pair file that is missing.
    let f = d.path().join("refs.toml");
    let src = std::fs::read_to_string(small()).unwrap();
    let body = src.split("[stiffness]").nth(1).unwrap();
    std::fs::write(
        &f,
        format!("pair = \"no/such/pair.toml\"\n[stiffness]{body}"),
    )
    .unwrap();
    let o = sweep(&f, &out, &["--backend", "cpu"]);
    code(&o, 2);
    // A directory where a file is expected.
    let adir = d.path().join("adir");
    std::fs::create_dir(&adir).unwrap();
    let o = sweep(&adir, &out, &["--backend", "cpu"]);
    code(&o, 2);
    // An unreadable file (unless running as root, who reads anything).
    let locked = d.path().join("locked.toml");
    std::fs::copy(small(), &locked).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o000)).unwrap();
    if std::fs::read(&locked).is_err() {
        code(&sweep(&locked, &out, &["--backend", "cpu"]), 2);
    }
    // --out naming a file is bad input; a directory that cannot be created is a failure (1).
    let file = d.path().join("plain.txt");
    std::fs::write(&file, "x").unwrap();
    code(&sweep(&small(), &file, &["--backend", "cpu"]), 2);
    let o = sweep(&small(), &file.join("sub"), &["--backend", "cpu"]);
    code(&o, 1);
}

// ---------------------------------------------------------------- 11: SIGTERM, SIGHUP

#[test]
fn sigterm_and_sighup_leave_a_resumable_directory() {
    let d = tempfile::tempdir().unwrap();
    let whole = d.path().join("whole");
    let cut = d.path().join("cut");
    ok(&sweep(&small(), &whole, &SLOW));
    for sig in ["TERM", "HUP"] {
        let a = if sig == "TERM" {
            spawn_sweep(&small(), &cut, &SLOW)
        } else {
            spawn_sweep(&small(), &cut, &[&SLOW[..], &["--resume"]].concat())
        };
        let before = names(&cut.join("chunks")).len();
        wait_for("a chunk", || names(&cut.join("chunks")).len() > before);
        signal(&a, sig);
        let o = a.wait_with_output().unwrap();
        code(&o, 130);
        let e = stderr(&o);
        assert!(
            e.contains("interrupted by a signal") && e.contains("resumable"),
            "{e}"
        );
        assert!(e.contains("--resume"), "{e}");
        assert!(!e.contains("error:"), "{e}");
        assert!(!cut.join("gearsweep.lock").exists(), "lock released");
        assert!(!cut.join("results.csv").exists());
        // Every chunk on disk is recorded in the manifest.
        let m = json(&cut.join("manifest.json"));
        assert_eq!(
            m["done"].as_array().unwrap().len(),
            names(&cut.join("chunks")).len()
        );
    }
    let r = sweep(&small(), &cut, &[&SLOW[..], &["--resume"]].concat());
    ok(&r);
    assert!(
        stderr(&r).lines().all(|l| !l.starts_with("warning: chunk")),
        "{}",
        text(&r)
    );
    same_file(&whole.join("results.csv"), &cut.join("results.csv"));
}

// ---------------------------------------------------------------- 12: --force, wording

#[test]
fn force_replaces_a_run_of_gearsweeps_files_and_a_changed_plan_gets_the_resume_command() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("main");
    ok(&sweep(&small(), &out, &["--backend", "cpu"]));
    let first = std::fs::read(out.join("results.csv")).unwrap();
    // Re-running the job: refused, worded as complete.
    let o = sweep(&small(), &out, &["--backend", "cpu"]);
    code(&o, 2);
    let e = stderr(&o);
    assert!(e.contains("complete") && e.contains("--force"), "{e}");
    assert!(!e.contains("to finish it"), "{e}");
    // --force runs it again and swaps it in; nothing left beside it.
    let o = sweep(&small(), &out, &["--backend", "cpu", "--force"]);
    ok(&o);
    assert_eq!(std::fs::read(out.join("results.csv")).unwrap(), first);
    assert_eq!(names(d.path()), ["main"]);
    assert_eq!(
        names(&out),
        [
            "manifest.json",
            "maps",
            "poincare.csv",
            "report.html",
            "results.csv",
            "run.json"
        ]
    );
    // --force onto another sweep's run (another --set).
    let o = sweep(
        &small(),
        &out,
        &[
            "--backend",
            "cpu",
            "--force",
            "--set",
            "excitation.ste_amplitude_um=1.0",
        ],
    );
    ok(&o);
    assert_eq!(
        json(&out.join("manifest.json"))["sets"][0],
        "excitation.ste_amplitude_um=1.0"
    );
    assert_ne!(std::fs::read(out.join("results.csv")).unwrap(), first);
    // A file that is not gearsweep's: --force refuses and touches nothing.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join("maps").join("sketch.odg"), "mine").unwrap();
    let o = sweep(&small(), &out, &["--backend", "cpu", "--force"]);
    code(&o, 2);
    let e = stderr(&o);
    assert!(
        e.contains("notes.txt") && e.contains("maps/sketch.odg"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(out.join("results.csv").exists());
    assert_eq!(names(d.path()), ["main"]);
    // --force with --resume is a usage error.
    code(&sweep(&small(), &out, &["--force", "--resume"]), 2);

    // A resume refused for a changed plan prints the command that resumes the run it holds.
    let cut = d.path().join("cut");
    let set = "sweep.backlash_um=[5, 20, 40]";
    let o = sweep_env(
        &small(),
        &cut,
        &["--backend", "cpu", "--set", set, "--stop-after-chunks", "2"],
        &[],
    );
    assert!(!o.status.success());
    let o = sweep(&small(), &cut, &["--backend", "cpu", "--resume"]);
    code(&o, 2);
    let e = stderr(&o);
    let resume = e
        .split('`')
        .find(|s| s.starts_with("gearsweep sweep ") && s.contains("--resume"))
        .unwrap_or_else(|| panic!("no resume command in: {e}"))
        .to_string();
    assert!(resume.contains(&format!("--set '{set}'")), "{resume}");
    // ... and it works, as printed.
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "{} --backend cpu",
            resume.replacen("gearsweep", BIN, 1)
        ))
        .output()
        .unwrap();
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("30 rows, 2 chunk(s) reused"),
        "{}",
        text(&o)
    );
}

// ---------------------------------------------------------------- 13: --backend auto

#[test]
fn auto_calibrates_both_engines_on_a_cpu_type_adapter_and_runs_the_faster() {
    let d = tempfile::tempdir().unwrap();
    let devices = run(&["devices"]);
    let listing = String::from_utf8_lossy(&devices.stdout).into_owned();
    let only_cpu_type = devices.status.success()
        && listing.contains("compute shaders: yes")
        && listing
            .lines()
            .filter(|l| l.contains("compute shaders: yes"))
            .all(|l| l.contains("type Cpu"));
    let o = Command::new(BIN)
        .arg("sweep")
        .arg(small())
        .arg("--out")
        .arg(d.path().join("auto"))
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove(gearsweep::integrators::gpu::context::ADAPTER_ENV)
        .output()
        .unwrap();
    ok(&o);
    let e = stderr(&o);
    assert!(!e.contains("error:"), "{e}");
    let rj = json(&d.path().join("auto/run.json"));
    if only_cpu_type {
        // Both engines integrated the calibration lanes; the faster one runs.
        let rate = |tag: &str| -> f64 {
            let i = e.find(tag).unwrap_or_else(|| panic!("no {tag:?} in: {e}")) + tag.len();
            let v = e[i..].split([',', ' ']).next().unwrap();
            v.parse()
                .unwrap_or_else(|_| panic!("{v:?} after {tag:?}: {e}"))
        };
        let (c, g) = (
            rate("calibrated on this sweep's lanes: cpu "),
            rate("(CPU-type) "),
        );
        let want = if g > c { "gpu" } else { "cpu" };
        assert_eq!(rj["backend"], want, "cpu {c:e}, gpu {g:e}: {e}");
        // --backend gpu still runs the shader on it.
        let o = Command::new(BIN)
            .arg("sweep")
            .arg(small())
            .arg("--out")
            .arg(d.path().join("gpu"))
            .args(["--backend", "gpu"])
            .env_remove("XDG_RUNTIME_DIR")
            .output()
            .unwrap();
        ok(&o);
        assert!(!stderr(&o).contains("error:"), "{}", text(&o));
        assert_eq!(json(&d.path().join("gpu/run.json"))["backend"], "gpu");
    } else if !listing.contains("compute shaders: yes") {
        assert!(e.contains("engine cpu (auto: no GPU adapter"), "{e}");
    } else {
        assert_eq!(rj["backend"], "gpu", "{e}");
        assert!(e.contains("(auto: "), "{e}");
    }
}

// ---------------------------------------------------------------- 14: plan, --dry-run

/// "results.csv ≈ 4.2 kB" in bytes.
fn estimated_bytes(e: &str) -> f64 {
    let s = e
        .split("results.csv ≈ ")
        .nth(1)
        .expect("an output size estimate");
    let mut w = s.split_whitespace();
    let x: f64 = w.next().unwrap().parse().unwrap();
    x * match w.next().unwrap() {
        "B" => 1.0,
        "kB" => 1e3,
        "MB" => 1e6,
        "GB" => 1e9,
        u => panic!("unit {u}"),
    }
}

#[test]
fn the_plan_is_printed_before_integrating_and_dry_run_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("dry");
    let o = sweep(&small(), &out, &["--backend", "cpu", "--dry-run"]);
    ok(&o);
    let e = stderr(&o);
    assert!(
        e.contains(
            "plan: 20 point(s), 20 row(s) in 5 chunk(s), 20 × 7680 steps = 1.536e5 lane-steps"
        ),
        "{e}"
    );
    assert!(
        e.contains("estimated ") && e.contains("lane-steps/s (calibrated on 4 lanes"),
        "{e}"
    );
    assert!(
        e.contains("--dry-run: nothing integrated, nothing written"),
        "{e}"
    );
    assert!(!out.exists(), "--dry-run wrote {}", out.display());
    assert!(names(d.path()).is_empty());
    // A real run prints the same plan first, and the size estimate is close.
    let o = sweep(&small(), &out, &["--backend", "cpu"]);
    ok(&o);
    let e = stderr(&o);
    let plan_at = e.find("plan: ").unwrap();
    assert!(!e[..plan_at].contains("wrote"));
    let real = std::fs::metadata(out.join("results.csv")).unwrap().len() as f64;
    let est = estimated_bytes(&e);
    assert!(
        (est / real - 1.0).abs() < 0.25,
        "estimated {est} B, wrote {real} B"
    );
    // --dry-run on an existing run says what it holds and leaves it as it is.
    let before = names(&out);
    let o = sweep(&small(), &out, &["--backend", "cpu", "--dry-run"]);
    ok(&o);
    assert!(stderr(&o).contains("holds a finished run"), "{}", text(&o));
    assert_eq!(names(&out), before);
}
