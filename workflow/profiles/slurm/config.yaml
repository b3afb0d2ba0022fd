# SLURM: snakemake --profile workflow/profiles/slurm [--configfile config/paper.yaml]
#              --default-resources slurm_partition=<partition> slurm_account=<account>
# Proven on a real (single-node) SLURM by tests/test_cluster.py.  Every rule carries its own
# runtime/mem_mb, so --default-resources only needs the partition and account (leave either out to
# use the cluster's default partition / your default account).
executor: slurm
jobs: 100                 # jobs queued at once
retries: 2                # a job killed (time limit, preemption, node failure) is resubmitted and
                          # resumes from its checkpoint
rerun-incomplete: true
latency-wait: 60          # shared file systems can show a job's output late
printshellcmds: true
# Job states from squeue, not sacct: sacct reports a scancel'led job as "CANCELLED by <uid>", which
# snakemake-executor-plugin-slurm 2.8.0 does not recognise (it would wait for that job for ever; found
# by tests/test_cluster.py).  The plugin falls back to sacct by itself when the cluster's MinJobAge is
# too short for squeue to still list finished jobs.
slurm-status-command: squeue
set-resources:
  simulate:
    # One SLURM task per MPI rank (config `ranks`), one CPU each, MPI started with srun over PMI2
    # inside the job.  Serial jobs (ranks: 1) get no launcher.
    mpi: "'srun --mpi=pmi2' if threads > 1 else ''"
    cpus_per_task: 1
    runtime: 720          # minutes per simulate job; a job past it is checkpointed and resubmitted
    mem_mb: 4000          # per job (all ranks); a K = 20, R = 8 run peaks at ~180 MB per rank
