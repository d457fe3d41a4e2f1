//! `run.json`, the provenance of a sweep: its schema (typed), writing it, and telling whether
//! the one in a directory records this run.

use super::*;

/// `run.json`: provenance of a sweep.
#[derive(Debug, serde::Serialize)]
pub(super) struct RunJson<'a> {
    pub(super) gearsweep_version: &'a str,
    /// The git commit of the build, where known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) commit: Option<&'a str>,
    /// The machine that wrote this run.json (its CPU, logical CPUs, OS).
    pub(super) host: String,
    pub(super) file: &'a Path,
    input_sha256: &'a str,
    plan_sha256: &'a str,
    pub(super) sets: &'a [String],
    pub(super) sweep: SweepJson<'a>,
    pub(super) backend: &'a str,
    pub(super) engine: &'a str,
    /// Every engine that computed chunks of these results (a resume may use another).
    pub(super) engines: Vec<EngineJson>,
    pub(super) shard: [usize; 2],
    pub(super) lanes: usize,
    pub(super) points: usize,
    pub(super) rows: usize,
    pub(super) diverged_rows: usize,
    pub(super) steps_per_lane: u64,
    pub(super) schedule: &'a crate::model::Schedule,
    pub(super) lane_steps: u64,
    pub(super) chunks: usize,
    pub(super) chunks_reused: usize,
    /// Chunk files found on disk but not used, and why.
    pub(super) chunks_rejected: &'a [String],
    pub(super) timings_s: Timings,
    pub(super) lane_steps_per_s: f64,
    pub(super) pairs: Vec<PairJson>,
    /// How this run.json came to be, where it is not the run's own record (a rewrite).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) note: Option<String>,
    /// The plan's warnings (a transient too short for the slowest decay); absent when none.
    #[serde(skip_serializing_if = "<[String]>::is_empty")]
    pub(super) warnings: &'a [String],
    /// The sweep file's text as run (before `--set`), when it could be read as UTF-8: the HTML
    /// report shows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) input_text: Option<String>,
}

#[derive(Debug, serde::Serialize)]
pub(super) struct EngineJson {
    pub(super) backend: String,
    pub(super) engine: String,
    pub(super) chunks: usize,
    pub(super) rows: usize,
}

#[derive(Debug, serde::Serialize)]
pub(super) struct SweepJson<'a> {
    pub(super) axes: &'a [crate::sweep::spec::Axis],
    pub(super) continuation: Continuation,
    pub(super) chunk_lanes: usize,
    pub(super) maps: Vec<serde_json::Value>,
    /// The sampled design (method, samples, seed, keys), when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) design: Option<&'a crate::sweep::sampling::DesignInfo>,
}

#[derive(Debug, serde::Serialize)]
pub(super) struct Timings {
    pub(super) plan: f64,
    pub(super) integrate: f64,
    pub(super) write: f64,
    pub(super) maps: f64,
    pub(super) total: f64,
}

#[derive(Debug, serde::Serialize)]
pub(super) struct PairJson {
    /// The structural axis values of this pair (empty: the file's own pair).
    pub(super) inputs: Vec<String>,
    pub(super) table: u32,
    pub(super) mean_mesh_stiffness_n_per_um: f64,
    pub(super) equivalent_mass_kg: f64,
    pub(super) natural_frequency_hz: f64,
    pub(super) contact_ratio: f64,
    pub(super) geometric_backlash_um: f64,
    /// The `[system]`'s elastic modes (resonance lines of redrawn maps and curves); absent for
    /// the SDOF.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub(super) modes: Vec<ModeJson>,
}

#[derive(Debug, serde::Serialize)]
pub(super) struct ModeJson {
    pub(super) frequency_hz: f64,
    pub(super) mesh_energy_fraction: f64,
}

/// What [`write_run_json`] takes besides the plan and the options.
pub(super) struct RunJsonParts<'a> {
    pub(super) engines: Vec<EngineJson>,
    pub(super) shard: [usize; 2],
    pub(super) rows: usize,
    pub(super) diverged: usize,
    pub(super) lane_steps: u64,
    pub(super) chunks: usize,
    pub(super) chunks_reused: usize,
    pub(super) rejected: &'a [String],
    pub(super) timings_s: Timings,
    pub(super) integrate_s: f64,
    pub(super) note: Option<String>,
}

