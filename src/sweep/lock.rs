//! The writer's lock of an output directory: `DIR/gearsweep.lock`.
//!
//! A sweep (or a shard, each in its own directory) and a merge take the lock of their `--out`
//! before they write anything, and hold it until they exit: a second writer is refused at
//! once, naming the holder (pid, host, start time, command).
//!
//! * **Creation** is `open(O_CREAT | O_EXCL)` (`create_new`), which is atomic on local
//!   filesystems and on NFS (v3 and later) and Lustre; nothing relies on `flock`/`fcntl`
//!   locks. The file holds JSON: pid, host, start time, command line (and, on Linux, the
//!   process's start tick, so a reused pid is not mistaken for the holder).
//! * **Release**: the guard removes the file when it is dropped (normal exit, error, Ctrl-C /
//!   SIGTERM / SIGHUP via the cancel flag), and [`release_all`] removes it from a signal
//!   handler that exits at once. Only a lock whose content is still this process's is removed.
//! * **Stale locks**: a lock of this host whose process is gone (killed, crashed, node
//!   rebooted) is taken over, with a message saying so. A lock of another host cannot be
//!   checked from here: it is refused with the instruction to pass `--break-lock` once the
//!   holder is known to be gone (a failed node, a cancelled job). Breaking goes through
//!   `gearsweep.lock.break` (also `create_new`), so two processes breaking the same stale lock
//!   do not both win. `--break-lock` never removes the lock of a holder that is alive on this
//!   host (running or stopped): it is refused, naming the pid; for a holder on another host it
//!   says whose lock it overrides.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Name of the lock file in an output directory.
pub const LOCK_FILE: &str = "gearsweep.lock";
/// Name of the transient file that serialises breaking a stale lock.
pub const BREAK_FILE: &str = "gearsweep.lock.break";

/// What a lock file says about its holder.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Holder {
    /// Process id.
    pub pid: u32,
    /// Host name.
    pub host: String,
    /// Start time, UTC, `YYYY-MM-DD HH:MM:SS UTC`.
    pub started: String,
    /// Start time, seconds since the Unix epoch.
    pub started_unix: u64,
    /// The command line.
    pub command: String,
    /// Linux: the process's start time in clock ticks after boot (field 22 of
    /// `/proc/PID/stat`), which tells a live holder from a later process with the same pid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proc_start: Option<u64>,
}

impl Holder {
    /// This process.
    pub fn this_process() -> Self {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        let pid = std::process::id();
        Holder {
            pid,
            host: host_name(),
            started: utc(now),
            started_unix: now,
            command: command_line(),
            proc_start: proc_start(pid),
        }
    }

    /// "pid 123 on host n1 since 2025-01-01 10:00:00 UTC (`gearsweep sweep …`)".
    pub fn describe(&self) -> String {
        format!(
            "pid {} on host {} since {} (`{}`)",
            self.pid, self.host, self.started, self.command
        )
    }
}

/// Locks registered for [`release_all`].
static HELD: Mutex<Vec<(PathBuf, String)>> = Mutex::new(Vec::new());

/// Removes every lock this process holds (for a signal handler that exits at once; the
/// guards' own drops are then skipped).
pub fn release_all() {
    if let Ok(held) = HELD.lock() {
        for (path, content) in held.iter() {
            remove_if_ours(path, content);
        }
    }
}

fn remove_if_ours(path: &Path, content: &str) {
    if std::fs::read_to_string(path).is_ok_and(|c| c == content) {
        let _ = std::fs::remove_file(path);
    }
}

/// The writer's lock of one output directory; released when dropped.
#[derive(Debug)]
pub struct DirLock {
    path: PathBuf,
    content: String,
    /// The directory, when this lock created it (removed again on release if still empty).
    created_dir: Option<PathBuf>,
    /// How a stale lock was taken over (or broken), for the caller to print.
    pub note: Option<String>,
}

