# The paper's experiment (Steinbock & Katzav) in longer runs: the 41 x 41 lattice (K = 20), g in {0, 0.01, 0.1, 1},
# 10 runs per g, T = 2.39 each: the project's reference sweep, every run kept (results/paper/runs) and published
# (results/paper).  Until 2026-12-15 this file was config/paper.yaml; config/paper.yaml is now the setting derived
# for error per CPU-second (1.0 h).  Budget (fvk paper budget --config config/paper_long.yaml
# [--derive], from committed K = 20 measurements; README, "The paper's experiment"): with the internal control
# variates, this setting's time-step bias measured by a coupled etd2 pair (results/studies/dt_pair.nc: S(0)
# 1.3-1.5 % low and Gamma_dyn as much high at g <= 0.1), the paper's own by a coupled eem pair at dt = 1e-6
# (results/studies/dt_pair_eem.nc: 2.4-2.9 % and 2.6-3.2 %) and the start's bias of S(0) measured by coupled starts
# (results/studies/start_bias.nc; Gamma_dyn's modelled, its first order gone in runs with each lag over its own
# t0), this setting's worst error over the shells n <= n_max/4, against 10 x 1e7 steps of plain eem at dt = 1e-6,
# is 0.60 for Gamma_stat (0.78 with its biases raised by 2 sigma; S(0)'s variance constants pooled with the coupled
# starts' stationary runs) and 0.60 for Gamma_dyn (0.78): it meets the paper's error at every shell, in 3.2 h on 2
# cores against 15 h.  Its options are kept so that the kept runs stay one sweep.  dt_bias: the fits also give the
# rates, ratio, C and kappa at dt -> 0 (fvk fit --dt-bias).  It differs from the paper in integrator, dt, run
# length, start and estimator.
g: [0, 0.01, 0.1, 1]
seeds: 10
K: 20
integrator: etd2          # 0.5 x its predicted stability limit at g = 0
dt: 2.25e-6
t_total: 2.39             # 1.06e6 steps per run
t_burn: 0.1               # after a stationary start (init: sce) the slow shells need little burn-in
init: sce                 # start in the Gaussian law S_n = n^2/(2 Gamma_SCE)
control_variate: sce      # shadow OU process at the lattice SCE rate: S = S_plain - (S_shadow - exact)
fft_planning: measure     # FFTW_MEASURE plans from one shared wisdom file (results/paper_run/fftw_wisdom.npz)
realisations: 1
ranks: 1
scene: full
observables: dynamic
cutoff: square
sample_every: 1
checkpoint_every: 300
results: results/paper_run     # publish: fvk publish --results results/paper_run --out results/paper
dt_bias: results/studies/dt_pair.nc   # fvk study dtpair --config config/studies.yaml (its dt_pair section)
keep_runs: results/paper/runs  # every finished run kept as a slim run file (fvk slim, ~1.25 MB), committed: the
                               # sweep goes on across sessions from what is committed (the merge reads these)
