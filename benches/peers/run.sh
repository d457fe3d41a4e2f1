#!/usr/bin/env bash
# The JAX peer against gearsweep's engines, in one run on this machine:
#   bash benches/peers/run.sh [LANES] [STEPS]
# Installs JAX (CPU) and numpy from the package registry into benches/peers/.venv (once),
# builds the release binary, exports the standard workload, then runs gearsweep's bench
# (f64, f32, lavapipe when present) and the peer, interleaved, and prints each throughput.
set -euo pipefail
cd "$(dirname "$0")/../.."
lanes="${1:-4096}"
steps="${2:-20000}"
venv=benches/peers/.venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --upgrade pip
  "$venv/bin/pip" install -q "jax[cpu]" numpy
fi
cargo build --release --locked -q
gs=target/release/gearsweep
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$gs" bench --lanes "$lanes" --steps "$steps" --export-workload "$work/workload"
lscpu | grep -E 'Model name|^CPU\(s\)' || true
for round in 1 2 3; do
  echo "== round $round"
  "$gs" bench --lanes "$lanes" --steps "$steps" | grep -E 'backend|throughput'
  "$gs" bench --lanes "$lanes" --steps "$steps" --f32 | grep -E 'backend|throughput'
  "$gs" bench --lanes "$lanes" --steps "$steps" --metrics core | grep -E 'backend|throughput' || true
  "$gs" bench --lanes "$lanes" --steps "$steps" --backend gpu 2>/dev/null | grep -E 'backend|throughput' || echo "gpu: no adapter"
  "$venv/bin/python" benches/peers/jax_peer.py "$work/workload" --repeat 5 | grep -E 'check|backend|throughput'
done
