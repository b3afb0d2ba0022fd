# The K ladder of the paper's experiment (issues 20 and 35): config/paper_long.yaml (K = 20) on the 57 x 57
# lattice K = 28, the same run options with dt = 0.5 x etd2's predicted stability limit at g = 0 (as
# paper_long.yaml's 2.25e-6 at K = 20; fvk.run.engine.predicted_dt_max), runs of T = 0.9 (max_lag 0.27).
# All four g at 10 seeds, published one folder per g as results/ladder/k28/gG from the kept runs (slim, in
# results/ladder/k28/runs while a g's seeds are made) by
#   snakemake --cores 2 --configfile config/ladder_k28.yaml --config 'g_values=[G]' seeds=10 results=results/ladder_run/k28_gG
#   fvk publish --results results/ladder_run/k28_gG --out results/ladder/k28/gG
# (seconds: no simulation).  Published, a g's runs left the tree; docs/results/data.md names the commit that restores
# them (to add seeds, raise seeds: the kept runs are not re-run).  A run: 12-55 min of stepping on one core with the
# machine's speed; 2.0-7.3 CPU h a g.  Figure and tables: fvk paper ladder, fvk paper continuum
# (docs/results/k-ladder.md).
g: [0, 0.01, 0.1, 1]
seeds: 10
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
