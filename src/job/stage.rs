//! Staging of a `--force` run and what `--out` holds: a run directory is replaced only when it
//! holds gearsweep's own files, by a run built beside it and swapped in when complete.

use crate::error::{Error, Result};
use crate::sweep::lock::LOCK_FILE;
use std::path::{Path, PathBuf};

/// What `--out` holds, for `--dry-run`.
pub fn describe_out(dir: &Path) -> String {
    if !dir.exists() {
        return format!("{} does not exist (it would be created)", dir.display());
    }
    match crate::sweep::output::read_manifest(dir) {
        Ok(Some(m)) => format!(
            "{} holds a{} run of {} ({} of {} chunk(s) recorded)",
            dir.display(),
            if m.complete {
                " finished"
            } else {
                "n unfinished"
            },
            m.file.display(),
            m.done.len(),
            m.chunks.len()
        ),
        Ok(None) => format!("{} exists and holds no run", dir.display()),
        Err(e) => format!("{}: {e}", dir.display()),
    }
}

/// `DIR`'s sibling `.NAME.gearsweep-TAG` (same filesystem, so renames are atomic).
pub fn sibling(dir: &Path, tag: &str) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty());
    let p = format!(".{name}.gearsweep-{tag}");
    parent.map_or_else(|| PathBuf::from(&p), |d| d.join(&p))
}

/// Whether `name` (in a run directory, or in its `sub`directory) is a file gearsweep writes.
fn is_ours(sub: Option<&str>, name: &str, is_dir: bool) -> bool {
    let tmp = name.ends_with(".tmp") || name.contains(".tmp.");
    match sub {
        None if is_dir => matches!(name, "chunks" | "maps" | "curves" | "poincare-chunks"),
        None => {
            tmp || matches!(
                name,
                "manifest.json"
                    | "run.json"
                    | "results.csv"
                    | "results.parquet"
                    | "report.html"
                    | "poincare.csv"
                    | "poincare.parquet"
                    | ".header.csv"
                    | LOCK_FILE
                    | crate::sweep::lock::BREAK_FILE
            )
        }
        Some(_) if is_dir => false,
        Some("chunks") => tmp || (name.starts_with("units-") && name.ends_with(".csv")),
        Some("poincare-chunks") => {
            tmp || (name.starts_with("poincare-units-") && name.ends_with(".csv"))
        }
        Some(_) => tmp || [".png", ".svg", ".csv"].iter().any(|e| name.ends_with(e)),
    }
}

/// Refuses (exit 2) unless every entry of `dir` is one of gearsweep's run files.
pub fn only_gearsweep_files(dir: &Path) -> Result<()> {
    let mut foreign = Vec::new();
    let list = |d: &Path| -> Result<Vec<(String, bool)>> {
        let mut v = Vec::new();
        for e in std::fs::read_dir(d).map_err(|e| Error::io(d, e))? {
            let e = e.map_err(|e| Error::io(d, e))?;
            let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
            v.push((e.file_name().to_string_lossy().into_owned(), is_dir));
        }
        Ok(v)
    };
    for (name, is_dir) in list(dir)? {
        if !is_ours(None, &name, is_dir) {
            foreign.push(name);
        } else if is_dir {
            for (n, d) in list(&dir.join(&name))? {
                if !is_ours(Some(&name), &n, d) {
                    foreign.push(format!("{name}/{n}"));
                }
            }
        }
    }
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    Err(Error::input(
        "--force",
        dir.display(),
        format!(
            "holds files that are not gearsweep's ({}): --force replaces only a run directory of gearsweep's own files; move them away, or choose another directory",
            foreign.join(", ")
        ),
    ))
}

/// Replaces `dir` by the finished run in `staging`: two renames on one filesystem, then the
/// old run (gearsweep's files only, checked before) is removed.
pub fn swap_in(staging: &Path, dir: &Path) -> Result<()> {
    let old = sibling(dir, "old");
    if old.exists() {
        only_gearsweep_files(&old)?;
        std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
    }
    std::fs::rename(dir, &old).map_err(|e| Error::io(dir, e))?;
    if let Err(e) = std::fs::rename(staging, dir) {
        let _ = std::fs::rename(&old, dir);
        return Err(Error::Other(format!(
            "--force: could not move the new run {} to {}: {e}; {} is unchanged",
            staging.display(),
            dir.display(),
            dir.display()
        )));
    }
    std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))
}
