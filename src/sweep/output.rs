//! Sweep outputs: the results table layout (columns and rows), chunk files, the resume
//! manifest, `results.csv`, `run.json`, and the hand-off to the map drawer.
//!
//! Every file is written atomically (temporary file, then rename), so a reader (or a resumed
//! run) sees either nothing or the whole file. Cells are shortest round-trip decimals, so a
//! resumed or re-run sweep reproduces results.csv byte for byte.

use super::plan::{Direction, Plan};
use super::spec::MapSpec;
use crate::error::{Error, Result};
use crate::export::maps::{Resonance, ResonanceInfo, HYSTERESIS_PREFIX};
use crate::model::layout::{LaneParams, LaneState, SystemState};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// Name of the resume manifest in the output directory.
pub const MANIFEST: &str = "manifest.json";
/// Files that mark a directory as a sweep's output (`simulate --out` refuses it).
pub const MARKERS: [&str; 2] = [MANIFEST, "run.json"];
/// Directory of the chunk files.
pub const CHUNK_DIR: &str = "chunks";

/// The columns of results.csv for `plan` (see [`super::columns`]).
pub fn columns(plan: &Plan) -> Vec<String> {
    super::columns::header(plan)
}

/// The CSV cells of one result row (see [`super::columns::ResultRow`]).
pub fn row(
    plan: &Plan,
    point: usize,
    direction: Option<Direction>,
    lane: &LaneParams<f64>,
    state: &LaneState<f64>,
    sys: Option<&SystemState<f64>>,
) -> Vec<String> {
    super::columns::ResultRow::new(plan, point, direction, lane, state, sys).csv_cells()
}

/// The CSV bytes of a header and rows.
pub fn csv_bytes(header: &[String], rows: &[Vec<String>]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::Other(format!("csv: {e}"));
    w.write_record(header).map_err(err)?;
    for r in rows {
        w.write_record(r).map_err(err)?;
    }
    w.into_inner()
        .map_err(|e| Error::Other(format!("csv: {e}")))
}

/// File name of the chunk holding units `range`.
pub fn chunk_name(range: &std::ops::Range<usize>) -> String {
    format!("units-{:010}-{:010}.csv", range.start, range.end)
}

/// The resume manifest: identifies the sweep a directory belongs to and its chunks.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// gearsweep version that planned the run.
    pub gearsweep_version: String,
    /// [`Plan::plan_sha256`].
    pub plan_sha256: String,
    /// SHA-256 of the sweep file's bytes.
    pub input_sha256: String,
    /// The sweep file.
    pub file: PathBuf,
    /// `--set` overrides.
    pub sets: Vec<String>,
    /// Shard index (0-based) and count.
    pub shard: [usize; 2],
    /// Units of this shard.
    pub units: [usize; 2],
    /// Chunk files (in `chunks/`), in order.
    pub chunks: Vec<String>,
    /// The chunks finished so far: units, point ids, rows, SHA-256 and engine (resume checks them).
    #[serde(default)]
    pub done: Vec<super::run::ChunkRecord>,
    /// Expected rows in results.csv.
    pub rows: usize,
    /// True once results.csv is complete.
    pub complete: bool,
    /// SHA-256 of each final file of a complete run ([`FINAL_FILES`] present when it finished):
    /// merge and `--resume` verify them before they use a file.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub files: std::collections::BTreeMap<String, String>,
}

/// The final files of a run that [`Manifest::files`] records.
pub const FINAL_FILES: [&str; 4] = [
    "results.csv",
    "results.parquet",
    "poincare.csv",
    "poincare.parquet",
];

