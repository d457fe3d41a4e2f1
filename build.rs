//! Records the git commit the binary was built from (`GEARSWEEP_GIT_COMMIT`, for run.json and
//! the HTML report), when built from a git checkout with `git` on the PATH; nothing otherwise.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn main() {
    println!("cargo:rerun-if-env-changed=GEARSWEEP_GIT_COMMIT");
    // Rebuild when HEAD moves (a commit, a checkout): HEAD and the ref it names.
    // (Only files that exist: a missing one would rerun this script on every build.)
    let mut watch = vec!["HEAD".to_string(), "packed-refs".to_string()];
    watch.extend(git(&["symbolic-ref", "-q", "HEAD"]));
    for p in watch {
        if let Some(path) = git(&["rev-parse", "--path-format=absolute", "--git-path", &p]) {
            if std::path::Path::new(&path).exists() {
                println!("cargo:rerun-if-changed={path}");
            }
        }
    }
    if std::env::var_os("GEARSWEEP_GIT_COMMIT").is_some() {
        return;
    }
    if let Some(c) = git(&["rev-parse", "--short=12", "HEAD"]) {
        println!("cargo:rustc-env=GEARSWEEP_GIT_COMMIT={c}");
    }
}
