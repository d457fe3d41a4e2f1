//! `report.html`: written at the end of a sweep (unless `[output] report = false`) and by
//! `gearsweep report DIR`; self-contained; its embedded data equal results.csv; its reproduce
//! commands (`simulate --sweep-base --set ...`) give the row's metrics. The page in a real
//! browser: python/tests/test_report_browser.py.

use crate::common::{fixture, gearsweep, run_ok, sweep_cpu};
use std::path::Path;

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn b64(s: &str) -> Vec<u8> {
    let val = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a' + 26) as u32,
            b'0'..=b'9' => (c - b'0' + 52) as u32,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("not base64: {c}"),
        }
    };
    let mut out = vec![];
    for q in s.as_bytes().chunks(4) {
        let pad = q.iter().filter(|&&c| c == b'=').count();
        let n = q
            .iter()
            .map(|&c| if c == b'=' { 0 } else { val(c) })
            .fold(0u32, |a, v| a << 6 | v);
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&b[..3 - pad]);
    }
    out
}

/// The JSON embedded in the page.
fn page_data(html: &str) -> serde_json::Value {
    let start = html
        .find("<script type=\"application/json\" id=\"gs-data\">")
        .expect("data script")
        + "<script type=\"application/json\" id=\"gs-data\">".len();
    let end = start + html[start..].find("</script>").expect("end of data");
    serde_json::from_str(&html[start..end].replace("<\\/", "</")).expect("data is JSON")
}

