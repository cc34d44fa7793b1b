# @package _global_
# Shared settings of the re-optimised sweeps (included by the sweep_* and thermal_limit experiments).
defaults:
  - override /evolution/strategy: ga
mode: optimize
evolution:
  population_size: 512
  generations: 200
# hold the perihelion: fitness stage 1 passes only for |r_min - r_SOM| < 0.02 AU (with the
# published 0.25-0.70 AU window the payload term pulls r_min away from a swept r_SOM)
mission:
  r_min_tol_AU: 0.02
# each job starts from the nearest finished job of the same multirun, else the published genome
sweep:
  warm_start: sweep
# the 0.1 m0 thrust floor (and the 250 kg one) would forbid payloads below 1,519 kg / 250 kg:
# lowered so that low-alpha_EPS / high-mu_s points can carry small payloads (MODEL.md section 2)
cutoffs:
  m_min_frac: 0.0
  m_min_kg: 0.0
