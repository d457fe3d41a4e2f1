//! `gearsweep merge`: combines the output directories of the shards of one sweep into one
//! `results.csv`, `run.json` and `maps/`, as if the sweep had run on one machine.
//!
//! * **Identity.** Every shard directory holds the sweep's `manifest.json` (gearsweep version,
//!   SHA-256 of the sweep file, plan hash, shard K/N, its work units, expected rows, and
//!   whether it finished). Shards from different gearsweep versions, different sweep files or
//!   different plans of one file (`--set`, pair files), and mixed shard counts are refused.
//! * **Completeness.** Duplicate shards are refused, naming both directories; missing shards
//!   are named (K of N, and the directory they would be in when the others follow one
//!   pattern); unfinished shards (killed, cancelled, timed out) are named with their progress
//!   and the `--resume` that finishes them.
//! * **Re-planning.** The sweep file recorded by the shards (or `--file`) is planned again and
//!   must give the same plan hash; each shard's units must be exactly `Plan::shard(K, N)`, and
//!   every row's `point_id` (and `direction`) must be the one expected at its place, so the
//!   merged table has each grid point exactly once.
//! * **Row order.** The partition is contiguous in unit order and a shard's rows are its units
//!   in order, so shard 0's rows, then shard 1's, … is the row order of a single-machine run;
//!   with the same engine the merged `results.csv` equals it byte for byte.
//! * **No half-writes.** Everything is checked before anything is written; every file is
//!   written atomically (temporary file, then rename), `manifest.json` last.

use super::output::{self, columns, Manifest, CHUNK_DIR};
use super::plan::{Direction, Plan};
use super::shard::ShardIdentity;
use super::spec::SweepFile;
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `gearsweep merge` reads and writes.
#[derive(Debug, Clone)]
pub struct MergeOptions {
    /// Shard output directories (any order).
    pub dirs: Vec<PathBuf>,
    /// Output directory of the merged sweep.
    pub out: PathBuf,
    /// The sweep file, when it is no longer where the shards recorded it.
    pub file: Option<PathBuf>,
    /// Which merged results files to write (the shards may hold either format).
    pub format: super::parquet::ResultsFormat,
}

/// A shard's results file: `results.csv`, else `results.parquet` (a `--format parquet` run).
fn shard_results(s: &Shard) -> PathBuf {
    // The one the shard recorded (verified by `verify_shard_files`), else what is there.
    for n in [super::parquet::RESULTS_CSV, super::parquet::RESULTS_PARQUET] {
        if s.manifest.files.contains_key(n) {
            return s.dir.join(n);
        }
    }
    super::parquet::results_file(&s.dir).unwrap_or_else(|| s.dir.join("results.csv"))
}

