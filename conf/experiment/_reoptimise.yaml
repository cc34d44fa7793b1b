# @package _global_
# Shared settings of the re-optimised sweeps (included by the sweep_* experiments).
mode: optimize
evolution:
  population_size: 256
  generations: 100
# each job starts from the nearest finished job of the same multirun, else the published genome
sweep:
  warm_start: sweep
# the 0.1 m0 thrust floor (and the 250 kg one) would forbid payloads below 1,519 kg / 250 kg:
# lowered so that low-alpha_EPS / high-mu_s points can carry small payloads (MODEL.md section 2)
cutoffs:
  m_min_frac: 0.0
  m_min_kg: 0.0
