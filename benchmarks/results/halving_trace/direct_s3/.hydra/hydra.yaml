hydra:
  run:
    dir: /work/main/benchmarks/results/halving_trace/direct_s3
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}_${oc.select:case,nocase}
    subdir: ${hydra.job.num}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: sombrero_jax
    header: "${hydra.help.app_name}: a JAX-vectorised batch optimiser for solar-electric\
      \ trajectories to 200 AU.\nEvolutionary neurocontrol of a solar-electric spacecraft\
      \ that dives to a solar Oberth manoeuvre\nat r_SOM, thrusts for 4.5 yr, then\
      \ coasts to 200 AU; whole populations are integrated at once.\n\nUsage: python\
      \ -m sombrero_jax.run +case=CASE [mode=MODE] [key=value ...]\n       python\
      \ -m sombrero_jax.run -m +case=CASE key=v1,v2 ...   (multirun sweep)"
    footer: 'Every field above can be overridden as key=value (e.g. spacecraft.alpha_EPS=150
      mission.r_SOM=0.4);

      invalid values stop before any compile with the field, the value and the allowed
      range.

      `python -m sombrero_jax.run +case=jga mode=simulate --help` shows the config
      composed with those overrides.

      Outputs go to outputs/DATE/TIME_CASE_MODE/ (multirun: multirun/DATE/TIME_CASE/N/).

      Powered by Hydra (https://hydra.cc); use --hydra-help for hydra''s own options.'
    template: "${hydra.help.header}\n\n== Modes (mode=...) ==\n  simulate     hot-start\
      \ a genome (the case's published one, or genome=PATH) and print the\n      \
      \         results table next to the paper's; writes summary.json, trajectory.csv\
      \ and plots\n  optimize     (default) a strategy (evolution/strategy=portfolio|portfolio_wide|cmaes|ga|islands;\n\
      \               default portfolio, for +case=jga portfolio_wide) at its evaluation\
      \ budget, checkpoints and\n               resume=RUN_DIR; writes best_genome.json\
      \ and the report\n  sensitivity  closed-form payload maps over alpha_EPS x mu_s\
      \ of a reference trajectory, with the\n               alpha_EPS thresholds of\
      \ given payloads\n  refine       gradient refinement (optax L-BFGS / Adam) of\
      \ a genome (published, or genome=PATH);\n               writes refined_genome.json\n\
      \  window       payload vs launch date over mission.launch_window (mission.sky=real),\
      \ every\n               date re-optimised in one batched island GA; writes window.csv\
      \ and plots\n  pareto       Pareto front of payload vs time to 200 AU (pareto.objectives;\
      \ pymoo NSGA-II /\n               SMS-EMOA / NSGA-III), checkpoints and resume=RUN_DIR;\
      \ writes pareto.csv, pareto.png\n\n== Cases (+case=..., required) ==\n  direct\
      \       direct solar-Oberth trajectory to 200 AU\n  jga          as direct,\
      \ with a Jupiter gravity assist at the 5.2 AU crossing\n\n== Main commands ==\n\
      \  python -m sombrero_jax.run +case=direct                     optimise from\
      \ a cold start (CMA-ES)\n  python -m sombrero_jax.run +case=direct evolution/strategy=ga\
      \   the same with the published GA\n  python -m sombrero_jax.run +case=jga mode=simulate\
      \          results table of the published JGA genome\n  python -m sombrero_jax.run\
      \ +case=direct mode=simulate genome=PATH   any genome file (e.g. best_genome.json)\n\
      \  python -m sombrero_jax.run +case=direct resume=RUN_DIR      continue an interrupted\
      \ optimisation\n  python -m sombrero_jax.run +case=direct mode=refine genome=PATH\
      \     gradient refinement of a genome\n  python -m sombrero_jax.run +case=jga\
      \ mode=sensitivity       payload map and alpha_EPS thresholds\n  python -m sombrero_jax.run\
      \ +case=direct mode=pareto         payload vs flight-time front (15-40 yr)\n\
      \  python -m sombrero_jax.run -m +case=direct spacecraft.alpha_EPS=150,200 mission.r_SOM=0.3,0.4\n\
      \                                                              re-optimised\
      \ multirun sweep\n  python -m sombrero_jax.run -m +experiment=sweep_alpha_mu_s\
      \  a prepared sweep (see experiment below)\n  python -m sombrero_jax.collect\
      \ MULTIRUN_DIR                 one CSV + plots of a finished sweep\n\n== Config\
      \ groups ==\n$APP_CONFIG_GROUPS\n== Config (composed with the overrides given\
      \ before --help) ==\n$CONFIG\n${hydra.help.footer}"
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: RUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.run.dir=/work/main/benchmarks/results/halving_trace/direct_s3
    - hydra.mode=RUN
    task:
    - +case=direct
    - seed=3
  job:
    name: cli
    chdir: false
    override_dirname: +case=direct,seed=3
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/sombrero_jax/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /work/main/benchmarks/results/halving_trace/direct_s3
    choices:
      case: direct
      evolution/strategy: portfolio
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: sombrero
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