/// Lower-case hex SHA-256 of a file's bytes.
pub fn sha256_file(path: &Path) -> Result<String> {
    use sha2::Digest;
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The SHA-256 of each of `names` (final files of `dir`) that exists.
pub fn final_digests(
    dir: &Path,
    names: &[&str],
) -> Result<std::collections::BTreeMap<String, String>> {
    let mut m = std::collections::BTreeMap::new();
    for n in names {
        let p = dir.join(n);
        if p.is_file() {
            m.insert(n.to_string(), sha256_file(&p)?);
        }
    }
    Ok(m)
}

/// What is wrong with the final files of the complete run in `dir` (manifest `m`), if
/// anything: a recorded file missing or with another SHA-256 (edited, damaged), or a final
/// file present that the run did not write (a stray results.csv beside a Parquet run).
pub fn final_files_problem(dir: &Path, m: &Manifest) -> Result<Option<String>> {
    if m.files.is_empty() {
        return Ok(Some(
            "its manifest.json records no SHA-256 of its final files (written by an older gearsweep), so they cannot be verified".into(),
        ));
    }
    for (name, want) in &m.files {
        let p = dir.join(name);
        if !p.is_file() {
            return Ok(Some(format!(
                "{} is missing (the run wrote it: its manifest.json records it)",
                p.display()
            )));
        }
        let got = sha256_file(&p)?;
        if &got != want {
            return Ok(Some(format!(
                "{} is not the file the run wrote (SHA-256 {} here, {} in its manifest.json): it was edited or damaged",
                p.display(),
                &got[..12],
                &want[..12.min(want.len())]
            )));
        }
    }
    if let Some(stray) = FINAL_FILES
        .iter()
        .find(|n| !m.files.contains_key(**n) && dir.join(n).is_file())
    {
        return Ok(Some(format!(
            "{} is not a file the run wrote (its manifest.json records {}): remove it",
            dir.join(stray).display(),
            m.files.keys().cloned().collect::<Vec<_>>().join(", ")
        )));
    }
    Ok(None)
}

/// Reads `DIR/manifest.json` when present.
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let p = dir.join(MANIFEST);
    match std::fs::read(&p) {
        Ok(b) => serde_json::from_slice(&b)
            .map(Some)
            .map_err(|e| Error::Parse {
                path: p,
                message: e.to_string(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(p, e)),
    }
}

/// Writes the manifest atomically.
pub fn write_manifest(dir: &Path, m: &Manifest) -> Result<()> {
    let text = serde_json::to_string_pretty(m).map_err(|e| Error::Other(e.to_string()))?;
    crate::io::write_atomic(&dir.join(MANIFEST), text.as_bytes())
}

/// Rows of an existing chunk file, checking its header; `None` if it does not exist.
pub fn chunk_rows(path: &Path, header: &[String]) -> Result<Option<usize>> {
    let f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(path, e)),
    };
    let mut r = csv::Reader::from_reader(std::io::BufReader::new(f));
    let h: Vec<String> = r
        .headers()
        .map_err(|e| Error::Parse {
            path: path.into(),
            message: e.to_string(),
        })?
        .iter()
        .map(String::from)
        .collect();
    if h != header {
        return Err(Error::Parse {
            path: path.into(),
            message: "chunk columns differ from this sweep's".into(),
        });
    }
    let mut n = 0;
    for rec in r.records() {
        rec.map_err(|e| Error::Parse {
            path: path.into(),
            message: e.to_string(),
        })?;
        n += 1;
    }
    Ok(Some(n))
}

/// Concatenates the chunk files (in order, one header) into `dest` atomically; returns rows.
pub fn assemble(chunks: &[PathBuf], dest: &Path) -> Result<usize> {
    let mut rows = 0usize;
    crate::io::write_atomic_with(dest, |tmp| {
        let f = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        let mut w = std::io::BufWriter::new(f);
        for (i, c) in chunks.iter().enumerate() {
            let f = std::fs::File::open(c).map_err(|e| Error::io(c, e))?;
            for (j, line) in std::io::BufReader::new(f).lines().enumerate() {
                let line = line.map_err(|e| Error::io(c, e))?;
                if j == 0 && i > 0 {
                    continue;
                }
                if j > 0 {
                    rows += 1;
                }
                writeln!(w, "{line}").map_err(|e| Error::io(tmp, e))?;
            }
        }
        let f = w.into_inner().map_err(|e| Error::io(tmp, e.into_error()))?;
        f.sync_all().map_err(|e| Error::io(tmp, e))
    })?;
    Ok(rows)
}

/// The resonance data of a plan for the map and curve drawers: f_n and z1 of its first pair
/// (the drawer prefers the per-row `speed_ratio` / `natural_frequency_hz` columns, which every
/// results.csv has) and, for a `[system]` plan, the modes, when every pair has the same mode
/// ratios f_i/f_n and mesh energy fractions (within 1e-6); otherwise only the f_n family is
/// drawn, and a warning says so (when the plan draws maps or curves).
pub fn resonance(plan: &Plan) -> Resonance {
    let r = plan_resonance(plan);
    if let Err(why) = &r.1 {
        if !plan.file.maps.is_empty() || !plan.file.curves.is_empty() {
            log::warn!(
                "resonance lines: only f_n, f_n/2 and f_n/3 are drawn, not the [system] modes: {why}"
            );
        }
    }
    r.0
}

