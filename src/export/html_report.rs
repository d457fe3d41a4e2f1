//! The sweep report: one self-contained HTML page (`DIR/report.html`) that a browser opens
//! offline — inline CSS, inline SVG and a small script, no network request of any kind.
//!
//! What it holds, read from the run directory alone (so `gearsweep report DIR` works on any
//! finished run, and the sweep writes it at its end unless `[output] report = false`):
//! - provenance from `run.json` and `manifest.json`: version, commit, engines and the chunks
//!   each computed, the host CPU, the plan (points, lane-steps, schedule, time);
//! - the inputs: the sweep file as run (`run.json`'s `input_text`, else the file when its
//!   SHA-256 still matches), the resolved pair geometry of the base case, the stiffness summary
//!   and the `[system]` modes of each pair;
//! - every `[[output.map]]`, redrawn in the page from the same cells, colours, colour range,
//!   categories and resonance lines as its PNG ([`crate::export::maps::interactive`]), with a
//!   metric selector; hovering a cell shows its results.csv row (exact values), clicking shows
//!   and copies the `gearsweep simulate --sweep-base … --set …` command that reproduces it;
//! - the other figures of the run (`curves/` and any other folder of SVGs) inlined as drawn;
//! - a sortable table of the worst points by a chosen metric (default `dynamic_factor`);
//! - warnings: diverged rows, the plan's transient warnings, rejected chunks, pairs near the
//!   model's limits.
//!
//! The results are embedded column by column: numbers as base64 little-endian f64 (exact; the
//! page prints them as Rust prints them, i.e. as results.csv has them), constant columns once,
//! text as a dictionary and codes. A 4 608-point quickstart makes a page of a few hundred kB.

use crate::error::{Error, Result};
use crate::export::maps::{self, ColumnView, MapSpec, ResultsTable};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// File name of the report in a run directory.
pub const REPORT_HTML: &str = "report.html";

