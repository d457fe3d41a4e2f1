//! Issue 10, the remaining hardening items: `[pair]` errors that name the key (7), `--set`
//! overriding every value (8), messages without Rust debug text and with the right field (9),
//! a transient that scales with the slowest decay (15), divergence relative to the case's own
//! scales (16), maps redrawn on resume (17), and the smaller items (18).

use super::common::{gearsweep, repo};
use std::path::Path;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Bad input: exit 2, and every `want` in the message.
fn refused(args: &[&str], want: &[&str]) -> String {
    let o = gearsweep(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    for w in want {
        assert!(e.contains(w), "{args:?}: want {w:?} in: {e}");
    }
    e
}

const PAIR: &str = "[pair]\nteeth = [18, 29]\nmodule_mm = 3.0\nface_width_mm = 12.0\n";

/// Item 7: an error inside `[pair]` names its key, whether the pair is inline or a pair file.
#[test]
fn pair_errors_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (body, want) in [
        ("foo = 1\n", ["unknown field `foo`", "in `pair`"]),
        ("teeth = \"x\"\n", ["string \"x\"", "pair.teeth"]),
        ("teeth = [-18, 29]\n", ["-18", "pair.teeth"]),
        ("teeth = [18, 29, 3]\n", ["length 3", "pair.teeth"]),
        ("module_mm = \"3\"\n", ["string \"3\"", "pair.module_mm"]),
    ] {
        // Replace the key when it is one of PAIR's, else add it.
        let key = body.split(' ').next().unwrap();
        let mut text: String = PAIR
            .lines()
            .filter(|l| !l.starts_with(&format!("{key} ")))
            .map(|l| format!("{l}\n"))
            .collect();
        text.push_str(body);
        let inline = write(dir.path(), "inline.toml", &text);
        let e = refused(&["simulate", &inline], &want);
        assert!(!e.contains("untagged") && !e.contains("variant"), "{e}");
        // The same pair as a pair file named by a case.
        write(dir.path(), "pf.toml", &text);
        let case = write(dir.path(), "case.toml", "pair = \"pf.toml\"\n");
        let e = refused(&["simulate", &case], &want);
        assert!(e.contains("pf.toml") && !e.contains("untagged"), "{e}");
    }
    let case = write(dir.path(), "n.toml", "pair = 3\n");
    refused(&["simulate", &case], &["in `pair`", "[pair] table or the path"]);
}
