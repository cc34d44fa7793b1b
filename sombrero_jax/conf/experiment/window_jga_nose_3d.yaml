# @package _global_
# JGA launch-window map in 3D (mode=window, mission.dynamics=3d): launch dates 2035-01-01 ..
# 2040-12-31 every 10 d, C3 free, the exit within 20 deg (the 3D angle) of the heliosphere's nose
# (255.8 deg longitude, mission.exit_latitude_deg = +5.2 deg latitude); each date re-optimised
# (32 genomes x 300 generations per date) from the sky=ideal cold-start genome, which is planar:
# it is flown in 3D with zero out-of-plane steering, launch declination 0 and the B-plane angle 0
# (the planar counter-clockwise turn), and the declination, B-plane angle and out-of-plane
# steering evolve from there. One map (no sweep):
#   python -m sombrero_jax.run +experiment=window_jga_nose_3d
# Its planar twin (the same map in the ecliptic, for comparison):
#   python -m sombrero_jax.run +experiment=window_jga_nose_3d mission.dynamics=planar
defaults:
  - /case: jga
mode: window
# as window_jga: the GA group's continuation, no launch hold
evolution:
  continuation_fraction: 0.5
  launch_hold_fraction: 0.0
initial:
  c3: null
mission:
  dynamics: 3d
  sky: real
  launch_window: [2035-01-01, 2040-12-31]
  exit_longitude_deg: 255.8
  exit_cone_deg: 20.0
window:
  step_days: 10.0
  population: 32
  generations: 300