/// Every final file a merge reads is the one its shard wrote: the SHA-256 recorded in the
/// shard's manifest.json, no final file the shard did not write, and every shard with
/// Poincaré samples or none.
fn verify_shard_files(shards: &[Shard]) -> Result<()> {
    for s in shards {
        if let Some(problem) = output::final_files_problem(&s.dir, &s.manifest)? {
            let [k, n] = s.manifest.shard;
            return Err(Error::input(
                "merge DIR",
                s.dir.display(),
                format!(
                    "shard {k}/{n}: {problem}; rerun the shard (`gearsweep sweep {} --shard {k}/{n} --force --out {}`)",
                    s.manifest.file.display(),
                    s.dir.display()
                ),
            ));
        }
    }
    let pc = super::poincare::POINCARE_CSV;
    let (with, without): (Vec<&Shard>, Vec<&Shard>) = shards
        .iter()
        .partition(|s| s.manifest.files.contains_key(pc));
    if !with.is_empty() && !without.is_empty() {
        let name = |v: &[&Shard]| {
            v.iter()
                .map(|s| {
                    format!(
                        "{}/{} in {}",
                        s.manifest.shard[0],
                        s.manifest.shard[1],
                        s.dir.display()
                    )
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        return Err(Error::input(
            "merge DIR...",
            format!("{pc} of {} shard(s)", with.len()),
            format!(
                "shard(s) {} wrote {pc} but shard(s) {} did not: they were run differently; rerun those",
                name(&with),
                name(&without)
            ),
        ));
    }
    Ok(())
}

/// What a merge reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MergeSummary {
    /// The merged results.csv.
    pub results: PathBuf,
    /// Rows in it.
    pub rows: usize,
    /// Shards merged.
    pub shards: usize,
    /// Backends that computed the shards (sorted, distinct).
    pub backends: Vec<String>,
    /// The table the figures read (the merged results.csv); the caller draws them (the sweep
    /// layer draws nothing).
    pub figures_table: PathBuf,
    /// A file the caller removes once the figures are drawn (results.csv of a Parquet-only
    /// merge).
    pub scratch: Option<PathBuf>,
    /// The plan re-made from the shards' file (what the figures are drawn for).
    #[serde(skip)]
    pub plan: Box<Plan>,
}

struct Shard {
    dir: PathBuf,
    manifest: Manifest,
    run: Option<serde_json::Value>,
}

fn short(h: &str) -> &str {
    &h[..12.min(h.len())]
}

fn list(dirs: &[&Path]) -> String {
    dirs.iter()
        .map(|d| d.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Groups shard directories by a key; returns the groups when there is more than one.
fn groups(
    shards: &[Shard],
    key: impl Fn(&Shard) -> String,
) -> Option<BTreeMap<String, Vec<&Path>>> {
    let mut g: BTreeMap<String, Vec<&Path>> = BTreeMap::new();
    for s in shards {
        g.entry(key(s)).or_default().push(&s.dir);
    }
    (g.len() > 1).then_some(g)
}

fn describe_groups(g: &BTreeMap<String, Vec<&Path>>) -> String {
    g.iter()
        .map(|(k, d)| format!("{k} ({})", list(d)))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Where a missing shard's directory would be, when the given ones share one pattern
/// (`…/shard-3` for shard 3, or `…/shard-4` for shard 3 of a 1-based array).
fn guess_dir(shards: &BTreeMap<usize, &Shard>, k: usize) -> Option<PathBuf> {
    let mut offset = None;
    let mut pattern: Option<(PathBuf, String)> = None;
    for (&i, s) in shards {
        let name = s.dir.file_name()?.to_str()?;
        let digits_at = name
            .rfind(|c: char| !c.is_ascii_digit())
            .map_or(0, |p| p + 1);
        let (prefix, num) = name.split_at(digits_at);
        let n: usize = num.parse().ok()?;
        let off = n.checked_sub(i)?;
        if *offset.get_or_insert(off) != off {
            return None;
        }
        let parent = s.dir.parent().map(Path::to_path_buf).unwrap_or_default();
        let p = (parent, prefix.to_string());
        if pattern.get_or_insert_with(|| p.clone()) != &p {
            return None;
        }
    }
    let (parent, prefix) = pattern?;
    Some(parent.join(format!("{prefix}{}", k + offset?)))
}

fn read_shard(dir: &Path) -> Result<Shard> {
    let manifest = output::read_manifest(dir)?.ok_or_else(|| {
        Error::input(
            "merge DIR",
            dir.display(),
            if dir.is_dir() {
                "holds no manifest.json: not a gearsweep sweep output directory (or its shard never started)"
            } else {
                "is not a directory"
            },
        )
    })?;
    let rp = dir.join("run.json");
    let run = match std::fs::read(&rp) {
        Ok(b) => Some(serde_json::from_slice(&b).map_err(|e| Error::Parse {
            path: rp.clone(),
            message: e.to_string(),
        })?),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(Error::io(rp, e)),
    };
    Ok(Shard {
        dir: dir.to_path_buf(),
        manifest,
        run,
    })
}

fn chunks_on_disk(s: &Shard) -> usize {
    let d = s.dir.join(CHUNK_DIR);
    s.manifest
        .chunks
        .iter()
        .filter(|c| d.join(c).is_file())
        .count()
}

/// Checks the shard directories against each other (versions, files, plans, counts,
/// duplicates, missing and unfinished shards) and returns them ordered by shard index.
fn check_set(shards: Vec<Shard>) -> Result<Vec<Shard>> {
    let field = "merge DIR...";
    if let Some(g) = groups(&shards, |s| s.manifest.gearsweep_version.clone()) {
        return Err(Error::input(
            field,
            "gearsweep versions",
            format!(
                "the shards were made by different gearsweep versions: {}; rerun the odd ones with one version",
                describe_groups(&g)
            ),
        ));
    }
    let version = &shards[0].manifest.gearsweep_version;
    if version != env!("CARGO_PKG_VERSION") {
        return Err(Error::input(
            field,
            format!("gearsweep {version}"),
            format!(
                "the shards were made by gearsweep {version}, this is gearsweep {}: merge with the version that ran them",
                env!("CARGO_PKG_VERSION")
            ),
        ));
    }
    if let Some(g) = groups(&shards, |s| {
        format!(
            "{} (sha256 {})",
            s.manifest.file.display(),
            short(&s.manifest.input_sha256)
        )
    }) {
        return Err(Error::input(
            field,
            "sweep files",
            format!(
                "the shards come from different sweep files: {}",
                describe_groups(&g)
            ),
        ));
    }
    if let Some(g) = groups(&shards, |s| {
        format!(
            "plan {} with --set [{}]",
            short(&s.manifest.plan_sha256),
            s.manifest.sets.join(" ")
        )
    }) {
        return Err(Error::input(
            field,
            "plans",
            format!(
                "the shards come from the same sweep file but different plans (--set values or pair files differ): {}",
                describe_groups(&g)
            ),
        ));
    }
    if let Some(g) = groups(&shards, |s| format!("N = {}", s.manifest.shard[1])) {
        return Err(Error::input(
            field,
            "shard counts",
            format!(
                "the shards split the sweep into different numbers of shards: {}",
                describe_groups(&g)
            ),
        ));
    }
    let n = shards[0].manifest.shard[1];
    let mut by_k: BTreeMap<usize, Vec<Shard>> = BTreeMap::new();
    for s in shards {
        by_k.entry(s.manifest.shard[0]).or_default().push(s);
    }
    if let Some((k, d)) = by_k.iter().find(|(_, v)| v.len() > 1) {
        let dirs: Vec<&Path> = d.iter().map(|s| s.dir.as_path()).collect();
        return Err(Error::input(
            field,
            format!("shard {k}/{n}"),
            format!(
                "is given more than once: {} (the same directory twice, or a copy); give each shard once",
                list(&dirs)
            ),
        ));
    }
    let one: BTreeMap<usize, &Shard> = by_k.iter().map(|(k, v)| (*k, &v[0])).collect();
    let missing: Vec<usize> = (0..n).filter(|k| !one.contains_key(k)).collect();
    let unfinished: Vec<&Shard> = one
        .values()
        .copied()
        .filter(|s| !s.manifest.complete || super::parquet::results_file(&s.dir).is_none())
        .collect();
    if !missing.is_empty() || !unfinished.is_empty() {
        let mut parts = Vec::new();
        if !missing.is_empty() {
            let ks: Vec<String> = missing.iter().map(|k| k.to_string()).collect();
            let guess: Vec<String> = missing
                .iter()
                .filter_map(|&k| guess_dir(&one, k))
                .map(|p| p.display().to_string())
                .collect();
            parts.push(format!(
                "missing shard(s) {} of {n} (no directory given holds them{})",
                ks.join(", "),
                if guess.len() == missing.len() {
                    format!("; expected {}", guess.join(", "))
                } else {
                    String::new()
                }
            ));
        }
        for s in &unfinished {
            parts.push(format!(
                "shard {}/{n} in {} is not finished ({} of {} chunk(s) on disk): rerun it with `gearsweep sweep {} --shard {}/{n} --resume --out {}` (or resubmit its array index)",
                s.manifest.shard[0],
                s.dir.display(),
                chunks_on_disk(s),
                s.manifest.chunks.len(),
                s.manifest.file.display(),
                s.manifest.shard[0],
                s.dir.display()
            ));
        }
        return Err(Error::input(
            field,
            format!("{} shard directory(ies) of {n}", one.len()),
            format!("cannot merge yet: {}", parts.join("; ")),
        ));
    }
    Ok(by_k.into_values().flatten().collect())
}

/// Plans the sweep again from the file the shards recorded (or `file`), and checks it is the
/// plan they ran.
fn replan(shards: &[Shard], file: Option<&Path>) -> Result<Plan> {
    let m = &shards[0].manifest;
    let recorded_abs = shards.iter().find_map(|s| {
        let v = s.run.as_ref()?.get("shard_identity")?.clone();
        serde_json::from_value::<ShardIdentity>(v)
            .ok()
            .map(|i| i.file_absolute)
    });
    let path = match file {
        Some(f) => f.to_path_buf(),
        None => match recorded_abs {
            Some(p) if p.is_file() => p,
            _ => m.file.clone(),
        },
    };
    let sweep = SweepFile::load(&path, &m.sets).map_err(|e| {
        Error::input(
            "--file",
            path.display(),
            format!(
                "cannot load the sweep file the shards were made from ({e}); pass --file PATH to where it is now"
            ),
        )
    })?;
    if sweep.input_sha256 != m.input_sha256 {
        return Err(Error::input(
            "--file",
            path.display(),
            format!(
                "is not the file the shards ran (sha256 {} here, {} in the shards): it changed since, or it is another file",
                short(&sweep.input_sha256),
                short(&m.input_sha256)
            ),
        ));
    }
    let plan = Plan::new(sweep)?;
    if plan.plan_sha256 != m.plan_sha256 {
        return Err(Error::input(
            "--file",
            path.display(),
            format!(
                "plans differently from the shards (plan {} here, {} in the shards): a pair file it references changed since",
                short(&plan.plan_sha256),
                short(&m.plan_sha256)
            ),
        ));
    }
    Ok(plan)
}

/// Checks one shard's results.csv: the sweep's columns and, row by row, the expected point id
/// (and direction). Returns its rows.
fn check_rows(plan: &Plan, s: &Shard, header: &[String]) -> Result<usize> {
    let path = shard_results(s);
    let parse = |message: String| Error::Parse {
        path: path.clone(),
        message,
    };
    let [a, b] = s.manifest.units;
    if std::fs::metadata(&path)
        .map_err(|e| Error::io(&path, e))?
        .len()
        == 0
    {
        return if a == b {
            Ok(0)
        } else {
            Err(parse(format!("empty, but shard has units {a}..{b}")))
        };
    }
    // A Parquet shard is checked through the CSV text it stands for.
    let csv_text;
    let input: Box<dyn std::io::Read> = if super::parquet::is_parquet(&path) {
        csv_text = super::parquet::read(&path)?.csv_bytes()?;
        Box::new(&csv_text[..])
    } else {
        Box::new(std::fs::File::open(&path).map_err(|e| Error::io(&path, e))?)
    };
    let mut r = csv::Reader::from_reader(input);
    let h: Vec<String> = r
        .headers()
        .map_err(|e| parse(e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    if h != header {
        return Err(parse(format!(
            "columns differ from the sweep's ({} here, {} expected)",
            h.len(),
            header.len()
        )));
    }
    let dir_col = header.iter().position(|c| c == "direction");
    let mut expect = (a..b).flat_map(|u| {
        let unit = plan.unit(u);
        (unit.first_point..unit.first_point + unit.points).map(move |p| (p, unit.direction))
    });
    let mut rows = 0usize;
    for rec in r.records() {
        let rec = rec.map_err(|e| parse(e.to_string()))?;
        let (p, d) = expect.next().ok_or_else(|| {
            parse(format!(
                "more rows than shard {}/{} has ({})",
                s.manifest.shard[0], s.manifest.shard[1], s.manifest.rows
            ))
        })?;
        let got = rec.get(0).unwrap_or("");
        let dir_ok = match (dir_col, d) {
            (Some(c), Some(d)) => rec.get(c) == Some(d.as_str()),
            _ => true,
        };
        if got != p.to_string() || !dir_ok {
            return Err(parse(format!(
                "row {}: point_id {got}{}, expected {p}{}: the file was edited or damaged; rerun the shard",
                rows + 1,
                dir_col.and_then(|c| rec.get(c)).map_or(String::new(), |x| format!(" {x}")),
                d.map_or(String::new(), |d: Direction| format!(" {}", d.as_str()))
            )));
        }
        rows += 1;
    }
    if expect.next().is_some() || rows != s.manifest.rows {
        return Err(parse(format!(
            "{rows} rows, expected {} for shard {}/{}: rerun the shard",
            s.manifest.rows, s.manifest.shard[0], s.manifest.shard[1]
        )));
    }
    Ok(rows)
}

/// Merges the shard directories `opts.dirs` into `opts.out`.
pub fn merge(opts: &MergeOptions) -> Result<MergeSummary> {
    let t0 = Instant::now();
    if opts.dirs.is_empty() {
        return Err(Error::input(
            "merge DIR...",
            "(none)",
            "give the shard output directories, e.g. `gearsweep merge out/shard-* --out out/merged`",
        ));
    }
    let same = |a: &Path, b: &Path| match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    };
    if let Some(d) = opts.dirs.iter().find(|d| same(d, &opts.out)) {
        return Err(Error::input(
            "--out",
            opts.out.display(),
            format!(
                "is one of the shard directories ({}): choose another directory",
                d.display()
            ),
        ));
    }
    if let Some(f) = &opts.file {
        for name in crate::io::RUN_FILES {
            crate::io::guard_not_input("--out", &opts.out.join(name), &[f])?;
        }
    }
    let shards = opts
        .dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<Result<Vec<_>>>()?;
    let shards = check_set(shards)?;
    let n = shards.len();
    let plan = replan(&shards, opts.file.as_deref())?;
    for s in &shards {
        let r = plan.shard(s.manifest.shard[0], n)?;
        if s.manifest.units != [r.start, r.end] {
            return Err(Error::Parse {
                path: s.dir.join(output::MANIFEST),
                message: format!(
                    "shard {}/{n} covers units {}..{}, but the partition gives {}..{}",
                    s.manifest.shard[0], s.manifest.units[0], s.manifest.units[1], r.start, r.end
                ),
            });
        }
    }
    verify_shard_files(&shards)?;
    let header = columns(&plan);
    let mut rows = 0usize;
    for s in &shards {
        rows += check_rows(&plan, s, &header)?;
    }
    if rows != plan.rows() {
        return Err(Error::Other(format!(
            "the shards hold {rows} rows, the sweep has {}",
            plan.rows()
        )));
    }
    match output::read_manifest(&opts.out)? {
        Some(m)
            if m.plan_sha256 != plan.plan_sha256
                || m.input_sha256 != plan.file.input_sha256
                || m.shard != [0, 1] =>
        {
            return Err(Error::input(
                "--out",
                opts.out.display(),
                format!(
                    "already holds another sweep ({}, plan {}, shard {}/{}): choose another directory",
                    m.file.display(),
                    short(&m.plan_sha256),
                    m.shard[0],
                    m.shard[1]
                ),
            ))
        }
        _ => {}
    }

    // Everything checked: write.
    std::fs::create_dir_all(&opts.out).map_err(|e| Error::io(&opts.out, e))?;
    let results = opts.out.join("results.csv");
    let tw = Instant::now();
    let mut parts: Vec<PathBuf> = Vec::new();
    let mut converted: Vec<PathBuf> = Vec::new();
    for s in shards.iter().filter(|s| s.manifest.rows > 0) {
        let p = shard_results(s);
        if super::parquet::is_parquet(&p) {
            // Its CSV text, beside the merged results while they are assembled.
            let tmp = opts
                .out
                .join(format!(".shard-{}.csv.tmp", s.manifest.shard[0]));
            let bytes = super::parquet::read(&p)?.csv_bytes()?;
            std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
            converted.push(tmp.clone());
            parts.push(tmp);
        } else {
            parts.push(p);
        }
    }
    if parts.is_empty() {
        let hp = opts.out.join(".header.csv");
        crate::io::write_atomic(&hp, &output::csv_bytes(&header, &[])?)?;
        parts.push(hp);
    }
    // The same assembly a single-machine run does with its chunks.
    let written = output::assemble(&parts, &results);
    let _ = std::fs::remove_file(opts.out.join(".header.csv"));
    for c in &converted {
        let _ = std::fs::remove_file(c);
    }
    let written = written?;
    if written != rows {
        return Err(Error::Other(format!(
            "{}: wrote {written} rows, expected {rows}",
            results.display()
        )));
    }
    let dirs: Vec<&Path> = shards.iter().map(|s| s.dir.as_path()).collect();
    super::poincare::merge_shards(&plan, &dirs, &opts.out)?;
    let write_s = tw.elapsed().as_secs_f64();
    let figures_table = results.clone();
    let (results, scratch) = if opts.format.parquet() {
        let pq = opts.out.join(super::parquet::RESULTS_PARQUET);
        super::parquet::write_from_csv(&results, &pq)?;
        if opts.format.csv() {
            (results, None)
        } else {
            (pq, Some(results))
        }
    } else {
        (results, None)
    };
    let (run, backends) = merged_run_json(&plan, &shards, rows, write_s, 0.0, t0);
    let text = serde_json::to_string_pretty(&run).map_err(|e| Error::Other(e.to_string()))?;
    crate::io::write_atomic(&opts.out.join("run.json"), text.as_bytes())?;
    let m = &shards[0].manifest;
    output::write_manifest(
        &opts.out,
        &Manifest {
            gearsweep_version: m.gearsweep_version.clone(),
            plan_sha256: m.plan_sha256.clone(),
            input_sha256: m.input_sha256.clone(),
            file: m.file.clone(),
            sets: m.sets.clone(),
            shard: [0, 1],
            units: [0, plan.units()],
            chunks: vec![],
            done: vec![],
            rows,
            complete: true,
            files: output::final_digests(
                &opts.out,
                &output::FINAL_FILES
                    .into_iter()
                    .filter(|f| scratch.is_none() || *f != super::parquet::RESULTS_CSV)
                    .collect::<Vec<_>>(),
            )?,
        },
    )?;
    Ok(MergeSummary {
        results,
        rows,
        shards: n,
        backends,
        figures_table,
        scratch,
        plan: Box::new(plan),
    })
}

fn num(v: Option<&serde_json::Value>) -> f64 {
    v.and_then(|x| x.as_f64()).unwrap_or(0.0)
}

/// The merged run.json: the first shard's provenance (version, file, hashes, resolved sweep,
/// schedule, pairs), totals over the shards, and one entry per shard (directory, backend,
/// engine, rows, lane-steps, timings, where it ran).
fn merged_run_json(
    plan: &Plan,
    shards: &[Shard],
    rows: usize,
    write_s: f64,
    maps_s: f64,
    t0: Instant,
) -> (serde_json::Value, Vec<String>) {
    use serde_json::{json, Value};
    let mut base = shards
        .iter()
        .find_map(|s| s.run.clone())
        .filter(Value::is_object)
        .unwrap_or_else(|| json!({}));
    let mut backends: Vec<String> = Vec::new();
    let mut engines: Vec<Value> = Vec::new();
    let mut per = Vec::new();
    let (mut lane_steps, mut integrate, mut wall_max) = (0.0f64, 0.0f64, 0.0f64);
    let (mut chunks, mut reused, mut diverged) = (0.0f64, 0.0f64, 0.0f64);
    for s in shards {
        let r = s.run.as_ref();
        let get = |k: &str| r.and_then(|r| r.get(k));
        let backend = get("backend")
            .and_then(Value::as_str)
            .unwrap_or("unknown")
            .to_string();
        // Each engine that computed chunks of the shard (a resumed shard may list several).
        let shard_engines: Vec<Value> = match get("engines").and_then(Value::as_array) {
            Some(e) if !e.is_empty() => e.clone(),
            _ => vec![json!({
                "backend": backend,
                "engine": get("engine").cloned().unwrap_or(Value::Null),
                "chunks": get("chunks").cloned().unwrap_or(Value::Null),
                "rows": s.manifest.rows,
            })],
        };
        for e in &shard_engines {
            let b = e
                .get("backend")
                .and_then(Value::as_str)
                .unwrap_or("unknown")
                .to_string();
            if !backends.contains(&b) {
                backends.push(b.clone());
            }
            let same = |x: &Value| {
                x.get("backend") == e.get("backend") && x.get("engine") == e.get("engine")
            };
            match engines.iter_mut().find(|x| same(x)) {
                Some(x) => {
                    for k in ["chunks", "rows"] {
                        let sum = num(x.get(k)) + num(e.get(k));
                        x[k] = json!(sum as u64);
                    }
                }
                None => engines.push(e.clone()),
            }
        }
        lane_steps += num(get("lane_steps"));
        integrate += num(get("timings_s").and_then(|t| t.get("integrate")));
        wall_max = wall_max.max(num(get("timings_s").and_then(|t| t.get("total"))));
        chunks += num(get("chunks"));
        reused += num(get("chunks_reused"));
        diverged += num(get("diverged_rows"));
        per.push(json!({
            "index": s.manifest.shard[0],
            "dir": s.dir,
            "units": s.manifest.units,
            "rows": s.manifest.rows,
            "backend": backend,
            "engine": get("engine").cloned().unwrap_or(Value::Null),
            "engines": shard_engines,
            "lane_steps": get("lane_steps").cloned().unwrap_or(Value::Null),
            "chunks_reused": get("chunks_reused").cloned().unwrap_or(Value::Null),
            "timings_s": get("timings_s").cloned().unwrap_or(Value::Null),
            "lane_steps_per_s": get("lane_steps_per_s").cloned().unwrap_or(Value::Null),
            "ran_on": get("shard_identity").and_then(|i| i.get("ran_on")).cloned().unwrap_or(Value::Null),
        }));
    }
    backends.sort();
    let obj = base.as_object_mut().expect("checked is_object");
    obj.remove("shard_identity");
    let mut set = |k: &str, v: Value| {
        obj.insert(k.to_string(), v);
    };
    set("gearsweep_version", json!(env!("CARGO_PKG_VERSION")));
    set("file", json!(plan.file.path));
    set("input_sha256", json!(plan.file.input_sha256));
    set("plan_sha256", json!(plan.plan_sha256));
    set(
        "backend",
        json!(if backends.len() == 1 {
            backends[0].clone()
        } else {
            format!("mixed ({})", backends.join(", "))
        }),
    );
    if engines.len() > 1 {
        set(
            "engine",
            json!("several engines: see engines, and merged_from per shard"),
        );
    }
    set("engines", Value::Array(engines));
    set("shard", json!([0, 1]));
    set("lanes", json!(rows));
    set("rows", json!(rows));
    set("points", json!(plan.points));
    set("diverged_rows", json!(diverged as u64));
    set("lane_steps", json!(lane_steps as u64));
    set("chunks", json!(chunks as u64));
    set("chunks_reused", json!(reused as u64));
    set(
        "timings_s",
        json!({
            "shards_integrate_sum": integrate,
            "shards_total_max": wall_max,
            "merge_write": write_s,
            "merge_maps": maps_s,
            "merge_total": t0.elapsed().as_secs_f64(),
        }),
    );
    set(
        "lane_steps_per_s",
        json!(if integrate > 0.0 {
            lane_steps / integrate
        } else {
            0.0
        }),
    );
    set("merged_from", Value::Array(per));
    (base, backends)
}
