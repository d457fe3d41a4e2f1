//! results.parquet: `sweep --format csv|parquet|both`, the writer's typed schema and its
//! round trip to the CSV (byte for byte), and `map`, `merge` and `--resume` reading it.

use super::common::{fixture, run_ok, sweep_cpu};
use gearsweep::sweep::parquet::{self, Values};
use std::path::Path;

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn format_both_writes_typed_columns_equal_to_the_csv() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    sweep_cpu(&fixture("small.toml"), &out, &["--format", "both"]);
    let csv = read(&out.join("results.csv"));
    let t = parquet::read(&out.join("results.parquet")).unwrap();
    assert_eq!(t.rows, 20);
    // Row order and every value: the Parquet file stands for exactly the CSV's bytes.
    assert_eq!(
        String::from_utf8(t.csv_bytes().unwrap()).unwrap(),
        String::from_utf8(csv).unwrap()
    );
    // Types from the column registry.
    assert!(matches!(t.get("point_id"), Some(Values::I64(_))));
    assert!(matches!(t.get("period"), Some(Values::I64(_))));
    assert!(matches!(t.get("dte_pp_um"), Some(Values::F64(_))));
    assert!(matches!(t.get("backlash_um"), Some(Values::F64(_))));
    assert!(matches!(t.get("converged"), Some(Values::Bool(_))));
    match t.get("regime") {
        Some(Values::Str(v)) => assert!(v
            .iter()
            .flatten()
            .all(|r| { ["no_impact", "single_sided", "double_sided"].contains(&r.as_str()) })),
        other => panic!("regime: {other:?}"),
    }
    match t.get("point_id") {
        Some(Values::I64(v)) => assert_eq!(v, &(0..20).map(Some).collect::<Vec<_>>()),
        _ => unreachable!(),
    }
    // poincare.parquet: the same rows as poincare.csv, typed (sample an integer, dte_um a
    // number).
    let pcsv = read(&out.join("poincare.csv"));
    let p = parquet::read(&out.join("poincare.parquet")).unwrap();
    assert!(p.rows > 0);
    assert_eq!(
        String::from_utf8(p.csv_bytes().unwrap()).unwrap(),
        String::from_utf8(pcsv).unwrap()
    );
    assert!(
        matches!(p.get("sample"), Some(Values::I64(_))),
        "{:?} {:?}",
        gearsweep::sweep::columns::lookup("sample"),
        p.get("sample")
            .map(|v| format!("{v:?}").chars().take(80).collect::<String>())
    );
    assert!(matches!(p.get("dte_um"), Some(Values::F64(_))));
}

#[test]
fn default_format_writes_no_parquet_and_parquet_only_drops_the_csv() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("csv"), d.path().join("pq"));
    sweep_cpu(&fixture("small.toml"), &a, &[]);
    assert!(!a.join("results.parquet").exists());
    sweep_cpu(&fixture("small.toml"), &b, &["--format", "parquet"]);
    assert!(!b.join("results.csv").exists());
    let t = parquet::read(&b.join("results.parquet")).unwrap();
    assert_eq!(t.csv_bytes().unwrap(), read(&a.join("results.csv")));
    // The maps are drawn all the same.
    assert!(b.join("maps").read_dir().unwrap().count() >= 3);
    // --resume of the finished Parquet-only run: nothing left to do.
    let o = run_ok(&[
        "sweep",
        fixture("small.toml").to_str().unwrap(),
        "--backend",
        "cpu",
        "--format",
        "parquet",
        "--resume",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("20 rows"),
        "{o:?}"
    );
}

