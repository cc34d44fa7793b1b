# @package _global_
# SLURM job arrays through hydra-submitit-launcher (pip install "sombrero_jax[cluster]"): one
# array task per job of a multirun, at most array_parallelism running at once (docs/cluster.md).
#   python -m sombrero_jax.run -m +case=direct spacecraft.alpha_EPS=100,150,200 \
#     hydra/launcher=slurm hydra.launcher.partition=PARTITION hydra.launcher.account=ACCOUNT
# Any sbatch option of submitit_slurm can be set the same way (hydra.launcher.qos=...,
# hydra.launcher.constraint=..., hydra.launcher.setup='[". ~/venv/bin/activate"]',
# +hydra.launcher.additional_parameters.mail-type=END); `--cfg all -p hydra.launcher` lists them.
defaults:
  - submitit_slurm@hydra.launcher
  - _self_
hydra:
  launcher:
    # minutes per job: a mode=optimize job at the default budget takes 5-10 min on 2 cores, a
    # mode=window chunk its share of the map (~2 CPU-s per date at 32 x 300); SLURM kills a job
    # at its limit (resume=RUN_DIR continues it)
    timeout_min: 240
    cpus_per_task: 4
    mem_gb: 8
    array_parallelism: 64
  job:
    env_set:
      # one XLA CPU device per core of the task (app/host.py), also where SLURM does not bind
      # the task to its cores
      SOMBRERO_CPU_DEVICES: ${hydra.launcher.cpus_per_task}