/// Writes `DIR/run.json` atomically.
pub(super) fn write_run_json(
    dir: &Path,
    plan: &Plan,
    opts: &RunOptions,
    parts: RunJsonParts,
) -> Result<()> {
    // This process's engine; on a rewrite (a note, nothing integrated) the one engine that
    // computed the chunks; "mixed" when several did.
    let (backend, engine_note) = match parts.engines.as_slice() {
        [e] if parts.note.is_some() => (e.backend.clone(), e.engine.clone()),
        [] | [_] => (opts.backend.clone(), opts.backend_note.clone()),
        many => {
            let mut b: Vec<&str> = many.iter().map(|e| e.backend.as_str()).collect();
            b.sort_unstable();
            b.dedup();
            (
                format!("mixed ({})", b.join(", ")),
                format!("{} engines: see engines (chunks per engine)", many.len()),
            )
        }
    };
    let rj = RunJson {
        gearsweep_version: env!("CARGO_PKG_VERSION"),
        commit: crate::GIT_COMMIT,
        host: crate::io::host_cpu(),
        file: &plan.file.path,
        input_sha256: &plan.file.input_sha256,
        plan_sha256: &plan.plan_sha256,
        sets: &plan.file.sets,
        sweep: SweepJson {
            axes: &plan.axes,
            continuation: plan.continuation,
            chunk_lanes: plan.chunk_lanes,
            maps: opts.outputs_json.clone(),
            design: plan.file.design.as_ref(),
        },
        backend: &backend,
        engine: &engine_note,
        engines: parts.engines,
        shard: parts.shard,
        lanes: parts.rows,
        points: plan.points,
        rows: parts.rows,
        diverged_rows: parts.diverged,
        steps_per_lane: plan.schedule.total_steps(),
        schedule: &plan.schedule,
        lane_steps: parts.lane_steps,
        chunks: parts.chunks,
        chunks_reused: parts.chunks_reused,
        chunks_rejected: parts.rejected,
        timings_s: parts.timings_s,
        lane_steps_per_s: if parts.integrate_s > 0.0 {
            parts.lane_steps as f64 / parts.integrate_s
        } else {
            0.0
        },
        pairs: pair_json(plan),
        warnings: &plan.warnings,
        note: parts.note,
        input_text: input_text(plan),
    };
    let text = serde_json::to_string_pretty(&rj).map_err(|e| Error::Other(e.to_string()))?;
    crate::io::write_atomic(&dir.join("run.json"), text.as_bytes())?;
    Ok(())
}

/// The sweep file's text, if it still has the bytes the plan hashed.
pub(super) fn input_text(plan: &Plan) -> Option<String> {
    use sha2::Digest;
    let bytes = std::fs::read(&plan.file.path).ok()?;
    let sha = crate::sweep::spec::hex(&sha2::Sha256::digest(&bytes));
    (sha == plan.file.input_sha256)
        .then(|| String::from_utf8(bytes).ok())
        .flatten()
}

/// Why `DIR/run.json` is not the record of this finished run (`None` when it is): unreadable,
/// another plan, file or `--set` values (an edited `[[output.map]]` changes the file), or
/// other row counts.
pub(super) fn stale_run_json(
    dir: &Path,
    plan: &Plan,
    opts: &RunOptions,
    rows: usize,
    diverged: usize,
) -> Option<String> {
    let path = dir.join("run.json");
    let v: serde_json::Value = match std::fs::read(&path) {
        Err(e) => return Some(format!("cannot be read ({e})")),
        Ok(b) => match serde_json::from_slice(&b) {
            Ok(v) => v,
            Err(e) => return Some(format!("is not valid JSON ({e})")),
        },
    };
    let want = [
        ("plan_sha256", serde_json::json!(plan.plan_sha256)),
        ("input_sha256", serde_json::json!(plan.file.input_sha256)),
        ("sets", serde_json::json!(plan.file.sets)),
        ("rows", serde_json::json!(rows)),
        ("diverged_rows", serde_json::json!(diverged)),
    ];
    for (k, w) in want {
        if v.get(k) != Some(&w) {
            return Some(if k == "input_sha256" {
                "records another version of the sweep file (edited since, e.g. its [[output.map]] tables)".to_string()
            } else {
                format!(
                    "has {k} = {}, this run {w}",
                    v.get(k).map_or("(none)".into(), |x| x.to_string())
                )
            });
        }
    }
    if v.pointer("/sweep/maps") != Some(&serde_json::json!(opts.outputs_json)) {
        return Some("records other [[output.map]] tables".into());
    }
    None
}

/// The distinct engines of `done`, in order of first use, with their chunk and row counts.
pub(super) fn engines_used(done: &[ChunkRecord]) -> Vec<EngineJson> {
    let mut v: Vec<EngineJson> = Vec::new();
    for r in done {
        match v
            .iter_mut()
            .find(|e| e.engine == r.engine && e.backend == r.backend)
        {
            Some(e) => {
                e.chunks += 1;
                e.rows += r.rows;
            }
            None => v.push(EngineJson {
                backend: r.backend.clone(),
                engine: r.engine.clone(),
                chunks: 1,
                rows: r.rows,
            }),
        }
    }
    v
}

pub(super) fn pair_json(plan: &Plan) -> Vec<PairJson> {
    plan.combos
        .iter()
        .map(|c| PairJson {
            inputs: plan.axes[..plan.structural]
                .iter()
                .zip(&c.index)
                .map(|(a, &i)| format!("{} = {}", a.written, a.values[i]))
                .collect(),
            table: c.table,
            mean_mesh_stiffness_n_per_um: c.pair.mean_stiffness_n_per_m * 1e-6,
            equivalent_mass_kg: c.pair.mass.equivalent_mass_kg,
            natural_frequency_hz: c.pair.natural_frequency_hz(),
            contact_ratio: c.pair.geometry.contact_ratio,
            geometric_backlash_um: c.pair.geometry.backlash_m * 1e6,
            modes: c.pair.system.as_ref().map_or(vec![], |s| {
                s.modes
                    .modes
                    .iter()
                    .map(|m| ModeJson {
                        frequency_hz: m.frequency_hz,
                        mesh_energy_fraction: m.mesh_energy_fraction,
                    })
                    .collect()
            }),
        })
        .collect()
}
