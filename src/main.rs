//! The `gearsweep` binary: parses the command line and maps errors to exit codes.
//!
//! * 0: done.
//! * 1: a runtime failure (an output that cannot be written, a GPU error).
//! * 2: bad input or usage: a value that breaks a rule (the message names the field, the value
//!   and the rule), a file that cannot be parsed, an input file that is missing or unreadable,
//!   a refused `--out` (locked by another writer, or holding another run).
//! * 130: interrupted by SIGINT, SIGTERM or SIGHUP; a sweep's directory is left resumable.
//!
//! * 3: finished, but some points diverged (`simulate`: the case; `sweep`: some rows): their
//!   response metrics are empty (CSV) or null (JSON).

mod cli;

use clap::Parser;
use cli::{Cli, Command};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Where a command writes: an I/O error on any other path is an input that could not be read.
fn outputs(cli: &Cli) -> Vec<PathBuf> {
    match &cli.command {
        Command::Sweep(a) => vec![a.out.clone()],
        Command::Merge(a) => vec![a.out.clone()],
        Command::Map(a) => vec![a.out.clone()],
        Command::Curve(a) => vec![a.out.clone()],
        Command::Bifurcation(a) => vec![a.out.clone()],
        Command::Campbell(a) => vec![a.out_file()],
        Command::Simulate(a) => a.out.iter().cloned().collect(),
        Command::Stiffness(a) => a.table.iter().chain(&a.plot).cloned().collect(),
        // The figures written beside the run's results.
        Command::Stats(a) => ["png", "svg"]
            .map(|e| a.dir.join(format!("stats_{}.{e}", a.metric)))
            .to_vec(),
        Command::Sensitivity(a) => ["png", "svg"]
            .map(|e| a.dir.join(format!("sensitivity_{}.{e}", a.metric)))
            .to_vec(),
        Command::Report(a) => vec![a
            .out
            .clone()
            .unwrap_or_else(|| a.dir.join(gearsweep::export::html_report::REPORT_HTML))],
        Command::Bench(_) | Command::Devices(_) | Command::Modes(_) => vec![],
    }
}

/// Whether `path` is an output of the command, inside one, or the directory an output file
/// is written in.
fn is_output(path: &Path, outputs: &[PathBuf]) -> bool {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let p = abs(path);
    outputs.iter().map(|o| abs(o)).any(|o| {
        p.starts_with(&o)
            || o.parent() == Some(p.as_path())
            || o.parent() == p.parent()
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().contains(".tmp"))
    })
}

/// The error and its causes, `: `-separated, each said once: a cause whose text its parent's
/// message already ends with (an I/O error's OS error) is not repeated.
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for c in e.chain() {
        let s = c.to_string();
        if out.ends_with(&s) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&s);
    }
    out
}

fn main() -> ExitCode {
    // Mesa's Vulkan device-select layer connects to a Wayland display to order the GPUs; with
    // no session (no XDG_RUNTIME_DIR, as on a headless node) libwayland prints "error:
    // XDG_RUNTIME_DIR is invalid or not set", which is no error of gearsweep's. gearsweep ranks
    // the adapters itself, so the layer is turned off there (set before any thread starts).
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let outs = outputs(&cli);
    match cli::run(cli) {
        Ok(cli::Outcome::Done) => ExitCode::SUCCESS,
        Ok(cli::Outcome::Diverged { .. }) => ExitCode::from(3),
        Err(e) => {
            let lib = e.chain().find_map(|c| c.downcast_ref::<gearsweep::Error>());
            if matches!(lib, Some(gearsweep::Error::Cancelled)) {
                eprintln!("{e}");
                return ExitCode::from(130);
            }
            eprintln!("error: {}", message(&e));
            let input = lib.is_some_and(|l| match l {
                gearsweep::Error::Input { .. } | gearsweep::Error::Parse { .. } => true,
                gearsweep::Error::Io { path, .. } => !is_output(path, &outs),
                _ => false,
            });
            ExitCode::from(if input { 2 } else { 1 })
        }
    }
}
