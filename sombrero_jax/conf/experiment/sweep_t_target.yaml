# @package _global_
# Payload / flight-time trade-off: re-optimised best payload vs t_target_yr = 15 ... 35 yr,
# direct and JGA (10 jobs).
# python -m sombrero_jax.run -m +experiment=sweep_t_target
defaults:
  - _reoptimise
hydra:
  sweep:
    dir: multirun/sweep_t_target/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +case: direct,jga
      mission.t_target_yr: 25,20,15,30,35
