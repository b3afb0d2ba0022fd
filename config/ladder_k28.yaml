# The K ladder of the paper's experiment (issue 20 item 4): config/paper_long.yaml (K = 20) on the 57 x 57
# lattice K = 28, the same run options with dt = 0.5 x etd2's predicted stability limit at g = 0 (as
# paper_long.yaml's 2.25e-6 at K = 20; `python -c "from fvk.run.engine import predicted_dt_max; ..."`).
# All four g, 3 seeds of T = 0.9 each (~33 CPU min per run on this machine; K = 28 costs 7.3 x K = 20 per unit
# time): results/ladder/k28.  Raise seeds to go on (issue 35: 10 per g): new runs are kept in results/ladder/k28/runs
# too.  Seeds 0-2 of g = 0.01, 0.1 were made before the runs carried each lag's own-t0 zero lags (S_plain_zero,
# S_cross_zero), which fvk merge refuses to mix with newer runs: those six kept runs left the tree (the 3-seed sweep
# results/ladder/k28 is published from them; `git checkout d52a104 -- results/ladder/k28/runs` restores them) and are re-run
# (g = 0.01: 0-9 kept in the new format; g = 0.1 has its ten, published as results/ladder/k28_g0.1 as g = 0 below, its runs: git checkout
# 185d24a -- results/ladder/k28/runs/g0.1).  g = 0 has 10 new-format seeds (35-55 min of stepping each, 7.3 CPU h in all),
# published as results/ladder/k28_g0 by
#   snakemake --cores 2 --configfile config/ladder_k28.yaml --config 'g_values=[0]' seeds=10 results=results/ladder_run/k28_g0
#   fvk publish --results results/ladder_run/k28_g0 --out results/ladder/k28_g0
# (seconds from the kept runs: no simulation).  Published, its runs left the tree (docs/results/data.md: in git
# history, `git checkout 8f5af11 -- results/ladder/k28/runs/g0` restores them to add seeds).
# g = 1 has 10 seeds too (6.8 CPU h), published the same way as results/ladder/k28_g1 (its runs: git checkout 097d963 --
# results/ladder/k28/runs/g1).
# Figure and table: fvk paper ladder, fvk paper continuum (docs/results/k-ladder.md).
g: [0, 0.01, 0.1, 1]
seeds: 3
K: 28
integrator: etd2
dt: 5.98e-7
t_total: 0.9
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
max_lag: 0.27              # reach the |n| = 1 decay as at K = 20 (0.276) although the run is shorter
results: results/ladder_run/k28
keep_runs: results/ladder/k28/runs   # committed (fvk slim): the sweep goes on across sessions from them
