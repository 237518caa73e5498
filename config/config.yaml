# Default run: `snakemake --cores 2` from the repository root.
#
# A small but real study (the scenarios below, each a file in
# config/scenarios/): every table and plot of the full study, at a coarse
# resolution and small sample sizes, in a few minutes on a 2-core machine.
# config/full.yaml is the paper-scale study (`--configfile config/full.yaml`).
#
# Budget: one model run costs about 0.003 s x steps_per_crank_rev on one core
# (quasi-static solver).  At 24 steps that is ~0.07 s, and per scenario this
# run makes about
#   Sobol'       n_base 64 x (10 types + 2)            ~  770 runs
#   Monte Carlo  n_samples                             =  200 runs
#   local        10 types x 4 magnitudes x stencil     ~  400 runs
# i.e. ~1400 runs, ~50 s on 2 cores; with the start-up of each job (~2 s)
# about 1.5 min per scenario.  24 steps per crank revolution resolve the
# disc-pin meshing well enough for the rankings (16..32 is the sensible range
# here; below 16 the max over a revolution misses peaks; the metrics converge
# at about 64, which full.yaml uses).

# KNOWN ISSUE (solver): the quasi-static Newton solve at step 0 fails under
# load for ~15 % of the combined error sets of source_study and loose (all
# ten types at 5..15 um together; the same sets converge at zero load), and
# the Sobol' and Monte Carlo analyses refuse failed runs.  Until the solver
# is fixed the default run is the tight class only; then restore
#   scenarios: [source_study, tight, loose]
scenarios: [tight]
scenario_dir: config/scenarios

# Merged into every scenario file (mappings key by key): resolution and sizes.
scenario_overrides:
  solver: {steps_per_crank_rev: 24}
  local: {magnitudes_um: {num: 4}}
  sobol: {n_base: 64, n_resamples: 200}
  montecarlo: {n_samples: 200}

chunk_size: 128        # model runs per simulate job
threads:
  simulate: 2          # joblib n_jobs inside each chunk job
  local: 2
results_dir: results
logs_dir: logs
