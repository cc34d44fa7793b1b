# @package _global_
# JGA launch-window maps (mode=window): launch dates 2030-01-01 .. 2042-12-31 (more than one
# 11.86 yr Jupiter period) every 10 d, each date re-optimised (32 genomes x 300 generations per date, started from
# the sky=ideal cold-start genome); C3 = 0 and C3 free, each without and with the exit within 20 deg of the
# heliosphere's nose (255.8 deg): 4 maps of 475 dates.
#   python -m sombrero_jax.run -m +experiment=window_jga
# Cost, measured (docs/windows.md): 2.3 M evaluations and ~860 CPU-seconds per map, 14-16 min of wall
# time at one core's worth; the four maps are about an hour on 2 cores.
defaults:
  - /case: jga
mode: window
# the GA group's continuation, which these maps were made with (+case=jga chose the GA until
# 2026-12-17, commit 9339f19; mode=window takes the continuation and the launch hold from evolution.*)
evolution:
  continuation_fraction: 0.5
  launch_hold_fraction: 0.0
mission:
  sky: real
  launch_window: [2030-01-01, 2042-12-31]
  exit_cone_deg: 20.0
window:
  step_days: 10.0
  population: 32
  generations: 300
hydra:
  sweep:
    dir: multirun/window_jga/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      initial.c3: 0,null
      mission.exit_longitude_deg: null,255.8
