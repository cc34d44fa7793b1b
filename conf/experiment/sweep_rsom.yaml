# @package _global_
# Re-optimised payload vs r_SOM at alpha_EPS = 200 W/kg, direct case, r_SOM = 0.25 ... 0.7 (7 jobs).
# python -m sombrero_jax.run -m +experiment=sweep_rsom
defaults:
  - _reoptimise
  - /case: direct
spacecraft:
  alpha_EPS: 200.0
# fitness stage 1 passes for r_min_lo < r_min < r_min_hi, which must bracket every r_SOM
mission:
  r_min_lo_AU: 0.2
  r_min_hi_AU: 0.8
hydra:
  sweep:
    dir: multirun/sweep_rsom/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      mission.r_SOM: 0.3,0.35,0.4,0.5,0.6,0.7,0.25
