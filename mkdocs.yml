site_name: stickles
site_description: Evolve crawling stick figures in Stickleworld, with an OpenCL batch evaluator
repo_name: stickles
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [host]
          options:
            docstring_style: google
            docstring_section_style: list
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            show_if_no_docstring: true
            merge_init_into_class: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_submodules: false
            members_order: source
            filters: public
hooks:
  - docs/hooks/cli_reference.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
  - pymdownx.highlight
validation:
  links:
    not_found: warn
    unrecognized_links: info
    absolute_links: info
exclude_docs: |
  hooks/
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tasks:
      - Evolve and watch: evolve-and-watch.md
      - Sweeps and reports: sweeps.md
      - Claims: claims.md
      - Strategies: strategies.md
      - Distributed sweeps: distributed.md
      - Benchmarks: benchmarks.md
      - Writing a body or a world: bodies-and-worlds.md
      - The Python API: python-api.md
      - Errors and limits: errors-and-limits.md
  - Background:
      - Physics: physics.md
      - Results: results.md
      - "Results: ablations": results-ablations.md
      - Performance: performance.md
      - Architecture: architecture.md
      - Trajectory files: record-format.md
  - Reference:
      - The public API: public-api.md
      - Command line: cli.md
      - The package: reference/package.md
      - Engines: reference/engines.md
      - Bodies and worlds: reference/model.md
      - Experiments and runs: reference/runs.md
      - Strategies: reference/strategies.md
      - Sweeps: reference/sweeps.md
      - Reports: reference/reports.md
  - Measurement log: measurements.md
  - Developing: developing.md
