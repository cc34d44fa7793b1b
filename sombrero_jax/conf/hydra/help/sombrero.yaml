# `python -m sombrero_jax.run --help` (selected by `override hydra/help: sombrero` in config.yaml).
# `template` is a python string.Template: $APP_CONFIG_GROUPS and $CONFIG are filled in by hydra,
# so the text must hold no other dollar sign; ${...} are OmegaConf interpolations.
app_name: sombrero_jax

header: |-
  ${hydra.help.app_name}: a JAX-vectorised batch optimiser for solar-electric trajectories to 200 AU.
  Evolutionary neurocontrol of a solar-electric spacecraft that dives to a solar Oberth manoeuvre
  at r_SOM, thrusts for 4.5 yr, then coasts to 200 AU; whole populations are integrated at once.

  Usage: python -m sombrero_jax.run +case=CASE [mode=MODE] [key=value ...]
         python -m sombrero_jax.run -m +case=CASE key=v1,v2 ...   (multirun sweep)

footer: |-
  Every field above can be overridden as key=value (e.g. spacecraft.alpha_EPS=150 mission.r_SOM=0.4);
  invalid values stop before any compile with the field, the value and the allowed range.
  `python -m sombrero_jax.run +case=jga mode=simulate --help` shows the config composed with those overrides.
  Outputs go to outputs/DATE/TIME_CASE_MODE/ (multirun: multirun/DATE/TIME_CASE/N/).
  Powered by Hydra (https://hydra.cc); use --hydra-help for hydra's own options.

template: |-
  ${hydra.help.header}

  == Modes (mode=...) ==
    simulate     hot-start a genome (the case's published one, or genome=PATH) and print the
                 results table next to the paper's; writes summary.json, trajectory.csv and plots
    optimize     (default) a strategy (evolution/strategy=portfolio|portfolio_wide|cmaes|ga|islands;
                 default portfolio, for +case=jga portfolio_wide) at its evaluation budget, checkpoints and
                 resume=RUN_DIR; writes best_genome.json and the report
    sensitivity  closed-form payload maps over alpha_EPS x mu_s of a reference trajectory, with the
                 alpha_EPS thresholds of given payloads
    refine       gradient refinement (optax L-BFGS / Adam) of a genome (published, or genome=PATH);
                 writes refined_genome.json
    window       payload vs launch date over mission.launch_window (mission.sky=real), every
                 date re-optimised in one batched island GA; writes window.csv and plots
    pareto       Pareto front of payload vs time to 200 AU (pareto.objectives; pymoo NSGA-II /
                 SMS-EMOA / NSGA-III), checkpoints and resume=RUN_DIR; writes pareto.csv, pareto.png

  == Cases (+case=..., required) ==
    direct       direct solar-Oberth trajectory to 200 AU
    jga          as direct, with a Jupiter gravity assist at the 5.2 AU crossing

  == Main commands ==
    python -m sombrero_jax.run +case=direct                     optimise from a cold start (CMA-ES)
    python -m sombrero_jax.run +case=direct evolution/strategy=ga   the same with the published GA
    python -m sombrero_jax.run +case=jga mode=simulate          results table of the published JGA genome
    python -m sombrero_jax.run +case=direct mode=simulate genome=PATH   any genome file (e.g. best_genome.json)
    python -m sombrero_jax.run +case=direct resume=RUN_DIR      continue an interrupted optimisation
    python -m sombrero_jax.run +case=direct mode=refine genome=PATH     gradient refinement of a genome
    python -m sombrero_jax.run +case=jga mode=sensitivity       payload map and alpha_EPS thresholds
    python -m sombrero_jax.run +case=direct mode=pareto         payload vs flight-time front (15-40 yr)
    python -m sombrero_jax.run -m +case=direct spacecraft.alpha_EPS=150,200 mission.r_SOM=0.3,0.4
                                                                re-optimised multirun sweep
    python -m sombrero_jax.run -m +experiment=sweep_alpha_mu_s  a prepared sweep (see experiment below)
    python -m sombrero_jax.collect MULTIRUN_DIR                 one CSV + plots of a finished sweep

  == Config groups ==
  $APP_CONFIG_GROUPS
  == Config (composed with the overrides given before --help) ==
  $CONFIG
  ${hydra.help.footer}
