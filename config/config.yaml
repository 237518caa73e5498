# Default run: `snakemake --cores 2` from the repository root.
#
# A small but real study (the scenarios below, each a file in
# config/scenarios/): every table and plot of the full study, at a coarse
# resolution and small sample sizes, in a few minutes on a 2-core machine.
# config/full.yaml is the paper-scale study (`--configfile config/full.yaml`).
#
# Budget: one model run costs about 0.45 ms x steps_per_crank_rev on one core
# (quasi-static solver; measured 13-15 ms at 32 steps).  Per scenario this run
# makes about
#   Sobol'       n_base 64 x (10 types + 2)            =  768 runs
#   Monte Carlo  n_samples                             =  200 runs
#   local        10 types x 4 magnitudes x 7 + nominal ~  350 runs
# i.e. ~1300 runs, about 10 s on 2 cores (acceptance: 5 types, ~820 runs, each
# with a torsion test beside it, about a third of a run's cost); the start-up
# of each job (~2 s) dominates (measured: 3 min 6 s for the three scenarios, 67 jobs).
# 32 steps per crank revolution: max |TE| is converged to 2e-4 from 16 steps
# (docs/model.md, Resolution), and every error set of the three scenarios'
# designs converges at 16, 24 and 32.  Finite-difference sensitivities move by
# up to a few per cent between 32 and 64 where a peak moves between sampled
# angles, so config/full.yaml and the scenario files themselves use 64.

scenarios: [source_study, tight, loose, acceptance]
scenario_dir: config/scenarios

# Merged into every scenario file (mappings key by key): resolution and sizes.
scenario_overrides:
  solver: {steps_per_crank_rev: 32}
  local: {magnitudes_um: {num: 4}}
  sobol: {n_base: 64, n_resamples: 200}
  montecarlo: {n_samples: 200}
  # the decision sections, where a scenario file has them (source_study): about
  # 1,300 more runs (rare_event 500, allocation 300 + 100 + 500 to verify)
  surrogate: {n_bootstrap: 50}
  rare_event: {n_samples: 500}
  allocation: {n_train: 300, n_test: 100, n_samples: 20000, n_verify: 500}

chunk_size: 512        # model runs per simulate job (few jobs: each starts Python and its workers)
threads:
  simulate: 2          # joblib n_jobs inside each chunk job
  local: 2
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
