site_name: AnimationPak
site_description: Packing 2D elements with scripted animations into a container, on USD and Warp
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            docstring_style: google
exclude_docs: |
  generate.py
  check_site.py
  gallery.md
  gallery_full.md
  *.json
not_in_nav: |
  gallery.md
  gallery_full.md
validation:
  links:
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - How it works: how-it-works.md
  - Guide:
      - Command line: guide/command-line.md
      - Python API: guide/python-api.md
      - Defaults: guide/defaults.md
      - Measuring and sweeping: guide/measuring.md
      - Using the result: guide/using-the-result.md
  - Reference:
      - Scene schema: reference/scene.md
      - CLI: reference/cli.md
      - Python API: reference/api.md
      - Packed stage: reference/packed-stage.md
      - Units and defaults: reference/units-and-defaults.md
  - Gallery: gallery/index.md
  - Performance: performance.md
  - Troubleshooting: troubleshooting.md
  - How the code is laid out: architecture.md
