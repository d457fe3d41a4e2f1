"""gearsweep from Python: spur-gear dynamics with backlash, over the same Rust library as the CLI.

    import gearsweep
    gearsweep.stiffness("sweeps/pairs/gp1.toml")            # the `stiffness --json` keys + arrays
    gearsweep.simulate("sweeps/paper/fig06.toml", operating__backlash_um=40)
    df = gearsweep.sweep("sweeps/quickstart.toml", backend="cpu")   # == results.csv, typed

`pair`, `case` and `spec` are a path to a TOML file or a dict of the same structure (nested
tables as dicts; file references in a dict are relative to the current directory). Overrides
use the CLI's `--set` keys: `operating__backlash_um=40` or `{"operating.backlash_um": 40}`.
"""

from __future__ import annotations

import json as _json
import os as _os
import shutil as _shutil
import sys as _sys
import tempfile as _tempfile
from typing import Any, Mapping, Optional, Tuple, Union

from . import _gearsweep

__version__ = _gearsweep.__version__
__all__ = ["stiffness", "simulate", "sweep", "report", "Report", "devices", "Error", "InputError",
           "column_info", "stats", "sensitivity"]

Spec = Union[str, "_os.PathLike[str]", Mapping[str, Any]]


class Error(Exception):
    """A gearsweep failure (an unreadable file, a GPU error, an output that cannot be written)."""


class InputError(Error, ValueError):
    """A value that breaks a rule: `field` (dotted input path), `value` and `rule` say which."""

    def __init__(self, message: str, field: str, value: str, rule: str):
        super().__init__(message)
        self.field = field
        self.value = value
        self.rule = rule


def _toml_value(v: Any) -> str:
    """A Python value as the TOML text `--set` parses (numbers, bools, strings, lists, dicts)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return _json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if hasattr(v, "tolist"):  # numpy scalars and arrays
        return _toml_value(v.tolist())
    raise TypeError(f"cannot pass {type(v).__name__} as an override value")


def _sets(overrides: Optional[Mapping[str, Any]], kwargs: Mapping[str, Any]) -> list:
    out = []
    for k, v in dict(overrides or {}).items():
        out.append(f"{k}={_toml_value(v)}")
    for k, v in kwargs.items():
        out.append(f"{k.replace('__', '.')}={_toml_value(v)}")
    return out


def _plain(v: Any) -> Any:
    """numpy arrays and scalars inside a dict spec as plain Python values (for JSON)."""
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, _os.PathLike):
        return _os.fspath(v)
    return v


def _source(spec: Spec) -> Tuple[Optional[str], Optional[str]]:
    if isinstance(spec, Mapping):
        return None, _json.dumps(_plain(spec))
    if isinstance(spec, (str, _os.PathLike)):
        return _os.fspath(spec), None
    raise TypeError(f"expected a path to a TOML file or a dict, got {type(spec).__name__}")


def stiffness(pair: Spec, *, load_n_per_mm: Optional[float] = None, samples: int = 1024,
              overrides: Optional[Mapping[str, Any]] = None, **kw: Any) -> dict:
    """The `gearsweep stiffness --json` object of a pair (or case) file or dict, plus the
    sampled cycle as numpy arrays under `"cycle"` (the `--table` columns)."""
    path, js = _source(pair)
    text, arrays = _gearsweep.stiffness(path, js, _sets(overrides, kw), samples, load_n_per_mm)
    out = _json.loads(text)
    out["cycle"] = dict(arrays)
    return out


def simulate(case: Spec, *, backend: str = "cpu", timeseries_cycles: Optional[int] = None,
             overrides: Optional[Mapping[str, Any]] = None, **kw: Any) -> dict:
    """The `gearsweep simulate --json` object of one case, plus its time series (the f64 CPU
    kernel, from t = 0, the first `timeseries_cycles` mesh cycles, default 10, 0 = the whole
    run) as numpy arrays under `"timeseries"` (the timeseries.csv columns).
    A diverged case has `converged = False` and `None` response metrics."""
    cycles = 10 if timeseries_cycles is None else int(timeseries_cycles)
    path, js = _source(case)
    text, arrays, names = _gearsweep.simulate(path, js, _sets(overrides, kw), backend, cycles)
    out = _json.loads(text)
    ts = dict(arrays)
    import numpy as np

    ts["contact_state"] = np.array(names, dtype=object)
    out["timeseries"] = ts
    return out


class _Progress:
    """A progress bar: tqdm's (notebook-aware via tqdm.auto) when installed, else one stderr line."""

    def __init__(self) -> None:
        self.bar = None
        self.last = -1
        try:
            from tqdm.auto import tqdm  # type: ignore

            self._tqdm = tqdm
        except Exception:
            self._tqdm = None

    def __call__(self, done: int, total: int) -> None:
        if total <= 0:
            return
        if self._tqdm is not None:
            if self.bar is None:
                self.bar = self._tqdm(total=total, unit=" lane-steps", unit_scale=True,
                                      desc="gearsweep")
            self.bar.update(done - self.bar.n)
            return
        pct = int(100 * done / total)
        if pct != self.last:
            self.last = pct
            n = pct // 4
            _sys.stderr.write(f"\rgearsweep [{'#' * n}{'.' * (25 - n)}] {pct:3d}%")
            _sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.last >= 0:
            _sys.stderr.write("\n")


