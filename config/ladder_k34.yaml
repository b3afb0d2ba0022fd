# The K ladder beyond K = 28 (issue 35 item 2): the 69 x 69 lattice K = 34 at g = 0, with config/ladder_k28.yaml's
# run options and dt = 0.5 x etd2's predicted stability limit at g = 0, which falls as K^-4
# (fvk.run.engine.predicted_dt_max: 2.78e-7 against K = 28's 5.98e-7).  Priced before it runs by
#   fvk paper budget --config config/ladder_k34.yaml --time
# Runs kept (slim, 4.3 MB each) in results/ladder/k34/runs while its seeds are being made, so the sweep goes on
# across sessions: 53 min of stepping a run two at a time beside other work (~41 min alone; 2.1 x a K = 28 run, as
# priced).  Published from the kept runs (seconds) by
#   snakemake --cores 2 --configfile config/ladder_k34.yaml --config 'g_values=[0]' seeds=N results=results/ladder_run/k34_g0
#   fvk publish --results results/ladder_run/k34_g0 --out results/ladder/k34/g0
g: [0]
seeds: 3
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
keep_runs: results/ladder/k34/runs   # committed (fvk slim) while its seeds are being made (docs/results/data.md)
