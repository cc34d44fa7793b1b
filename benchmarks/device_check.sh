#!/usr/bin/env bash
# The evaluator on the device JAX finds, in under 8 minutes, with no network: one JSON file.
#
#   bash benchmarks/device_check.sh [JSON_PATH] [device_check.py options]
#
# JSON_PATH defaults to $OUT/device_check.json ($OUT: the folder that comes back from a device
# machine), else ./device_check.json. Made for a one-GPU node with this checkout and a virtual
# environment holding jax[cuda12] (pip install -e ".[cuda]"): it uses $PYTHON, else the active
# one, else .venv/ here, else python3. On a CPU the same script runs at small sizes, e.g.
#
#   bash benchmarks/device_check.sh check.json --sizes 64,256 --budget 2560
#
# What it measures and writes: benchmarks/device_check.py's docstring (devices, versions,
# throughput at N = 4096 ... 262144 under solver.lanes=auto, one main-command run).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"

out="${OUT:-.}/device_check.json"
if [[ $# -gt 0 && "$1" != -* ]]; then
    out="$1"
    shift
fi
[[ "$out" == /* ]] || out="$PWD/$out"  # relative to where it was called from

if [[ -n "${PYTHON:-}" ]]; then
    python="$PYTHON"
elif [[ -n "${VIRTUAL_ENV:-}" ]]; then
    python="python"
elif [[ -x "$root/.venv/bin/python" ]]; then
    python="$root/.venv/bin/python"
else
    python="python3"
fi

cd "$root"
# the driver ends its stages by --deadline-s (450 s); this is the backstop for a hung child
# (timeout signals the whole process group, the children included)
exec timeout --kill-after=10 475 "$python" "$here/device_check.py" --out "$out" "$@"
