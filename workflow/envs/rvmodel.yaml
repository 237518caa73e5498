# Software of every rule, for `snakemake --sdm conda` (not needed when
# rvmodel is installed in the running environment: `pip install -e .`).
# The project itself is installed into the environment from the repository
# (the pip path is relative to this file).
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
  - joblib>=1.3
  - matplotlib-base>=3.8
  - pyyaml>=6
  - jsonschema>=4
  - tqdm>=4.66
  - pip
  - pip:
      - -e ../..