fn csv_rows(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(p).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

/// Column `name` of the page's data as CSV text, one per row (numbers as Rust prints them).
fn column_text(data: &serde_json::Value, name: &str, rows: usize) -> Vec<String> {
    let c = data["columns"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["n"] == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    let num = |x: f64| {
        if x.is_nan() {
            String::new()
        } else {
            format!("{x}")
        }
    };
    match c["e"].as_str().unwrap() {
        "c" => vec![
            match &c["v"] {
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Null => String::new(),
                v => num(v.as_f64().unwrap()),
            };
            rows
        ],
        "f" => b64(c["d"].as_str().unwrap())
            .chunks(8)
            .map(|b| num(f64::from_le_bytes(b.try_into().unwrap())))
            .collect(),
        "t" => {
            let dict: Vec<String> = c["dict"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s.as_str().unwrap().to_string())
                .collect();
            let w = c["w"].as_u64().unwrap() as usize;
            b64(c["d"].as_str().unwrap())
                .chunks(w)
                .map(|b| {
                    let mut x = [0u8; 4];
                    x[..w].copy_from_slice(b);
                    dict[u32::from_le_bytes(x) as usize].clone()
                })
                .collect()
        }
        e => panic!("encoding {e}"),
    }
}

#[test]
fn a_sweep_writes_a_self_contained_report_whose_data_are_results_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = sweep_cpu(&fixture("small.toml"), &out, &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("report.html"), "{stdout}");
    let page = out.join("report.html");
    let html = read(&page);
    // Self-contained: nothing the browser would fetch. (The SVG namespace URI is a name.)
    let lower = html.to_lowercase();
    for bad in [
        "<link",
        "src=\"",
        "src='",
        "@import",
        "url(http",
        "fetch(",
        "xmlhttprequest",
    ] {
        assert!(!lower.contains(bad), "the page holds {bad}");
    }
    let stripped = lower.replace("http://www.w3.org/2000/svg", "");
    assert!(
        !stripped.contains("http://") && !stripped.contains("https://"),
        "the page names a URL"
    );
    assert!(
        html.contains("default-src 'none'"),
        "a CSP that forbids requests"
    );
    // The embedded columns are results.csv, cell for cell.
    let data = page_data(&html);
    let (header, rows) = csv_rows(&out.join("results.csv"));
    assert_eq!(data["rows"], rows.len());
    for (k, name) in header.iter().enumerate() {
        let got = column_text(&data, name, rows.len());
        let want: Vec<String> = rows.iter().map(|r| r[k].clone()).collect();
        assert_eq!(got, want, "column {name}");
    }
    // The map: each cell's row has the cell's x and y (and the `where` load).
    let m = &data["maps"];
    assert_eq!(m["maps"].as_array().unwrap().len(), 1);
    let g = &m["grids"][0];
    let (nx, ny) = (
        g["nx"].as_u64().unwrap() as usize,
        g["ny"].as_u64().unwrap() as usize,
    );
    assert_eq!((nx, ny), (5, 2));
    let cells: Vec<i32> = b64(g["rows"].as_str().unwrap())
        .chunks(4)
        .map(|b| i32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    for j in 0..ny {
        for i in 0..nx {
            let r = &rows[cells[j * nx + i] as usize];
            assert_eq!(
                r[col("speed_ratio")].parse::<f64>().unwrap(),
                g["x"]["values"][i].as_f64().unwrap()
            );
            assert_eq!(
                r[col("backlash_um")].parse::<f64>().unwrap(),
                g["y"]["values"][j].as_f64().unwrap()
            );
            assert_eq!(r[col("load_n_per_mm")], "10");
        }
    }
    // Its own layer first, then the other metrics; colours are 3 bytes per cell.
    let opts = m["maps"][0]["options"].as_array().unwrap();
    assert_eq!(
        m["layers"][opts[0].as_u64().unwrap() as usize]["metric"],
        "dte_pp_um"
    );
    let metrics: Vec<&str> = opts
        .iter()
        .map(|l| {
            m["layers"][l.as_u64().unwrap() as usize]["metric"]
                .as_str()
                .unwrap()
        })
        .collect();
    assert!(
        metrics.contains(&"regime") && metrics.contains(&"dynamic_factor"),
        "{metrics:?}"
    );
    for l in m["layers"].as_array().unwrap() {
        assert_eq!(b64(l["colors"].as_str().unwrap()).len(), 3 * nx * ny);
    }
    // Provenance.
    let run = &data["run"];
    assert!(run["host"].as_str().is_some_and(|h| !h.is_empty()));
    assert_eq!(data["default_metric"], "dynamic_factor");
    assert!(
        html.contains("chunk_lanes = 4"),
        "the sweep file's text is in the page"
    );

    // `gearsweep report DIR --out FILE` writes the same page elsewhere.
    let other = dir.path().join("copy.html");
    let o = run_ok(&[
        "report",
        out.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("copy.html"));
    let a = page_data(&read(&other));
    assert_eq!(a["columns"], data["columns"]);
    assert_eq!(a["maps"], data["maps"]);
}

#[test]
fn reproduce_commands_give_the_rows_metrics() {
    // The point's axes as `--set dotted.path=value`, the run's schedule pinned: the base case
    // of the sweep file run by simulate equals the sweep's row, value for value.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let file = fixture("small.toml");
    sweep_cpu(&file, &out, &[]);
    let data = page_data(&read(&out.join("report.html")));
    let (header, rows) = csv_rows(&out.join("results.csv"));
    let rep = &data["reproduce"];
    let axes = rep["axes"].as_array().unwrap();
    let sched = &rep["schedule"];
    for r in [0usize, 7, 13, 19] {
        let pid: usize = rows[r][0].parse().unwrap();
        let mut rem = pid;
        let mut sets = vec![];
        for a in axes.iter().rev() {
            let vals = a["values"].as_array().unwrap();
            sets.push(format!(
                "{}={}",
                a["path"].as_str().unwrap(),
                vals[rem % vals.len()].as_str().unwrap()
            ));
            rem /= vals.len();
        }
        for k in [
            "steps_per_mesh",
            "transient_mesh_cycles",
            "record_mesh_cycles",
        ] {
            sets.push(format!("integration.{k}={}", sched[k]));
        }
        let mut args = vec!["simulate", file.to_str().unwrap(), "--sweep-base", "--json"];
        for s in &sets {
            args.extend(["--set", s.as_str()]);
        }
        let o = run_ok(&args);
        let text = String::from_utf8(o.stdout).unwrap();
        let got: serde_json::Value = serde_json::from_str(&text).unwrap();
        // A number's own text (serde_json's f64 parsing is not exact to the last bit).
        let raw = |name: &str| -> f64 {
            let key = format!("\"{name}\": ");
            let at = text.find(&key).unwrap() + key.len();
            let end = at + text[at..].find([',', '\n', '}']).unwrap();
            text[at..end].trim().parse().unwrap()
        };
        let mut compared = 0;
        for (k, name) in header.iter().enumerate() {
            let Some(v) = got.get(name) else { continue };
            let cell = &rows[r][k];
            match v {
                serde_json::Value::Number(_) => {
                    assert_eq!(raw(name), cell.parse::<f64>().unwrap(), "row {r} {name}")
                }
                serde_json::Value::String(s) => assert_eq!(s, cell, "row {r} {name}"),
                serde_json::Value::Bool(b) => assert_eq!(b.to_string(), *cell, "row {r} {name}"),
                _ => continue,
            }
            compared += 1;
        }
        assert!(compared >= 15, "row {r}: only {compared} values compared");
    }
}

#[test]
fn report_can_be_switched_off_and_bad_input_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let src = read(&fixture("small.toml")).replace(
        "[[output.map]]",
        "[output]\nreport = false\n\n[[output.map]]",
    );
    let file = dir.path().join("report_off.toml");
    std::fs::write(&file, src).unwrap();
    let out = dir.path().join("off");
    sweep_cpu(&file, &out, &[]);
    assert!(out.join("results.csv").is_file());
    assert!(!out.join("report.html").exists());
    // A non-boolean is an input error naming the key.
    let o = gearsweep(&[
        "sweep",
        fixture("small.toml").to_str().unwrap(),
        "--out",
        dir.path().join("bad").to_str().unwrap(),
        "--set",
        "output.report=3",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("output.report") && e.contains("true or false"),
        "{e}"
    );
    // `report` of a directory that is not a run.
    let o = gearsweep(&["report", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("run.json"));
    // `simulate --sweep-base` of a case file.
    let o = gearsweep(&[
        "simulate",
        crate::common::repo("sweeps/paper/fig06.toml")
            .to_str()
            .unwrap(),
        "--sweep-base",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a sweep file"));
}