/// [`resonance`] without the warning, and why the modes were left out.
fn plan_resonance(plan: &Plan) -> (Resonance, std::result::Result<(), String>) {
    let c = &plan.combos[0];
    let info = ResonanceInfo {
        natural_frequency_hz: c.pair.natural_frequency_hz(),
        pinion_teeth: c.pair.geometry.spec.teeth[0],
    };
    let pairs: Vec<Vec<(f64, f64)>> = plan
        .combos
        .iter()
        .map(|c| {
            c.pair.system.as_ref().map_or(vec![], |s| {
                s.modes
                    .modes
                    .iter()
                    .map(|m| (m.frequency_hz, m.mesh_energy_fraction))
                    .collect()
            })
        })
        .collect();
    let (modes, why) = match crate::export::maps::shared_modes(&pairs) {
        Ok(m) => (m, Ok(())),
        Err(e) => (vec![], Err(e)),
    };
    (
        Resonance {
            info: Some(info),
            modes,
        },
        why,
    )
}

/// The resonance data a results directory records: the modes its `run.json` lists per pair
/// (`pairs[].modes`, written for `[system]` plans), for redrawing maps and curves without the
/// plan. Without run.json, or an SDOF run, or modes not shared by every pair: the f_n family
/// only (`Resonance::default()`; the lines are placed from the results' columns).
pub fn resonance_of_run(dir: &Path) -> Resonance {
    let Ok(bytes) = std::fs::read(dir.join("run.json")) else {
        return Resonance::default();
    };
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(&bytes) else {
        return Resonance::default();
    };
    let pairs: Vec<Vec<(f64, f64)>> = v
        .get("pairs")
        .and_then(|p| p.as_array())
        .map_or(&[][..], |a| a.as_slice())
        .iter()
        .map(|p| {
            p.get("modes")
                .and_then(|m| m.as_array())
                .map_or(&[][..], |a| a.as_slice())
                .iter()
                .filter_map(|m| {
                    Some((
                        m.get("frequency_hz")?.as_f64()?,
                        m.get("mesh_energy_fraction")?.as_f64()?,
                    ))
                })
                .collect()
        })
        .collect();
    match crate::export::maps::shared_modes(&pairs) {
        Ok(modes) => Resonance { info: None, modes },
        Err(why) => {
            log::warn!(
                "resonance lines: only f_n, f_n/2 and f_n/3 are drawn, not the [system] modes of {}: {why}",
                dir.join("run.json").display()
            );
            Resonance::default()
        }
    }
}

/// Checks that each map names existing columns.
pub fn check_maps(maps: &[MapSpec], columns: &[String]) -> Result<()> {
    for (i, m) in maps.iter().enumerate() {
        let has = |c: &str| columns.iter().any(|x| x == c);
        let metric = m
            .metric
            .strip_prefix(HYSTERESIS_PREFIX)
            .unwrap_or(&m.metric);
        if metric.len() != m.metric.len() && !has("direction") {
            return Err(Error::input(
                format!("output.map[{i}].metric"),
                &m.metric,
                "hysteresis maps need both branches: set continuation = \"both\"",
            ));
        }
        for (f, c) in [("x", m.x.as_str()), ("y", m.y.as_str()), ("metric", metric)] {
            if !has(c) {
                return Err(Error::input(
                    format!("output.map[{i}].{f}"),
                    c,
                    format!("not a results.csv column ({})", columns.join(", ")),
                ));
            }
        }
        for (c, _) in &m.filters {
            if !has(c) {
                return Err(Error::input(
                    format!("output.map[{i}].where.{c}"),
                    c,
                    "not a results.csv column",
                ));
            }
        }
    }
    Ok(())
}

/// Plans larger than this many rows skip [`check_outputs_planned`]'s stand-in table (the
/// column checks of [`check_maps`] and [`check_views`] still apply).
pub const PLANNED_CHECK_MAX_ROWS: usize = 400_000;

/// A stand-in for an empty metric cell: a value of the column's kind, `None` for a number.
fn placeholder(column: &str) -> Option<String> {
    use crate::model::columns::ColumnKind as K;
    let base = column.rsplit('.').next().unwrap_or(column);
    match super::columns::lookup(base).map(|c| c.kind) {
        Some(K::Categorical(values)) => Some(values.first().copied().unwrap_or("x").to_string()),
        Some(K::Boolean) => Some("true".into()),
        Some(K::Text) => Some("x".into()),
        _ => None,
    }
}

