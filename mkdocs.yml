site_name: egws
site_description: Grasp quality from the extended grasp wrench space of a torque-limited robot hand
docs_dir: docs
exclude_docs: |
  griffe_rst.py
  javascripts/mathjax/LICENSE
strict: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
  - pymdownx.arithmatex:
      generic: true

# MathJax 3.2.2 (Apache-2.0) is served with the site, not from a CDN: an offline build renders the formulas.
# docs/javascripts/mathjax/ holds es5/tex-svg-full.js of the npm package mathjax@3.2.2 (every TeX extension and
# the SVG output in one file, no fonts to fetch) and its LICENSE.
extra_javascript:
  - javascripts/mathjax.js
  - javascripts/mathjax/tex-svg-full.js

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            show_root_heading: true
            show_if_no_docstring: false
            extensions:
              - docs/griffe_rst.py:ReSTRoles

nav:
  - Home: index.md
  - Quickstart: quickstart.md
  - The measure: measure.md
  - Command line: cli.md
  - Reproducing the paper: reproducing.md
  - Hands: hands.md
  - Panda gripper: panda.md
  - BH8 motors: motors.md
  - Closing: closing.md
  - Objects: objects.md
  - Gravity: gravity.md
  - Physics check: physics.md
  - Why is my grasp weak?: why-weak.md
  - 3D viewer: viewer.md
  - Performance: performance.md
  - Planning: planning.md
  - Limitations: limitations.md
  - Architecture: architecture.md
  - API reference: api.md
