#!/usr/bin/env bash
# Every experiment of experiments/README.md, one after the other (~35 min on 2 CPU cores).
#   experiments/run_all.sh [hydra overrides passed to every experiment]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
for name in sensitivity_maps sweep_alpha_rsom sweep_rsom sweep_t_target sweep_alpha_mu_s; do
    OUT="" "$here/run_experiment.sh" "$name" "$@"
done
