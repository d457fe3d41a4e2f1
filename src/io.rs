//! Small file helpers: every output file is written atomically (temporary file, then rename).

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary sibling used while `path` is being written.
fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

/// Writes `bytes` to `path` atomically: a reader sees the old file or the whole new one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = tmp_path(path);
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Renders into a temporary file with `f`, then renames it onto `path` (for writers such as
/// plotters that want a path). The temporary keeps `path`'s extension so format detection works.
pub fn write_atomic_with(path: &Path, f: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("tmp");
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
    let tmp = path.with_file_name(format!(".{stem}.{}.tmp.{ext}", std::process::id()));
    if let Err(e) = f(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// The files a sweep's run directory owns (its results, Poincaré samples, provenance, resume
/// manifest and lock): no command writes one of them except the sweep (or merge) of that run.
pub const RUN_FILES: [&str; 7] = [
    "results.csv",
    "poincare.csv",
    "results.parquet",
    "poincare.parquet",
    "run.json",
    "manifest.json",
    "gearsweep.lock",
];

/// Files that mark a directory as a sweep's run directory.
const RUN_MARKERS: [&str; 2] = ["manifest.json", "run.json"];

/// `p` made absolute and resolved as the OS will when a writer creates it: its longest existing
/// prefix through links (and its `..`), the rest with `.` and `..` taken lexically (the
/// directories may not exist yet: `run/maps/../results.csv` is `run/results.csv` even before
/// `run/maps/` exists, which is where a writer creating the missing directories puts it).
fn resolved(p: &Path) -> PathBuf {
    use std::path::Component;
    let a = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let comps: Vec<Component> = a.components().collect();
    for k in (1..=comps.len()).rev() {
        let head: PathBuf = comps[..k].iter().collect();
        if let Ok(mut real) = std::fs::canonicalize(&head) {
            for c in &comps[k..] {
                match c {
                    Component::CurDir => {}
                    Component::ParentDir => {
                        real.pop();
                    }
                    c => real.push(c),
                }
            }
            return real;
        }
    }
    a
}

/// True when `a` and `b` name the same file (the same resolved path, or one file through a
/// link).
fn same_file(a: &Path, b: &Path) -> bool {
    if resolved(a) == resolved(b) {
        return true;
    }
    #[cfg(unix)]
    {
        // One file under two names (a hard link).
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    false
}

/// The one output-path guard of every command that writes a file: refuses (input error on
/// `field`, nothing written) an `out` that is one of the command's `inputs`, or a file of a
/// sweep's run directory (a directory holding `manifest.json` or `run.json`) outside its
/// `maps/` — its results.csv, poincare.csv, results.parquet, run.json, manifest.json, chunks
/// and lock are the run's own data.
pub fn guard_output(field: &str, out: &Path, inputs: &[&Path]) -> Result<()> {
    guard_not_input(field, out, inputs)?;
    let target = resolved(out);
    for dir in target.ancestors().skip(1) {
        if RUN_MARKERS.iter().any(|m| dir.join(m).is_file()) {
            let inside = target.strip_prefix(dir).unwrap_or(&target);
            let in_maps = inside.components().count() >= 2
                && inside
                    .components()
                    .next()
                    .is_some_and(|c| c.as_os_str() == "maps");
            if !in_maps {
                return Err(Error::input(
                    field,
                    out.display(),
                    format!(
                        "is a file of the run directory {} outside its maps/ (its {} are the run's own): write to {}",
                        dir.display(),
                        RUN_FILES.join(", "),
                        dir.join("maps")
                            .join(target.file_name().unwrap_or_default())
                            .display()
                    ),
                ));
            }
            break;
        }
    }
    Ok(())
}

/// The part of [`guard_output`] for a run's own writer (sweep, merge): refuses an `out` that
/// is one of the command's `inputs`.
pub fn guard_not_input(field: &str, out: &Path, inputs: &[&Path]) -> Result<()> {
    if let Some(input) = inputs.iter().find(|i| same_file(out, i)) {
        return Err(Error::input(
            field,
            out.display(),
            format!(
                "is an input of this command ({}): writing it would overwrite the data it reads; write elsewhere{}",
                input.display(),
                if RUN_FILES.iter().any(|f| out.file_name().is_some_and(|n| n == *f)) {
                    " (e.g. DIR/maps/NAME.png beside a sweep's results)"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(())
}

/// This machine's CPU in words (`/proc/cpuinfo`'s model name on Linux, else the architecture),
/// with its logical CPU count: provenance for run.json.
pub fn host_cpu() -> String {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name") || l.starts_with("Model"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .filter(|m| !m.is_empty())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    format!("{model} ({threads} logical CPUs, {})", std::env::consts::OS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guard_refuses_inputs_and_run_files() {
        let d = tempfile::tempdir().unwrap();
        let run = d.path().join("run");
        std::fs::create_dir_all(run.join("maps")).unwrap();
        std::fs::write(run.join("manifest.json"), "{}").unwrap();
        std::fs::write(run.join("results.csv"), "a\n").unwrap();
        let input = run.join("results.csv");
        // The input itself, also through another spelling of the same path.
        let other = run.join("maps").join("..").join("results.csv");
        for out in [&input, &other] {
            let e = guard_output("--out", out, &[&input])
                .unwrap_err()
                .to_string();
            assert!(e.contains("is an input of this command"), "{e}");
        }
        // Any run file, even one that is not this command's input.
        for f in RUN_FILES {
            let e = guard_output("--out", &run.join(f), &[])
                .unwrap_err()
                .to_string();
            assert!(e.contains("outside its maps/"), "{f}: {e}");
        }
        assert!(guard_output("--out", &run.join("chunks").join("x.csv"), &[]).is_err());
        // maps/ and directories outside runs are fine.
        guard_output("--out", &run.join("maps").join("a.png"), &[&input]).unwrap();
        guard_output("--out", &d.path().join("a.csv"), &[&input]).unwrap();
        // A plain input file outside any run.
        let pair = d.path().join("pair.toml");
        std::fs::write(&pair, "").unwrap();
        assert!(guard_output("--plot", &pair, &[&pair]).is_err());
    }
}