impl DirLock {
    /// Takes the lock of `dir` (created if missing). `break_lock`: remove any existing lock
    /// first (`--break-lock`). `flag` names the option in messages (`--out`).
    pub fn acquire(dir: &Path, flag: &str, break_lock: bool) -> Result<DirLock> {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::input(
                flag,
                dir.display(),
                "is a file, not a directory: give a directory (it is created if missing)",
            ));
        }
        let created_dir = if dir.exists() {
            None
        } else {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            Some(dir.to_path_buf())
        };
        let res = Self::take(dir, flag, break_lock);
        if res.is_err() {
            if let Some(d) = &created_dir {
                let _ = std::fs::remove_dir(d);
            }
        }
        let (path, content, note) = res?;
        if let Ok(mut h) = HELD.lock() {
            h.push((path.clone(), content.clone()));
        }
        Ok(DirLock {
            path,
            content,
            created_dir,
            note,
        })
    }

    fn take(dir: &Path, flag: &str, break_lock: bool) -> Result<(PathBuf, String, Option<String>)> {
        let path = dir.join(LOCK_FILE);
        let me = Holder::this_process();
        let content = serde_json::to_string_pretty(&me).map_err(|e| Error::Other(e.to_string()))?;
        let mut note = None;
        // A few rounds: create; if held, judge the holder; a stale one is broken and we retry.
        for _ in 0..4 {
            match create_new(&path, &content) {
                Ok(()) => return Ok((path, content, note)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(Error::io(&path, e)),
            }
            let (text, holder) = read_holder(&path)?;
            let Some(text) = text else { continue }; // released meanwhile: retry
            let verdict = match &holder {
                Some(h) if h.host == me.host => match alive(h) {
                    Some(false) => Verdict::Break(format!(
                        "took over the stale lock {} of {}: that process is gone (killed or crashed); its finished chunks are kept",
                        path.display(),
                        h.describe()
                    )),
                    Some(true) if break_lock => Verdict::Refuse(format!(
                        "--break-lock refused: the lock's holder, {}, is alive on this host (pid {} exists, running or stopped): breaking its lock would let two writers mix their rows; stop it first (`kill {}`), or wait for it to finish, or choose another directory",
                        h.describe(),
                        h.pid,
                        h.pid
                    )),
                    Some(true) => Verdict::Refuse(format!(
                        "is being written by {}: wait for it to finish (or stop it), or choose another directory",
                        h.describe()
                    )),
                    None if break_lock => Verdict::Break(format!(
                        "--break-lock: removed the lock {} of {} (whether that process still runs cannot be told on this system)",
                        path.display(),
                        h.describe()
                    )),
                    None => Verdict::Refuse(format!(
                        "is being written by {} (whether it still runs cannot be told on this system): wait for it, or rerun with --break-lock once it is gone",
                        h.describe()
                    )),
                },
                Some(h) if break_lock => Verdict::Break(format!(
                    "--break-lock: removed the lock {} of {}, a process on another host that cannot be checked from {}: its lock is overridden; if it is still running, it and this process now both write to {}",
                    path.display(),
                    h.describe(),
                    me.host,
                    dir.display()
                )),
                Some(h) => Verdict::Refuse(format!(
                    "is locked by {}, a process on another host, which cannot be checked from {}: if it is still running, wait for it or choose another directory; if it is gone (a failed node, a cancelled or timed-out job), rerun with --break-lock to remove its lock",
                    h.describe(),
                    me.host
                )),
                None if break_lock => Verdict::Break(format!(
                    "--break-lock: removed the lock {} of an unknown holder (unreadable lock file)",
                    path.display()
                )),
                None => Verdict::Refuse(format!(
                    "is locked ({} exists but does not say by whom): if no gearsweep is writing there, rerun with --break-lock to remove it",
                    path.display()
                )),
            };
            match verdict {
                Verdict::Refuse(rule) => return Err(Error::input(flag, dir.display(), rule)),
                Verdict::Break(msg) => {
                    break_stale(dir, &path, &text, flag)?;
                    note = Some(msg);
                }
            }
        }
        Err(Error::input(
            flag,
            dir.display(),
            format!(
                "could not take the lock {}: other processes keep taking it",
                path.display()
            ),
        ))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        remove_if_ours(&self.path, &self.content);
        if let Ok(mut h) = HELD.lock() {
            h.retain(|(p, c)| !(p == &self.path && c == &self.content));
        }
        if let Some(d) = &self.created_dir {
            let _ = std::fs::remove_dir(d); // only if empty
        }
    }
}

enum Verdict {
    Refuse(String),
    Break(String),
}

fn create_new(path: &Path, content: &str) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)?;
    let r = f.write_all(content.as_bytes()).and_then(|_| f.sync_all());
    if r.is_err() {
        let _ = std::fs::remove_file(path);
    }
    r
}

