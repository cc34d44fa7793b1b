#!/usr/bin/env bash
# The experiments marked for run_all.sh in experiments/README.md, one after the other (the four sweeps took 565 s
# together on 2 CPU cores with the GA sweeps of 2026-12-13 and 1,389-1,921 s each on one shared core with
# today's local CMA-ES per job, docs/sweeps.md; the sensitivity maps take seconds).
#   experiments/run_all.sh [hydra overrides passed to every experiment]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
for name in sensitivity_maps sweep_alpha_rsom sweep_rsom sweep_t_target sweep_alpha_mu_s; do
    OUT="" "$here/run_experiment.sh" "$name" "$@"
done
