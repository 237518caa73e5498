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

default-resources:
  # slurm_account: "my_account"
  # slurm_partition: "compute"
  runtime: 15              # minutes
  mem_mb: 2000
  cpus_per_task: 1

# threads of the heavy rules: joblib n_jobs inside each job = cpus_per_task
set-threads:
  simulate_chunk: 8
  local: 8

set-resources:
  simulate_chunk:
    runtime: 60
    mem_mb: 4000
    cpus_per_task: 8
  local:
    runtime: 120
    mem_mb: 4000
    cpus_per_task: 8
  sobol:
    runtime: 30
    mem_mb: 4000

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
  plot: post
  report: post
group-components:
  chunks: 4
  prep: 6
  post: 3
