site_name: bco
site_description: Behavioral Cloning from Observation, as a pipeline of stage commands
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
hooks:
  - scripts/docs_hooks.py
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
nav:
  - Home: index.md
  - Quick start: quickstart.md
  - Guides:
      - From your demonstrations to a policy: guides/from-demos.md
      - Your own environment: guides/own-environment.md
      - Your own demos: guides/own-demos.md
      - Exploration: guides/exploration.md
      - Auditing inferred actions: guides/auditing.md
      - Sharing inverse models: guides/sharing.md
      - Sweeps on Ray: guides/sweeps.md
      - The paper's study: guides/paper.md
  - Results: results.md
  - Reference:
      - CLI: reference/cli.md
      - Params keys: reference/params.md
      - The pipeline: reference/pipeline.md
      - The stages: reference/stages.md
      - File formats: reference/formats.md
  - Architecture: architecture.md
  - Development: development.md
