# The documentation site: `.venv/bin/pip install -e '.[docs]' && .venv/bin/mkdocs build --strict`
# (.ci/run builds it after the tests; `mkdocs serve` serves it while you edit). Pages are docs/*.md;
# the API reference is built from the docstrings by mkdocstrings.
site_name: jaxtex
site_description: Differentiable texture mapping and image warping in JAX
docs_dir: docs
site_dir: build/site  # build/ is git-ignored
strict: true  # a broken link, reference or missing page is an error, not a warning

exclude_docs: |
  _hooks/
  *.py

hooks:
  - docs/_hooks/jaxtex_docs.py  # the benchmark pages, their tables, docstring lists

theme:
  name: material
  features:
    - navigation.sections
    - toc.integrate
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: white
      accent: indigo
      toggle:
        icon: material/weather-night
        name: Dark mode
    - scheme: slate
      primary: black
      accent: indigo
      toggle:
        icon: material/weather-sunny
        name: Light mode

markdown_extensions:
  - admonition
  - attr_list
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
  - toc:
      permalink: "¤"
      toc_depth: 3

plugins:
  - search:
      # `warp_backward` and `jaxtex.warp_backward` find the same page.
      separator: '[\s\-,:!=\[\]()"/]+|\.(?!\d)'
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            # Read from the sources, so signatures show the annotations as written; the
            # docstrings that `fill_docstring` completes at import are read from jaxtex.
            extensions:
              - docs/_hooks/runtime_docstrings.py:RuntimeDocstrings
            # The docstrings are Markdown (`**Arguments:**` lists), not Google or NumPy style.
            docstring_style: null
            heading_level: 3
            show_root_heading: true
            show_root_full_path: true
            show_root_members_full_path: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            members_order: source
            show_source: false
            show_bases: false
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: false
            show_if_no_docstring: true  # a class's fields are its constructor's arguments
            show_labels: false
            filters: ["!^_"]

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Conventions: conventions.md
  - Which filter should I use: filters.md
  - Gallery: gallery.md
  - Command line: cli.md
  - Scaling and the compilation cache: scaling.md
  - Errors: errors.md
  - Performance notes: performance.md
  - API reference:
      - api/index.md
      - Projective maps: api/projective.md
      - Sampling and colour: api/sampling.md
      - Warps: api/warps.md
      - Filters and MIP maps: api/filters.md
      - Surfaces and camera: api/surfaces.md
      - Shading and displacement: api/shading.md
      - Environment maps: api/envmap.md
      - Scenes: api/scenes.md
      - Fitting: api/fitting.md
      - Images and other libraries: api/images.md
  - Benchmarks:
      - Results: benchmarks/RESULTS.md
      - Accuracy vs time: benchmarks/accuracy.md
      - How they are taken: benchmarks/README.md
