# @package _global_
# Re-optimised payload vs r_SOM at alpha_EPS = 200 W/kg, direct case, r_SOM = 0.25 ... 0.7 (7 jobs).
# python -m sombrero_jax.run -m +experiment=sweep_rsom
defaults:
  - _reoptimise
  - /case: direct
spacecraft:
  alpha_EPS: 200.0
hydra:
  sweep:
    dir: multirun/sweep_rsom/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      mission.r_SOM: 0.3,0.35,0.4,0.5,0.6,0.7,0.25
