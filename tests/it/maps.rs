//! Resonance maps from synthetic results tables: the matrix CSV cell by cell, PNG/SVG files,
//! categorical legends, the hysteresis map, resonance lines, errors, and `gearsweep map`.

use gearsweep::export::maps::{draw_map, draw_maps_from_csv, MapSpec, ResonanceInfo, ResultsTable};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const XS: [f64; 6] = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5];
/// Non-uniform on purpose.
const YS: [f64; 4] = [10.0, 20.0, 40.0, 80.0];
const LOADS: [f64; 2] = [100.0, 200.0];
const F_N: f64 = 1000.0;
const Z1: f64 = 20.0;

/// The known metric.
fn pp(x: f64, y: f64, load: f64) -> f64 {
    10.0 * x + y + load / 100.0
}

/// Three regions along x.
fn regime(x: f64) -> &'static str {
    if x < 0.6 {
        "no_impact"
    } else if x < 1.1 {
        "single_sided"
    } else {
        "double_sided"
    }
}

fn period(x: f64, y: f64) -> u32 {
    if x > 1.4 {
        0
    } else if y < 30.0 {
        1
    } else {
        2
    }
}

/// The down branch differs from the up branch by this much (the hysteresis region).
fn down_offset(x: f64, y: f64) -> f64 {
    if (0.7..1.1).contains(&x) && y == 20.0 {
        5.0
    } else {
        0.0
    }
}

/// The cell that diverged.
fn diverged(x: f64, y: f64) -> bool {
    x == 1.5 && y == 80.0
}

/// A results table: every (x, y, load) point, in scrambled order; with `both`, up and down rows.
fn results_csv(both: bool) -> String {
    let mut s =
        String::from("point_id,pair,speed_ratio,pinion_speed_rad_s,backlash_um,load_n_per_mm,");
    if both {
        s.push_str("direction,");
    }
    s.push_str("dte_pp_um,regime,period,mesh_frequency_hz,natural_frequency_hz,converged\n");
    let mut rows = Vec::new();
    for &load in &LOADS {
        for &y in &YS {
            for &x in &XS {
                for dir in if both { vec!["up", "down"] } else { vec![""] } {
                    rows.push((x, y, load, dir));
                }
            }
        }
    }
    // Any order: reverse and interleave.
    rows.reverse();
    let n = rows.len();
    let order: Vec<usize> = (0..n).map(|i| (i * 7) % n).collect();
    assert_eq!(
        order.iter().collect::<std::collections::HashSet<_>>().len(),
        n,
        "a permutation"
    );
    for (id, &i) in order.iter().enumerate() {
        let (x, y, load, dir) = rows[i];
        let f_mesh = x * F_N;
        let omega1 = 2.0 * std::f64::consts::PI * f_mesh / Z1;
        let _ = write!(s, "{id},gp1,{x},{omega1},{y},{load},");
        if both {
            let _ = write!(s, "{dir},");
        }
        if diverged(x, y) {
            let _ = writeln!(s, ",,,{f_mesh},{F_N},false");
        } else {
            let v = pp(x, y, load)
                + if dir == "down" {
                    down_offset(x, y)
                } else {
                    0.0
                };
            let _ = writeln!(s, "{v},{},{},{f_mesh},{F_N},true", regime(x), period(x, y));
        }
    }
    s
}

fn write_results(dir: &Path, both: bool) -> PathBuf {
    let p = dir.join("results.csv");
    std::fs::write(&p, results_csv(both)).unwrap();
    p
}

/// Parses a matrix CSV into (x values, y values, cells by (y, x) index).
/// (x values, y values, cells by (row, column)).
type Matrix = (Vec<f64>, Vec<f64>, HashMap<(usize, usize), String>);

fn read_matrix(p: &Path) -> Matrix {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let xs = head[1..].iter().map(|v| v.parse().unwrap()).collect();
    let mut ys = Vec::new();
    let mut cells = HashMap::new();
    for (j, l) in lines.enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        ys.push(f[0].parse().unwrap());
        for (i, c) in f[1..].iter().enumerate() {
            cells.insert((j, i), c.to_string());
        }
    }
    (xs, ys, cells)
}

fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&b[12..16], b"IHDR");
    let w = u32::from_be_bytes(b[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(b[20..24].try_into().unwrap());
    (w, h)
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn matrix_csv_equals_the_known_function_cell_by_cell() {
    let dir = tempfile::tempdir().unwrap();
    let table = ResultsTable::read(&write_results(dir.path(), false)).unwrap();
    assert_eq!(table.len(), XS.len() * YS.len() * LOADS.len());
    for load in LOADS {
        let out = dir.path().join(format!("pp{load}.csv"));
        let spec = MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um")
            .filter("load_n_per_mm", format!("{load}"));
        draw_map(&table, &spec, &out, None).unwrap();
        let (xs, ys, cells) = read_matrix(&out);
        assert_eq!(xs, XS);
        assert_eq!(ys, YS);
        assert_eq!(
            std::fs::read_to_string(&out)
                .unwrap()
                .lines()
                .next()
                .unwrap()
                .split(',')
                .next()
                .unwrap(),
            "backlash_um\\speed_ratio"
        );
        for (j, &y) in YS.iter().enumerate() {
            for (i, &x) in XS.iter().enumerate() {
                let c = &cells[&(j, i)];
                if diverged(x, y) {
                    assert_eq!(c, "", "diverged cell is empty");
                } else {
                    let v: f64 = c.parse().unwrap();
                    assert!(
                        (v - pp(x, y, load)).abs() < 1e-12,
                        "({x}, {y}): {v} vs {}",
                        pp(x, y, load)
                    );
                }
            }
        }
    }
}

#[test]
fn categorical_matrices_hold_regimes_and_periods() {
    let dir = tempfile::tempdir().unwrap();
    let table = ResultsTable::read(&write_results(dir.path(), false)).unwrap();
    let out = dir.path().join("regime.csv");
    draw_map(
        &table,
        &MapSpec::new("speed_ratio", "backlash_um", "regime").filter("load_n_per_mm", "200"),
        &out,
        None,
    )
    .unwrap();
    let (_, _, cells) = read_matrix(&out);
    let outp = dir.path().join("period.csv");
    draw_map(
        &table,
        &MapSpec::new("speed_ratio", "backlash_um", "period").filter("load_n_per_mm", "200"),
        &outp,
        None,
    )
    .unwrap();
    let (_, _, periods) = read_matrix(&outp);
    for (j, &y) in YS.iter().enumerate() {
        for (i, &x) in XS.iter().enumerate() {
            let (want_r, want_p) = if diverged(x, y) {
                (String::new(), String::new())
            } else {
                (regime(x).to_string(), period(x, y).to_string())
            };
            assert_eq!(cells[&(j, i)], want_r, "regime at ({x}, {y})");
            assert_eq!(periods[&(j, i)], want_p, "period at ({x}, {y})");
        }
    }
}

#[test]
fn draw_maps_from_csv_writes_png_svg_csv_with_labels_legends_and_resonance_lines() {
    let dir = tempfile::tempdir().unwrap();
    let results = write_results(dir.path(), false);
    let out = dir.path().join("maps");
    let specs = vec![
        MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um").filter("load_n_per_mm", "100"),
        MapSpec {
            name: Some("regime".into()),
            ..MapSpec::new("speed_ratio", "backlash_um", "regime").filter("load_n_per_mm", "100")
        },
        MapSpec {
            name: Some("period".into()),
            ..MapSpec::new("backlash_um", "pinion_speed_rad_s", "period")
                .filter("load_n_per_mm", "100")
        },
        MapSpec {
            name: Some("no_speed".into()),
            ..MapSpec::new("backlash_um", "load_n_per_mm", "dte_pp_um").filter("speed_ratio", "0.5")
        },
    ];
    let paths = draw_maps_from_csv(&results, &specs, &out, None).unwrap();
    let mut want: Vec<String> = [
        "speed_ratio_backlash_um_dte_pp_um_load_n_per_mm-100",
        "regime",
        "period",
        "no_speed",
    ]
    .iter()
    .flat_map(|s| ["png", "svg", "csv"].map(|e| format!("{s}.{e}")))
    .collect();
    assert_eq!(
        paths
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect::<Vec<_>>(),
        want
    );
    want.sort();
    assert_eq!(files_in(&out), want, "exactly these files, no temporaries");
    for p in paths.iter().filter(|p| p.extension().unwrap() == "png") {
        assert_eq!(png_size(p), (1100, 760), "{}", p.display());
    }
    let svg = |stem: &str| std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();

    let pp = svg("speed_ratio_backlash_um_dte_pp_um_load_n_per_mm-100");
    for text in [
        "speed ratio Ω = f_mesh/f_n",
        "backlash δ [µm]",
        "peak-to-peak DTE x_d [µm]",
        "load_n_per_mm = 100",
        "diverged (not converged)",
        "\nf_n\n",
        "\nf_n/2\n",
        "\nf_n/3\n",
    ] {
        assert!(pp.contains(text), "dte map SVG lacks {text:?}");
    }
    assert!(!pp.contains("no data"), "every cell has a row");

    let reg = svg("regime");
    for text in [
        "contact regime",
        "no impact (always in contact)",
        "single-sided impacts",
        "double-sided impacts",
        "diverged (not converged)",
    ] {
        assert!(reg.contains(text), "regime SVG lacks {text:?}");
    }

    let per = svg("period");
    for text in [
        "pinion speed ω₁ [rad/s]",
        "none/chaotic",
        "period 1",
        "period 2",
        "\nf_n/2\n",
    ] {
        assert!(per.contains(text), "period SVG lacks {text:?}");
    }

    let ns = svg("no_speed");
    assert!(ns.contains("load F_n/b [N/mm]"));
    for text in ["\nf_n\n", "\nf_n/2\n", "\nf_n/3\n", "resonance lines"] {
        assert!(
            !ns.contains(text),
            "no resonance lines on non-speed axes, found {text:?}"
        );
    }
}

#[test]
fn resonance_lines_come_from_resonance_info_without_frequency_columns() {
    let dir = tempfile::tempdir().unwrap();
    // Only inputs and one metric: pinion speed in rpm over 10..1000 (log-spaced), no f_n column.
    let mut s = String::from("pinion_speed_rpm,backlash_um,dte_rms_um\n");
    for &n in &[10.0, 31.622776601683793, 100.0, 316.22776601683796, 1000.0] {
        for y in [5.0, 10.0] {
            let _ = writeln!(s, "{n},{y},{}", n * 1e-3 + y);
        }
    }
    let p = dir.path().join("results.csv");
    std::fs::write(&p, s).unwrap();
    let table = ResultsTable::read(&p).unwrap();
    let spec = MapSpec::new("pinion_speed_rpm", "backlash_um", "dte_rms_um");
    let out = dir.path().join("a.svg");
    draw_map(&table, &spec, &out, None).unwrap();
    assert!(
        !std::fs::read_to_string(&out).unwrap().contains("\nf_n/2\n"),
        "nothing to place the lines with"
    );
    // f_n = 50 Hz, z1 = 20: n = 60 f / z1 = 150, 75, 50 rpm.
    let info = ResonanceInfo {
        natural_frequency_hz: 50.0,
        pinion_teeth: 20,
    };
    draw_map(&table, &spec, &out, Some(&info)).unwrap();
    let svg = std::fs::read_to_string(&out).unwrap();
    for text in ["\nf_n\n", "\nf_n/2\n", "\nf_n/3\n", "pinion speed n₁ [rpm]"] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
}

#[test]
fn hysteresis_map_is_the_up_down_difference() {
    let dir = tempfile::tempdir().unwrap();
    let table = ResultsTable::read(&write_results(dir.path(), true)).unwrap();
    let out = dir.path().join("h.csv");
    let spec = MapSpec::new("speed_ratio", "backlash_um", "hysteresis:dte_pp_um")
        .filter("load_n_per_mm", "100");
    draw_map(&table, &spec, &out, None).unwrap();
    let (_, _, cells) = read_matrix(&out);
    let mut nonzero = 0;
    for (j, &y) in YS.iter().enumerate() {
        for (i, &x) in XS.iter().enumerate() {
            let c = &cells[&(j, i)];
            if diverged(x, y) {
                assert_eq!(c, "");
            } else {
                let v: f64 = c.parse().unwrap();
                assert!((v - down_offset(x, y)).abs() < 1e-9, "({x}, {y}): {v}");
                nonzero += usize::from(v > 0.0);
            }
        }
    }
    assert_eq!(nonzero, 2);
    // The pictures render, with the label of the difference.
    let svg = dir.path().join("h.svg");
    draw_map(&table, &spec, &svg, None).unwrap();
    assert!(std::fs::read_to_string(&svg)
        .unwrap()
        .contains("|up − down| of peak-to-peak DTE x_d [µm]"));
    draw_map(&table, &spec, &dir.path().join("h.png"), None).unwrap();

    // One branch is an ordinary map.
    let up = dir.path().join("up.csv");
    let spec_up = MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um")
        .filter("load_n_per_mm", "100")
        .filter("direction", "down");
    draw_map(&table, &spec_up, &up, None).unwrap();
    let (_, _, cells) = read_matrix(&up);
    let v: f64 = cells[&(1, 2)].parse().unwrap(); // x = 0.75, y = 20
    assert!((v - pp(0.75, 20.0, 100.0) - 5.0).abs() < 1e-12);

    // Without a direction filter, both branches fall into each cell: an error that says what to do.
    let e = draw_map(
        &table,
        &MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um").filter("load_n_per_mm", "100"),
        &up,
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("`direction` (down, up)") && e.contains("hysteresis:dte_pp_um"),
        "{e}"
    );

    // Categorical hysteresis: do the regimes agree?
    let hr = dir.path().join("hr.csv");
    draw_map(
        &table,
        &MapSpec::new("speed_ratio", "backlash_um", "hysteresis:regime")
            .filter("load_n_per_mm", "100"),
        &hr,
        None,
    )
    .unwrap();
    assert!(std::fs::read_to_string(&hr).unwrap().contains("same"));

    // Hysteresis needs a direction column.
    std::fs::create_dir_all(dir.path().join("one")).unwrap();
    let table1 = ResultsTable::read(&write_results(&dir.path().join("one"), false)).unwrap();
    let e = draw_map(
        &table1,
        &MapSpec::new("speed_ratio", "backlash_um", "hysteresis:dte_pp_um"),
        &hr,
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("direction"), "{e}");
}

#[test]
fn errors_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let table = ResultsTable::read(&write_results(dir.path(), false)).unwrap();
    let out = dir.path().join("m.png");
    let err = |spec: MapSpec| draw_map(&table, &spec, &out, None).unwrap_err().to_string();

    let e = err(MapSpec::new("speed_ratio", "backlash_nm", "dte_pp_um"));
    assert!(
        e.contains("backlash_nm")
            && e.contains("available columns")
            && e.contains("backlash_um, load_n_per_mm"),
        "{e}"
    );
    let e = err(MapSpec::new("speed_ratio", "backlash_um", "dte_pk_um"));
    assert!(e.contains("dte_pk_um") && e.contains("dte_pp_um"), "{e}");
    let e = err(MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um").filter("laod", "100"));
    assert!(e.contains("laod") && e.contains("available columns"), "{e}");

    // load varies and is not fixed: named, with its values.
    let e = err(MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um"));
    assert!(
        e.contains("`load_n_per_mm` (100, 200)") && e.contains("--where load_n_per_mm=100"),
        "{e}"
    );
    assert!(!e.contains("`dte_pp_um`"), "outputs are not blamed: {e}");

    // A filter that matches nothing lists the values there are.
    let e =
        err(MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um").filter("load_n_per_mm", "150"));
    assert!(
        e.contains("no row matches") && e.contains("100, 200"),
        "{e}"
    );

    // Text axes and bad extensions.
    let e = err(MapSpec::new("pair", "backlash_um", "dte_pp_um"));
    assert!(e.contains("numeric"), "{e}");
    let e = draw_map(
        &table,
        &MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um").filter("load_n_per_mm", "100"),
        &dir.path().join("m.jpg"),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains(".png, .svg or .csv"), "{e}");
    assert!(!out.exists() && !dir.path().join("m.jpg").exists());

    // draw_maps_from_csv checks every spec before writing anything.
    let maps_dir = dir.path().join("maps");
    let specs = [
        MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um").filter("load_n_per_mm", "100"),
        MapSpec::new("speed_ratio", "backlash_um", "nope"),
    ];
    assert!(draw_maps_from_csv(&dir.path().join("results.csv"), &specs, &maps_dir, None).is_err());
    assert!(!maps_dir.exists());
}

use super::common::gearsweep;

#[test]
fn map_command_redraws_from_results_and_rejects_bad_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let results = write_results(dir.path(), true);
    let r = results.to_str().unwrap();
    let d = dir.path();
    let base = ["map", r, "--x", "speed_ratio", "--y", "backlash_um"];
    let with =
        |rest: &[&str]| -> Vec<String> { base.iter().chain(rest).map(|s| s.to_string()).collect() };
    let run = |args: Vec<String>| gearsweep(&args.iter().map(String::as_str).collect::<Vec<_>>());

    for ext in ["csv", "png", "svg"] {
        let out = d.join(format!("m.{ext}"));
        let o = run(with(&[
            "--metric",
            "hysteresis:dte_pp_um",
            "--where",
            "load_n_per_mm=100",
            "--out",
            out.to_str().unwrap(),
        ]));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(out.exists());
    }
    let (_, _, cells) = read_matrix(&d.join("m.csv"));
    assert_eq!(cells[&(1, 2)], "5");
    let out = d.join("up.png");
    let o = run(with(&[
        "--metric",
        "regime",
        "--where",
        "load_n_per_mm=200",
        "--where",
        "direction=up",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(png_size(&out), (1100, 760));

    let bad = d.join("bad.png");
    let b = bad.to_str().unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            with(&[
                "--metric",
                "dte_pq_um",
                "--where",
                "direction=up",
                "--out",
                b,
            ]),
            "available columns",
        ),
        (
            with(&[
                "--metric",
                "dte_pp_um",
                "--where",
                "load_n_per_mm",
                "--out",
                b,
            ]),
            "COL=VALUE",
        ),
        (
            with(&[
                "--metric",
                "dte_pp_um",
                "--where",
                "direction=up",
                "--out",
                b,
            ]),
            "load_n_per_mm",
        ),
        (
            with(&[
                "--metric",
                "dte_pp_um",
                "--where",
                "direction=up",
                "--where",
                "load_n_per_mm=100",
                "--out",
                d.join("bad.jpg").to_str().unwrap(),
            ]),
            ".png, .svg or .csv",
        ),
    ];
    for (args, want) in cases {
        let o = run(args.clone());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    let mut left = files_in(d);
    left.retain(|f| f.starts_with("bad") || f.contains("tmp"));
    assert!(left.is_empty(), "no half-written files: {left:?}");
}

// ---------------------------------------------------------------------------------------------
// Issue 10 item 17: values kept apart, axes spanning decades, a fixed colour scale, `--where`
// as printed.

fn table_of(dir: &Path, name: &str, text: &str) -> (PathBuf, ResultsTable) {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    let t = ResultsTable::read(&p).unwrap();
    (p, t)
}

/// The cell rows of a map SVG whose rows are each one colour: (top y, height, fill) of the
/// filled rectangles wider than 200 px (not the background, legend swatches or colour bar), top
/// to bottom.
fn row_rects(svg: &str) -> Vec<(i32, i32, String)> {
    let attr = |tag: &str, name: &str| -> String {
        let key = format!(" {name}=\"");
        let start = tag.find(&key).unwrap() + key.len();
        tag[start..].split('"').next().unwrap().to_string()
    };
    let mut rows: Vec<(i32, i32, String)> = svg
        .split("<rect")
        .skip(1)
        .map(|r| r.split("/>").next().unwrap())
        .filter(|r| r.contains(" fill=\"#"))
        .map(|r| {
            let n = |k: &str| attr(r, k).parse::<i32>().unwrap();
            (n("y"), n("height"), n("width"), attr(r, "fill"))
        })
        .filter(|&(_, _, w, ref fill)| w > 200 && w < 1100 && fill != "#FFFFFF")
        .map(|(y, h, _, fill)| (y, h, fill))
        .collect();
    rows.sort();
    rows
}

fn hex(c: plotters::style::RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

#[test]
fn nearly_equal_axis_values_that_the_sweep_keeps_apart_are_not_merged() {
    let dir = tempfile::tempdir().unwrap();
    let (_, t) = table_of(
        dir.path(),
        "r.csv",
        "speed_ratio,backlash_um,dte_pp_um\n0.5,0.1,1\n0.5,0.100000000001,2\n1,0.1,3\n1,0.100000000001,4\n",
    );
    let out = dir.path().join("m.csv");
    draw_map(
        &t,
        &MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um"),
        &out,
        None,
    )
    .unwrap();
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "backlash_um\\speed_ratio,0.5,1\n0.1,1,3\n0.100000000001,2,4\n"
    );

    // A nearly equal value in another swept column is a value to fix, not a duplicate row.
    let (_, t) = table_of(
        dir.path(),
        "l.csv",
        "speed_ratio,backlash_um,load_n_per_mm,dte_pp_um\n0.5,10,100,1\n0.5,10,100.0000000001,2\n",
    );
    let e = draw_map(
        &t,
        &MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um"),
        &out,
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("`load_n_per_mm` (100, 100.0000000001)"),
        "the varying input is named: {e}"
    );
    for (value, want) in [("100", "1"), ("100.0000000001", "2")] {
        let spec =
            MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um").filter("load_n_per_mm", value);
        let notes = draw_map(&t, &spec, &out, None).unwrap();
        assert!(notes.is_empty(), "an exact value: {notes:?}");
        let (_, _, cells) = read_matrix(&out);
        assert_eq!(cells[&(0, 0)], want, "load_n_per_mm = {value}");
    }
}

#[test]
fn list_axes_spanning_decades_are_drawn_log_or_categorical_with_ticks_at_the_swept_values() {
    let dir = tempfile::tempdir().unwrap();
    // The paper sweeps' backlash list; one category per row so each row is one rectangle.
    let backlash = ["0.1", "0.2", "0.5", "1", "2", "5", "20"];
    let mut s = String::from("load_n_per_mm,backlash_um,band\n");
    for (j, b) in backlash.iter().enumerate() {
        for x in [100, 200, 300] {
            let _ = writeln!(s, "{x},{b},band{j}");
        }
    }
    let (_, t) = table_of(dir.path(), "r.csv", &s);
    let out = dir.path().join("log.svg");
    draw_map(
        &t,
        &MapSpec::new("load_n_per_mm", "backlash_um", "band"),
        &out,
        None,
    )
    .unwrap();
    let svg = std::fs::read_to_string(&out).unwrap();
    let rows = row_rects(&svg);
    assert_eq!(rows.len(), backlash.len(), "{rows:?}");
    let total: i32 = rows.iter().map(|r| r.1).sum();
    let top = rows[0].1; // the 20 µm row is drawn at the top
    assert!(
        f64::from(top) < 0.3 * f64::from(total),
        "the 20 µm row takes {top} of {total} px (linear: more than half)"
    );
    let thinnest = rows.iter().map(|r| r.1).min().unwrap();
    assert!(thinnest >= 40, "every row is readable: {rows:?}");
    for b in backlash {
        assert!(svg.contains(&format!("\n{b}\n")), "a tick at {b} µm");
    }

    // With a zero the axis cannot be log: one equal cell per value, ticks at the values.
    let mut s = String::from("load_n_per_mm,ste_amplitude_um,band\n");
    for (j, a) in ["0", "0.1", "1", "10"].iter().enumerate() {
        for x in [100, 200, 300] {
            let _ = writeln!(s, "{x},{a},band{j}");
        }
    }
    let (_, t) = table_of(dir.path(), "c.csv", &s);
    let out = dir.path().join("cat.svg");
    draw_map(
        &t,
        &MapSpec::new("load_n_per_mm", "ste_amplitude_um", "band"),
        &out,
        None,
    )
    .unwrap();
    let svg = std::fs::read_to_string(&out).unwrap();
    let heights: Vec<i32> = row_rects(&svg).iter().map(|r| r.1).collect();
    assert_eq!(heights.len(), 4, "{heights:?}");
    assert!(
        heights.iter().max().unwrap() - heights.iter().min().unwrap() <= 1,
        "equal cells: {heights:?}"
    );
    for a in ["0", "0.1", "1", "10"] {
        assert!(svg.contains(&format!("\n{a}\n")), "a tick at {a}");
    }
}

#[test]
fn a_fixed_colour_range_puts_the_up_and_down_maps_on_one_scale() {
    let dir = tempfile::tempdir().unwrap();
    // Up: 10 and 20; down: 10 and 30 (rows uniform).
    let mut s = String::from("direction,speed_ratio,backlash_um,dte_pp_um\n");
    for (dir_, top) in [("up", 20), ("down", 30)] {
        for x in ["0.5", "0.75", "1"] {
            let _ = writeln!(s, "{dir_},{x},10,10");
            let _ = writeln!(s, "{dir_},{x},20,{top}");
        }
    }
    let (_, t) = table_of(dir.path(), "r.csv", &s);
    let v = gearsweep::export::figure::viridis;
    let colours = |spec: &MapSpec, name: &str| -> (Vec<String>, String) {
        let out = dir.path().join(name);
        draw_map(&t, spec, &out, None).unwrap();
        let svg = std::fs::read_to_string(&out).unwrap();
        (row_rects(&svg).into_iter().map(|r| r.2).collect(), svg)
    };
    let base = MapSpec::new("speed_ratio", "backlash_um", "dte_pp_um");
    for (d, top) in [("up", 20.0), ("down", 30.0)] {
        let spec = base.clone().filter("direction", d).color_range(0.0, 40.0);
        let (rows, svg) = colours(&spec, &format!("{d}.svg"));
        // Top row first (y = 20), then y = 10: colours of the shared 0..40 scale.
        assert_eq!(rows, vec![hex(v(top / 40.0)), hex(v(0.25))], "{d}");
        assert!(
            svg.contains("colour scale 0 to 40"),
            "{d}: the subtitle says so"
        );
        assert!(
            svg.contains("\n40\n") && svg.contains("\n0\n"),
            "{d}: the bar spans 0..40"
        );
    }
    // Without it, each map spans its own data.
    let (rows, _) = colours(&base.clone().filter("direction", "up"), "free.svg");
    assert_eq!(rows, vec![hex(v(1.0)), hex(v(0.0))]);
    // Values beyond a fixed end are counted in the subtitle.
    let (_, svg) = colours(
        &base
            .clone()
            .filter("direction", "down")
            .color_range(0.0, 25.0),
        "beyond.svg",
    );
    assert!(svg.contains("3 cells beyond it"), "three cells of 30 > 25");
    // A categorical metric has no colour scale to fix.
    let mut s =
        String::from("speed_ratio,backlash_um,regime\n0.5,10,no_impact\n1,10,single_sided\n");
    s.push_str("0.5,20,no_impact\n1,20,no_impact\n");
    let (_, tc) = table_of(dir.path(), "c.csv", &s);
    let e = draw_map(
        &tc,
        &MapSpec::new("speed_ratio", "backlash_um", "regime").color_range(0.0, 1.0),
        &dir.path().join("c.svg"),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("categories"), "{e}");
}

#[test]
fn hysteresis_sweep_draws_up_and_down_on_one_colour_scale() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/hysteresis_up_down.toml");
    let f = gearsweep::sweep::SweepFile::load(&file, &[]).unwrap();
    let f = gearsweep::export::outputs::OutputSpecs::parse(f.output.as_ref()).unwrap();
    let by_dir = |d: &str| {
        f.maps
            .iter()
            .find(|m| {
                m.metric == "dte_pp_um" && m.filters.contains(&("direction".into(), d.into()))
            })
            .unwrap()
            .color_range
    };
    let (up, down) = (by_dir("up"), by_dir("down"));
    assert_eq!(up, down);
    assert!(
        up.min.is_some() && up.max.is_some(),
        "both ends fixed: {up:?}"
    );
}

#[test]
fn where_accepts_a_value_as_printed_and_says_which_swept_value_it_took() {
    let dir = tempfile::tempdir().unwrap();
    let amps = [0.31622776601683794, 3.1622776601683795];
    let mut s = String::from("speed_ratio,backlash_um,ste_amplitude_um,dte_pp_um\n");
    for (k, a) in amps.iter().enumerate() {
        for x in [0.5, 1.0] {
            for y in [10.0, 20.0] {
                let _ = writeln!(s, "{x},{y},{a},{}", k + 1);
            }
        }
    }
    let (p, _) = table_of(dir.path(), "results.csv", &s);
    let out = dir.path().join("m.csv");
    let run = |value: &str| {
        let filter = format!("ste_amplitude_um={value}");
        gearsweep(&[
            "map",
            p.to_str().unwrap(),
            "--x",
            "speed_ratio",
            "--y",
            "backlash_um",
            "--metric",
            "dte_pp_um",
            "--where",
            &filter,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    // As printed to 5 digits: the nearest swept value, and stderr says which.
    let o = run("0.31623");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("took the nearest, ste_amplitude_um = 0.31622776601683794"),
        "{err}"
    );
    let (_, _, cells) = read_matrix(&out);
    assert_eq!(cells[&(0, 0)], "1");
    // The exact value: no note.
    let o = run("3.1622776601683795");
    assert!(o.status.success());
    assert!(!String::from_utf8_lossy(&o.stderr).contains("nearest"));
    let (_, _, cells) = read_matrix(&out);
    assert_eq!(cells[&(0, 0)], "2");
    // Nothing near: refused with the values there are.
    let o = run("0.5");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no row matches this filter")
            && err.contains("0.31622776601683794, 3.1622776601683795"),
        "{err}"
    );
}
