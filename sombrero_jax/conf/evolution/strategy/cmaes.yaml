# @package evolution
# CMA-ES (evosax) with IPOP restarts: the default optimiser before the portfolio
# (benchmarks/optimisers.py, docs/optimiser.md). The budget is in evaluations; the
# continuation of fixed launch genes is off (CMA-ES does not need it); free C3 / launch angle are
# held at 0 for the first 30 % of the budget.
strategy: cmaes
budget_evals: 640000
continuation_fraction: 0.0
launch_hold_fraction: 0.3
