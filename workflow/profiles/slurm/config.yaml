# SLURM profile (Snakemake >= 8 with snakemake-executor-plugin-slurm):
#
#   pip install snakemake-executor-plugin-slurm
#   snakemake --profile workflow/profiles/slurm --configfile config/full.yaml
#
# Set your account (and partition, if the cluster has no default) below or on
# the command line: --default-resources slurm_account=ACCOUNT slurm_partition=PART
# Dry run: add -n.
executor: slurm
jobs: 100                  # at most this many SLURM jobs queued or running
latency-wait: 60           # shared file systems can be slow to show new files
rerun-incomplete: true     # a job killed by the scheduler is redone, not trusted
retries: 1
printshellcmds: true
keep-going: true

# Resources from measured figures (sacct MaxRSS and Elapsed of a run of .test/ on the
# single-node cluster of local-cluster.sh, and the rules' benchmark files): a job of one
# process peaks at 0.30-0.58 GB; a chunk or local job at 1.15 GB with 2 joblib workers,
# i.e. ~0.4 GB for the process and ~0.37 GB per worker, so 3.3 GB with 8 workers; every
# job took under 40 s, most of it start-up.  A chunk of config/full.yaml (512 runs of
# 64 steps, ~15 s of model time) and its local study (~2,100 runs, ~60 s) stay far
# below the runtimes here, which leave room for a slow or shared node.
default-resources:
  # slurm_account: "my_account"
  # slurm_partition: "compute"
  runtime: 10              # minutes; measured < 1
  mem_mb: 1000             # measured <= 580 MB
  cpus_per_task: 1

# threads of the heavy rules: joblib n_jobs inside each job = cpus_per_task
set-threads:
  simulate_chunk: 8
  local: 8

set-resources:
  simulate_chunk:
    runtime: 20
    mem_mb: 4000           # 0.4 GB + 8 x 0.37 GB measured, and a margin
    cpus_per_task: 8
  local:
    runtime: 30
    mem_mb: 4000
    cpus_per_task: 8
  sobol:
    runtime: 10
    mem_mb: 2000           # measured 0.25 GB at N = 8; the full design's arrays are a few MB

# Chunk jobs run several to one SLURM allocation (4 chunks of 8 threads share
# one job of 32 cores); the small per-scenario jobs (sample, gather,
# analyses, plots, report) run together in one job per group as well.
groups:
  simulate_chunk: chunks
  sample: prep
  gather: post
  sobol: post
  linear_vs_sobol: post
  montecarlo: post
  montecarlo_acceptance: post   # reads gather's table and feeds the report
  plot: post
  report: post
  surrogate: post         # the decision rules read gather's tables and feed the report
  rare_event: post
  allocation: post
  source_readings: post
group-components:
  chunks: 4
  prep: 6
  post: 3
