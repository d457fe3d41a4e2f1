//! Sharded sweeps and `gearsweep merge`, end to end through the real binary: `--shard K/N` and
//! `--shard auto` (Slurm array and Kubernetes index variables), the shard identity in run.json,
//! merged == unsharded byte for byte (with and without continuation, and with empty shards),
//! and every refusal of `merge` (different file, plan, version, shard count; duplicate, missing
//! and unfinished shards; damaged rows; a moved sweep file), each writing nothing.
//! The partition itself (balance, lines whole, every unit once) is tested in tests/sweep.rs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use super::common::BIN;

/// Scheduler variables a test must not inherit (cargo test may itself run inside a Slurm job).
const SCHEDULER_VARS: [&str; 9] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_JOB_ID",
    "JOB_COMPLETION_INDEX",
    "GEARSWEEP_SHARD_COUNT",
    "GEARSWEEP_SHARD_FIRST",
];

use super::common::fixture;

fn gearsweep(args: &[&std::ffi::OsStr], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(BIN);
    c.args(args);
    for k in SCHEDULER_VARS {
        c.env_remove(k);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run gearsweep")
}

fn os(s: &str) -> &std::ffi::OsStr {
    std::ffi::OsStr::new(s)
}

/// `gearsweep sweep FILE --backend cpu --out OUT [--shard SHARD] extra...`
fn sweep(file: &Path, out: &Path, shard: Option<&str>, extra: &[&str]) -> Output {
    sweep_env(file, out, shard, extra, &[])
}

fn sweep_env(
    file: &Path,
    out: &Path,
    shard: Option<&str>,
    extra: &[&str],
    env: &[(&str, &str)],
) -> Output {
    let mut a: Vec<&std::ffi::OsStr> = vec![
        os("sweep"),
        file.as_os_str(),
        os("--backend"),
        os("cpu"),
        os("--out"),
        out.as_os_str(),
    ];
    if let Some(s) = shard {
        a.push(os("--shard"));
        a.push(os(s));
    }
    a.extend(extra.iter().map(|x| os(x)));
    gearsweep(&a, env)
}

fn merge(dirs: &[PathBuf], out: &Path, extra: &[&str]) -> Output {
    let mut a: Vec<&std::ffi::OsStr> = vec![os("merge")];
    a.extend(dirs.iter().map(|d| d.as_os_str()));
    a.push(os("--out"));
    a.push(out.as_os_str());
    a.extend(extra.iter().map(|x| os(x)));
    gearsweep(&a, &[])
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", text(o));
}

/// Asserts exit code 2 with `needle` in stderr.
fn refused(o: &Output, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "{}", text(o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains(needle), "expected {needle:?} in: {e}");
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Runs all N shards of `file` into `root/shard-K`; returns the directories.
fn shards(file: &Path, root: &Path, n: usize, extra: &[&str]) -> Vec<PathBuf> {
    (0..n)
        .map(|k| {
            let d = root.join(format!("shard-{k}"));
            ok(&sweep(file, &d, Some(&format!("{k}/{n}")), extra));
            d
        })
        .collect()
}

fn assert_same_file(a: &Path, b: &Path) {
    let (x, y) = (
        std::fs::read_to_string(a).unwrap(),
        std::fs::read_to_string(b).unwrap(),
    );
    assert_eq!(x, y, "{} vs {}", a.display(), b.display());
}

#[test]
fn merged_shards_equal_an_unsharded_run_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for (file, ns) in [
        ("small.toml", &[3usize, 24][..]), // 20 units: 24 shards leaves some empty
        ("shard_continuation.toml", &[2, 3][..]),
    ] {
        let f = fixture(file);
        let whole = dir.path().join(format!("{file}-whole"));
        ok(&sweep(&f, &whole, None, &[]));
        for &n in ns {
            let root = dir.path().join(format!("{file}-{n}"));
            let mut ds = shards(&f, &root, n, &[]);
            ds.reverse(); // any order
            let out = root.join("merged");
            let o = merge(&ds, &out, &[]);
            ok(&o);
            assert!(
                String::from_utf8_lossy(&o.stdout).contains(&format!("merged {n} shard(s) (cpu)")),
                "{}",
                text(&o)
            );
            assert_same_file(&out.join("results.csv"), &whole.join("results.csv"));
            // The maps are drawn by the same function from the same table.
            for m in std::fs::read_dir(whole.join("maps")).into_iter().flatten() {
                let m = m.unwrap().path();
                let name = m.file_name().unwrap();
                assert_eq!(
                    std::fs::read(&m).unwrap(),
                    std::fs::read(out.join("maps").join(name)).unwrap(),
                    "{name:?}"
                );
            }
            let rj = json(&out.join("run.json"));
            let wj = json(&whole.join("run.json"));
            for k in [
                "plan_sha256",
                "input_sha256",
                "rows",
                "points",
                "lane_steps",
            ] {
                assert_eq!(rj[k], wj[k], "{k}");
            }
            assert_eq!(rj["shard"], serde_json::json!([0, 1]));
            assert_eq!(rj["backend"], "cpu");
            assert_eq!(rj["merged_from"].as_array().unwrap().len(), n);
            assert!(rj.get("shard_identity").is_none());
            // The merged directory is a finished sweep: --resume has nothing to do, and it can
            // itself be merged as the single shard 0/1.
            let m = json(&out.join("manifest.json"));
            assert_eq!(m["complete"], true);
            ok(&sweep(&f, &out, None, &["--resume"]));
            assert_same_file(&out.join("results.csv"), &whole.join("results.csv"));
            let again = root.join("again");
            ok(&merge(std::slice::from_ref(&out), &again, &[]));
            assert_same_file(&again.join("results.csv"), &whole.join("results.csv"));
            // Merging again into the same directory is allowed (same sweep), and identical.
            ok(&merge(&ds, &out, &[]));
            assert_same_file(&out.join("results.csv"), &whole.join("results.csv"));
        }
    }
}

#[test]
fn shard_identity_is_recorded_in_run_json() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture("shard_continuation.toml");
    let d = dir.path().join("s1");
    let o = sweep(&f, &d, Some("1/2"), &[]);
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("shard 1/2 (--shard 1/2): units 2..4 of 4"),
        "{}",
        text(&o)
    );
    let id = &json(&d.join("run.json"))["shard_identity"];
    assert_eq!(id["index"], 1);
    assert_eq!(id["count"], 2);
    assert_eq!(id["units"], serde_json::json!([2, 4]));
    assert_eq!(id["total_units"], 4);
    // Units 2 and 3 are line 1 (backlash 20) up and down: points 5..9, 10 rows.
    assert_eq!(id["point_ids"], serde_json::json!([5, 9]));
    assert_eq!(id["points"], 5);
    assert_eq!(id["rows"], 10);
    assert_eq!(id["total_rows"], 20);
    assert_eq!(id["gearsweep_version"], env!("CARGO_PKG_VERSION"));
    let m = json(&d.join("manifest.json"));
    assert_eq!(id["input_sha256"], m["input_sha256"]);
    assert_eq!(id["plan_sha256"], m["plan_sha256"]);
    assert!(Path::new(id["file_absolute"].as_str().unwrap()).is_absolute());
    // Shards do not draw maps (the merge does).
    assert!(!d.join("maps").exists());
}

