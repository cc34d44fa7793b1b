# @package evolution
# The portfolio of portfolio.yaml (its budget and regrow) with other runs and the launch hold of
# its measurements (30 %; the direct case's 10 % was measured on the direct case only):
# 8 CMA-ES runs of lambda 32 from random means, the worse half dropped at 25 %, 50 %
# and 75 % of the budget (8 -> 4 -> 2 -> 1), the survivors' lambda regrown to keep 256 samples per
# generation. The default of +case=jga, where four runs of lambda 64 often all settle in a worse
# basin (docs/optimiser.md).
defaults:
  - portfolio
  - _self_
launch_hold_fraction: 0.3
cmaes:
  popsize: 32
portfolio:
  instances: 8
  halve_at: [0.25, 0.5, 0.75]
  # a decomposition in every ask: the JGA case's results (docs/optimiser.md) were measured so;
  # portfolio.yaml's lazy decomposition is measured on the direct case only
  lazy_decomposition: false
