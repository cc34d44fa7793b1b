# @package _global_
# JGA case: as direct, plus an analytic Jupiter gravity assist at the 5.2 AU crossing. Its optimiser
# is the wide portfolio (8 CMA-ES runs of lambda 32, conf/evolution/strategy/portfolio_wide.yaml):
# in the published setting it reached >= 3,500 kg where the GA and the 4-run portfolio did not
# (docs/optimiser.md).
defaults:
  - override /evolution/strategy: portfolio_wide
case: jga
mission:
  flyby: true
