# The documentation site: `mkdocs build --strict` (.ci/run builds it; warnings are errors).
# Install with `pip install ".[docs]"`; preview with `mkdocs serve`.
site_name: birod_ocp
site_description: Growing birods (Morphoelastic rods Part II) as CasADi direct-collocation NLPs
docs_dir: docs
strict: true
exclude_docs: |
  hooks/
  make_tutorial.py
hooks:
  - docs/hooks/scene_reference.py   # the generated reference/scene.md
  - docs/hooks/home.py              # the home page is README.md
  - docs/hooks/notebooks.py         # examples/notebooks/*.ipynb, rendered by mkdocs-jupyter
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocs-jupyter:
      execute: false          # CI executes the notebooks in a test; the build only renders them
      include: ["*.ipynb"]    # not the .py files of docs/
      include_source: true
      cache: false            # its cache would be written into the working tree (.cache/)
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - First hour: first-hour.md
  - Tutorial: tutorial.md
  - Examples gallery: gallery.md
  - User guide:
      - Installation: guide/install.md
      - Status of the models: guide/models.md
      - The CLI: guide/cli.md
      - Result files: guide/result-files.md
      - Figures: guide/figures.md
      - Conventions: guide/conventions.md
      - Python API: guide/python-api.md
      - In notebooks: guide/notebooks.md
      - Parameters: guide/parameters.md
      - Scene format: guide/scene-format.md
      - Solvers: guide/solvers.md
      - What accuracy costs: guide/accuracy.md
      - Performance: guide/performance.md
      - Hard cases: guide/hard-cases.md
      - "Every equilibrium: deflation": guide/deflation.md
      - "Deflation in 3D": guide/deflation-3d.md
      - "Branches all: routes and verdicts": guide/branches-all.md
      - Energy: guide/energy.md
      - Stability: guide/stability.md
      - Vibration modes: guide/modes.md
      - Sweeps: guide/sweeps.md
      - "Deflated sweeps: every branch": guide/deflated-sweeps.md
      - Design: guide/design.md
      - "Fitting growth to data": guide/fit.md
      - Atlases: guide/atlases.md
      - Examples: guide/examples.md
  - Reference:
      - Scene reference: reference/scene.md
      - Python API: reference/api.md
  - Project:
      - Architecture: architecture.md
      - Paper errata: errata.md
      - Reliability log: reliability.md
      - Citing: citing.md
