# @package _global_
# The jobs of a multirun on this machine through hydra-joblib-launcher, one job per core at a
# time, each on one XLA CPU device (pip install "sombrero_jax[cluster]"; docs/cluster.md):
#   python -m sombrero_jax.run -m +case=direct seed=1,2,3,4 hydra/launcher=per_core
# hydra/launcher=joblib alone runs as many jobs at once (n_jobs -1: one per core) but gives each
# job one device per core, n_jobs x cores threads. Other splits, e.g. 2 jobs of 4 devices:
#   hydra.launcher.n_jobs=2 hydra.job.env_set.SOMBRERO_CPU_DEVICES=4
# A joblib worker runs several jobs in turn and keeps the device count of its first one.
defaults:
  - joblib@hydra.launcher
  - _self_
hydra:
  launcher:
    n_jobs: -1
  job:
    env_set:
      SOMBRERO_CPU_DEVICES: "1"
