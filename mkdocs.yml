# The documentation site: guides and an API reference generated from the docstrings.
# Build it offline with `mkdocs build --strict` (pip install -e ".[docs]"): any warning,
# a broken cross-reference or a docstring griffe cannot parse, fails the build.
site_name: scara_pin
site_description: Model-based sliding-mode control of robot arms on Pinocchio
docs_dir: docs
# The griffe extension is code for the build, not a page of the site.
exclude_docs: |
  *.py
strict: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

theme:
  name: material
  # Offline: the system's fonts, no font service.
  font: false
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              # Types live in the signatures; a parameter the code leaves unannotated is mypy's
              # business, not the reference's. Names in Args that the signature lacks still warn.
              warn_missing_types: false
            # Public means __all__ where a module has one: a package page shows what it exports.
            filters: public
            show_source: false
            show_root_heading: false
            show_root_full_path: true
            show_submodules: false
            # Every public name appears, documented or not, so that a reference to it has a target.
            show_if_no_docstring: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            merge_init_into_class: true
            members_order: source
            heading_level: 2
            extensions:
              # The docstrings write Sphinx roles (:class:`~scara_pin.robot.Robot`); this turns
              # them into cross-references, so a reference to nothing fails the strict build.
              - docs/sphinx_roles.py:SphinxRoles

markdown_extensions:
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

nav:
  - Home: index.md
  - Guides:
      - The paper reproduced: guides/paper.md
      - Robustness studies: guides/robustness.md
      - Any URDF arm: guides/arms.md
      - Tool paths and fast moves: guides/tool-paths.md
      - On the robot: guides/on-the-robot.md
      - On ROS 2: guides/ros2.md
      - Identification: guides/identification.md
      - Seeing the tracking: guides/viewing.md
      - The library in a loop: guides/library.md
      - Speed: guides/performance.md
      - The command line: guides/cli.md
  - API reference:
      - reference/index.md
      - scara_pin: reference/scara_pin.md
      - Models and loading:
          - robot: reference/robot.md
          - catalog: reference/catalog.md
          - urdf: reference/urdf.md
          - dynamics: reference/dynamics.md
          - models: reference/models.md
          - paper: reference/paper.md
      - References:
          - trajectories: reference/trajectories.md
          - planning: reference/planning.md
          - ik: reference/ik.md
          - feasibility: reference/feasibility.md
          - identification: reference/identification.md
      - Control:
          - controllers: reference/controllers.md
          - tuning: reference/tuning.md
          - estimation: reference/estimation.md
          - safety: reference/safety.md
      - Running:
          - plant: reference/plant.md
          - simulation: reference/simulation.md
          - loop: reference/loop.md
          - ros: reference/ros.md
          - scenario: reference/scenario.md
          - studies: reference/studies.md
      - Results:
          - results: reference/results.md
          - metrics: reference/metrics.md
          - viz: reference/viz.md
          - files: reference/files.md
      - Support:
          - errors: reference/errors.md
          - boxqp: reference/boxqp.md
          - cli: reference/cli.md
