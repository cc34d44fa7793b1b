case: direct
mode: optimize
genome: null
seed: 3
spacecraft:
  alpha_EPS: 200.0
  mu_s: 0.3
  kappa: 1.5
  isp: 6000.0
  eta: 0.75
  p_cap: null
  array:
    T_max_C: null
    alpha_net: 0.9
    eps_front: 0.9
    eps_rear: 0.9
    limit: hard
launcher:
  m0_max: 15189.0
  gamma: 0.02165
mission:
  r_SOM: 0.3
  r_SOM_from_T: true
  t_thrust: 141912000.0
  t_target_yr: 25.0
  r_target_AU: 200.0
  flyby: false
  r_jupiter_AU: 5.2
  r_sundive_AU: 0.15
  flyby_rp_RJ: 1.34
  r_min_lo_AU: null
  r_min_hi_AU: null
  r_min_tol_AU: null
  sky: ideal
  launch_window: null
  flyby_rp_min_RJ: 1.34
  flyby_rp_max_RJ: 50.0
  r_soi_AU: 0.32
  t_encounter_max_yr: 10.0
  exit_longitude_deg: null
  exit_cone_deg: 30.0
  dynamics: planar
  launch_dec_max_deg: 30.0
  flyby_bplane_min_deg: -180.0
  flyby_bplane_max_deg: 180.0
  exit_latitude_deg: 5.2
cutoffs:
  r_max_AU: 5.2
  m_min_kg: 250.0
  m_min_frac: 0.1
  p_min_frac: 0.01
initial:
  c3: null
  launch_angle: null
  mu_pp: null
  launch_date: null
  flyby_rp_RJ: null
  flyby_side: null
  launch_dec_deg: null
  dla_max_deg: null
  flyby_bplane_deg: null
controller:
  hidden_width: 20
  n_hidden_layers: 0
  inputs: published
solver:
  rtol: 1.0e-09
  atol: 1.0e-09
  max_steps: 20000
  n_save: 512
  dense_points: 4000
  fast: true
  lanes: auto
  devices: 0
  bucket: auto
resume: null
checkpoint_every: 10
evolution:
  strategy: portfolio
  population_size: 512
  generations: 5000
  budget_evals: 640000
  launch_hold_fraction: 0.3
  islands:
    n_islands: 4
    migrate_every: 50
    migrants: 1
  cmaes:
    popsize: 16
    sigma0: 0.5
    restarts: ipop
    separable: false
    max_popsize: 4096
    stall_generations: 300
    stall_tol: 0.0001
    penalty_weight: 0.01
    min_generations: 50
    init_mean: centre
  portfolio:
    instances: 16
    halve_at:
    - 0.2
    - 0.4
    - 0.6
    - 0.8
    regrow: true
    lazy_decomposition: true
  memetic:
    every_evals: 0
    top_k: 1
    steps: 10
    step_cost_evals: 500
  p_m: 0.1
  sigma_m: 0.1
  exploit_p_m: 0.05
  exploit_sigma_m: 0.05
  explore_fraction: 0.5
  reinit_failed: true
  ranking: shaped
  time_bonus_kg_per_yr: 2.0
  continuation_fraction: 0.0
  continuation_steps: 20
  screen_rtol: 1.0e-07
  screen_atol: 1.0e-07
  screen_t_margin_yr: 0.01
  screen_r_margin_AU: 0.001
  progress: true
  report: true
init:
  genome: null
  copy_fraction: 0.5
  jitter_sigma: 0.05
refine:
  steps: 100
  learning_rate: 0.0001
  n_starts: 4
  top_k: 0
  optimizer: lbfgs
  objective: payload
  perturb_sigma: 0.001
  penalty_weight: 100.0
  t_margin_yr: 0.005
  r_min_margin_AU: 0.001
  r_min_lo_AU: null
  r_min_hi_AU: null
  throttle_width: 0.001
  cutoff_width: 0.0001
  free_launch: false
  free_mu_pp: true
  rtol: null
  atol: null
  checkpoints: 1024
  progress_every: 10
sensitivity:
  alpha_min: 50.0
  alpha_max: 300.0
  n_alpha: 101
  mu_s_min: 0.15
  mu_s_max: 0.45
  n_mu_s: 61
  reference: trajectory
  threshold_mu_s: 0.3
  thresholds_kg:
  - 100.0
  - 1000.0
  isoline_step_kg: 1000.0
sweep:
  warm_start: null
  origin: published
  scale_alpha_EPS: 50.0
  scale_mu_s: 0.05
  scale_r_SOM: 0.05
  scale_t_target_yr: 5.0
window:
  step_days: 10.0
  population: 32
  generations: 300
  warm_from_neighbours: true
  migrate_every: 10
  start_genome: cold
  ideal_payload_kg: null
  ideal_genome: cold
  chunks: 1
  chunk: 0
  chunk_halo: 0
pareto:
  objectives:
  - payload_kg
  - t_200AU_yr
  algorithm: nsga2
  population_size: 256
  budget_evals: 1280000
  t_range_yr:
  - 15.0
  - 40.0
  seed_genomes:
  - best
  seed_fraction: 0.25
  seed_jitter: 0.05
  bound: 8.0
  crossover_eta: 15.0
  mutation: ga
  p_m: 0.1
  sigma_m: 0.2
  sigma_m_final: 0.05
  mutation_eta: 20.0
  reference_point: null
  progress: true
  index: null
