# A sweep small enough for the test suite (seconds): 2 g x 2 seeds on a 9 x 9 lattice.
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
results: results/tiny
