site_name: granjax
site_description: Differentiable JAX simulator of dilute granular gases with dissipative contacts and long-range 1/r forces
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # our docstrings give units and meaning, not types, and list related arguments together
            docstring_options:
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Command line and files: guide/command-line.md
      - Python API tour: guide/python.md
      - Scene reference: reference/scene.md
  - Architecture: architecture.md
  - Methods:
      - Contacts and the clamp calibration: methods/contacts.md
      - Long-range forces (direct, HLC, PME, P3M): methods/long_range.md
      - Multiple time stepping: methods/multiple_time_stepping.md
      - "Liquid-state theory of the barrier": methods/liquid_theory.md
      - "Long range at the thesis's size": methods/long_range_performance.md
  - Validation against the thesis: validation.md
  - Performance: performance.md
  - Experiments: experiments.md
  - API reference: reference/api.md