#[test]
fn map_reads_parquet_as_it_reads_the_csv() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    sweep_cpu(&fixture("small.toml"), &out, &["--format", "both"]);
    let mut mats = Vec::new();
    for f in ["results.csv", "results.parquet"] {
        let m = d.path().join(format!("{f}.matrix.csv"));
        run_ok(&[
            "map",
            out.join(f).to_str().unwrap(),
            "--x",
            "speed_ratio",
            "--y",
            "backlash_um",
            "--metric",
            "regime",
            "--where",
            "load_n_per_mm=50",
            "--out",
            m.to_str().unwrap(),
        ]);
        mats.push(read(&m));
    }
    assert_eq!(mats[0], mats[1]);
    assert!(mats[0].len() > 20);
}

#[test]
fn merge_reads_parquet_shards_and_writes_either_format() {
    let d = tempfile::tempdir().unwrap();
    let whole = d.path().join("whole");
    sweep_cpu(&fixture("small.toml"), &whole, &[]);
    let mut shards = Vec::new();
    for k in 0..2 {
        let s = d.path().join(format!("shard-{k}"));
        // One CSV shard, one Parquet shard.
        let fmt = if k == 0 { "csv" } else { "parquet" };
        sweep_cpu(
            &fixture("small.toml"),
            &s,
            &["--shard", &format!("{k}/2"), "--format", fmt],
        );
        shards.push(s);
    }
    assert!(shards[1].join("results.parquet").exists() && !shards[1].join("results.csv").exists());
    let merged = d.path().join("merged");
    run_ok(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--format",
        "both",
        "--out",
        merged.to_str().unwrap(),
    ]);
    let want = read(&whole.join("results.csv"));
    assert_eq!(read(&merged.join("results.csv")), want);
    let t = parquet::read(&merged.join("results.parquet")).unwrap();
    assert_eq!(t.csv_bytes().unwrap(), want);
    // No converted shard text is left behind.
    let left: Vec<_> = std::fs::read_dir(&merged)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn writer_round_trips_nulls_text_unknown_columns_and_many_row_groups() {
    let d = tempfile::tempdir().unwrap();
    let csv_path = d.path().join("results.csv");
    // 300 000 rows: more than one row group. Diverged rows have empty response metrics.
    let mut text = String::from("point_id,pair,dte_pp_um,period,regime,converged,foreign\n");
    for i in 0..300_000u64 {
        if i % 7 == 3 {
            text.push_str(&format!("{i},\"pairs/a,b.toml\",,,,false,x{i}\n"));
        } else {
            let v = (i as f64) * 0.1 + 1e-17 * (i as f64);
            text.push_str(&format!(
                "{i},pairs/gp1.toml,{v},{},single_sided,true,\n",
                i % 3
            ));
        }
    }
    std::fs::write(&csv_path, &text).unwrap();
    let pq = d.path().join("results.parquet");
    assert_eq!(parquet::write_from_csv(&csv_path, &pq).unwrap(), 300_000);
    assert!(parquet::is_parquet(&pq) && !parquet::is_parquet(&csv_path));
    let t = parquet::read(&pq).unwrap();
    assert_eq!(String::from_utf8(t.csv_bytes().unwrap()).unwrap(), text);
    match t.get("dte_pp_um") {
        Some(Values::F64(v)) => {
            assert_eq!(v[3], None);
            assert_eq!(v[4], Some(4.0 * 0.1 + 4e-17));
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(t.get("foreign"), Some(Values::Str(_))));
    assert_eq!(
        parquet::count_rows(&pq).unwrap(),
        (300_000, (0..300_000).filter(|i| i % 7 == 3).count())
    );
    // A results file that does not parse as its registry type is refused, naming the cell.
    std::fs::write(&csv_path, "point_id,dte_pp_um\n0,abc\n").unwrap();
    let e = parquet::write_from_csv(&csv_path, &d.path().join("bad.parquet")).unwrap_err();
    assert!(e.to_string().contains("dte_pp_um"), "{e}");
    assert!(!d.path().join("bad.parquet").exists());
    // A damaged file is an error, not a panic.
    let bytes = read(&pq);
    std::fs::write(&pq, &bytes[..bytes.len() / 2]).unwrap();
    assert!(parquet::read(&pq).is_err());
}
