# @package _global_
# Payload vs the solar arrays' temperature limit: T_max = 200 ... 500 degC in 25 degC steps,
# two-sided emission (eps_rear = eps_front = alpha_net = 0.9: r(400 degC) = 0.242 AU) and one-sided
# (eps_rear = 0: 0.342 AU), a hard limit (r_SOM = r(T_max), infeasible inside it) and tilted arrays (power held
# at P(r(T_max)) inside r(T_max), r_SOM = 0.3 AU), direct and JGA: 2 x 2 x 2 x 13 = 104 re-optimised jobs.
# python -m sombrero_jax.run -m +experiment=thermal_limit
#   (or experiments/run_experiment.sh thermal_limit; the collector writes thermal.csv, payload_vs_T_max.png)
# T_max starts at the paper's 400 degC and moves outward so that each job warm-starts from a near neighbour.
# A hard job ranks against a perihelion floor of r(T_max) + evolution.screen_r_margin_AU and is reported at
# solver.rtol against r(T_max) itself. One case and one limit (here the hard jobs of the direct half, 26 jobs):
#   experiments/run_experiment.sh thermal_limit +case=direct spacecraft.array.limit=hard
defaults:
  - _reoptimise
hydra:
  sweep:
    dir: multirun/thermal_limit/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +case: direct,jga
      spacecraft.array.limit: hard,tilt
      spacecraft.array.eps_rear: 0.9,0.0
      spacecraft.array.T_max_C: 400,425,450,475,500,375,350,325,300,275,250,225,200
