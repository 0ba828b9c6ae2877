site_name: allocbench
site_description: Benchmark multi-UAV task-allocation heuristics against proven optima
repo_url: https://example.invalid/allocbench
edit_uri: ""
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
hooks:
  - docs/hooks.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  links:
    not_found: warn
    anchors: info
    absolute_links: info
    unrecognized_links: info
nav:
  - Home: index.md
  - Tutorials:
      - A first sweep and its report: tutorials/first-sweep.md
      - Your own solver (lap, gap, routing): tutorials/own-solver.md
      - Your own problem family: tutorials/own-family.md
  - How-to:
      - Resume and reuse: how-to/resume.md
      - Run on Dask: how-to/dask.md
      - Export to IOHprofiler: how-to/export.md
      - Convert OR-Library and TSPLIB files: how-to/convert.md
      - The quality baseline in CI: how-to/quality-baseline.md
      - Reproduce a committed report: how-to/reproduce.md
  - Explanation:
      - Problem families: explanation/families.md
      - Routing: explanation/routing.md
      - The GAP frontier: explanation/gap-frontier.md
      - Distance models: explanation/distance-models.md
      - Solvers: explanation/solvers.md
      - How evaluations are counted: explanation/evaluations.md
      - What the report says: explanation/report.md
  - Reference:
      - Command line: reference/cli.md
      - Instance format: reference/instance-format.md
      - Solver parameters: reference/solver-parameters.md
      - Python API (guide): reference/python-api.md
      - Python API (generated): reference/api.md
  - Development: development.md
  - Changelog: changelog.md