/// The page's script and style (kept in files beside this one).
const SCRIPT: &str = include_str!("html_report.js");
const STYLE: &str = include_str!("html_report.css");

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        out.push(A[(n >> 18) as usize & 63] as char);
        out.push(A[(n >> 12) as usize & 63] as char);
        out.push(if c.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if c.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    out
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReportSummary {
    /// The page.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: usize,
    /// Rows of results embedded.
    pub rows: usize,
    /// Interactive maps in it.
    pub maps: usize,
    /// Figures inlined as SVG.
    pub figures: usize,
}

/// Writes the report of run directory `dir` to `out` (default `DIR/report.html`) atomically.
pub fn write_report(dir: &Path, out: Option<&Path>) -> Result<ReportSummary> {
    let (html, rows, nmaps, figures) = render(dir)?;
    let path = out.map_or_else(|| dir.join(REPORT_HTML), Path::to_path_buf);
    crate::io::write_atomic(&path, html.as_bytes())?;
    Ok(ReportSummary {
        path,
        bytes: html.len(),
        rows,
        maps: nmaps,
        figures,
    })
}

/// The report page of run directory `dir` as text.
pub fn report_html(dir: &Path) -> Result<String> {
    render(dir).map(|r| r.0)
}

fn read_json(path: &Path) -> Result<Option<Value>> {
    match std::fs::read(path) {
        Ok(b) => serde_json::from_slice(&b)
            .map(Some)
            .map_err(|e| Error::Parse {
                path: path.into(),
                message: e.to_string(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// The results table of a run: results.csv, else results.parquet.
fn results_table(dir: &Path) -> Result<ResultsTable> {
    for name in ["results.csv", "results.parquet"] {
        let p = dir.join(name);
        if p.is_file() {
            return ResultsTable::read(&p);
        }
    }
    Err(Error::input(
        "report DIR",
        dir.display(),
        "holds no results.csv or results.parquet: not a finished sweep run",
    ))
}

/// The sweep file's text: run.json's copy, else the file when it still hashes as run.
fn input_text(run: &Value) -> Option<String> {
    if let Some(t) = run.get("input_text").and_then(Value::as_str) {
        return Some(t.to_string());
    }
    use sha2::Digest;
    let file = run.get("file")?.as_str()?;
    let bytes = std::fs::read(file).ok()?;
    let sha = crate::sweep::spec::hex(&sha2::Sha256::digest(&bytes));
    (run.get("input_sha256")?.as_str()? == sha)
        .then(|| String::from_utf8(bytes).ok())
        .flatten()
}

/// The `--set` values of the run that address the case (not `sweep.*`).
fn case_sets(run: &Value) -> Vec<String> {
    run.get("sets")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice)
        .iter()
        .filter_map(Value::as_str)
        .filter(|s| !s.trim_start().starts_with("sweep."))
        .map(str::to_string)
        .collect()
}

/// The maps of the run: parsed from the sweep file's text (all their settings), else the
/// `sweep.maps` run.json records (x, y, metric, where, name).
fn map_specs(run: &Value, text: Option<&str>) -> Vec<MapSpec> {
    let from_text = text.and_then(|t| {
        let doc: toml::Value = toml::from_str(t).ok()?;
        let out = doc.get("output").cloned();
        maps::parse_output(out).ok()
    });
    if let Some(m) = from_text {
        if run
            .pointer("/sweep/maps")
            .and_then(Value::as_array)
            .map(Vec::len)
            == Some(m.len())
        {
            return m;
        }
    }
    run.pointer("/sweep/maps")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice)
        .iter()
        .filter_map(|m| {
            let s = |k: &str| m.get(k).and_then(Value::as_str).map(str::to_string);
            let mut spec = MapSpec::new(s("x")?, s("y")?, s("metric")?);
            spec.name = s("name");
            spec.filters = m
                .get("where")
                .and_then(Value::as_array)
                .map_or(&[][..], Vec::as_slice)
                .iter()
                .filter_map(|f| {
                    let a = f.as_array()?;
                    Some((
                        a.first()?.as_str()?.to_string(),
                        a.get(1)?.as_str()?.to_string(),
                    ))
                })
                .collect();
            Some(spec)
        })
        .collect()
}

/// One column, compactly: `c` (constant: one value), `f` (base64 f64) or `t` (text: dict and
/// base64 codes of width `w` bytes).
fn column_json(t: &ResultsTable, col: usize) -> Value {
    let name = &t.columns()[col];
    let label = maps::column_label(name);
    let kind = crate::sweep::columns::lookup(name)
        .map(|c| c.doc)
        .or_else(|| crate::model::metric(name).map(|m| m.info.doc))
        .unwrap_or("");
    match t.column(col) {
        ColumnView::Num(v) => {
            let first = v.first().copied().unwrap_or(f64::NAN);
            let constant = v
                .iter()
                .all(|x| x.to_bits() == first.to_bits() || (x.is_nan() && first.is_nan()));
            if constant {
                json!({"n": name, "l": label, "doc": kind, "e": "c", "v": if first.is_finite() { json!(first) } else { Value::Null }})
            } else {
                let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                json!({"n": name, "l": label, "doc": kind, "e": "f", "d": base64(&bytes)})
            }
        }
        ColumnView::Text { dict, codes } => {
            if dict.len() == 1 {
                return json!({"n": name, "l": label, "doc": kind, "e": "c", "v": dict[0]});
            }
            let (w, bytes): (u8, Vec<u8>) = if dict.len() <= 256 {
                (1, codes.iter().map(|&c| c as u8).collect())
            } else if dict.len() <= 65536 {
                (
                    2,
                    codes
                        .iter()
                        .flat_map(|&c| (c as u16).to_le_bytes())
                        .collect(),
                )
            } else {
                (4, codes.iter().flat_map(|&c| c.to_le_bytes()).collect())
            };
            json!({"n": name, "l": label, "doc": kind, "e": "t", "dict": dict, "w": w, "d": base64(&bytes)})
        }
    }
}

/// The axes as the reproduce command needs them: each swept key's dotted path and the TOML
/// text of each value (grid order: the point id is their mixed-radix index, speed fastest).
fn reproduce_axes(run: &Value) -> Vec<Value> {
    run.pointer("/sweep/axes")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice)
        .iter()
        .map(|a| {
            let path = a.get("path").and_then(Value::as_str).unwrap_or("");
            let int_pair = crate::sweep::keys::SWEEPABLE
                .iter()
                .any(|k| k.path == path && k.kind == crate::sweep::keys::ValueKind::IntPair);
            let values: Vec<String> = a
                .get("values")
                .and_then(Value::as_array)
                .map_or(&[][..], Vec::as_slice)
                .iter()
                .map(|v| toml_text(v, int_pair))
                .collect();
            json!({
                "written": a.get("written"),
                "path": path,
                "columns": a.get("columns"),
                "values": values,
            })
        })
        .collect()
}

/// A run.json axis value as TOML text: floats as round-trip decimals, integer pairs as
/// integers, paths quoted.
fn toml_text(v: &Value, int_pair: bool) -> String {
    let float = |x: f64| format!("{x:?}");
    match v {
        Value::Number(n) => float(n.as_f64().unwrap_or(f64::NAN)),
        Value::Array(a) => {
            let parts: Vec<String> = a
                .iter()
                .map(|x| {
                    let f = x.as_f64().unwrap_or(f64::NAN);
                    if int_pair {
                        format!("{}", f as i64)
                    } else {
                        float(f)
                    }
                })
                .collect();
            format!("[{}]", parts.join(", "))
        }
        Value::String(s) => toml::Value::String(s.clone()).to_string(),
        other => other.to_string(),
    }
}

/// The base case's pair geometry and stiffness summary (`stiffness --json`'s scalars), or why
/// it could not be resolved (the sweep file or its pair file is not where run.json says).
fn pair_summary(run: &Value) -> Value {
    let Some(file) = run.get("file").and_then(Value::as_str) else {
        return json!({"error": "run.json names no sweep file"});
    };
    let sets = case_sets(run);
    let case = crate::model::CaseFile::load_sweep_base(
        Path::new(file),
        &sets,
        &crate::sweep::keys::bare_set_key,
    );
    match case.and_then(|c| crate::case::stiffness_of(c, 64, None)) {
        Ok(r) => {
            let mut j = crate::case::stiffness_json(&r);
            if let Some(o) = j.as_object_mut() {
                o.retain(|_, v| !v.is_array() || v.as_array().is_some_and(|a| a.len() <= 2));
                o.retain(|_, v| !v.is_object() || v.as_object().is_some_and(|m| m.len() <= 6));
            }
            j
        }
        Err(e) => json!({"error": e.to_string()}),
    }
}

/// The metric columns the selector and the worst-points table offer, in the order of the
/// metric registry: numeric ones that vary, and the categorical `regime` and `period`.
fn metric_choices(t: &ResultsTable) -> (Vec<String>, Vec<String>) {
    let mut map_metrics = vec![];
    let mut numeric = vec![];
    for m in crate::model::METRICS {
        let name = m.info.name;
        let Some(col) = t.columns().iter().position(|c| c == name) else {
            continue;
        };
        match t.column(col) {
            ColumnView::Num(v) => {
                let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
                let varies = finite.iter().any(|x| *x != finite[0]);
                if varies {
                    numeric.push(name.to_string());
                    map_metrics.push(name.to_string());
                }
            }
            ColumnView::Text { dict, .. } => {
                if dict.len() > 1 && name != "converged" {
                    map_metrics.push(name.to_string());
                }
            }
        }
    }
    (map_metrics, numeric)
}

/// SVG figures of the run's folders other than `maps/` (curves, bifurcation diagrams, and
/// any other folder of SVGs): (folder/name, the SVG without its XML prolog).
fn figures(dir: &Path) -> Vec<(String, String)> {
    let mut out = vec![];
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    let mut subdirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_dir() && !p.ends_with("maps") && !p.ends_with("chunks"))
        .collect();
    subdirs.sort();
    for d in subdirs {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        let mut files: Vec<PathBuf> = rd
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "svg"))
            .collect();
        files.sort();
        for f in files {
            let Ok(text) = std::fs::read_to_string(&f) else {
                continue;
            };
            let start = text.find("<svg").unwrap_or(0);
            let rel = f.strip_prefix(dir).unwrap_or(&f).display().to_string();
            out.push((rel, text[start..].to_string()));
        }
    }
    out
}

