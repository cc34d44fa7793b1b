# @package _global_
# Cold starts under the published model settings (C3 = 0, launch angle = 0; mu_pp evolved), seeds 1-3,
# at the default strategy and budget (direct: portfolio, jga: portfolio_wide, 640,000 evaluations each;
# continuation and the shaped ranking as by default).
#   python -m sombrero_jax.run -m +case=direct +experiment=cold_published
#   python -m sombrero_jax.collect multirun/cold_published/direct_<time>    (median / best over the seeds)
# One process per case side by side uses both cores (SOMBRERO_CPU_DEVICES=1 for each).
mode: optimize
initial:
  c3: 0.0
  launch_angle: 0.0
hydra:
  sweep:
    dir: multirun/cold_published/${oc.select:case,nocase}_${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      seed: 1,2,3
