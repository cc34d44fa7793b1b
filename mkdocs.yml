# The documentation site: `pip install -e ".[docs]"`, then `mkdocs build --strict` (into site/)
# or `mkdocs serve`. tests/test_docs.py builds it strictly.
site_name: sombrero_jax
site_description: >-
  JAX-vectorised optimiser of solar-electric solar-Oberth trajectories to 200 AU: the manual's
  companion report, organised by question.
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false  # system fonts: the site needs nothing from the network
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo

nav:
  - Overview: index.md
  - Results:
      - Reproduction and validation: reproduction.md
      - Optimiser benchmark: optimiser.md
      - Gradient refinement: refinement.md
      - Sensitivity and sweeps: sweeps.md
      - Thermal limit: thermal.md
      - The real sky: real-sky.md
      - Launch windows: windows.md
      - Flying it in 3D: dynamics-3d.md
      - Pareto fronts: pareto.md
      - Performance: performance.md
  - Using it:
      - Configuration: configuration.md
      - Experiments: experiments.md
      - Parallel runs and clusters: cluster.md
      - Trajectory export: export.md
      - Python API: api.md
  - Developing:
      - Code layout and extending: development.md
      - Config validation design: design/config-validation.md
      - 3D dynamics design: design/dynamics-3d.md
  - Changelog: changelog.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:  # docs/experiments.md and docs/changelog.md include the repo's files
      base_path: [!relative $config_dir]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 3
