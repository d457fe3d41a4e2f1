//! The library's layers hold: every `crate::<module>` reference (and `super::` that climbs to
//! the crate root) of every file under `src/` is collected, each file is mapped to its
//! top-level module, and a reference from a lower layer to a higher one fails the test, naming
//! the file and the reference. The graph is printed (`cargo test --test it layers:: --
//! --nocapture`).
//!
//! What is read: comments (`//`, `/* */`) and string literals are blanked first, then every
//! `#[cfg(test)]` item (the unit-test modules) is cut, so a test module may reach anywhere.
//! `src/main.rs` and `src/cli/` are the binary: they name the library as `gearsweep::` and sit
//! above every layer. This file uses std only.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The enforced order, lowest first. A module may name modules of its own rank or below only
/// (same rank: utilities shared by everything).
pub const ORDER: &[&[&str]] = &[
    &["error", "io", "validity"],
    &["geometry"],
    &["stiffness"],
    &["model"],
    &["integrators"],
    &["sweep"],
    &["case"],
    &["export"],
    &["analysis"],
    &["bench", "job"],
];

fn rank(module: &str) -> Option<usize> {
    ORDER.iter().position(|r| r.contains(&module))
}

/// Blanks comments and string/char literals (keeps newlines so line numbers stay).
fn strip_comments_and_strings(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                out.push(b' ');
                i += 1;
            }
        } else if c == b'/' && b.get(i + 1) == Some(&b'*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
                    depth += 1;
                    out.extend_from_slice(b"  ");
                    i += 2;
                } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
                    depth -= 1;
                    out.extend_from_slice(b"  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(if b[i] == b'\n' { b'\n' } else { b' ' });
                    i += 1;
                }
            }
        } else if c == b'r'
            && (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#'))
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
        {
            // raw string r"..." / r#"..."#
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == b'"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&b'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            for &x in &b[i..j.min(b.len())] {
                out.push(if x == b'\n' { b'\n' } else { b' ' });
            }
            i = j;
        } else if c == b'"' {
            out.push(b' ');
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' {
                    out.push(b' ');
                    i += 1;
                }
                if i < b.len() {
                    out.push(if b[i] == b'\n' { b'\n' } else { b' ' });
                    i += 1;
                }
            }
            out.push(b' ');
            i += 1;
        } else if c == b'\'' {
            // a char literal ('x', '\n', '\'') — not a lifetime ('a)
            let lit = if b.get(i + 1) == Some(&b'\\') {
                let mut j = i + 2;
                while j < b.len() && b[j] != b'\'' && j < i + 12 {
                    j += 1;
                }
                Some(j)
            } else if b.get(i + 2) == Some(&b'\'') {
                Some(i + 2)
            } else {
                None
            };
            match lit {
                Some(j) => {
                    out.extend(std::iter::repeat_n(b' ', j.min(b.len() - 1) + 1 - i));
                    i = j + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Cuts every item annotated `#[cfg(test)]` (through its matching brace or semicolon).
fn strip_test_items(src: &str) -> String {
    let mut out = src.to_string();
    while let Some(at) = out.find("#[cfg(test)]") {
        let b = out.as_bytes();
        let mut i = at + "#[cfg(test)]".len();
        // the item ends at the first `;` before any `{`, or at the `{`'s matching `}`
        let mut end = b.len();
        while i < b.len() {
            if b[i] == b';' {
                end = i + 1;
                break;
            }
            if b[i] == b'{' {
                let mut depth = 0;
                while i < b.len() {
                    if b[i] == b'{' {
                        depth += 1;
                    } else if b[i] == b'}' {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    i += 1;
                }
                end = i + 1;
                break;
            }
            i += 1;
        }
        let end = end.min(b.len());
        let blank: String = out[at..end]
            .chars()
            .map(|c| if c == '\n' { '\n' } else { ' ' })
            .collect();
        out.replace_range(at..end, &blank);
    }
    out
}

fn is_ident(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

/// The top-level modules named by `crate::…` (also `crate::{a, b::c}`) in `code`, with the
/// line of each.
fn crate_refs(code: &str) -> Vec<(String, usize)> {
    let b = code.as_bytes();
    let mut refs = Vec::new();
    let line_of = |i: usize| code[..i].bytes().filter(|&c| c == b'\n').count() + 1;
    let mut from = 0;
    while let Some(p) = code[from..].find("crate::") {
        let at = from + p;
        from = at + 7;
        if at > 0 && (is_ident(b[at - 1]) || b[at - 1] == b'$') {
            continue; // `$crate::`, `mycrate::`
        }
        let mut i = at + 7;
        if b.get(i) == Some(&b'{') {
            // the idents at brace depth 1
            let mut depth = 0;
            let mut expect = true;
            while i < b.len() {
                match b[i] {
                    b'{' => {
                        depth += 1;
                        expect = depth == 1;
                    }
                    b'}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    b',' if depth == 1 => expect = true,
                    c if is_ident(c) && expect && depth == 1 => {
                        let s = i;
                        while i < b.len() && is_ident(b[i]) {
                            i += 1;
                        }
                        refs.push((code[s..i].to_string(), line_of(s)));
                        expect = false;
                        continue;
                    }
                    _ => {}
                }
                i += 1;
            }
        } else {
            let s = i;
            while i < b.len() && is_ident(b[i]) {
                i += 1;
            }
            if i > s {
                refs.push((code[s..i].to_string(), line_of(s)));
            }
        }
    }
    refs
}

/// The targets of `super::…` chains that climb to the crate root from a file whose module path
/// has `depth` components (src/a/b.rs: 2).
fn super_refs(code: &str, depth: usize) -> Vec<(String, usize)> {
    let b = code.as_bytes();
    let mut refs = Vec::new();
    let mut from = 0;
    while let Some(p) = code[from..].find("super::") {
        let at = from + p;
        if at > 0 && is_ident(b[at - 1]) {
            from = at + 7;
            continue;
        }
        let mut i = at;
        let mut ups = 0;
        while code[i..].starts_with("super::") {
            ups += 1;
            i += 7;
        }
        from = i;
        if ups >= depth {
            let s = i;
            while i < b.len() && is_ident(b[i]) {
                i += 1;
            }
            if i > s {
                let line = code[..s].bytes().filter(|&c| c == b'\n').count() + 1;
                refs.push((code[s..i].to_string(), line));
            }
        }
    }
    refs
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path length of a file (src/a.rs, src/a/mod.rs: 1; src/a/b.rs: 2).
fn module_depth(rel: &Path) -> usize {
    let n = rel.components().count();
    if rel.file_name().is_some_and(|f| f == "mod.rs") {
        n - 1
    } else {
        n
    }
}

/// One reference between two top-level modules.
#[derive(Debug)]
struct Edge {
    from: String,
    to: String,
    file: String,
    line: usize,
}

fn edges(src_dir: &Path) -> Vec<Edge> {
    let mut files = Vec::new();
    rust_files(src_dir, &mut files);
    let mut out = Vec::new();
    for f in files {
        let rel = f.strip_prefix(src_dir).unwrap().to_path_buf();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if top == "main" || top == "cli" || top == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code = strip_test_items(&strip_comments_and_strings(&text));
        let mut refs = crate_refs(&code);
        refs.extend(super_refs(&code, module_depth(&rel)));
        for (to, line) in refs {
            if to != top && to != "Error" && to != "Result" && to != "GIT_COMMIT" {
                out.push(Edge {
                    from: top.clone(),
                    to,
                    file: format!("src/{}", rel.display()),
                    line,
                });
            }
        }
    }
    out
}

fn graph(edges: &[Edge]) -> BTreeMap<String, BTreeMap<String, usize>> {
    let mut g: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for e in edges {
        *g.entry(e.from.clone())
            .or_default()
            .entry(e.to.clone())
            .or_default() += 1;
    }
    g
}

/// The strongly connected components with more than one module (the cycles).
fn cycles(g: &BTreeMap<String, BTreeMap<String, usize>>) -> Vec<BTreeSet<String>> {
    let nodes: BTreeSet<String> = g
        .iter()
        .flat_map(|(a, t)| std::iter::once(a.clone()).chain(t.keys().cloned()))
        .collect();
    let reach = |start: &str| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![start.to_string()];
        while let Some(n) = stack.pop() {
            for t in g.get(&n).into_iter().flat_map(|t| t.keys()) {
                if seen.insert(t.clone()) {
                    stack.push(t.clone());
                }
            }
        }
        seen
    };
    let mut out: Vec<BTreeSet<String>> = Vec::new();
    for n in &nodes {
        let r = reach(n);
        let comp: BTreeSet<String> = nodes
            .iter()
            .filter(|m| *m == n || (r.contains(*m) && reach(m).contains(n)))
            .cloned()
            .collect();
        if comp.len() > 1 && !out.contains(&comp) {
            out.push(comp);
        }
    }
    out
}

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn layers_hold() {
    let edges = edges(&src_dir());
    let g = graph(&edges);
    println!("module graph (references between top-level modules, tests excluded):");
    for (from, to) in &g {
        let list: Vec<String> = to.iter().map(|(t, n)| format!("{t} ({n})")).collect();
        println!("  {from:<12} -> {}", list.join(", "));
    }
    let cyc = cycles(&g);
    for c in &cyc {
        println!(
            "  cycle: {}",
            c.iter().cloned().collect::<Vec<_>>().join(" <-> ")
        );
    }
    let order: Vec<String> = ORDER.iter().map(|r| r.join(" | ")).collect();
    println!("enforced order (lowest first): {}", order.join(" < "));
    let mut bad = Vec::new();
    for e in &edges {
        match (rank(&e.from), rank(&e.to)) {
            (Some(a), Some(b)) if b > a => bad.push(format!(
                "{}:{}: {} (layer {}) names crate::{} (layer {}, higher)",
                e.file, e.line, e.from, a, e.to, b
            )),
            (None, _) => bad.push(format!(
                "{}: module `{}` has no place in ORDER (tests/it/layers.rs)",
                e.file, e.from
            )),
            (_, None) => bad.push(format!(
                "{}:{}: names crate::{}, which has no place in ORDER (tests/it/layers.rs)",
                e.file, e.line, e.to
            )),
            _ => {}
        }
    }
    bad.dedup();
    assert!(bad.is_empty(), "upward references:\n{}", bad.join("\n"));
    assert!(cyc.is_empty(), "cycles: {cyc:?}");
}

/// The scanner itself: the reference forms it must see and the ones it must not.
#[test]
fn layer_scanner_reads_the_forms() {
    let code = strip_test_items(&strip_comments_and_strings(
        "use crate::{a, b::{c, d}, e::f};\n\
         use crate::g::h;\n\
         // crate::comment\n\
         let s = \"crate::string\";\n\
         let x = super::super::k::m;\n\
         #[cfg(test)]\n\
         mod tests { use crate::t; }\n\
         fn z<'a>(c: char) -> bool { c == '{' || crate::y::w() }\n",
    ));
    let names: Vec<String> = crate_refs(&code).into_iter().map(|r| r.0).collect();
    assert_eq!(names, ["a", "b", "e", "g", "y"]);
    let sup: Vec<String> = super_refs(&code, 2).into_iter().map(|r| r.0).collect();
    assert_eq!(sup, ["k"]);
    assert!(super_refs(&code, 3).is_empty());
}
