# The tests' and CI's config (Snakemake's .test/ convention): the tiny scenario,
#   snakemake --cores 2 --configfile .test/config/config.yaml
# Sobol' design: 8 x (3 + 2) = 40 rows, in chunks of 16: 3 chunks; Monte Carlo:
# 16 rows, 1 chunk; the decision analyses: about 140 runs more.  Run from the
# repository root, Snakemake merges this file over config/config.yaml, so every
# key is set here, the overrides too (to the tiny scenario's own values).

scenarios: [tiny]
scenario_dir: .test/config/scenarios

scenario_overrides:
  solver: {steps_per_crank_rev: 8}
  local: {magnitudes_um: [2.0, 6.0]}
  sobol: {n_base: 8, n_resamples: 20}
  montecarlo: {n_samples: 16}
  surrogate: {n_bootstrap: 20}
  rare_event: {n_samples: 40}
  allocation: {n_train: 40, n_test: 16, n_samples: 2000, n_verify: 40, n_crude: 40}

chunk_size: 16
# one process per job: a job with threads > 1 starts joblib workers, each importing
# rvmodel and loading its kernels (about 3 s of CPU), which is most of a tiny job's cost;
# snakemake runs two single-threaded jobs side by side instead
threads:
  simulate: 1
  local: 1
results_dir: results
logs_dir: logs
