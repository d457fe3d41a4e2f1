//! Helpers shared by the integration tests: the binary, the fixtures, and the one GPU gate.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The gearsweep binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_gearsweep");

/// A path in the repository.
pub fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// A sweep fixture in `tests/fixtures/sweep`.
pub fn fixture(name: &str) -> PathBuf {
    repo("tests/fixtures/sweep").join(name)
}

/// Runs the binary with `args`; returns its output.
pub fn gearsweep(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("run gearsweep")
}

/// Reports a skipped test where it is seen: straight to the process's stderr (libtest
/// captures `eprintln!` of passing tests), as `SKIPPED <test>: <why>`.
pub fn skipped(why: &str) {
    let name = std::thread::current()
        .name()
        .unwrap_or("(unnamed test)")
        .to_string();
    let _ = writeln!(std::io::stderr(), "SKIPPED {name}: {why}");
}

/// True when `GEARSWEEP_REQUIRE_GPU=1` (CI): a missing adapter is then a failure.
pub fn gpu_required() -> bool {
    std::env::var("GEARSWEEP_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// The GPU gate: `true` when a GPU adapter exists; otherwise the test is reported skipped
/// (visibly) and this returns `false` — or it panics under `GEARSWEEP_REQUIRE_GPU=1`.
pub fn have_gpu() -> bool {
    match gearsweep::integrators::gpu::context::GpuContext::open(None) {
        Ok(_) => true,
        Err(e) => {
            assert!(
                !gpu_required(),
                "GEARSWEEP_REQUIRE_GPU=1 but no GPU adapter: {e}"
            );
            skipped(&format!("no GPU adapter ({e})"));
            false
        }
    }
}

/// Runs the binary with `args`, asserting it exits 0; returns its output.
pub fn run_ok(args: &[&str]) -> Output {
    let o = gearsweep(args);
    assert!(
        o.status.success(),
        "gearsweep {}: {}\n{}",
        args.join(" "),
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// `gearsweep sweep FILE --backend cpu --out OUT extra...`, whatever its exit. Scheduler
/// variables are not inherited (a test may run inside a Slurm job).
pub fn sweep_cpu_output(file: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut c = Command::new(BIN);
    c.arg("sweep")
        .arg(file)
        .args(["--backend", "cpu", "--out"])
        .arg(out)
        .args(extra);
    for k in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "JOB_COMPLETION_INDEX",
        "GEARSWEEP_SHARD_COUNT",
    ] {
        c.env_remove(k);
    }
    c.output().expect("run gearsweep")
}

/// [`sweep_cpu_output`], asserting it exits 0.
pub fn sweep_cpu(file: &Path, out: &Path, extra: &[&str]) -> Output {
    let o = sweep_cpu_output(file, out, extra);
    assert!(
        o.status.success(),
        "sweep {}: {}\n{}",
        file.display(),
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}
