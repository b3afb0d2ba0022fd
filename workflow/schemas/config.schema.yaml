$schema: "https://json-schema.org/draft/2020-12/schema"
description: fvk sweep configuration (config/config.yaml)
type: object
additionalProperties: false
properties:
  g:
    type: array
    items: {type: number, minimum: 0}
    minItems: 1
    description: bending parameters
  seeds:
    oneOf:
      - {type: integer, minimum: 1}
      - {type: array, items: {type: integer, minimum: 0}, minItems: 1, uniqueItems: true}
    description: number of seeds (0..N-1) or explicit list
  K: {type: integer, minimum: 1, maximum: 512, description: lattice half-width}
  Kmax: {type: integer, minimum: 1, maximum: 512, description: alias of K for --config (snakemake rejects one-letter keys there)}
  g_values:
    oneOf:
      - {type: array, items: {type: [number, string]}, minItems: 1}
      - {type: [number, string]}
    description: alias of g for --config, e.g. --config 'g_values=[0, 0.1]'
  n_max: {type: [number, "null"], description: disk radius (cutoff disk; default K)}
  grid_M: {type: [integer, "null"], description: real-space grid M per axis (default the fastest exact size)}
  lags_per_level: {type: integer, minimum: 4, description: multi-tau lags per level}
  init_amplitude: {type: number, minimum: 0, description: random initial amplitude (init flat)}
  init: {type: string, enum: [flat, sce, bare], description: "start: flat, or stationary OU law at the SCE / bare rate"}
  control_variate: {type: string, enum: [auto, none, sce, bare], description: "shadow OU process (variance reduction); auto: sce in the full scene"}
  fft_planning: {type: string, enum: [estimate, measure], description: "FFTW planning (measure: shared wisdom)"}
  dt: {type: number, exclusiveMinimum: 0, description: time step}
  t_total: {type: number, exclusiveMinimum: 0, description: simulated time incl. burn-in}
  t_burn: {type: number, minimum: 0, description: burn-in}
  realisations: {type: integer, minimum: 1, description: realisations per run}
  ranks: {type: integer, minimum: 1, description: MPI ranks per simulate job}
  integrator: {type: string, enum: [eem, eem-sce, etd2], description: registered integrator (`fvk integrators`)}
  scene: {type: string, enum: [full, linear], description: "full, or linear (cubic term off)"}
  observables: {type: string, enum: [dynamic, static], description: "dynamic (S_n(t)) or static (S_n(0) only)"}
  cutoff: {type: string, enum: [square, disk], description: "square |nx|,|ny| <= K or disk |n| <= n_max"}
  sample_every: {type: integer, minimum: 1, description: correlator sampling interval in steps}
  precision: {type: string, enum: [double, single], description: "float64 (default) or float32 state and FFTs"}
  checkpoint_every: {type: number, exclusiveMinimum: 0, description: wall seconds between checkpoints of a simulate job}
  results: {type: string, description: output directory}
  keep_runs: {type: [string, "null"], description: "folder where each run is kept as a slim run file (fvk slim) that the merge reads; commit it to carry a sweep over sessions"}
  studies_config: {type: string, description: parameters of the studies target (default config/studies.yaml)}
required: [g, seeds, K, dt, t_total, t_burn, realisations, ranks]
