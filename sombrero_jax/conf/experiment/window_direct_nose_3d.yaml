# @package _global_
# Direct-case launch-window map in 3D (mode=window, mission.dynamics=3d): launch dates 2030-01-01
# .. 2032-12-31 every 10 d, C3 free, the exit within 20 deg (the 3D angle) of the heliosphere's
# nose (255.8 deg longitude, mission.exit_latitude_deg = +5.2 deg latitude); each date
# re-optimised (32 genomes x 300 generations per date) from the sky=ideal cold-start direct
# genome, which is planar: it is flown in 3D with zero out-of-plane steering and launch
# declination 0, and the declination and out-of-plane steering evolve from there. Without a
# flyby the exit direction is set by the launch date and the steering alone; in 3D the
# launch declination and the out-of-plane thrust can also lift the asymptote towards the nose's
# +5.2 deg latitude. One map (no sweep):
#   python -m sombrero_jax.run +experiment=window_direct_nose_3d
# Its planar twin (the same map in the ecliptic, for comparison):
#   python -m sombrero_jax.run +experiment=window_direct_nose_3d mission.dynamics=planar
defaults:
  - /case: direct
mode: window
initial:
  c3: null
mission:
  dynamics: 3d
  sky: real
  launch_window: [2030-01-01, 2032-12-31]
  exit_longitude_deg: 255.8
  exit_cone_deg: 20.0
window:
  step_days: 10.0
  population: 32
  generations: 300
