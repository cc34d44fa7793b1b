# @package _global_
# Direct-case launch-window maps with the exit within 20 deg of the heliosphere's nose (255.8 deg), C3 = 0 and free
# (mode=window): launch dates 2030-01-01 .. 2042-12-31 every 10 d, 32 genomes x 300
# generations per date from the sky=ideal cold-start direct genome. Without a flyby the exit direction is set by
# the launch date and the steering alone (the orbit's orientation follows Earth's longitude at launch), so the
# map shows the yearly launch season that points the escape asymptote at the nose.
#   python -m sombrero_jax.run -m +experiment=window_direct_nose
defaults:
  - /case: direct
mode: window
mission:
  sky: real
  launch_window: [2030-01-01, 2042-12-31]
  exit_longitude_deg: 255.8
  exit_cone_deg: 20.0
window:
  step_days: 10.0
  population: 32
  generations: 300
hydra:
  sweep:
    dir: multirun/window_direct_nose/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      initial.c3: 0,null
