# The K ladder of the paper's experiment (issue 20 item 4): config/paper_long.yaml (K = 20) on the 29 x 29
# lattice K = 14, the same run options with dt = 0.5 x etd2's predicted stability limit at g = 0 (as
# paper_long.yaml's 2.25e-6 at K = 20; `python -c "from fvk.run.engine import predicted_dt_max; ..."`).
# all four g and 10 seeds of T = 2.39, as config/paper_long.yaml.
# Figure and table: fvk paper ladder (README, "The K ladder").
g: [0, 0.01, 0.1, 1]
seeds: 10
K: 14
integrator: etd2
dt: 9.09e-6
t_total: 2.39
t_burn: 0.1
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

results: results/ladder_run/k14
keep_runs: results/ladder/k14/runs   # not committed: the sweep re-makes all 40 in ~50 min on 2 cores
