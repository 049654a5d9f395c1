# The docs site: `make docs` (tools/gen_docs.py, then mkdocs build --strict into site/).
# tests/test_docs_site.py builds it with --strict: a broken link or anchor fails.
site_name: active_suspension
site_description: An open testbed for active-suspension control on ROS 2 Jazzy
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  not_found: warn
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
nav:
  - Home: index.md
  - User guide: user-guide.md
  - Controller contract: controller-contract.md
  - Checking a controller: check-controller.md
  - ROS interfaces: ros-interfaces.md
  - ROS conventions: ros-conventions.md
  - Experiment:
      - The experiment: experiment.md
      - The committed report: experiment/report.md
      - Tuned gains: experiment/tuned/tune.md
      - Robustness atlas: experiment/atlas/study.md
      - The half car: experiment/half_car/half_car.md
      - Semi-active dampers: experiment/semi_active/semi_active.md
  - Tuning and studies: tuning-and-studies.md
  - Robustness atlas: atlas.md
  - Sensors and plant limits: sensors.md
  - Real time: realtime.md
  - Bags: bags.md
  - Long runs: long_runs.md
  - Benchmarks: benchmarks.md
  - 'Benchmarks: the laws and the MPC': benchmarks-laws.md
  - Reliability: reliability.md
  - Model: model.md
  - Baselines' designs: baselines.md
  - The half car: half-car.md
  - Architecture: architecture.md
