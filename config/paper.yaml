# The paper's experiment (Steinbock & Katzav): 41 x 41 lattice, dt = 1e-6, 1e7 steps per run,
# 10 runs for each g.  Hours to days of CPU: run it on a cluster (workflow/profiles/slurm).
# Projected on a 2-core machine: 28.5 h (benchmarks/project_paper.py).  The studies (README) find eem
# at dt = 1e-6 biased by ~3 % in S(0) at the top of the lattice (1.2 % mid); integrator: etd2 with
# dt: 8.0e-7 keeps every shell within 1 % at 2.2 x the cost.
g: [0, 0.01, 0.1, 1]
seeds: 10
K: 20
dt: 1.0e-6
t_total: 10.0             # 1e7 steps
t_burn: 1.0
realisations: 1
ranks: 1
integrator: eem
scene: full
observables: dynamic
cutoff: square
sample_every: 1
checkpoint_every: 300
results: results/paper
