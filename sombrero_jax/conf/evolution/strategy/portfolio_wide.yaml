# @package evolution
# The portfolio of search/portfolio.py with twice the runs at half the lambda: 8 CMA-ES runs of
# lambda 32 from random means, the worse half dropped at 25 %, 50 % and 75 % of the budget
# (8 -> 4 -> 2 -> 1), the survivors' lambda regrown to keep 256 samples per generation. The
# default of +case=jga, where four runs of lambda 64 often all settle in a worse basin
# (docs/results.md 3b); as portfolio.yaml otherwise.
strategy: portfolio
budget_evals: 640000
continuation_fraction: 0.0
launch_hold_fraction: 0.3
cmaes:
  popsize: 32
portfolio:
  instances: 8
  halve_at: [0.25, 0.5, 0.75]
  regrow: true
