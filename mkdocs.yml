# The API reference of dde, generated from its docstrings (make docs: mkdocs build --strict
# into site/; CI builds it: a broken reference fails). Its pages are docs/api/*.md.
site_name: dde — API reference
docs_dir: docs/api
site_dir: site
theme:
  name: mkdocs
  navigation_depth: 3
nav:
  - Overview: index.md
  - Runs and results: results.md
  - Sweeps and the runs folder: runs.md
  - Control tools: control.md
  - The HDF5 file: data.md
  - Tutorial: tutorial.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 3
            filters: ["!^_"]
markdown_extensions:
  - toc:
      permalink: true
  - admonition
