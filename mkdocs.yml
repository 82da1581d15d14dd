# The documentation site: `make docs` (mkdocs build --strict, so a broken link, a missing
# page or an unresolved cross-reference fails). docs/*.md are its pages; docs/reference/
# holds the API reference, generated from the docstrings by mkdocstrings (griffe reads the
# sources statically, and python/uvms_osc/_core.pyi for the compiled core).
site_name: uvms-osc
site_description: Task-priority operational space control of vehicle-manipulator systems whose dynamic model is wrong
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
  - pymdownx.highlight

# Fails the build on a docstring section that is not numpy style (the one-line
# "name : description" form parses silently as a type that is a sentence).
hooks:
  - .ci/docstring_sections.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: false

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Guides:
      - The public contract: api.md
      - Design conventions: design.md
      - Your own vehicle from URDF: urdf.md
      - The Eelume: eelume.md
      - The Eelume study: study.md
      - The study file: study-file.md
      - BlueROV2-Alpha: bluerov2_alpha.md
      - Speed: speed.md
  - API reference:
      - reference/index.md
      - Model and core: reference/core.md
      - Tasks, laws and references: reference/control.md
      - Simulation: reference/simulation.md
      - Vehicles and scenarios: reference/vehicles.md
      - Studies, plots, playback: reference/study.md
      - URDF: reference/urdf.md
      - Robustness campaigns: reference/robustness.md
      - NumPy reference: reference/numpy-reference.md
      - Utilities: reference/utilities.md
