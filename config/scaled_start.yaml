# A start nearer the stationary law (docs/investigations/scaled_start.md; a row of `fvk paper budget --table`): the
# paper's lattice, integrator, dt and estimators with the start scaled to the slow shells' measured S
# (init_scale_by_g) and no burn-in, T = 0.6, seeds 20-29 (independent of the paper sweep's 0-9); run for g = 0 and
# 0.1 (--config 'g_values=[0, 0.1]').  The budget with the coupled starts of this start does not let it meet the
# paper at the slow shells with the +2 sigma bias (worst 0.74 central, 1.09 +2 sigma; 18 pairs, pooled variance constants):
# config/paper.yaml adds the burn-in of 0.1 it needs.
g: [0, 0.01, 0.1, 1]
seeds: [20, 21, 22, 23, 24, 25, 26, 27, 28, 29]   # 10; disjoint from the paper sweep's 0-9 and the short runs' 10-19
K: 20
integrator: etd2          # 0.5 x its predicted stability limit at g = 0
dt: 2.25e-6
t_total: 0.6              # 2.67e5 steps per run
t_burn: 0.0
max_lag: 0.229            # the paper sweep's (largest lag 0.276): |n| = 1's fit window unchanged
init: sce                 # the Gaussian law S_n = scale x n^2/(2 Gamma_SCE), scale per g:
init_scale_by_g: {0: 1.44, 0.01: 1.43, 0.1: 1.38, 1: 1.13}   # fvk paper start-scale
control_variate: sce
controls: internal        # the fits' S_xfit uses the internal controls alone (no S_shadow: 10 % less a step)
fft_planning: measure
realisations: 1
ranks: 1
scene: full
observables: dynamic
cutoff: square
sample_every: 1
checkpoint_every: 300
results: results/scaled_start
dt_bias: results/studies/dt_pair.nc