def _read_results(out: str, as_arrow: bool):
    import pyarrow.parquet as pq

    t = pq.read_table(_os.path.join(out, "results.parquet"))
    if as_arrow:
        import pyarrow as pa
        import pyarrow.compute as pc

        cols = []
        for name in t.column_names:
            c = t[name]
            info = _gearsweep.column_info(name)
            if info is not None and info[1] == "categorical":
                c = pc.dictionary_encode(c)
            cols.append(c)
        return pa.table(cols, names=t.column_names)
    return t.to_pandas()


def sweep(spec: Spec, *, out: Optional[Union[str, "_os.PathLike[str]"]] = None,
          backend: str = "auto", resume: bool = False, shard: Optional[Tuple[int, int]] = None,
          progress: bool = True, as_arrow: bool = False, format: str = "both",
          force: bool = False, dry_run: bool = False,
          overrides: Optional[Mapping[str, Any]] = None, **kw: Any):
    """Runs (or with `resume=True` finishes) a design-space sweep and returns its results: a
    pandas.DataFrame (a pyarrow.Table with `as_arrow=True`) with the rows and columns of
    `results.csv`, typed (floats, integers, booleans; `regime`/`direction` strings, dictionary-
    encoded in the Arrow table).

    `out`: the run directory (results.csv/results.parquet per `format`, run.json, maps/,
    resumable chunks); by default a temporary one that is removed afterwards. `shard=(k, n)`
    runs shard k of n. Ctrl-C stops after dropping the chunk in flight: the directory is
    resumable (`resume=True`) and KeyboardInterrupt is raised.

    The same job as `gearsweep sweep`: `force=True` replaces what `out` holds (a run of
    gearsweep's files only; the new run is built beside it and swapped in when complete, so an
    interruption leaves `out` unchanged), `dry_run=True` plans, estimates and checks the
    `[[output.*]]` tables, writes nothing and returns a dict (`estimate`, `out`: what `out`
    holds) instead of a DataFrame; `format` is the CLI's `--format` (`csv`, `parquet`,
    `both`; the DataFrame is read from results.parquet, which `csv` removes afterwards)."""
    if shard is not None:
        shard = (int(shard[0]), int(shard[1]))
    path, js = _source(spec)
    tmp = None
    if out is None:
        tmp = _tempfile.mkdtemp(prefix="gearsweep-")
        out = _os.path.join(tmp, "run")
        fmt = "parquet"
    else:
        out = _os.fspath(out)
        fmt = format
        if fmt == "csv":
            fmt = "both"  # the DataFrame is read from results.parquet
    bar = _Progress() if progress else None
    try:
        summary = _json.loads(_gearsweep.sweep(path, js, _sets(overrides, kw), out, backend,
                                               resume, shard, fmt, bar, None, force, dry_run))
        if dry_run:
            return {"estimate": summary["estimate"], "out": summary["out"]}
        if bar is not None:
            bar.close()
            bar = None
        res = summary["results"]
        if not res.endswith(".parquet") and not _os.path.exists(_os.path.join(out, "results.parquet")):
            # A finished run resumed without a Parquet file (say, from the CLI's default).
            _gearsweep.csv_to_parquet(_os.path.join(out, "results.csv"),
                                      _os.path.join(out, "results.parquet"))
        result = _read_results(out, as_arrow)
        if format == "csv" and tmp is None:
            _os.remove(_os.path.join(out, "results.parquet"))
        return result
    finally:
        if bar is not None:
            bar.close()
        if tmp is not None:
            _shutil.rmtree(tmp, ignore_errors=True)