#[test]
fn shard_auto_reads_slurm_and_kubernetes_variables() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture("small.toml");
    let reference = dir.path().join("ref");
    ok(&sweep(&f, &reference, Some("2/3"), &[]));

    // --array=1-3: task 3 is shard 2 of 3.
    let slurm = dir.path().join("slurm");
    let o = sweep_env(
        &f,
        &slurm,
        Some("auto"),
        &[],
        &[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_JOB_ID", "77"),
        ],
    );
    ok(&o);
    assert_same_file(&slurm.join("results.csv"), &reference.join("results.csv"));
    let id = &json(&slurm.join("run.json"))["shard_identity"];
    assert_eq!(
        (id["index"].clone(), id["count"].clone()),
        (2.into(), 3.into())
    );
    assert!(id["source"]
        .as_str()
        .unwrap()
        .contains("SLURM_ARRAY_TASK_ID=3"));
    assert!(id["ran_on"].as_str().unwrap().starts_with("slurm job 77_3"));

    // Kubernetes Indexed Job.
    let k8s = dir.path().join("k8s");
    ok(&sweep_env(
        &f,
        &k8s,
        Some("auto"),
        &[],
        &[
            ("JOB_COMPLETION_INDEX", "2"),
            ("GEARSWEEP_SHARD_COUNT", "3"),
        ],
    ));
    assert_same_file(&k8s.join("results.csv"), &reference.join("results.csv"));

    // A one-index resubmission (sbatch --array=2) with the count pinned resumes shard 2/3 ...
    let cut = dir.path().join("cut");
    let pinned = [
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_MIN", "2"),
        ("SLURM_ARRAY_TASK_MAX", "2"),
        ("SLURM_ARRAY_TASK_COUNT", "1"),
        ("GEARSWEEP_SHARD_COUNT", "3"),
    ];
    ok(&sweep_env(&f, &cut, Some("2/3"), &[], &[]));
    ok(&sweep_env(&f, &cut, Some("auto"), &["--resume"], &pinned));
    assert_same_file(&cut.join("results.csv"), &reference.join("results.csv"));
    // ... and without the pin Slurm's one-task array reads as 0/1: the resume check refuses
    // the directory of shard 2/3 instead of overwriting it.
    refused(
        &sweep_env(&f, &cut, Some("auto"), &["--resume"], &pinned[..4]),
        "different sweep",
    );
    assert_same_file(&cut.join("results.csv"), &reference.join("results.csv"));

    // Errors before anything is written.
    for (env, needle) in [
        (&[][..], "neither SLURM_ARRAY_TASK_ID"),
        (
            &[("SLURM_ARRAY_TASK_ID", "1")][..],
            "SLURM_ARRAY_TASK_COUNT is not set",
        ),
        (
            &[("JOB_COMPLETION_INDEX", "1")][..],
            "GEARSWEEP_SHARD_COUNT is not set",
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "7"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "7"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ][..],
            "not one range",
        ),
    ] {
        let d = dir.path().join("never");
        refused(&sweep_env(&f, &d, Some("auto"), &[], env), needle);
        assert!(!d.exists(), "{needle}: wrote {}", d.display());
    }
    let d = dir.path().join("never");
    for bad in ["3/3", "1/0", "x/2", "2"] {
        let o = sweep(&f, &d, Some(bad), &[]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("--shard"),
            "{}",
            text(&o)
        );
        assert!(!d.exists());
    }
}

