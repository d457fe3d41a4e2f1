#!/usr/bin/env python3
"""The gearsweep SDOF benchmark loop in JAX (jit + lax.fori_loop, f64), for comparison.

Reads the workload that `gearsweep bench --export-workload DIR` writes (the same GP1 kernel
table, lanes and schedule the Rust engines integrate) and integrates it with the same
equations, stepping and running metrics as `src/integrators/kernel.rs::advance`:

    q'' = a (f - sum_j kappa_j g(q + A cos 2 pi phi + e_j)) - b q',
    g(u) = max(u, 0) + min(u + delta, 0),

classical RK4 with h = 1/M, step k reading table nodes 2ph, 2ph+1, 2ph+2 (ph = k mod M); a
transient without observation, then a record window with the tooth force and contact state
observed after every step: x_d min/max/mean/RMS, the largest force, separated / back-flank step
counts and impacts. The lanes are the vector axis (one array op per stage over all lanes).

It first checks its results against the engine's own (`expected.csv`), then times `--repeat`
runs after one untimed compile run, and prints the median lane-steps/s.

    python benches/peers/jax_peer.py DIR [--repeat 5]
"""
import argparse
import csv
import json
import os
import time

os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=true")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

DRIVE, SEPARATED, BACK = 0, 1, 2


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def build(schedule, table):
    m = int(schedule["steps_per_mesh"])
    slots = int(schedule["slots"])
    h = float(schedule["h"])
    sixth = float(schedule["sixth"])
    half = h * 0.5
    kap = jnp.asarray(np.stack([table["k0"], table["k1"], table["k2"]], axis=1))
    gap = jnp.asarray(np.stack([table["e0"], table["e1"], table["e2"]], axis=1))
    cos = jnp.asarray(table["cos"])

    def force(q, n, p):
        base = q + p["ste"] * cos[n]
        f = jnp.zeros_like(q)
        for j in range(slots):
            u = base + gap[n, j]
            f = f + kap[n, j] * (jnp.maximum(u, 0.0) + jnp.minimum(u + p["d"], 0.0))
        return f

    def observe(q, n, p):
        base = q + p["ste"] * cos[n]
        f = jnp.zeros_like(q)
        drive = jnp.zeros(q.shape, bool)
        back = jnp.zeros(q.shape, bool)
        for j in range(slots):
            u = base + gap[n, j]
            f = f + kap[n, j] * (jnp.maximum(u, 0.0) + jnp.minimum(u + p["d"], 0.0))
            on = kap[n, j] > 0.0
            drive = drive | (on & (u > 0.0))
            back = back | (on & (u < -p["d"]))
        st = jnp.where(drive, DRIVE, jnp.where(back, BACK, SEPARATED))
        return f, st

    def accel(q, v, n, p):
        return p["a"] * (p["f"] - force(q, n, p)) - p["b"] * v

    def rk4(q, v, f1, ph, p):
        n1, n2 = 2 * ph + 1, 2 * ph + 2
        a1 = p["a"] * (p["f"] - f1) - p["b"] * v
        q2, v2 = q + half * v, v + half * a1
        a2 = accel(q2, v2, n1, p)
        q3, v3 = q + half * v2, v + half * a2
        a3 = accel(q3, v3, n1, p)
        q4, v4 = q + h * v3, v + h * a3
        a4 = accel(q4, v4, n2, p)
        return (
            q + sixth * (v + 2.0 * (v2 + v3) + v4),
            v + sixth * (a1 + 2.0 * (a2 + a3) + a4),
        )

    @jax.jit
    def transient(q, v, p, steps):
        def body(k, s):
            q, v = s
            ph = k % m
            return rk4(q, v, force(q, 2 * ph, p), ph, p)

        return jax.lax.fori_loop(0, steps, body, (q, v))

    @jax.jit
    def record(q, v, p, steps):
        f0, st0 = observe(q, 0, p)
        z = jnp.zeros_like(q)
        zi = jnp.zeros(q.shape, jnp.int64)
        init = (q, v, f0, st0, q, q, f0, z, z, zi, zi, zi)

        def body(k, s):
            q, v, f1, prev, mn, mx, mf, s1, s2, nsep, nback, nimp = s
            ph = k % m
            q, v = rk4(q, v, f1, ph, p)
            f, st = observe(q, 2 * ph + 2, p)
            x = q - shift
            return (
                q,
                v,
                f,
                st,
                jnp.minimum(mn, q),
                jnp.maximum(mx, q),
                jnp.maximum(mf, f),
                s1 + x,
                s2 + x * x,
                nsep + (st == SEPARATED),
                nback + (st == BACK),
                nimp + ((st != prev) & (st != SEPARATED)),
            )

        shift = q
        out = jax.lax.fori_loop(0, steps, body, init)
        return out, shift

    def run(lanes):
        p = {k: jnp.asarray(lanes[k]) for k in ("a", "b", "f", "d", "ste")}
        q, v = jnp.asarray(lanes["q0"]), jnp.asarray(lanes["v0"])
        tr = int(schedule["transient_mesh_cycles"]) * m
        rec = int(schedule["record_mesh_cycles"]) * m
        q, v = transient(q, v, p, tr)
        out, shift = record(q, v, p, rec)
        jax.block_until_ready(out)
        q, v, _, _, mn, mx, mf, s1, s2, nsep, nback, nimp = out
        mean = s1 / rec
        return {
            "min": np.asarray(mn),
            "max": np.asarray(mx),
            "max_force": np.asarray(mf),
            "mean": np.asarray(shift + mean),
            "rms": np.sqrt(np.maximum(np.asarray(s2 / rec - mean * mean), 0.0)),
            "n_separated": np.asarray(nsep),
            "n_back": np.asarray(nback),
            "n_impacts": np.asarray(nimp),
        }, tr + rec

    return run


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="the directory `gearsweep bench --export-workload` wrote")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with open(os.path.join(args.dir, "schedule.json")) as f:
        schedule = json.load(f)
    table = read_csv(os.path.join(args.dir, "table.csv"))
    lanes = read_csv(os.path.join(args.dir, "lanes.csv"))
    expected = read_csv(os.path.join(args.dir, "expected.csv"))
    run = build(schedule, table)

    got, steps = run(lanes)  # compiles, and the check
    pp = expected["max"] - expected["min"]
    scale = np.maximum(pp, 1e-9)
    worst = max(
        float(np.max(np.abs(got[k] - expected[k]) / scale)) for k in ("min", "max", "mean", "rms")
    )
    agree = np.all(
        [np.abs(got[k] - expected[k]) <= 1e-6 * scale for k in ("min", "max", "mean", "rms")],
        axis=0,
    ) & np.all([got[k] == expected[k] for k in ("n_separated", "n_back")], axis=0)
    print(
        f"check against gearsweep's f64 engine: {int(agree.sum())}/{agree.size} lanes within "
        f"1e-6 of the peak-to-peak with equal contact counts; worst relative difference {worst:.2e}"
    )
    if agree.mean() < 0.95:
        raise SystemExit("the peer does not integrate the same loop: fewer than 95 % of lanes agree")

    times = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        run(lanes)
        times.append(time.perf_counter() - t)
    times.sort()
    med = times[len(times) // 2]
    n = lanes["a"].size
    print(
        f"backend: jax {jax.__version__} ({jax.devices()[0].platform}, f64, jit + fori_loop)\n"
        f"lanes: {n}  steps/lane: {steps}  runs: {len(times)}\n"
        f"median wall: {med:.4f} s  (min {times[0]:.4f}, max {times[-1]:.4f})\n"
        f"throughput: {n * steps / med:.3e} lane-steps/s"
    )


if __name__ == "__main__":
    main()
