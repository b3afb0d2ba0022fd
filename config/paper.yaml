# The paper's experiment (Steinbock & Katzav): 41 x 41 lattice, dt = 1e-6, 1e7 steps per run,
# 10 runs for each g.  Hours to days of CPU: run it on a cluster (workflow/profiles/slurm).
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
