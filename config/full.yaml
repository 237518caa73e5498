# Paper-scale study: `snakemake --cores N --configfile config/full.yaml`
# (or on a cluster: `--profile workflow/profiles/slurm --configfile config/full.yaml`).
#
# The source's ten error types x 30 magnitudes (0.5..15 um) in the local
# study, Sobol' N = 1024 (x 12 runs), 2000 Monte Carlo units, 64 steps per
# crank revolution (converged quasi-static metrics), for every scenario.
# About 16 500 runs of ~30 ms per scenario (~8 core-minutes of model runs);
# acceptance's runs carry a torsion test each.  On 2 cores source_study, tight
# and loose take about 19 min (127 jobs, no failed run).
#
# Snakemake merges this file over config/config.yaml, mapping by mapping, so
# every override the default run sets is set again here explicitly.

scenarios: [source_study, tight, loose, acceptance]
scenario_dir: config/scenarios

scenario_overrides:
  solver: {steps_per_crank_rev: 64}
  local: {magnitudes_um: {num: 30}}
  sobol: {n_base: 1024, n_resamples: 1000}
  montecarlo: {n_samples: 2000}
  surrogate: {n_bootstrap: 200, fit_blocks: 96}   # the chaos on 1,152 of the 12,288 Saltelli runs
  rare_event: {n_samples: 2000}
  allocation: {n_train: 800, n_test: 200, n_samples: 50000, n_verify: 2000, n_crude: 4000}

chunk_size: 512
threads:
  simulate: 4
  local: 4
results_dir: results
logs_dir: logs
