# The Snakemake catalog's test setup: `snakemake --directory .test --cores 2` runs the whole workflow on this
# tiny sweep in about half a minute (tests/test_workflow.py::test_tiny_sweep_end_to_end runs it so in CI).
# The same sweep as config/tiny.yaml (a test keeps the two equal), its results under .test/results.
g: [0, 0.1]
seeds: 2
K: 4
dt: 5.0e-4
t_total: 3.0
t_burn: 0.5
realisations: 2
ranks: 2
integrator: eem
scene: full
observables: dynamic
cutoff: square
sample_every: 1
checkpoint_every: 60
results: results
