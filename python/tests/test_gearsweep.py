"""The Python package against the CLI (the same library): results row for row, dict specs,
errors, Parquet, and Ctrl-C leaving a resumable directory.

The CLI binary is `$GEARSWEEP_BIN`, else `target/release/gearsweep`, else `target/debug/gearsweep`
of the checkout (as `.ci/run` builds it)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import gearsweep

ROOT = Path(__file__).resolve().parents[2]
SWEEPS = ROOT / "sweeps"
SMALL = ROOT / "tests" / "fixtures" / "sweep" / "small.toml"


def cli_bin() -> Path:
    env = os.environ.get("GEARSWEEP_BIN")
    if env:
        return Path(env)
    tgt = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for p in (tgt / "release" / "gearsweep", tgt / "debug" / "gearsweep"):
        if p.exists():
            return p
    pytest.skip("no gearsweep CLI binary built (set GEARSWEEP_BIN)")


def cli(*args, cwd=ROOT):
    r = subprocess.run([str(cli_bin()), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


def test_sweep_equals_the_cli_results_row_for_row(tmp_path):
    cli("sweep", SWEEPS / "quickstart.toml", "--backend", "cpu", "--out", tmp_path / "cli")
    want = pd.read_csv(tmp_path / "cli" / "results.csv")
    got = gearsweep.sweep(SWEEPS / "quickstart.toml", backend="cpu", progress=False)
    assert len(got) == 4608
    assert list(got.columns) == list(want.columns)
    # pandas infers int64 for an all-integer CSV column such as impacts_per_cycle; the
    # Parquet columns carry the registry's types, so values are compared, dtypes below.
    pd.testing.assert_frame_equal(got, want, check_exact=True, check_dtype=False)
    # Typed columns.
    assert got["point_id"].dtype == np.int64
    assert got["converged"].dtype == bool
    assert got["dte_pp_um"].dtype == np.float64
    assert got["impacts_per_cycle"].dtype == np.float64


def test_sweep_into_a_directory_writes_the_cli_files(tmp_path):
    cli("sweep", SMALL, "--backend", "cpu", "--out", tmp_path / "cli")
    df = gearsweep.sweep(SMALL, backend="cpu", out=tmp_path / "py", progress=False)
    assert (tmp_path / "py" / "results.csv").read_bytes() == (tmp_path / "cli" / "results.csv").read_bytes()
    assert len(df) == 20
    # Arrow: categorical columns dictionary-encoded.
    t = gearsweep.sweep(SMALL, backend="cpu", out=tmp_path / "py", resume=True, progress=False,
                        as_arrow=True)
    assert str(t.schema.field("regime").type).startswith("dictionary")
    assert t.to_pandas()["regime"].astype(str).tolist() == df["regime"].tolist()


def test_dict_spec_equals_its_toml_file(tmp_path, monkeypatch):
    spec = tomllib.loads((SWEEPS / "quickstart.toml").read_text())
    # File references in a dict are relative to the current directory.
    monkeypatch.chdir(SWEEPS)
    spec["sweep"]["speed_ratio"]["steps"] = 12  # keep it short
    from_dict = gearsweep.sweep(spec, backend="cpu", progress=False)
    from_file = gearsweep.sweep(SWEEPS / "quickstart.toml", backend="cpu", progress=False,
                                overrides={"sweep.speed_ratio.steps": 12})
    assert len(from_dict) == 12 * 48
    pd.testing.assert_frame_equal(from_dict, from_file, check_exact=True)


def test_input_error_names_the_field():
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.sweep(SMALL, backend="cpu", progress=False, sweep__no_such_key=[1, 2])
    assert "no_such_key" in e.value.field
    assert e.value.rule
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.simulate(SWEEPS / "paper" / "fig06.toml", operating__backlash_um=-5)
    assert e.value.field == "operating.backlash_um"
    assert e.value.value == "-5"
    assert isinstance(e.value, ValueError) and isinstance(e.value, gearsweep.Error)
    with pytest.raises(gearsweep.Error):
        gearsweep.stiffness("/no/such/pair.toml")


def test_form_errors_of_dict_and_file_specs_are_input_errors(tmp_path, monkeypatch):
    # Unknown keys and wrong types name the field, in a dict spec (named `<dict>`, no path
    # made up) and in a file spec alike.
    monkeypatch.chdir(SWEEPS)
    spec = tomllib.loads((SWEEPS / "quickstart.toml").read_text())
    spec["dynamics"]["bogus"] = 1
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.sweep(spec, backend="cpu", progress=False)
    assert e.value.field == "dynamics.bogus"
    assert e.value.value == "1"
    assert "unknown key" in e.value.rule and "<dict>" in e.value.rule
    assert "<dict>.toml" not in str(e.value) and str(Path.cwd()) not in str(e.value)
    spec = tomllib.loads((SWEEPS / "quickstart.toml").read_text())
    spec["operating"]["load_n_per_mm"] = "ten"
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.sweep(spec, backend="cpu", progress=False)
    assert e.value.field == "operating.load_n_per_mm"
    assert e.value.value == '"ten"'
    f = tmp_path / "case.toml"
    f.write_text('pair = "%s"\n[operating]\nload_n_per_mm = "ten"\n' % (SWEEPS / "pairs" / "gp1.toml"))
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.simulate(f)
    assert e.value.field == "operating.load_n_per_mm"
    assert str(f) in e.value.rule
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.simulate({"pair": str(SWEEPS / "pairs" / "gp1.toml"), "nonsense": {"a": 1}})
    assert e.value.field == "nonsense"


def test_sweep_force_dry_run_and_format_follow_the_cli(tmp_path):
    out = tmp_path / "run"
    # dry_run: planned and checked, nothing written.
    plan = gearsweep.sweep(SMALL, backend="cpu", out=out, dry_run=True, progress=False)
    assert "does not exist" in plan["out"] and plan["estimate"]
    assert not out.exists()
    # A bad [[output.map]] is refused at plan time, by dry_run too.
    bad = tomllib.loads(SMALL.read_text())
    bad["output"]["map"][0]["y"] = "nope"
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.sweep(bad, backend="cpu", out=out, dry_run=True, progress=False)
    assert e.value.field == "output.map[0].y"
    assert not out.exists()
    gearsweep.sweep(SMALL, backend="cpu", out=out, format="csv", progress=False)
    assert (out / "results.csv").is_file() and not (out / "results.parquet").exists()
    first = (out / "results.csv").read_bytes()
    # Without force (or resume) an occupied directory is refused, as by the CLI.
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.sweep(SMALL, backend="cpu", out=out, progress=False)
    assert e.value.field == "--out"
    # force: the run is replaced (built beside it, swapped in), no staging left behind.
    (out / "maps").mkdir(exist_ok=True)
    df = gearsweep.sweep(SMALL, backend="cpu", out=out, force=True, format="parquet",
                         progress=False)
    assert len(df) == 20
    assert (out / "results.parquet").is_file() and not (out / "results.csv").exists()
    assert not any(p.name.startswith(".run.gearsweep-") for p in tmp_path.iterdir())
    cli("sweep", SMALL, "--backend", "cpu", "--out", tmp_path / "cli", "--format", "csv")
    assert (tmp_path / "cli" / "results.csv").read_bytes() == first
    # force refuses a directory of someone else's files.
    other = tmp_path / "other"
    other.mkdir()
    (other / "thesis.tex").write_text("x")
    with pytest.raises(gearsweep.InputError) as e:
        gearsweep.sweep(SMALL, backend="cpu", out=other, force=True, progress=False)
    assert e.value.field == "--force" and "thesis.tex" in e.value.rule
    with pytest.raises(gearsweep.InputError):
        gearsweep.sweep(SMALL, backend="cpu", out=out, force=True, resume=True, progress=False)


def test_results_parquet_read_by_pyarrow_equals_the_csv(tmp_path):
    cli("sweep", SWEEPS / "quickstart.toml", "--backend", "cpu", "--format", "both",
        "--out", tmp_path / "run")
    t = pq.read_table(tmp_path / "run" / "results.parquet")
    csv = pd.read_csv(tmp_path / "run" / "results.csv")
    pd.testing.assert_frame_equal(t.to_pandas(), csv, check_exact=True, check_dtype=False)
    types = {f.name: str(f.type) for f in t.schema}
    assert types["point_id"] == "int64"
    assert types["period"] == "int64"
    assert types["converged"] == "bool"
    assert types["regime"] == "string"
    assert types["speed_ratio"] == "double"
    meta = json.loads(t.schema.metadata[b"gearsweep.columns"])
    assert {c["name"] for c in meta} == set(t.column_names)


def test_stiffness_and_simulate_match_the_cli_json():
    want = json.loads(cli("stiffness", SWEEPS / "pairs" / "gp1.toml", "--json").stdout)
    got = gearsweep.stiffness(SWEEPS / "pairs" / "gp1.toml")
    cycle = got.pop("cycle")
    assert got == want
    assert len(cycle["mesh_phase"]) == want["samples"]
    assert np.isclose(cycle["total_n_per_um"].mean(), want["mesh_stiffness_n_per_um"]["mean"])
    want = json.loads(cli("simulate", SWEEPS / "paper" / "fig06.toml", "--json").stdout)
    got = gearsweep.simulate(SWEEPS / "paper" / "fig06.toml")
    ts = got.pop("timeseries")
    assert got == want
    assert len(ts["dte_um"]) == len(ts["time_s"]) > 100
    assert set(ts["contact_state"]) <= {"contact", "separated", "back_contact"}


def test_sigint_leaves_a_resumable_directory(tmp_path):
    out = tmp_path / "run"
    # A sweep of a few seconds in many chunks.
    sets = {"sweep.chunk_lanes": 64, "integration.transient_mesh_cycles": 1500}
    script = textwrap.dedent(f"""
        import gearsweep
        gearsweep.sweep({str(SWEEPS / 'quickstart.toml')!r}, out={str(out)!r}, backend="cpu",
                        progress=False, overrides={sets!r})
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    manifest = out / "manifest.json"
    deadline = time.time() + 120
    while time.time() < deadline:
        if manifest.exists():
            try:
                if len(json.loads(manifest.read_text())["done"]) >= 2:
                    break
            except ValueError:
                pass  # being replaced
        assert p.poll() is None, p.stderr.read()
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    err = p.communicate(timeout=60)[1]
    assert p.returncode != 0, err
    assert "KeyboardInterrupt" in err and "resumable" in err, err
    m = json.loads(manifest.read_text())
    assert not m["complete"] and 2 <= len(m["done"]) < len(m["chunks"])
    assert not (out / "gearsweep.lock").exists()
    # Resume from Python: the same rows as an uninterrupted CLI run.
    got = gearsweep.sweep(SWEEPS / "quickstart.toml", out=out, backend="cpu", resume=True,
                          progress=False, overrides=sets)
    cli("sweep", SWEEPS / "quickstart.toml", "--backend", "cpu", "--out", tmp_path / "whole",
        *[a for k, v in sets.items() for a in ("--set", f"{k}={v}")])
    assert (out / "results.csv").read_bytes() == (tmp_path / "whole" / "results.csv").read_bytes()
    assert len(got) == 4608
    assert json.loads((out / "run.json").read_text())["chunks_reused"] >= 2


def test_devices_is_a_list():
    d = gearsweep.devices()
    assert isinstance(d, list)
    for a in d:
        assert {"name", "backend", "device_type"} <= set(a)


def test_stats_and_sensitivity_equal_the_cli_json(tmp_path):
    sampled = ROOT / "tests" / "fixtures" / "sweep" / "sampled.toml"
    out = tmp_path / "s"
    cli("sweep", sampled, "--backend", "cpu", "--out", out)
    want = json.loads(cli("stats", out, "--metric", "dynamic_factor", "--exceed", "2",
                          "--by", "speed_ratio", "--json").stdout)
    got = gearsweep.stats(out, "dynamic_factor", exceed=2.0, by="speed_ratio")
    assert got == want
    assert got["n"] == 18 and len(got["by"]) == 3
    with pytest.raises(gearsweep.InputError):
        gearsweep.stats(out, "regime")
    with pytest.raises(gearsweep.InputError):
        gearsweep.sensitivity(out, "dynamic_factor")
