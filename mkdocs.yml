# The documentation site: `python3 dev.py docs` (= mkdocs build --strict, into site/).
site_name: sarsalab
site_description: >-
  Rummery (1995), Problem Solving with Reinforcement Learning, as fast, tested software
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  # the system fonts: the site opens with no network access (the theme would fetch
  # Roboto from Google's servers)
  font: false
  features:
    - navigation.sections
    - content.code.copy
  palette:
    primary: indigo

# The scripts that made some of the reproduction pages' numbers, and the griffe extension
# below, are code, not pages.
exclude_docs: |
  scripts/
  _ext/

nav:
  - Getting started: index.md
  - Reproducing a table: reproducing.md
  - Training the robot: robot.md
  - Your own Gymnasium env: gym.md
  - Running on Ray: cluster.md
  - Thesis → code map: thesis_map.md
  - Reproduction:
      - The thesis beside ours: reproduction.md
      - The robot world's readings: readings.md
      - The classic-control table: gym_classic.md
      - Today's agents on the thesis's tasks: modern.md
  - Design: design.md
  - API reference:
      - api/index.md
      - sarsalab: api/sarsalab.md
      - rules: api/rules.md
      - policy: api/policy.md
      - approx: api/approx.md
      - agents: api/agents.md
      - envs: api/envs.md
      - envs.robot: api/robot.md
      - learners: api/learners.md
      - experiments: api/experiments.md
      - io: api/io.md
      - solvers: api/solvers.md
      - criteria: api/criteria.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

plugins:
  - search
  - autorefs
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            # The docstrings are free prose with reST roles; the sphinx parser finds no field
            # lists in them and warns about nothing (google, numpy and none warn about
            # nothing either).  The extension shows their roles as links and their doctest
            # lines as code (docs/_ext/rst_roles.py).
            docstring_style: sphinx
            extensions:
              - docs/_ext/rst_roles.py
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

# Every kind of broken link is a warning (so an error under --strict), anchors included;
# so is a page in docs/ that the nav above leaves out (add new pages to the nav).
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
