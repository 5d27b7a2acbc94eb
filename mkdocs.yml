# The documentation site: `make docs` builds it strictly into site/ (a warning fails the build).
site_name: socialdrive
site_description: Socially-aware lane changes - yielding-intention inference and DQN-YI, reproduced and tested
docs_dir: docs
site_dir: site
strict: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: null
            show_submodules: true
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source

nav:
  - Home: index.md
  - Components:
      - The scenario: scenario.md
      - Target vehicles: tv-models.md
      - The batch backend: batch-backend.md
      - NGSIM US-101: ngsim.md
      - The intention model: intention-model.md
      - Agents: agents.md
      - Runs: runs.md
      - Case studies: case-studies.md
      - Tests: tests.md
  - Studies:
      - Table II: studies/table2.md
      - Value of information: studies/voi.md
      - The pre-registered experiment: studies/preregistered.md
      - The experiment on US-101: studies/us101.md
      - NGSIM calibration: studies/calibration.md
      - The intention model: studies/intention.md
  - Reference:
      - Command line: cli.md
      - The commands behind results/: results.md
      - API: api.md