/// Checks every `[[output.map]]`, `[[output.curve]]` and `[[output.bifurcation]]` of the plan
/// before any lane runs (nothing is written when one is refused): against the columns, and
/// then by building each (as the drawers do after integrating) on a stand-in of the run's
/// results.csv and poincare.csv — every row with its real inputs, a placeholder in each
/// response metric. So a `where` value the sweep never takes, a swept column left unfixed,
/// `color_min` on a categorical metric, two specs writing one file name or a bifurcation
/// without Poincaré samples are refused at plan time, naming `output.curve[1].where` etc.
pub fn check_outputs_planned(plan: &Plan) -> Result<()> {
    let header = columns(plan);
    check_maps(&plan.file.maps, &header)?;
    check_views(plan, &header)?;
    let f = &plan.file;
    if f.maps.is_empty() && f.curves.is_empty() && f.bifurcations.is_empty() {
        return Ok(());
    }
    let count = if f.bifurcations.is_empty() {
        0
    } else {
        super::poincare::count(plan)?
    };
    if plan.rows() * (1 + count) > PLANNED_CHECK_MAX_ROWS {
        return Ok(());
    }
    let state = LaneState::<f64>::default();
    let fill: Vec<Option<String>> = header.iter().map(|c| placeholder(c)).collect();
    // The response columns (what integrating computes) all get stand-ins.
    let outputs: Vec<bool> = header
        .iter()
        .map(|c| c != "point_id" && super::columns::is_output_column(c))
        .collect();
    let mut rows = Vec::with_capacity(plan.rows());
    let mut samples = Vec::new();
    let with_dir = plan.continuation == super::spec::Continuation::Both;
    for u in 0..plan.units() {
        let unit = plan.unit(u);
        for p in unit.first_point..unit.first_point + unit.points {
            let lane = plan.lane(p);
            let mut cells =
                super::columns::ResultRow::planned(plan, p, unit.direction, &lane, &state)
                    .csv_cells();
            // Numeric placeholders differ from row to row, as real responses do (a drawer
            // that only objects where the metric varies must see it vary).
            let n = rows.len() + 1;
            for ((c, ph), stand_in) in cells.iter_mut().zip(&fill).zip(&outputs) {
                if *stand_in || c.is_empty() {
                    *c = match ph {
                        Some(text) => text.clone(),
                        None => n.to_string(),
                    };
                }
            }
            rows.push(cells);
            for k in 0..count {
                let mut r = vec![p.to_string()];
                if with_dir {
                    r.push(unit.direction.map_or("", |d| d.as_str()).to_string());
                }
                r.push(k.to_string());
                r.push("0".into());
                samples.push(r);
            }
        }
    }
    let planned = |name: &str, h: &[String], rows: &[Vec<String>]| -> Result<_> {
        crate::export::maps::ResultsTable::from_reader(
            &csv_bytes(h, rows)?[..],
            Path::new(&format!("{name} (planned)")),
        )
    };
    let t = planned("results.csv", &header, &rows)?;
    let res = plan_resonance(plan).0;
    crate::export::maps::check_maps_on(&t, &f.maps, &res)?;
    let p = if f.bifurcations.is_empty() {
        None
    } else {
        Some(planned(
            super::poincare::POINCARE_CSV,
            &super::poincare::header(plan),
            &samples,
        )?)
    };
    crate::export::maps::views::check_views_on(&t, p.as_ref(), &f.curves, &f.bifurcations, &res)?;
    crate::export::maps::campbell::check_nvh_on(&t, &f.nvh, &res) // nvh (issue 25)
}

/// Draws the file's maps from results.csv into `maps_dir` (PNG, SVG and the matrix as CSV).
pub fn draw_maps(
    results_csv: &Path,
    maps: &[MapSpec],
    maps_dir: &Path,
    resonance: &Resonance,
) -> Result<Vec<PathBuf>> {
    if maps.is_empty() {
        return Ok(vec![]);
    }
    crate::export::maps::draw_maps_from_csv_with(results_csv, maps, maps_dir, resonance)
}

