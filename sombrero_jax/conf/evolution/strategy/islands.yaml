# @package evolution
# The published GA on 4 islands of 128 (ring migration every 50 generations), the GA's budget.
strategy: islands
population_size: 512
generations: 5000
budget_evals: 0
continuation_fraction: 0.5
launch_hold_fraction: 0.0
