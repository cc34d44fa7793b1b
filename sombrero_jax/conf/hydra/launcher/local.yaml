# @package _global_
# The jobs of a multirun as local processes through hydra-submitit-launcher (submitit_local;
# pip install "sombrero_jax[cluster]"), e.g. the chunks of a window map (docs/cluster.md):
#   python -m sombrero_jax.run -m +experiment=window_jga initial.c3=0 \
#     mission.exit_longitude_deg=null window.chunks=2 'window.chunk=range(2)' hydra/launcher=local
# submitit_local starts every job at once (it has no queue: cpus_per_task is not used), so each
# job gets one XLA CPU device; with fewer jobs than cores give each more:
#   hydra.job.env_set.SOMBRERO_CPU_DEVICES=2
defaults:
  - submitit_local@hydra.launcher
  - _self_
hydra:
  launcher:
    # minutes before submitit kills a job (the plugin's default, 60, is shorter than a map)
    timeout_min: 1440
  job:
    env_set:
      SOMBRERO_CPU_DEVICES: "1"
