# The budget's start-bias models tested where they bite (docs/investigations/short_runs.md): config/paper_long.yaml's
# lattice, integrator, dt, start and estimators, but runs of T = 0.45 after t_burn = 0.05 (a fifth of the paper
# sweep's), g = 0 and 0.1, 10 seeds disjoint from the paper sweep's (10-19: independent noise), max_lag kept at
# the paper sweep's 0.229 (its largest lag 0.276, so |n| = 1's fit window is the same).  Compared shell by shell with
# the paper sweep (results/paper/gamma.nc) by fvk paper compare.  Made twice: before and with each lag's
# zero lags over its own t0 (--config results=results/short_runs_own; short_runs_own_gamma.nc).
g: [0, 0.1]
seeds: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
K: 20
integrator: etd2
dt: 2.25e-6
t_total: 0.5
t_burn: 0.05
max_lag: 0.229
init: sce
control_variate: sce
fft_planning: measure
realisations: 1
ranks: 1
scene: full
observables: dynamic
cutoff: square
sample_every: 1
checkpoint_every: 300
results: results/short_runs
