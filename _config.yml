# Jupyter Book v1 configuration (jupyter-book >= 1.0.4, < 2)
title: "Inertial MWD surveying"
author: "The mwd contributors"
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns:
  - .venv
  - .pytest_cache
  - .hypothesis
  - .git
  - .ci
  - _build
  - "**.ipynb_checkpoints"
  - README.md
  - tests
  - benchmarks
  - data
  - tools

# `make book` executes every notebook anew (tools/execute_notebooks.py, in parallel) into
# _build/.jupyter_cache before the build; the build takes the outputs from there
execute:
  execute_notebooks: cache
  timeout: 900
  allow_errors: false

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist

bibtex_bibfiles:
  - book/references.bib

html:
  use_issues_button: false
  use_repository_button: false
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""

sphinx:
  extra_extensions:
    - sphinx.ext.autodoc
    - sphinx.ext.napoleon
    # MathJax served from the build, so the equations render offline
    - sphinx-mathjax-offline
  config:
    autodoc_member_order: bysource
    autodoc_typehints: none
    napoleon_google_docstring: false
    napoleon_numpy_docstring: true
    # parameter and return types stay text (numpydoc type phrases such as "(n, 3) array" are no targets)
    napoleon_use_param: false
    napoleon_use_rtype: false
    # -n checks every cross-reference; what is ignored here cannot be one: the type phrases of numpydoc
    # attribute lists (shapes, units, prose, literal choices; the package's classes are CapWords) and
    # classes of outside packages (no intersphinx inventories: the build runs offline)
    nitpick_ignore_regex:
      - [py:class, '.*[\s"''{}()/,].*']
      - [py:class, '[a-z_][a-z0-9_]*|\d+']
      - [py:class, 'North|East|TVD|Hz|A|nT']
      - [py:class, '(numpy|pandas|datetime|filterpy|pathlib)\..+|DataFrame']
      # the compiled kernels (mwd._kernels, mwd._ekf) are internals without an API page
      - ['py:.*', 'mwd\._.*']
      - [py:mod, 'ppigrf']
    bibtex_reference_style: author_year
    nb_execution_raise_on_error: true
    nb_merge_streams: true
    html_show_sourcelink: false
