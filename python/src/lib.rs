//! `gearsweep._gearsweep`: the native half of the Python package. Thin: every function loads a
//! document (a TOML file, or a Python dict passed as JSON), calls the library and hands back
//! JSON text plus numpy arrays; `python/gearsweep/__init__.py` shapes that into dicts and
//! DataFrames. The GIL is released while integrating.

use gearsweep::integrators::backend::{open_engine, Backend};
use gearsweep::integrators::Control;
use gearsweep::case::Case;
use gearsweep::model::CaseFile;
use gearsweep::job::{JobOutcome, SweepJob};
use gearsweep::sweep::parquet::ResultsFormat;
use gearsweep::sweep::progress::FnProgress;
use gearsweep::sweep::shard::ShardArg;
use gearsweep::sweep::SweepFile;
use numpy::IntoPyArray;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sha2::Digest;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// A library error as `gearsweep.InputError(message, field, value, rule)` or `gearsweep.Error`.
fn to_py(py: Python<'_>, e: gearsweep::Error) -> PyErr {
    let msg = e.to_string();
    let module = match py.import("gearsweep") {
        Ok(m) => m,
        Err(err) => return err,
    };
    let made = match &e {
        gearsweep::Error::Input { field, value, rule } => module
            .getattr("InputError")
            .and_then(|c| c.call1((msg, field.as_str(), value.as_str(), rule.as_str()))),
        _ => module.getattr("Error").and_then(|c| c.call1((msg,))),
    };
    match made {
        Ok(v) => PyErr::from_value(v),
        Err(err) => err,
    }
}

/// Where a document comes from: a TOML file, or a dict's JSON (paths in it relative to the
/// current directory, as if it were a file there).
struct Source {
    doc: toml::Value,
    path: PathBuf,
    bytes: Vec<u8>,
}

