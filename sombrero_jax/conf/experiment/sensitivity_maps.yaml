# @package _global_
# Closed-form payload maps over alpha_EPS x mu_s (MODEL.md section 8), both cases, from
#   paper:      the published table's masses (reproduces the published thresholds), and
#   trajectory: the published genomes integrated to convergence by this model.
# python -m sombrero_jax.run -m +experiment=sensitivity_maps   (4 jobs, ~1 min on 2 cores)
mode: sensitivity
hydra:
  sweep:
    dir: multirun/sensitivity_maps/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +case: direct,jga
      sensitivity.reference: paper,trajectory
