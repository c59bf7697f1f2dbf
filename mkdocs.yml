# The documentation site: the pages of docs/ and an API reference built from the docstrings.
#   pip install '.[docs]' && mkdocs build --strict    (CI runs this; warnings are errors)
# The site loads nothing from the network: the theme's fonts are off (system fonts), and the
# equations are rendered to MathML at build time (docs/hooks/mathml.py).
site_name: cram
site_description: Neuroadaptive control of elastic-joint robots with the CMAC-RBF Associative Memory
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false
exclude_docs: |
  hooks/
  sweeps/*.toml
  figures/*.py
hooks:
  - docs/hooks/mathml.py
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
nav:
  - Home: index.md
  - Getting started:
      - Install: install.md
      - Tutorial: tutorial.md
      - Examples: examples.md
      - Troubleshooting: troubleshooting.md
  - User guide:
      - The arm model: model.md
      - Any arm, from a URDF: arms.md
      - The CRAM network: network.md
      - Controllers: controllers.md
      - The experiment: experiment.md
      - Smooth torques (scheme F): smooth-control.md
      - Sweeps: sweeps.md
      - Robustness: robustness.md
      - Benchmarks: benchmarks.md
  - Reference:
      - Notation and units: notation.md
      - Python API: api/index.md
      - Arms and the network: api/arms.md
      - Trajectories: api/trajectories.md
      - Controllers: api/controllers.md
      - Learner and results: api/learner.md
      - Experiment files: api/experiments.md
      - Sweeps: api/sweeps.md
      - Gymnasium environment: api/envs.md
      - Plots and reports: api/plots.md
      - Errors: api/errors.md
  - Project:
      - Changelog: changelog.md
      - Citing: citing.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: google
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            show_symbol_type_heading: true
            members_order: source
            merge_init_into_class: true
            filters: ["!^_"]
            # The native module is read from its stubs (python/cram/_cram.pyi, which carry the
            # docstrings), never imported: the reference is the same with or without a build.
            allow_inspection: false
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - attr_list
  - tables
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true
  - pymdownx.inlinehilite
  - pymdownx.arithmatex:
      generic: true
