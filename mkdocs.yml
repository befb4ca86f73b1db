site_name: adsref
site_description: The classic ADS (ambient + diffuse + specular) lighting model as a vectorized software rasterizer, measured against Mitsuba 3
repo_name: adsref
docs_dir: docs
strict: true
# the studies' write-ups come as README.md (for the repository) and index.html (the same page, for the site)
exclude_docs: |
  studies/*/README.md
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:   # docs/changelog.md includes the repository's CHANGELOG.md
      base_path: [.]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
nav:
  - Getting started: index.md
  - The model: model.md
  - Scenes: scenes.md
  - Comparisons with Mitsuba: comparisons.md
  - Sweeps: sweeps.md
  - Tolerance tests: tolerance-tests.md
  - Fitting to physics: fit.md
  - Engines:
      - Real engines and their readings: engines.md
      - Filament and the glTF Sample Viewer: engines-filament-khronos.md
      - "Blender: Cycles and EEVEE": engines-blender.md
  - Studies: studies.md
  - Numerics: numerics.md
  - How it works: how-it-works.md
  - File formats: formats.md
  - API reference: api.md
  - Changelog: changelog.md
