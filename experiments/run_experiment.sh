#!/usr/bin/env bash
# Run one experiment (conf/experiment/NAME.yaml) as a hydra multirun, then collect it.
#   experiments/run_experiment.sh NAME [more hydra overrides, e.g. hydra/launcher=joblib hydra.launcher.n_jobs=2]
# Environment: PYTHON (default: python), OUT (default: multirun/NAME/<date>_<time>).
set -euo pipefail
name=${1:?usage: $0 NAME [hydra overrides]}
shift
root=$(cd "$(dirname "$0")/.." && pwd)
py=${PYTHON:-python}
out=${OUT:-$root/multirun/$name/$(date +%Y-%m-%d_%H-%M-%S)}
cd "$root"
start=$(date +%s)
"$py" -m sombrero_jax.run -m +experiment="$name" hydra.sweep.dir="$out" "$@"
"$py" -m sombrero_jax.collect "$out"
echo "$name: $(( $(date +%s) - start )) s wall; sweep.csv and figures in $out"
