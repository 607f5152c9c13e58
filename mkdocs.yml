# The documentation site: mkdocs build --strict (CI's tests build it), mkdocs serve to browse.
site_name: heave-gym
site_description: A Gymnasium simulator of a heave-compensated redundant hydraulic manipulator
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false  # no web fonts: the site works offline
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null  # the docstrings are prose (and tables), not sections
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:  # docs/getting-started.md: the README's sections between its marks
      base_path: ["."]
      check_paths: true
  - pymdownx.highlight
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
exclude_docs: |
  hooks.py
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Parameters and sea states: parameters.md
  - The model:
      - The plant: plant.md
      - The design: design.md
  - Controllers: controllers.md
  - The environment: environment.md
  - Faults: faults.md
  - The benchmark and its results: benchmark.md
  - Residual RL:
      - Training, evaluation, campaigns: rl.md
      - RL libraries: clients.md
  - On a cluster: cluster.md
  - Performance: performance.md
  - Known limitations: limitations.md
  - Development notes: development.md
  - API reference: api.md
