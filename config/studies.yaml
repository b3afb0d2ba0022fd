# Studies (snakemake --cores 2 studies): error against run time, and the stability map.
# Sized for a 2-core machine (~35 min in all); scale t_total / realisations up for sharper numbers.
error:
  g: 0.1
  seed: 0
  integrators: [eem, etd2, eem-sce]
  # one coupled dt ladder dt0 * 2^j (j < levels) per K; the coarsest level sits near eem's observed
  # stability limit (etd2 and eem-sce tolerate ~1.5x more)
  cases:
    - {K: 10, dt0: 3.0e-6, levels: 4, t_total: 0.6, t_burn: 0.2, realisations: 2}
    - {K: 20, dt0: 4.0e-7, levels: 3, t_total: 0.03, t_burn: 0.01, realisations: 2}
  linear:   {K: 10, dt0: 1.0e-5, levels: 3, t_total: 2.0, t_burn: 0.0, realisations: 4}   # starts stationary
  statistics: {K: 10, dt: 2.4e-5, integrator: eem, t_measure: [0.5, 1.0, 2.0, 4.0], t_burn: 1.0,
               realisations: 8}
  # single (float32) against double precision on the same noise
  precision: {K: 10, dt: 2.0e-5, integrator: eem, t_total: 2.5, t_burn: 0.5, realisations: 4}
  # SCE control variate (fvk/studies/cv.py): block means of one ensemble per (K, g), stationary start.
  # K = 10 blocks are 2.2 slowest correlation times long (independent); K = 20 blocks are short
  # (0.1 of it: the ratio of short-time averages), sized for a 2-core machine (~20 min)
  cv:
    cases:
      - {K: 10, g: [0, 0.1, 1], dt_fraction: 0.5, t_burn: 0.3, block: 0.5, blocks: 16, realisations: 2}
      - {K: 20, g: [0, 0.1, 1], dt_fraction: 0.5, t_burn: 0.02, block: 0.02, blocks: 16, realisations: 2}
  # relaxation of S(0) from a flat and from an SCE-stationary start (how much burn-in is needed)
  burnin: {K: 10, g: 0.1, dt_fraction: 0.5, t_total: 2.0, block: 0.05, realisations: 16, inits: [flat, sce]}
# the time-step bias of config/paper.yaml's and config/paper_long.yaml's rates (fvk study dtpair --config
# config/studies.yaml --out results/studies/dt_pair.nc; fvk fit --dt-bias corrects the sweep with it): etd2 at the
# sweep's dt and dt/2 on one Brownian path, 10 realisations of T = 0.15 from the SCE start per g (~9 CPU min per g here)
dt_pair: {K: 20, g: [0, 0.01, 0.1, 1], dt: 2.25e-6, integrator: etd2, init: sce, levels: 2, t_total: 0.15,
          t_burn: 0.05, realisations: 10, seed: 2}
# the start's bias of config/paper_long.yaml's S(0) estimators (the budget's burn-in; fvk paper budget
# --start-bias): per g, 2 rounds of 4 pairs, one from the SCE start and one stationary (relaxed t_eq = 1.2 first) on
# one noise, 0.8 time units each, blocks of 0.01 (~60 CPU min per g here; run per g with --g G and join them with
# fvk paper join), then one more round with --rounds 1 --seed 31, joined along the pairs (--along pair):
# results/studies/start_bias.nc, 12 pairs per g
start_bias: {K: 20, g: [0, 0.1], dt: 2.25e-6, integrator: etd2, init: sce, t_max: 0.8, block: 0.01, t_eq: 1.2,
             realisations: 4, rounds: 2, seed: 11, shells: 0.25}   # the budget's shells n <= n_max/4
stability:
  g: [0, 1, 100, 10000]
  K: [4, 10, 20, 40]
  integrators: [eem, etd2, eem-sce]
  multiples: [0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8]   # dt / predicted limit
  steps: 3000            # steps per case (divergence near the limit is a rare excursion: long runs)
