# @package _global_
# Re-optimised 3 x 3 sweep, direct case: alpha_EPS x r_SOM (9 jobs).
# python -m sombrero_jax.run -m +experiment=sweep_alpha_rsom
# Values start at the published point so that each job warm-starts from a near neighbour.
defaults:
  - _reoptimise
  - /case: direct
hydra:
  sweep:
    dir: multirun/sweep_alpha_rsom/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      spacecraft.alpha_EPS: 200,150,100
      mission.r_SOM: 0.3,0.4,0.5