/// Warnings for the page: (severity, text).
fn warnings(run: &Value, t: &ResultsTable) -> Vec<(String, String)> {
    let mut w = vec![];
    let rows = t.len();
    let diverged = run
        .get("diverged_rows")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    if diverged > 0 {
        w.push((
            "bad".to_string(),
            format!("{diverged} of {rows} points diverged (|x_d| beyond 1e4 times the lane's scale, or NaN): their metrics are empty, drawn in dark grey on the maps"),
        ));
    }
    for s in run
        .get("warnings")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice)
    {
        if let Some(s) = s.as_str() {
            w.push(("warn".into(), format!("transient: {s}")));
        }
    }
    for s in run
        .get("chunks_rejected")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice)
    {
        if let Some(s) = s.as_str() {
            w.push(("warn".into(), format!("chunk not used: {s}")));
        }
    }
    if let Some(n) = run.get("note").and_then(Value::as_str) {
        w.push(("info".into(), format!("run.json: {n}")));
    }
    for (i, p) in run
        .get("pairs")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice)
        .iter()
        .enumerate()
    {
        let cr = p
            .get("contact_ratio")
            .and_then(Value::as_f64)
            .unwrap_or(2.0);
        if cr < 1.2 {
            w.push((
                "warn".into(),
                format!("pair {i}: transverse contact ratio {cr:.3} < 1.2: close to the loss of continuous contact (the model's single/double-tooth stiffness cycle assumes ε_α ≥ 1)"),
            ));
        }
    }
    if run
        .get("continuation")
        .and_then(Value::as_str)
        .is_some_and(|c| c != "none")
        || run
            .pointer("/sweep/continuation")
            .and_then(Value::as_str)
            .is_some_and(|c| c != "none")
    {
        w.push((
            "info".into(),
            "continuation: each point started from its neighbour's final state; a reproduce command starts from the case's initial state, so on a hysteresis branch its metrics may differ".into(),
        ));
    }
    if let Some([k, n]) = run
        .get("shard")
        .and_then(Value::as_array)
        .and_then(|a| Some([a.first()?.as_u64()?, a.get(1)?.as_u64()?]))
    {
        if n > 1 {
            w.push((
                "info".into(),
                format!("this directory is shard {k} of {n}: merge the shards for the whole grid"),
            ));
        }
    }
    w
}

