# Primary config of sombrero_jax. Pick a case with +case=direct or +case=jga.
# Every field is typed by the structured schema in sombrero_jax/app/schema.py.
defaults:
  - sombrero_schema
  - evolution/strategy: portfolio  # portfolio | portfolio_wide | cmaes | ga | islands (conf/evolution/strategy/)
  - _self_
  - override hydra/help: sombrero  # `--help`: conf/hydra/help/sombrero.yaml

mode: optimize
seed: 0
genome: null  # null = the case's published genome in conf/genomes/

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${oc.select:case,nocase}_${mode}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}_${oc.select:case,nocase}
    subdir: ${hydra.job.num}
