site_name: deconflict
site_description: >-
  Integrated conflict management for Urban Air Mobility: strategic DCB, tactical speed
  advisories, exact fast simulation and safety metrics.
docs_dir: docs
strict: true
validation:
  links:
    anchors: warn
    unrecognized_links: warn

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
    - search.highlight

# docs/hooks.py renders the option tables from the typer app and the result tables from
# docs/data/ at build time, so no number or option in the site is typed by hand.
hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_if_no_docstring: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details

exclude_docs: |
  data/
  hooks.py
  tutorial.py

not_in_nav: |
  /learning-curves/

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Commands:
      - Overview and exit codes: commands/index.md
      - simulate and run: commands/simulate.md
      - plan: commands/plan.md
      - eta-model: commands/eta-model.md
      - demand: commands/demand.md
      - scenario: commands/scenario.md
      - train: commands/train.md
      - experiment: commands/experiment.md
      - reproduce: commands/reproduce.md
      - replay and plot: commands/replay-plot.md
      - bluesky: commands/bluesky.md
  - File formats: formats.md
  - Tutorial: tutorial.md
  - Experiments and results: experiments.md
  - Performance: performance.md
  - Architecture: architecture.md
  - API reference:
      - airspace: api/airspace.md
      - demand: api/demand.md
      - sim: api/sim.md
      - strategic: api/strategic.md
      - tactical: api/tactical.md
      - metrics: api/metrics.md
      - rl: api/rl.md
      - experiments: api/experiments.md
      - plots: api/plots.md
      - bluesky: api/bluesky.md
      - units, errors, methods: api/base.md
