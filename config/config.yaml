# Embedded default sweep: the paper's shape (4 g x 10 seeds) on a small lattice with short runs, so that
# `snakemake --cores 2` finishes in minutes on a 2-core machine.  Only what differs from a run's defaults is
# set here; every other run option (K, dt, t_total, t_burn, integrator, control variate, ...) is
# RunConfig's default: `fvk simulate --help` lists them, and any of them can be set here or overridden:
#   snakemake --cores 2 --config Kmax=8 seeds=3 t_total=40
# (Kmax is K: snakemake's --config parser refuses one-letter keys).  Sweep keys left out: ranks 1 (no
# mpiexec), results "results" (the output folder).  tests/test_schema.py fails when this file repeats a
# run option's default.

g: [0, 0.01, 0.1, 1]      # bending parameters, one simulate job per (g, seed)
seeds: 10                 # a count (seeds 0..N-1) or a list of seeds
realisations: 2           # per run (default 4): 2 x 10 seeds per g is enough at this size and halves the time
checkpoint_every: 60      # wall seconds between checkpoints (default 300): runs here last minutes
