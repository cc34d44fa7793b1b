# @package evolution
# A portfolio of CMA-ES runs (search/portfolio.py), the default optimiser of +case=direct (10 of 10
# seeds of the main command at >= 2,150 kg, docs/optimiser.md): evolution.portfolio.instances runs of
# lambda = evolution.cmaes.popsize from random means, one batch per generation, the worse half
# dropped at each share of the budget in evolution.portfolio.halve_at. Free C3 / launch angle are
# held at 0 for the first 30 % of the budget, as for cmaes.
strategy: portfolio
budget_evals: 640000
continuation_fraction: 0.0
launch_hold_fraction: 0.3
cmaes:
  popsize: 64
portfolio:
  instances: 4
  halve_at: [0.5, 0.75]
  # the survivors' lambda grows at each halving (64 -> 128 -> 256) so that every generation keeps
  # 256 samples: a generation's wall time is set by its slowest trajectory, so the main command
  # takes 4 min 7 s instead of 6 min 26 s on 2 cores at the same payloads (docs/optimiser.md)
  regrow: true
