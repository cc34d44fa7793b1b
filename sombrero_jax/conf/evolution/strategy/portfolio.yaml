# @package evolution
# A portfolio of CMA-ES runs (search/portfolio.py), the default optimiser of +case=direct
# (docs/optimiser.md): evolution.portfolio.instances runs of lambda = evolution.cmaes.popsize from
# random means, one batch per generation, the worse half dropped at each share of the budget in
# evolution.portfolio.halve_at: 16 runs of lambda 16, halved at 20, 40, 60 and 80 % (16 -> 8 ->
# 4 -> 2 -> 1), which reached basin A on all ten held-out seeds 201-210 of the published setting,
# where 4 runs of lambda 64 missed it in two. Free C3 / launch angle are held at 0 for the first
# 10 % of the budget (30 % until 2026-12-25: over seeds 1-10 of the main command, on one host,
# 8 of 10 seeds then end on basin A's upper level instead of 5; docs/optimiser.md).
strategy: portfolio
budget_evals: 640000
continuation_fraction: 0.0
launch_hold_fraction: 0.1
cmaes:
  popsize: 16
portfolio:
  instances: 16
  halve_at: [0.2, 0.4, 0.6, 0.8]
  # the survivors' lambda grows at each halving (16 -> 32 -> ... -> 256) so that every generation
  # keeps 256 samples: a generation's wall time is set by its slowest trajectory, so fewer, equally
  # wide batches finish sooner (4 runs of lambda 64: 4 min 7 s instead of 6 min 26 s on 2 cores at
  # the same payloads, docs/optimiser.md)
  regrow: true
  # each run's covariance decomposed every few generations (purecma's lazy gap: every 9th at
  # lambda 16, every 4th at 32, 2nd at 64, every one at 128 and 256) instead of in every ask
  lazy_decomposition: true
