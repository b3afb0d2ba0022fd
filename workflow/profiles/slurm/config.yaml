# SLURM: snakemake --profile workflow/profiles/slurm
# Set your partition/account with --default-resources slurm_partition=... slurm_account=...
executor: slurm
jobs: 100
rerun-incomplete: true
retries: 1
latency-wait: 60
default-resources:
  mem_mb: 2000
  runtime: 60
set-resources:
  simulate:
    mpi: "srun --mpi=pmi2"
    runtime: 720
    mem_mb_per_cpu: 1000