/// Reads a lock file: `(None, _)` when it is gone. A lock file that is still being written
/// (empty) is read again for up to a second.
fn read_holder(path: &Path) -> Result<(Option<String>, Option<Holder>)> {
    for i in 0..10 {
        match std::fs::read_to_string(path) {
            Ok(t) => {
                let h = serde_json::from_str::<Holder>(&t).ok();
                if h.is_some() || i == 9 {
                    return Ok((Some(t), h));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((None, None)),
            Err(e) => return Err(Error::io(path, e)),
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    unreachable!("the loop returns on its last round")
}

/// Removes the lock at `path` if it still reads `judged`, under `gearsweep.lock.break`.
fn break_stale(dir: &Path, path: &Path, judged: &str, flag: &str) -> Result<()> {
    let bp = dir.join(BREAK_FILE);
    let mut got = create_new(&bp, &std::process::id().to_string());
    if got
        .as_ref()
        .is_err_and(|e| e.kind() == std::io::ErrorKind::AlreadyExists)
    {
        // A breaker that died mid-way leaves its file: after a minute it is itself stale.
        let old = std::fs::metadata(&bp)
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|a| a.as_secs() > 60);
        if old {
            let _ = std::fs::remove_file(&bp);
            got = create_new(&bp, &std::process::id().to_string());
        }
    }
    match got {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            return Err(Error::input(
                flag,
                dir.display(),
                format!(
                    "another process is breaking its stale lock right now ({} exists): retry in a moment",
                    bp.display()
                ),
            ))
        }
        Err(e) => return Err(Error::io(&bp, e)),
    }
    let r = match std::fs::read_to_string(path) {
        Ok(t) if t == judged => std::fs::remove_file(path).map_err(|e| Error::io(path, e)),
        _ => Ok(()), // changed or gone: the next round judges it again
    };
    let _ = std::fs::remove_file(&bp);
    r
}

/// Whether the holder (on this host) is alive; `None` when it cannot be told.
fn alive(h: &Holder) -> Option<bool> {
    if h.pid == std::process::id() {
        // This very process (a lock it took before): alive.
        return Some(true);
    }
    if Path::new("/proc/self/stat").exists() {
        if !Path::new(&format!("/proc/{}", h.pid)).exists() {
            return Some(false);
        }
        if proc_state(h.pid) == Some('Z') {
            return Some(false); // a zombie: it has exited, only its parent has not reaped it
        }
        return match (h.proc_start, proc_start(h.pid)) {
            (Some(a), Some(b)) => Some(a == b), // a different start: the pid was reused
            _ => Some(true),
        };
    }
    // Elsewhere (macOS, BSD): `kill -0 PID` succeeds while the process exists.
    std::process::Command::new("kill")
        .arg("-0")
        .arg(h.pid.to_string())
        .stderr(std::process::Stdio::null())
        .status()
        .ok()
        .map(|s| s.success())
}

/// Field 3 of `/proc/PID/stat` (the state: R, S, D, T, Z, ...).
fn proc_state(pid: u32) -> Option<char> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    s[s.rfind(')')? + 1..]
        .split_whitespace()
        .next()?
        .chars()
        .next()
}

/// Field 22 of `/proc/PID/stat` (start time in clock ticks after boot).
fn proc_start(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: split after the last ')'.
    let rest = &s[s.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// This machine's host name.
pub fn host_name() -> String {
    for p in ["/proc/sys/kernel/hostname", "/etc/hostname"] {
        if let Ok(s) = std::fs::read_to_string(p) {
            let s = s.trim();
            if !s.is_empty() {
                return s.to_string();
            }
        }
    }
    if let Ok(h) = std::env::var("HOSTNAME") {
        if !h.is_empty() {
            return h;
        }
    }
    std::process::Command::new("hostname")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// The command line, each argument quoted for a POSIX shell where needed.
pub fn command_line() -> String {
    let args: Vec<String> = std::env::args().collect();
    let mut parts = vec!["gearsweep".to_string()];
    parts.extend(args.iter().skip(1).map(|a| shell_quote(a)));
    parts.join(" ")
}

/// `s` quoted for a POSIX shell when it holds anything but `[A-Za-z0-9_./=:,+@%-]`.
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_./=:,+@%-".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// `secs` after the Unix epoch as `YYYY-MM-DD HH:MM:SS UTC`.
pub fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_formats_known_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc(1_700_000_000), "2023-11-14 22:13:20 UTC");
    }

    #[test]
    fn shell_quoting() {
        assert_eq!(shell_quote("a=1"), "a=1");
        assert_eq!(shell_quote("pair.teeth=[18, 29]"), "'pair.teeth=[18, 29]'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
    }

    #[test]
    fn second_lock_is_refused_and_released_on_drop() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path().join("out");
        let a = DirLock::acquire(&dir, "--out", false).unwrap();
        // The same process's own lock counts as alive: refused.
        let e = DirLock::acquire(&dir, "--out", false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is being written by pid"), "{e}");
        drop(a);
        assert!(!dir.exists(), "created directory removed again when empty");
    }
}