/// Writes `DIR/report.html` ([`crate::export::html_report`]) at the end of a run whose file
/// asks for it (`[output] report`, default true); a report that cannot be written is a warning,
/// not a failed run (the results are complete). Returns the page and its size.
pub fn write_report(plan: &Plan, dir: &Path) -> Option<(PathBuf, usize)> {
    if !plan.file.report {
        return None;
    }
    match crate::export::html_report::write_report(dir, None) {
        Ok(r) => Some((r.path, r.bytes)),
        Err(e) => {
            log::warn!("report.html not written: {e}");
            None
        }
    }
}

/// Checks that each curve and bifurcation diagram names existing columns.
pub fn check_views(plan: &Plan, columns: &[String]) -> Result<()> {
    use crate::export::maps::views_spec::x_column;
    let has = |c: &str| columns.iter().any(|x| x == c);
    let mut named: Vec<(String, String)> = vec![];
    for (i, c) in plan.file.curves.iter().enumerate() {
        let f = format!("output.curve[{i}]");
        named.push((format!("{f}.x"), x_column(&c.x, c.speed_axis)));
        named.push((format!("{f}.metric"), c.metric.clone()));
        named.extend(c.series.clone().map(|s| (format!("{f}.series"), s)));
        named.extend(
            c.filters
                .iter()
                .map(|(k, _)| (format!("{f}.where.{k}"), k.clone())),
        );
    }
    for (i, b) in plan.file.bifurcations.iter().enumerate() {
        let f = format!("output.bifurcation[{i}]");
        named.push((format!("{f}.x"), x_column(&b.x, b.speed_axis)));
        named.extend(
            b.filters
                .iter()
                .map(|(k, _)| (format!("{f}.where.{k}"), k.clone())),
        );
    }
    match named.into_iter().find(|(_, c)| !has(c)) {
        Some((f, c)) => Err(Error::input(
            f,
            &c,
            format!("not a results.csv column ({})", columns.join(", ")),
        )),
        None => Ok(()),
    }
}

/// Draws the file's curves and bifurcation diagrams into `DIR/curves/` from `DIR/results.csv`
/// and `DIR/poincare.csv`.
pub fn draw_views(plan: &Plan, dir: &Path) -> Result<Vec<PathBuf>> {
    use crate::export::maps::views;
    let out = dir.join("curves");
    let mut paths = if plan.file.curves.is_empty() {
        vec![]
    } else {
        // The warning about modes left out went with the maps' resonance().
        let res = plan_resonance(plan).0;
        views::draw_curves_with(&dir.join("results.csv"), &plan.file.curves, &out, &res)?
    };
    if dir.join(super::poincare::POINCARE_CSV).is_file() {
        paths.extend(views::draw_bifurcations(
            dir,
            &plan.file.bifurcations,
            &out,
        )?);
    }
    // nvh (issue 25): Campbell diagrams and order maps.
    if !plan.file.nvh.is_empty() {
        let res = plan_resonance(plan).0;
        paths.extend(crate::export::maps::campbell::draw_nvh(
            &dir.join("results.csv"),
            &plan.file.nvh,
            &out,
            &res,
        )?);
    }
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_json_gives_its_modes_to_redrawn_maps_and_curves() {
        let dir = tempfile::tempdir().unwrap();
        // No run.json, or an SDOF one: the f_n family only.
        assert_eq!(resonance_of_run(dir.path()), Resonance::default());
        let pair =
            |modes: &str| format!("{{\"inputs\": [], \"natural_frequency_hz\": 4419.0{modes}}}");
        let write = |pairs: &[String]| {
            std::fs::write(
                dir.path().join("run.json"),
                format!("{{\"pairs\": [{}]}}", pairs.join(", ")),
            )
            .unwrap()
        };
        write(&[pair("")]);
        assert_eq!(resonance_of_run(dir.path()), Resonance::default());
        let modes = ", \"modes\": [{\"frequency_hz\": 1325.7, \"mesh_energy_fraction\": 0.11}, \
                     {\"frequency_hz\": 4419.0, \"mesh_energy_fraction\": 0.89}]";
        write(&[pair(modes), pair(modes)]);
        let r = resonance_of_run(dir.path());
        assert!(r.info.is_none());
        let labels: Vec<&str> = r.modes.iter().map(|m| m.label.as_str()).collect();
        assert_eq!(
            labels,
            ["f₁ 1326 Hz (11 % mesh)", "f_n = f₂ 4419 Hz (89 % mesh)"]
        );
        // Pairs that differ: the f_n family only.
        write(&[pair(modes), pair("")]);
        assert_eq!(resonance_of_run(dir.path()), Resonance::default());
    }
}
