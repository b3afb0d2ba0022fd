# The K ladder on the disk cutoff (issue 20 item 4): config/ladder_k10.yaml with the modes |n| <= n_max = 10
# only (no corners: the cutoff is isotropic, the lattice's own anisotropy stays), dt = 0.5 x etd2's predicted
# stability limit at g = 0 on this disk.  10 seeds of T = 2.39 per g.
# Table and figures: fvk paper ladder (README, "The K ladder").
g: [0, 0.01, 0.1, 1]
seeds: 10
K: 10
cutoff: disk
n_max: 10
integrator: etd2
dt: 6.85e-5
t_total: 2.39
t_burn: 0.1
init: sce
control_variate: sce
fft_planning: measure
realisations: 1
ranks: 1
scene: full
observables: dynamic
sample_every: 1
checkpoint_every: 300
results: results/ladder_run/disk_k10
keep_runs: results/ladder/disk_k10/runs   # not committed: the sweep re-makes them in ~5 min on 2 cores