#[test]
fn merge_refuses_inconsistent_or_incomplete_shard_sets_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let f = fixture("small.toml");
    let good = shards(&f, &root.join("a"), 3, &[]);
    let out = root.join("merged");
    let check = |dirs: &[PathBuf], needle: &str| {
        refused(&merge(dirs, &out, &[]), needle);
        assert!(
            !out.exists(),
            "{needle}: the refused merge wrote {}",
            out.display()
        );
    };
    let copy = |from: &Path, to: &Path| {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            if e.path().is_file() {
                std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
            }
        }
    };
    let edit = |path: &Path, from: &str, to: &str| {
        let s = std::fs::read_to_string(path).unwrap();
        assert!(s.contains(from), "{from} in {}", path.display());
        std::fs::write(path, s.replacen(from, to, 1)).unwrap();
    };

    // Missing: named, with the directory it would be in.
    check(
        &[good[0].clone(), good[2].clone()],
        "missing shard(s) 1 of 3",
    );
    check(
        &[good[0].clone(), good[2].clone()],
        &format!("expected {}", good[1].display()),
    );
    check(&[good[2].clone()], "missing shard(s) 0, 1 of 3");
    // Duplicate: the same directory twice, and a copy.
    check(
        &[
            good[0].clone(),
            good[1].clone(),
            good[1].clone(),
            good[2].clone(),
        ],
        "shard 1/3",
    );
    let dup = root.join("dup");
    copy(&good[1], &dup);
    check(
        &[
            good[0].clone(),
            good[1].clone(),
            dup.clone(),
            good[2].clone(),
        ],
        "is given more than once",
    );
    // A different sweep file (one byte more).
    let other_file = root.join("other.toml");
    let mut t = std::fs::read_to_string(&f).unwrap();
    t.push_str("\n# another file\n");
    std::fs::write(&other_file, &t).unwrap();
    let other = root.join("other-1");
    ok(&sweep(&other_file, &other, Some("1/3"), &[]));
    check(
        &[good[0].clone(), other.clone(), good[2].clone()],
        "different sweep files",
    );
    // The same file with a different --set.
    let set = root.join("set-1");
    ok(&sweep(
        &f,
        &set,
        Some("1/3"),
        &["--set", "excitation.ste_amplitude_um=1.0"],
    ));
    check(
        &[good[0].clone(), set.clone(), good[2].clone()],
        "different plans",
    );
    // Different shard counts.
    let two = shards(&f, &root.join("two"), 2, &[]);
    check(
        &[two[0].clone(), good[1].clone(), good[2].clone()],
        "different numbers of shards",
    );
    // A shard from another gearsweep version, and a whole set from another version.
    let old = root.join("old-1");
    copy(&good[1], &old);
    edit(
        &old.join("manifest.json"),
        &format!("\"gearsweep_version\": \"{}\"", env!("CARGO_PKG_VERSION")),
        "\"gearsweep_version\": \"0.0.1\"",
    );
    check(
        &[good[0].clone(), old.clone(), good[2].clone()],
        "different gearsweep versions",
    );
    check(std::slice::from_ref(&old), "made by gearsweep 0.0.1");

    // Unfinished: a shard stopped after 1 of its 2 chunks (chunk_lanes = 4, 7 units).
    let cut = root.join("cut").join("shard-0");
    let o = sweep_env(&f, &cut, Some("0/3"), &["--stop-after-chunks", "1"], &[]);
    assert!(!o.status.success());
    let set3 = [cut.clone(), good[1].clone(), good[2].clone()];
    check(&set3, "shard 0/3 in");
    check(&set3, "is not finished (1 of 2 chunk(s) on disk)");
    check(&set3, "--resume");
    // Missing and unfinished are reported together.
    check(&[cut.clone(), good[2].clone()], "missing shard(s) 1 of 3");
    // Resumed, it merges.
    ok(&sweep(&f, &cut, Some("0/3"), &["--resume"]));
    ok(&merge(&set3, &root.join("after-resume"), &[]));

    // Damaged rows: a point id changed.
    let bad = root.join("bad-1");
    copy(&good[1], &bad);
    edit(&bad.join("results.csv"), "\n8,", "\n9,");
    // (Refused by the digest the shard recorded, before its rows are read.)
    check(
        &[good[0].clone(), bad.clone(), good[2].clone()],
        "shard 1/3: ",
    );
    check(
        &[good[0].clone(), bad.clone(), good[2].clone()],
        "results.csv is not the file the run wrote",
    );
    // A row removed.
    let short = root.join("short-1");
    copy(&good[1], &short);
    let s = std::fs::read_to_string(short.join("results.csv")).unwrap();
    let cut_at = s.trim_end().rfind('\n').unwrap();
    std::fs::write(short.join("results.csv"), &s[..=cut_at]).unwrap();
    check(
        &[good[0].clone(), short.clone(), good[2].clone()],
        "results.csv is not the file the run wrote",
    );
    // Not a shard directory.
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    check(std::slice::from_ref(&empty), "holds no manifest.json");
    // --out is one of the shards.
    refused(
        &merge(&good, &good[1], &[]),
        "is one of the shard directories",
    );
    // --out already holds another sweep.
    let taken = root.join("taken");
    ok(&sweep(&other_file, &taken, None, &[]));
    refused(&merge(&good, &taken, &[]), "already holds another sweep");

    // The sweep file moved: merge says so, --file finds it, a different file is refused.
    let moved_src = root.join("moved.toml");
    std::fs::copy(&f, &moved_src).unwrap();
    let moved = shards(&moved_src, &root.join("m"), 3, &[]);
    let gone = root.join("gone.toml");
    std::fs::rename(&moved_src, &gone).unwrap();
    refused(&merge(&moved, &out, &[]), "pass --file PATH");
    assert!(!out.exists());
    refused(
        &merge(&moved, &out, &["--file", other_file.to_str().unwrap()]),
        "is not the file the shards ran",
    );
    assert!(!out.exists());
    ok(&merge(&moved, &out, &["--file", gone.to_str().unwrap()]));
    assert_same_file(
        &out.join("results.csv"),
        &root.join("after-resume").join("results.csv"),
    );
}

