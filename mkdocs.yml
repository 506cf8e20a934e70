site_name: brainprog
site_description: Brain programming for visual attention and tracking
docs_dir: docs
exclude_docs: |
  hooks/
use_directory_urls: false  # plain .html links, so that the built site reads from the disk (file://)
strict: true
theme:
  name: readthedocs
  highlightjs: false  # highlight.js comes from a CDN: code stays plain, the site needs no network
  collapse_navigation: false
  navigation_depth: 3
extra_css:
  - css/extra.css
hooks:
  - docs/hooks/generate.py
markdown_extensions:
  - toc:
      permalink: false
  - tables
  - admonition
  - pymdownx.superfences  # code blocks inside lists
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - Evolve and read a program: tutorials/evolve.md
      - Export and run a program standalone: tutorials/export.md
      - Build, export and track with a committee: tutorials/committee.md
      - Teach and track an object: tutorials/teach-track.md
      - Track a class with no box: tutorials/chain.md
      - Compare methods: tutorials/compare.md
      - Run on a Dask cluster: tutorials/dask.md
      - Pick a program for a frame budget: tutorials/pick.md
  - Concepts:
      - The dorsal stream: concepts/dorsal-stream.md
      - Brain programming: concepts/brain-programming.md
      - The protocol: concepts/protocol.md
      - Scoring trackers: concepts/scoring.md
      - Speed: concepts/speed.md
  - Reference:
      - Commands and API at a glance: reference/overview.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - Reports: reference/reports.md
      - Layout, dependencies and data: reference/layout.md
      - The test suite: reference/tests.md
  - Results:
      - Current results: results/current.md
      - Archive (benchmarks/RESULTS.md): results/archive.md
  - Troubleshooting: troubleshooting.md
