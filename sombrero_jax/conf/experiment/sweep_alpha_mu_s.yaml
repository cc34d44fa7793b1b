# @package _global_
# Re-optimised payload on a 3 x 3 alpha_EPS x mu_s grid, direct case (9 jobs): compared by the
# collector with the closed-form map of the published trajectory.
# python -m sombrero_jax.run -m +experiment=sweep_alpha_mu_s
defaults:
  - _reoptimise
  - /case: direct
hydra:
  sweep:
    dir: multirun/sweep_alpha_mu_s/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      spacecraft.alpha_EPS: 200,150,100
      spacecraft.mu_s: 0.30,0.25,0.35
