# The K ladder beyond K = 28 (issue 35 item 2): the 69 x 69 lattice K = 34 at g = 0, with config/ladder_k28.yaml's
# run options and dt = 0.5 x etd2's predicted stability limit at g = 0, which falls as K^-4
# (fvk.run.engine.predicted_dt_max: 2.78e-7 against K = 28's 5.98e-7).  Priced before it ran by
#   fvk paper budget --config config/ladder_k34.yaml --time
# 10 seeds, published as results/ladder/k34/g0 from the kept runs (slim, 4.3 MB each, in results/ladder/k34/runs
# while the seeds were made, across sessions) by
#   snakemake --cores 2 --configfile config/ladder_k34.yaml --config 'g_values=[0]' seeds=10 results=results/ladder_run/k34_g0
#   fvk publish --results results/ladder_run/k34_g0 --out results/ladder/k34/g0
# (seconds: no simulation).  Published, the runs left the tree; docs/results/data.md names the commit that restores
# them (to add seeds, raise seeds: the kept runs are not re-run).  A run: 41-53 min of stepping on one core, 2.1 x a
# K = 28 run as priced; 7.6 CPU h recorded for the ten.
g: [0]
seeds: 10
K: 34
integrator: etd2
dt: 2.775e-7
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
results: results/ladder_run/k34
keep_runs: results/ladder/k34/runs   # committed (fvk slim) while its seeds were made (docs/results/data.md)
