# The studies at toy size (seconds; used by the tests): same structure as config/studies.yaml.
error:
  g: 0.1
  seed: 0
  integrators: [eem, etd2]
  cases:
    - {K: 3, dt0: 1.0e-4, levels: 3, t_total: 0.2, t_burn: 0.05, realisations: 2}
  linear: {K: 3, dt0: 1.0e-4, levels: 2, t_total: 0.2, t_burn: 0.0, realisations: 2}
  statistics: {K: 3, dt: 2.0e-4, integrator: eem, t_measure: [0.1, 0.2], t_burn: 0.05, realisations: 3}
  precision: {K: 3, dt: 2.0e-4, integrator: eem, t_total: 0.2, t_burn: 0.05, realisations: 2}
  cv:
    cases:
      - {K: 3, g: [0.1], dt: 2.0e-4, t_burn: 0.02, block: 0.05, blocks: 4, realisations: 2}
  burnin: {K: 3, g: 0.1, dt: 2.0e-4, t_total: 0.2, block: 0.05, realisations: 3, inits: [flat, sce]}
dt_pair: {K: 3, g: [0, 0.1], dt: 2.0e-4, levels: 3, t_total: 0.2, t_burn: 0.05, realisations: 3}
start_bias: {K: 3, g: [0.1], dt: 2.0e-4, t_max: 0.1, block: 0.02, t_eq: 0.05, realisations: 2, rounds: 2}
stability:
  g: [0, 100]
  K: [3]
  integrators: [eem]
  multiples: [0.5, 4.0]
  steps: 200
