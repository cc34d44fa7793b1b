# @package _global_
# Shared settings of the re-optimised sweeps (included by the sweep_* and thermal_limit experiments).
# Each job is a local CMA-ES search (evolution.strategy=cmaes, lambda 64, no restarts, 51,200
# evaluations) around its warm start: the nearest finished job of the multirun, else the case's
# best-known genome (sweep.origin=best: free_direct.json, 2,449 kg direct; portfolio_jga.json, 3,699 kg JGA),
# so that the job at the reference point starts from the best single run there (docs/sweeps.md).
defaults:
  - override /evolution/strategy: cmaes
mode: optimize
evolution:
  budget_evals: 51200
  cmaes:
    popsize: 64
    restarts: none
    # a warm start samples at sigma0 / 10 = 0.1 of the init box's half-width
    sigma0: 1.0
# hold the perihelion: fitness stage 1 passes only for |r_min - r_SOM| < 0.02 AU (with the
# published 0.25-0.70 AU window the payload term pulls r_min away from a swept r_SOM)
mission:
  r_min_tol_AU: 0.02
sweep:
  warm_start: sweep
  origin: best
# the 0.1 m0 thrust floor (and the 250 kg one) would forbid payloads below 1,519 kg / 250 kg:
# lowered so that low-alpha_EPS / high-mu_s points can carry small payloads (MODEL.md section 2)
cutoffs:
  m_min_frac: 0.0
  m_min_kg: 0.0
