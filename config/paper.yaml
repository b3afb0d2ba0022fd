# The paper's experiment (Steinbock & Katzav): the 41 x 41 lattice (K = 20), g in {0, 0.01, 0.1, 1}, 10 runs per g,
# re-derived for error per CPU-second.  The paper ran 1e7 steps of dt = 1e-6 per run and names no integrator; this
# setting differs from it in integrator, dt, run length, start and estimator: the internal control variates, each
# lag normalised over its own t0 (Gamma_dyn's start bias gone at first order) and a start nearer the stationary law
# (the SCE Gaussian's variance times S/S_SCE at the slow shells, measured by config/paper_long.yaml's sweep: python
# fvk paper start-scale).  Budget (fvk paper budget [--derive], from committed K = 20
# measurements; README, "The paper's experiment"): worst error over the shells n <= n_max/4, against 10 x 1e7 steps
# of plain eem at dt = 1e-6, 0.64 for Gamma_stat (0.95 with its biases raised by 2 sigma) and 0.72 for Gamma_dyn
# (0.85), in 0.58-1.67 h on 2 cores as the VM goes, 0.053-0.060 of the paper's budget timed beside it.  The burn-in
# of 0.1 is what the start bias measured by coupled starts of this start (results/studies/start_bias_scaled.nc,
# 18 pairs, +2 sigma) asks for.  Its whole sweep took 49 min here (median 130 s a run, two at a time) and has every
# rate at n <= n_max/4 within its errors and fit-window systematics of config/paper_long.yaml's at every g (README,
# "The paper's experiment in an hour").  Until 2026-12-15 this file was config/paper_fast.yaml, and
# config/paper.yaml held what is now config/paper_long.yaml; until 2026-12-20 it ran double precision on seeds 20-29.
# Not kept per run; its whole sweep is published in results/paper_1h (fits, shells, figures: fvk publish).
g: [0, 0.01, 0.1, 1]
seeds: [90, 91, 92, 93, 94, 95, 96, 97, 98, 99]   # 10, disjoint from every other sweep's and study's (the double runs of
                                                   # this setting until 2026-12-20 used 20-29, the S(0) target 70-89)
K: 20
integrator: etd2          # 0.5 x its predicted stability limit at g = 0
dt: 2.25e-6
t_total: 0.715            # 3.18e5 steps per run
t_burn: 0.1               # the start bias measured by coupled starts of this start (+2 sigma) needs it
max_lag: 0.229            # paper_long.yaml's sweep's (largest lag 0.276): |n| = 1's fit window unchanged
init: sce                 # the Gaussian law S_n = scale x n^2/(2 Gamma_SCE), scale per g:
init_scale_by_g: {0: 1.44, 0.01: 1.43, 0.1: 1.38, 1: 1.13}   # fvk paper start-scale
control_variate: sce
controls: internal        # the fits' S_xfit uses the internal controls alone (no S_shadow: 10 % less a step)
fft_planning: measure
precision: single         # 1.15-1.17 x faster with the controls (its correlator in float32 too: bench_precision --config,
                          # 2026-12-20); the same noise's double run differs by <= 0.016 of a
                          # seed-to-seed sigma (docs/investigations/single_precision.md)
realisations: 1
ranks: 1
scene: full
observables: dynamic
cutoff: square
sample_every: 1
checkpoint_every: 300
results: results/paper_fast_run   # publish: fvk publish --results results/paper_fast_run --out results/paper_1h
dt_bias: results/studies/dt_pair.nc