fn source(
    path: Option<PathBuf>,
    json: Option<String>,
    sets: &[String],
) -> gearsweep::Result<Source> {
    let (mut doc, path, bytes) = match (path, json) {
        (Some(p), None) => {
            let bytes = std::fs::read(&p).map_err(|e| gearsweep::Error::io(&p, e))?;
            (gearsweep::model::read_toml_value(&p)?, p, bytes)
        }
        (None, Some(j)) => {
            // Named `<dict>` in messages; its relative paths resolve against the current
            // directory (the parent of a bare name is the empty path).
            let path = PathBuf::from("<dict>");
            let v: serde_json::Value =
                serde_json::from_str(&j).map_err(|e| gearsweep::Error::Parse {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
            let doc = toml::Value::try_from(v).map_err(|e| gearsweep::Error::Parse {
                path: path.clone(),
                message: format!("not representable as TOML: {e}"),
            })?;
            let text = toml::to_string(&doc).map_err(|e| gearsweep::Error::Other(e.to_string()))?;
            (doc, path, text.into_bytes())
        }
        _ => return Err(gearsweep::Error::Other("give a path or a dict".into())),
    };
    gearsweep::model::apply_overrides(&mut doc, sets)?;
    Ok(Source { doc, path, bytes })
}

fn json_err(e: serde_json::Error) -> gearsweep::Error {
    gearsweep::Error::Other(e.to_string())
}

/// `stiffness(path, json, sets, samples, load_n_per_mm) -> (json_text, {arrays})`.
#[pyfunction]
#[pyo3(signature = (path, json, sets, samples=1024, load_n_per_mm=None))]
fn stiffness<'py>(
    py: Python<'py>,
    path: Option<PathBuf>,
    json: Option<String>,
    sets: Vec<String>,
    samples: usize,
    load_n_per_mm: Option<f64>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let r = py
        .detach(|| {
            let s = source(path, json, &sets)?;
            let case = CaseFile::from_value(s.doc, &s.path)?;
            gearsweep::case::stiffness_of(case, samples, load_n_per_mm)
        })
        .map_err(|e| to_py(py, e))?;
    let text = serde_json::to_string(&gearsweep::case::stiffness_json(&r))
        .map_err(|e| to_py(py, json_err(e)))?;
    let t = &r.table;
    let d = PyDict::new(py);
    d.set_item("mesh_phase", t.phase.clone().into_pyarray(py))?;
    d.set_item(
        "position_mm",
        t.position_m
            .iter()
            .map(|x| x * 1e3)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    for j in 0..3 {
        d.set_item(
            format!("pair{}_n_per_um", j + 1),
            t.pair_n_per_m
                .iter()
                .map(|k| k[j] * 1e-6)
                .collect::<Vec<_>>()
                .into_pyarray(py),
        )?;
    }
    d.set_item(
        "total_n_per_um",
        t.pair_n_per_m
            .iter()
            .map(|k| k.iter().sum::<f64>() * 1e-6)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    Ok((text, d))
}

/// `simulate(path, json, sets, backend, timeseries_cycles) -> (json_text, {arrays}, contact_names)`.
#[pyfunction]
#[pyo3(signature = (path, json, sets, backend="cpu", timeseries_cycles=10, adapter=None))]
#[allow(clippy::type_complexity)]
fn simulate<'py>(
    py: Python<'py>,
    path: Option<PathBuf>,
    json: Option<String>,
    sets: Vec<String>,
    backend: &str,
    timeseries_cycles: u32,
    adapter: Option<String>,
) -> PyResult<(String, Bound<'py, PyDict>, Vec<&'static str>)> {
    let backend = parse_backend(py, backend)?;
    let (text, ts) = py
        .detach(|| -> gearsweep::Result<_> {
            let s = source(path, json, &sets)?;
            let case = Case::resolve(CaseFile::from_value(s.doc, &s.path)?)?;
            let (mut engine, note) = open_engine(backend, adapter.as_deref())?;
            let (states, sys) = engine.run_systems(&case.batch(), &Control::default())?;
            let m = case.metrics(&states[0], sys.first());
            let report = gearsweep::case::simulate_report(&case, &states[0], &m, &note)?;
            let text = serde_json::to_string(&report).map_err(json_err)?;
            Ok((
                text,
                gearsweep::case::timeseries(&case, None, timeseries_cycles),
            ))
        })
        .map_err(|e| to_py(py, e))?;
    let d = PyDict::new(py);
    d.set_item("time_s", ts.time_s.into_pyarray(py))?;
    d.set_item("mesh_phase", ts.mesh_phase.into_pyarray(py))?;
    d.set_item("dte_um", ts.dte_um.into_pyarray(py))?;
    d.set_item("dte_velocity_mm_s", ts.dte_velocity_mm_s.into_pyarray(py))?;
    d.set_item("tooth_force_n", ts.tooth_force_n.into_pyarray(py))?;
    d.set_item(
        "mesh_stiffness_n_per_um",
        ts.mesh_stiffness_n_per_um.into_pyarray(py),
    )?;
    let names: Vec<&'static str> = ts
        .contact
        .iter()
        .map(|&c| gearsweep::case::state_name(c))
        .collect();
    d.set_item("contact_code", ts.contact.into_pyarray(py))?;
    Ok((text, d, names))
}

fn parse_backend(py: Python<'_>, b: &str) -> PyResult<Backend> {
    match b {
        "auto" => Ok(Backend::Auto),
        "gpu" => Ok(Backend::Gpu),
        "cpu" => Ok(Backend::Cpu),
        _ => Err(to_py(
            py,
            gearsweep::Error::input("backend", b, "must be \"auto\", \"gpu\" or \"cpu\""),
        )),
    }
}

/// `sweep(path, json, sets, out, backend, resume, shard, format, progress_cb, adapter, force,
/// dry_run) -> summary JSON`: the library's sweep job ([`gearsweep::job::SweepJob`]), as the
/// CLI's `sweep` runs it (plan, lock, `force` staging, resume, shards, figures).
///
/// The job runs on a worker thread while this thread, holding the GIL only briefly every
/// 100 ms, reports progress and checks for signals: a KeyboardInterrupt sets the job's cancel
/// flag, the chunk in flight is dropped, the directory stays resumable and KeyboardInterrupt
/// is raised.
#[pyfunction]
#[pyo3(signature = (path, json, sets, out, backend="auto", resume=false, shard=None, format="csv", progress=None, adapter=None, force=false, dry_run=false))]
#[allow(clippy::too_many_arguments)]
fn sweep(
    py: Python<'_>,
    path: Option<PathBuf>,
    json: Option<String>,
    sets: Vec<String>,
    out: PathBuf,
    backend: &str,
    resume: bool,
    shard: Option<(usize, usize)>,
    format: &str,
    progress: Option<Py<PyAny>>,
    adapter: Option<String>,
    force: bool,
    dry_run: bool,
) -> PyResult<String> {
    let backend = parse_backend(py, backend)?;
    let format = match format {
        "csv" => ResultsFormat::Csv,
        "parquet" => ResultsFormat::Parquet,
        "both" => ResultsFormat::Both,
        f => {
            return Err(to_py(
                py,
                gearsweep::Error::input("format", f, "must be \"csv\", \"parquet\" or \"both\""),
            ))
        }
    };
    if force && resume {
        return Err(to_py(
            py,
            gearsweep::Error::input("force", "True", "force=True replaces the run; resume=True finishes it: give one"),
        ));
    }
    let file = py
        .detach(|| -> gearsweep::Result<_> {
            let s = source(path, json, &sets)?;
            let mut file = SweepFile::from_value(s.doc, &s.path)?;
            file.input_sha256 = gearsweep::sweep::spec::hex(&sha2::Sha256::digest(&s.bytes));
            file.sets = sets.clone();
            Ok(file)
        })
        .map_err(|e| to_py(py, e))?;
    let cancel = AtomicBool::new(false);
    let done = AtomicU64::new(0);
    let total = AtomicU64::new(0);
    let tick = |x: u64, t: u64| {
        done.fetch_add(x, Ordering::Relaxed);
        total.store(t, Ordering::Relaxed);
    };
    let bar = FnProgress(&tick);
    let job = SweepJob {
        file,
        out: out.clone(),
        backend,
        adapter,
        resume,
        force,
        break_lock: false,
        dry_run,
        stop_after_chunks: None,
        shard: shard.map(|(index, count)| ShardArg::Fixed { index, count }),
        format,
        cancel: &cancel,
        progress: &bar,
        say: &|_: &str| {},
    };
    // A force=True run replacing a run is built beside it: an interruption leaves out as it was.
    let staged = force
        && gearsweep::sweep::output::read_manifest(&out)
            .ok()
            .flatten()
            .is_some();
    let result = std::thread::scope(|scope| -> PyResult<gearsweep::Result<_>> {
        let worker = scope.spawn(|| job.run());
        let mut interrupted: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                for _ in 0..10 {
                    if worker.is_finished() {
                        return true;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
                worker.is_finished()
            });
            if let Some(cb) = &progress {
                let (d, t) = (done.load(Ordering::Relaxed), total.load(Ordering::Relaxed));
                if let Err(e) = cb.call1(py, (d, t)) {
                    interrupted.get_or_insert(e);
                    cancel.store(true, Ordering::SeqCst);
                }
            }
            if finished {
                break;
            }
            if interrupted.is_none() {
                if let Err(e) = py.check_signals() {
                    cancel.store(true, Ordering::SeqCst);
                    interrupted = Some(e);
                }
            }
        }
        let r = worker
            .join()
            .map_err(|_| gearsweep::Error::Other("the sweep thread panicked".into()));
        match (interrupted, r) {
            // A Ctrl-C: the message says the directory is resumable (below).
            (Some(e), Ok(Err(gearsweep::Error::Cancelled)))
                if !e.is_instance_of::<PyKeyboardInterrupt>(py) =>
            {
                Err(e)
            }
            (_, Ok(r)) => Ok(r),
            (_, Err(e)) => Ok(Err(e)),
        }
    });
    let s = match result? {
        Ok(JobOutcome::DryRun { estimate, out }) => {
            return Ok(serde_json::json!({
                "dry_run": true,
                "estimate": estimate.to_string(),
                "out": out,
            })
            .to_string())
        }
        Ok(JobOutcome::Done(s)) => s,
        Err(gearsweep::Error::Cancelled) => {
            return Err(PyKeyboardInterrupt::new_err(if staged {
                format!(
                    "sweep interrupted: {} is unchanged (the force=True run was dropped)",
                    out.display()
                )
            } else {
                format!(
                    "sweep interrupted: the finished chunks are in {}; it is resumable with resume=True",
                    out.display()
                )
            }))
        }
        Err(e) => return Err(to_py(py, e)),
    };
    let v = serde_json::json!({
        "results": s.run.results,
        "rows": s.run.rows,
        "diverged": s.run.diverged,
        "chunks_run": s.run.chunks_run,
        "chunks_reused": s.run.chunks_reused,
        "lane_steps": s.run.lane_steps,
        "integrate_s": s.run.integrate_s,
        "total_s": s.run.total_s,
        "maps": s.maps,
        "engine": s.engine,
    });
    Ok(v.to_string())
}

/// The GPU adapters wgpu can see, as JSON objects.
#[pyfunction]
fn devices() -> PyResult<String> {
    use gearsweep::integrators::gpu::context;
    let instance = context::instance();
    let chosen = context::select_adapter(&instance, None)
        .ok()
        .map(|a| a.get_info());
    let list: Vec<serde_json::Value> = context::adapters(&instance)
        .iter()
        .map(|a| {
            let info = a.get_info();
            let l = a.limits();
            serde_json::json!({
                "name": info.name,
                "description": context::describe_info(&info),
                "backend": format!("{:?}", info.backend),
                "device_type": format!("{:?}", info.device_type),
                "driver": info.driver,
                "driver_info": info.driver_info,
                "vendor": info.vendor,
                "device": info.device,
                "default": chosen.as_ref() == Some(&info),
                "max_storage_buffer_binding_size": l.max_storage_buffer_binding_size,
                "max_buffer_size": l.max_buffer_size,
                "max_compute_workgroups_per_dimension": l.max_compute_workgroups_per_dimension,
            })
        })
        .collect();
    Ok(serde_json::Value::Array(list).to_string())
}

/// The results columns' registry: name → (label, kind) for every column gearsweep can write.
#[pyfunction]
fn column_info(name: &str) -> Option<(String, String)> {
    use gearsweep::model::columns::ColumnKind;
    gearsweep::sweep::columns::lookup(name).map(|c| {
        let kind = match c.kind {
            ColumnKind::Number => "number",
            ColumnKind::Integer => "integer",
            ColumnKind::Categorical(_) => "categorical",
            ColumnKind::Boolean => "boolean",
            ColumnKind::Text => "text",
        };
        (c.label.to_string(), kind.to_string())
    })
}

/// `gearsweep stats DIR --metric M [--exceed X] [--by KEY]` as its JSON text (figures written).
#[pyfunction]
#[pyo3(signature = (dir, metric, exceed=None, by=None, figures=true))]
fn stats(
    py: Python<'_>,
    dir: PathBuf,
    metric: String,
    exceed: Option<f64>,
    by: Option<String>,
    figures: bool,
) -> PyResult<String> {
    py.detach(|| gearsweep::analysis::stats(&dir, &metric, exceed, by.as_deref(), figures))
        .map(|r| r.json().to_string())
        .map_err(|e| to_py(py, e))
}

/// `gearsweep sensitivity DIR --metric M [--by KEY]` as its JSON text (figures written).
#[pyfunction]
#[pyo3(signature = (dir, metric, by=None, figures=true))]
fn sensitivity(
    py: Python<'_>,
    dir: PathBuf,
    metric: String,
    by: Option<String>,
    figures: bool,
) -> PyResult<String> {
    py.detach(|| gearsweep::analysis::sensitivity(&dir, &metric, by.as_deref(), figures))
        .map(|r| r.json().to_string())
        .map_err(|e| to_py(py, e))
}

/// Writes `dest` (results.parquet) from a results.csv, as `sweep --format parquet` does.
#[pyfunction]
fn csv_to_parquet(py: Python<'_>, csv: PathBuf, dest: PathBuf) -> PyResult<usize> {
    py.detach(|| gearsweep::sweep::parquet::write_from_csv(&csv, &dest))
        .map_err(|e| to_py(py, e))
}

/// Writes a sweep directory's HTML report (`gearsweep report DIR [--out FILE]`); returns the
/// summary as JSON (path, bytes, rows, maps, figures).
#[pyfunction]
#[pyo3(signature = (dir, out=None))]
fn report(py: Python<'_>, dir: PathBuf, out: Option<PathBuf>) -> PyResult<String> {
    let s = py
        .detach(|| gearsweep::export::html_report::write_report(&dir, out.as_deref()))
        .map_err(|e| to_py(py, e))?;
    serde_json::to_string(&s).map_err(|e| to_py(py, json_err(e)))
}

#[pymodule]
fn _gearsweep(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(stiffness, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(devices, m)?)?;
    m.add_function(wrap_pyfunction!(column_info, m)?)?;
    m.add_function(wrap_pyfunction!(csv_to_parquet, m)?)?;
    m.add_function(wrap_pyfunction!(stats, m)?)?;
    m.add_function(wrap_pyfunction!(sensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(report, m)?)?;
    Ok(())
}
