# Software of every rule, for `snakemake --sdm conda` (not needed when the
# running environment has rvmodel's dependencies: `pip install -e .`).
# rvmodel itself is not installed here: the rule scripts import the
# repository's own package (workflow/scripts/_common.py puts the repository
# root on sys.path).  Keep in step with pyproject.toml's dependencies.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - numpy>=1.26
  - scipy>=1.11
  - numba>=0.59
  - pandas>=2.1
  - pyarrow>=14
  - salib>=1.5
  - openturns>=1.28
  - joblib>=1.3
  - matplotlib-base>=3.8
  - pyyaml>=6
  - jsonschema>=4
  - tqdm>=4.66
