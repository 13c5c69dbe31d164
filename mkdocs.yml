# The documentation site: `make docs` builds it into site/ (mkdocs build --strict), `make docs-serve`
# serves it on http://127.0.0.1:8001. Builds offline: no web fonts, no CDN scripts.
site_name: pathchase
site_description: Moving-target path planning with the paper's PSO–BA + LS + ODA method, as a library, a CLI and a REST service
copyright: Apache-2.0
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest
  palette:
    - scheme: default
      primary: indigo

hooks:
  - scripts/docs_hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 3
            separate_signature: true
            show_signature_annotations: true
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

exclude_docs: |
  notes/README.md

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Documents:
      - Scenario document: scenario.md
      - Result document: result.md
      - What a planner knows: knowledge.md
      - "Targets: routes, patrols, tracks": targets.md
  - Planners:
      - Overview: planners/index.md
      - pso-ba (the paper): planners/pso-ba.md
      - pso: planners/pso.md
      - ba: planners/ba.md
      - pure-pursuit: planners/pure-pursuit.md
      - apf: planners/apf.md
      - visibility: planners/visibility.md
      - ompl: planners/ompl.md
      - predictive: planners/predictive.md
      - predictive-pso-ba: planners/predictive-pso-ba.md
      - Writing a planner plugin: plugins.md
  - Using it:
      - Command line: cli.md
      - Importing your own map: import.md
      - Python library: python.md
      - Python client: client.md
      - REST API: rest-api.md
      - Sweeps: sweeps.md
      - Pictures: pictures.md
      - Viewer: viewer.md
      - Running the service: operations.md
      - Deployment (container): deployment.md
      - Service limits: service-limits.md
  - Benchmarks:
      - Running benchmarks: benchmarks.md
      - Results: results.md
      - Bench report: results/report.md
      - Performance: performance.md
  - Reference:
      - Python API: reference.md
      - Architecture: architecture.md
  - Contributing: contributing.md
  - Development notes:
      - Overview: notes/index.md
      - predictive, round by round: notes/predictive.md
      - The optimiser's budget: optimiser_budget.md