class Report:
    """A sweep's HTML report (`report.html`): `path`, `bytes`, `rows`, `maps`, `figures`.

    In a notebook it displays itself (the page in an iframe); `html()` returns the page.
    """

    def __init__(self, summary: Mapping[str, Any]):
        self.path = summary["path"]
        self.bytes = summary["bytes"]
        self.rows = summary["rows"]
        self.maps = summary["maps"]
        self.figures = summary["figures"]

    def html(self) -> str:
        with open(self.path, encoding="utf-8") as f:
            return f.read()

    def _repr_html_(self) -> str:
        import html as _html
        return ('<iframe style="width:100%;height:900px;border:1px solid #ddd" srcdoc="'
                + _html.escape(self.html(), quote=True) + '"></iframe>')

    def __repr__(self) -> str:
        return f"Report({self.path!r}, {self.bytes} bytes, {self.rows} rows, {self.maps} maps)"


def report(dir: Union[str, "_os.PathLike[str]"], out: Optional[Union[str, "_os.PathLike[str]"]] = None
           ) -> Report:
    """Writes the self-contained HTML report of sweep directory `dir` (default `dir/report.html`,
    as `gearsweep report DIR [--out FILE]`) and returns it as a `Report` (displayed in notebooks)."""
    s = _gearsweep.report(_os.fspath(dir), None if out is None else _os.fspath(out))
    return Report(_json.loads(s))


def devices() -> list:
    """The GPU adapters wgpu can see: name, backend, device type, driver and limits."""
    return _json.loads(_gearsweep.devices())


def column_info(name: str) -> Optional[Tuple[str, str]]:
    """A results column's plot label (with unit) and kind, from the column registry."""
    return _gearsweep.column_info(name)


def stats(run_dir: Union[str, "_os.PathLike[str]"], metric: str, *, exceed: Optional[float] = None,
          by: Optional[str] = None, figures: bool = True) -> dict:
    """Distribution of `metric` over a finished sweep (``gearsweep stats``): a dict with ``n``,
    ``diverged`` (counted apart), ``mean``, ``sd``, ``quantiles`` {p01, p05, p50, p95, p99},
    with ``exceed`` also ``p_exceed`` and its 95 % Wilson interval ``p_exceed_ci``, and with
    ``by`` (a grid axis column) a list ``by`` of the same per axis value. ``figures`` writes
    RUN_DIR/stats_METRIC.png/.svg."""
    return _json.loads(_gearsweep.stats(_os.fspath(run_dir), metric, exceed, by, figures))


def sensitivity(run_dir: Union[str, "_os.PathLike[str]"], metric: str, *, by: Optional[str] = None,
                figures: bool = True) -> dict:
    """Sobol indices of a ``method = "saltelli"`` sweep (``gearsweep sensitivity``): a dict with
    ``n_base`` and ``indices`` {key: {first, total, first_ci, total_ci}} (with ``by``: a list
    ``by`` of {axis value, n_used, indices}). ``figures`` writes RUN_DIR/sensitivity_METRIC.png/.svg."""
    return _json.loads(_gearsweep.sensitivity(_os.fspath(run_dir), metric, by, figures))