/// Escapes text for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// (page, rows, maps, figures).
fn render(dir: &Path) -> Result<(String, usize, usize, usize)> {
    let run = read_json(&dir.join("run.json"))?.ok_or_else(|| {
        Error::input(
            "report DIR",
            dir.display(),
            "holds no run.json: not a finished sweep run (run `gearsweep sweep FILE --out DIR` first)",
        )
    })?;
    let manifest = read_json(&dir.join(crate::sweep::output::MANIFEST))?.unwrap_or(Value::Null);
    let table = results_table(dir)?;
    let text = input_text(&run);
    let specs = map_specs(&run, text.as_deref());
    let resonance = crate::export::outputs::resonance_of_run(dir);
    let (map_metrics, numeric) = metric_choices(&table);
    let maps_json = maps::interactive::map_views(&table, &specs, &resonance, &map_metrics)?;
    let nmaps = specs.len();
    let columns: Vec<Value> = (0..table.columns().len())
        .map(|c| column_json(&table, c))
        .collect();
    let figs = figures(dir);
    let default_metric = ["dynamic_factor", "dte_pp_um"]
        .iter()
        .find(|m| numeric.iter().any(|n| n == *m))
        .map(|m| m.to_string())
        .or_else(|| numeric.first().cloned());
    let mut run_shown = run.clone();
    if let Some(o) = run_shown.as_object_mut() {
        o.remove("input_text");
    }
    let data = json!({
        "run": run_shown,
        "manifest": {
            "complete": manifest.get("complete"),
            "chunks": manifest.get("chunks").and_then(Value::as_array).map(Vec::len),
            "done": manifest.get("done").and_then(Value::as_array).map(|d| d.iter().map(|c| json!({
                "units": c.get("units"), "rows": c.get("rows"), "engine": c.get("engine"), "backend": c.get("backend"),
            })).collect::<Vec<_>>()),
        },
        "rows": table.len(),
        "columns": columns,
        "maps": maps_json,
        "viridis": maps::interactive::viridis_samples(64),
        "no_data_color": maps::interactive::hex_color(crate::export::figure::NO_DATA),
        "diverged_color": maps::interactive::hex_color(crate::export::figure::DIVERGED),
        "numeric_metrics": numeric,
        "default_metric": default_metric,
        "reproduce": {
            "file": run.get("file"),
            "sets": case_sets(&run),
            "axes": reproduce_axes(&run),
            "schedule": run.get("schedule"),
            "backend": "cpu",
        },
        "pair": pair_summary(&run),
        "warnings": warnings(&run, &table),
        "commit": crate::GIT_COMMIT,
        "report_version": env!("CARGO_PKG_VERSION"),
    });
    // `</` never appears inside the script element.
    let data_text = serde_json::to_string(&data)
        .map_err(|e| Error::Other(e.to_string()))?
        .replace("</", "<\\/");
    let title = format!(
        "gearsweep report: {}",
        run.get("file").and_then(Value::as_str).unwrap_or("sweep")
    );
    let mut fig_html = String::new();
    for (name, svg) in &figs {
        fig_html.push_str(&format!(
            "<figure class=\"fig\"><figcaption>{}</figcaption>{}</figure>\n",
            esc(name),
            svg
        ));
    }
    let input_html = match &text {
        Some(t) => format!("<pre class=\"src\">{}</pre>", esc(t)),
        None => "<p class=\"muted\">The sweep file's text is not recorded in run.json and the file is not where run.json says (or was edited since).</p>".to_string(),
    };
    let html = format!(
        r##"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-inline'; img-src data:">
<title>{title}</title>
<style>{STYLE}</style>
</head>
<body>
<header><h1>{title}</h1><div id="subtitle" class="muted"></div>
<nav><a href="#provenance">Provenance</a> <a href="#warnings">Warnings</a> <a href="#maps">Maps</a> <a href="#worst">Worst points</a> <a href="#figures">Figures</a> <a href="#inputs">Inputs</a></nav></header>
<main>
<section id="provenance"><h2>Provenance</h2><div id="prov"></div></section>
<section id="warnings"><h2>Warnings</h2><ul id="warn-list"></ul></section>
<section id="maps"><h2>Maps</h2><p class="muted">Hover a cell for its results.csv row; click it for the command that reproduces the point.</p><div id="map-list"></div></section>
<section id="worst"><h2>Worst points</h2><div id="worst-ctl"></div><div id="worst-table"></div><pre class="cmd" id="worst-cmd" hidden></pre></section>
<section id="figures"><h2>Figures</h2>{figs_block}</section>
<section id="inputs"><h2>Inputs</h2><h3>The sweep file as run</h3>{input_html}<div id="pairs"></div></section>
</main>
<footer class="muted">Written by gearsweep <span id="ver"></span>. This file is self-contained: it makes no network request; send it as it is.</footer>
<script type="application/json" id="gs-data">{data_text}</script>
<script>{SCRIPT}</script>
</body>
</html>
"##,
        title = esc(&title),
        figs_block = if fig_html.is_empty() {
            "<p class=\"muted\">No curves or other figures in this run.</p>".to_string()
        } else {
            fig_html
        },
    );
    Ok((html, table.len(), nmaps, figs.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        // RFC 4648 §10.
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn axis_values_become_toml_that_reads_back_exactly() {
        for x in [0.05, 50.0, 1e-7, 0.1 + 0.2, 123456.789e10] {
            let t = toml_text(&json!(x), false);
            let v: toml::Value = toml::from_str(&format!("a = {t}")).unwrap();
            assert_eq!(v["a"].as_float(), Some(x), "{t}");
        }
        assert_eq!(toml_text(&json!([20.0, 41.0]), true), "[20, 41]");
        assert_eq!(
            toml_text(&json!("pairs/gp1.toml"), false),
            "\"pairs/gp1.toml\""
        );
    }
}
