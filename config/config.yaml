# Embedded default sweep (control_variate: auto = sce in the full scene, README): the paper's shape (4 g x 10 seeds) on a 13 x 13 lattice with
# short runs, so that `snakemake --cores 2` finishes in minutes on a 2-core machine.
# Top-level keys can be overridden on the command line: snakemake --config Kmax=8 seeds=3
# (Kmax is K: snakemake's --config parser refuses one-letter keys)

g: [0, 0.01, 0.1, 1]      # bending parameters, one simulate job per (g, seed)
seeds: 10                 # a count (seeds 0..N-1) or a list of seeds
K: 6                      # lattice half-width: modes |nx|, |ny| <= K (n_max = K*sqrt(2))
dt: 2.0e-4                # time step: 0.62 x eem's predicted stability limit 3.2e-4 at g = 0 (3.5e-4 at
                          # g = 0.1; `fvk simulate` warns above 0.7 x for long runs)
t_total: 20.0             # simulated time per run, burn-in included
t_burn: 2.0               # burn-in discarded before measuring
realisations: 2           # realisations per run (batched; spread over `ranks` MPI ranks)
ranks: 1                  # MPI ranks per simulate job (1: no mpiexec)
integrator: eem           # see `fvk integrators`
scene: full               # full | linear (cubic term off)
observables: dynamic      # dynamic (S_n(t)) | static (S_n(0) only; no fits of decay rates)
cutoff: square            # square | disk
sample_every: 1           # correlator sampling interval in steps
checkpoint_every: 60      # wall seconds between checkpoints of a simulate job
results: results          # output directory
