# Default run: `snakemake --cores 2` from the repository root.
#
# A small but real study (the scenarios below, each a file in
# config/scenarios/): every table and plot of the full study, at a coarse
# resolution and small sample sizes, in a few minutes on a 2-core machine.
# config/full.yaml is the paper-scale study (`--configfile config/full.yaml`).
#
# Budget: one model run costs about 0.003 s x steps_per_crank_rev on one core
# (quasi-static solver; measured ~0.04 s at 32 steps).  At 32 steps that is
# <= 0.1 s, and per scenario this run makes about
#   Sobol'       n_base 64 x (10 types + 2)            =  768 runs
#   Monte Carlo  n_samples                             =  200 runs
#   local        10 types x 4 magnitudes x 7 + nominal ~  350 runs
# i.e. ~1300 runs, 30..60 s on 2 cores; with the start-up of each job (~2 s)
# about 1 min per scenario (measured: 3 min 19 s for the three, 67 jobs).
# 32 steps per crank revolution (the top of the
# sensible 16..32 range for a quick run) resolve the disc-pin meshing well
# enough for the rankings and are where every combined error set of these
# scenarios converged (at 24 a few of source_study's did not); the metrics
# converge at about 64, which full.yaml uses.

scenarios: [source_study, tight, loose]
scenario_dir: config/scenarios

# Merged into every scenario file (mappings key by key): resolution and sizes.
scenario_overrides:
  solver: {steps_per_crank_rev: 32}
  local: {magnitudes_um: {num: 4}}
  sobol: {n_base: 64, n_resamples: 200}
  montecarlo: {n_samples: 200}

chunk_size: 128        # model runs per simulate job
threads:
  simulate: 2          # joblib n_jobs inside each chunk job
  local: 2
results_dir: results
logs_dir: logs
