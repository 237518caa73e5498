# Default run: `snakemake --cores 2` from the repository root.
#
# A small but real study, a few minutes on a 2-core machine: every kind of
# table and plot the full study makes, at a coarse resolution and small sample
# sizes, for two scenarios (each a file in config/scenarios/):
#   source_study  the source's ten error types in their fixed patterns, with the
#                 decisions (surrogate, ppm yield, tolerance allocation) and the
#                 comparison of the source's open readings;
#   acceptance    unit-to-unit variation judged on the catalogue's figures
#                 (TE, lost motion, torsional rigidity).
# config/full.yaml is the paper-scale study, with the tolerance classes tight
# and loose too (`--configfile config/full.yaml`).
#
# Budget: one model run costs about 0.45 ms x steps_per_crank_rev on one core
# (quasi-static solver; 13-15 ms at 32 steps), a torsion test beside it about a
# third of that.  Per scenario this run makes about
#   Sobol'       n_base 64 x (types + 2)               = 768 runs (acceptance 448)
#   Monte Carlo  n_samples                             = 200 runs
#   local        types x 4 magnitudes x 7 + nominal   ~ 290 runs (acceptance 140)
# and source_study's decisions about 2,700 more (rare_event 500, allocation
# 600 + 100, 500 to verify each of its rounds and a crude check of 1,000), its
# readings four local studies.  The start-up of
# each job (Python and its imports, 1-3 s) is a large part of the whole.
# 32 steps per crank revolution: max |TE| is converged to 2e-4 from 16 steps
# (docs/model.md, Resolution), and every error set of the scenarios' designs
# converges at 16, 24 and 32.  Finite-difference sensitivities move by up to a
# few per cent between 32 and 64 where a peak moves between sampled angles, so
# config/full.yaml and the scenario files themselves use 64.

scenarios: [source_study, acceptance]
scenario_dir: config/scenarios

# Merged into every scenario file (mappings key by key): resolution and sizes.
scenario_overrides:
  solver: {steps_per_crank_rev: 32}
  local: {magnitudes_um: {num: 4}}
  sobol: {n_base: 64, n_resamples: 200}
  montecarlo: {n_samples: 200}
  # the decision sections, where a scenario file has them (source_study); the
  # allocation's optimiser evaluates the surrogate on n_samples points per step
  surrogate: {n_bootstrap: 50}
  rare_event: {n_samples: 500}
  allocation: {n_train: 600, n_test: 100, n_samples: 5000, n_verify: 500, n_crude: 1000}

# One process per job: on 2 cores the DAG always has two jobs ready, and a job's
# joblib workers would each pay Python's imports and the kernels' load again
# (about 2 s of CPU apiece: 240 s of CPU in all with 2 workers, 197 s without).
chunk_size: 256        # model runs per simulate job
threads:
  simulate: 1          # joblib n_jobs inside each chunk job, the decisions and the measured units
  local: 1             # ... inside the local and the readings jobs
results_dir: results
logs_dir: logs

# The synthetic measured data set (docs/measured.md): TE of its 8 units and the
# selective assembly of its lots, about 140 model runs.
measured:
  dir: examples/measured
  simulation: {solver: {name: quasistatic, steps_per_crank_rev: 32}}
  spec_limit_arcsec: 20.0
  spec_metric: te_p2p
  objective: yield
  n_random: 200
  seed: 0