#[test]
fn cpu_and_gpu_shards_merge() {
    if !super::common::have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let f = fixture("shard_continuation.toml");
    let whole = dir.path().join("whole");
    ok(&sweep(&f, &whole, None, &[]));
    let n = 3;
    let ds: Vec<PathBuf> = (0..n)
        .map(|k| {
            let d = dir.path().join(format!("shard-{k}"));
            let backend = if k == 1 { "gpu" } else { "cpu" };
            let mut a: Vec<&std::ffi::OsStr> = vec![os("sweep"), f.as_os_str(), os("--out")];
            a.push(d.as_os_str());
            let shard = format!("{k}/{n}");
            a.extend([os("--backend"), os(backend), os("--shard"), os(&shard)]);
            ok(&gearsweep(&a, &[]));
            d
        })
        .collect();
    let out = dir.path().join("merged");
    let o = merge(&ds, &out, &[]);
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("(cpu, gpu)"),
        "{}",
        text(&o)
    );
    let rj = json(&out.join("run.json"));
    assert_eq!(rj["backend"], "mixed (cpu, gpu)");
    let per: Vec<_> = rj["merged_from"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["backend"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(per, ["cpu", "gpu", "cpu"]);
    // Same rows in the same order (point_id, direction); the values of the GPU shard are f32.
    let ids = |p: &Path| -> Vec<(String, String)> {
        let mut r = csv::Reader::from_path(p).unwrap();
        r.records()
            .map(|x| {
                let x = x.unwrap();
                (x[0].to_string(), x[1].to_string())
            })
            .collect()
    };
    assert_eq!(
        ids(&out.join("results.csv")),
        ids(&whole.join("results.csv"))
    );
    let merged = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let reference = std::fs::read_to_string(whole.join("results.csv")).unwrap();
    let (m, r): (Vec<&str>, Vec<&str>) = (merged.lines().collect(), reference.lines().collect());
    let [a, b] = json(&ds[1].join("manifest.json"))["units"]
        .as_array()
        .map(|u| {
            [
                u[0].as_u64().unwrap() as usize,
                u[1].as_u64().unwrap() as usize,
            ]
        })
        .unwrap();
    let rows_per_unit = 5;
    // Outside the GPU shard the rows are the CPU's, byte for byte.
    for (i, (x, y)) in m.iter().zip(&r).enumerate() {
        let row = i.checked_sub(1);
        let in_gpu = row.is_some_and(|j| (a * rows_per_unit..b * rows_per_unit).contains(&j));
        if !in_gpu {
            assert_eq!(x, y, "line {i}");
        }
    }
}
