# @package evolution
# The published GA (MODEL.md section 7) with this project's continuation and shaped ranking, at the
# budget it was run with before the strategies came: 512 x 5000 (1.28 M evaluations).
strategy: ga
population_size: 512
generations: 5000
budget_evals: 0
continuation_fraction: 0.5
launch_hold_fraction: 0.0
