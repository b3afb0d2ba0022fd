$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Parameters of the numerical studies (`fvk study KIND --config FILE`, the workflow's `studies`
  target; config/studies.yaml, config/studies_tiny.yaml). Times are in the model's units.
type: object
additionalProperties: false
required: []
$defs:
  ladder:
    type: object
    additionalProperties: false
    required: [K, dt0, levels, t_total, t_burn, realisations]
    properties:
      K: {type: integer, minimum: 1, description: lattice half-width}
      dt0: {type: number, exclusiveMinimum: 0, description: finest time step of the ladder dt0 * 2^j}
      levels: {type: integer, minimum: 2, description: rungs j = 0 .. levels-1}
      t_total: {type: number, exclusiveMinimum: 0, description: simulated time per rung, burn-in included}
      t_burn: {type: number, minimum: 0, description: burn-in}
      realisations: {type: integer, minimum: 2, description: realisations (jackknife needs two)}
  dt_choice:
    description: "either dt, or dt_fraction of the predicted stability limit"
    oneOf:
      - {required: [dt]}
      - {required: [dt_fraction]}
properties:
  error:
    type: object
    additionalProperties: false
    required: [g, integrators, cases, linear, statistics, precision]
    properties:
      g: {type: number, minimum: 0, description: bending parameter of the error studies}
      seed: {type: integer, minimum: 0, description: run seed}
      integrators: {type: array, items: {type: string}, minItems: 1, description: schemes compared}
      cases: {type: array, items: {$ref: "#/$defs/ladder"}, minItems: 1, description: one coupled dt ladder per K}
      linear: {$ref: "#/$defs/ladder", description: linear scene against exact OU (stationary start)}
      statistics:
        type: object
        additionalProperties: false
        required: [K, dt, integrator, t_measure, t_burn, realisations]
        properties:
          K: {type: integer, minimum: 1}
          dt: {type: number, exclusiveMinimum: 0}
          integrator: {type: string}
          t_measure: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2}
          t_burn: {type: number, minimum: 0}
          realisations: {type: integer, minimum: 2}
      precision:
        type: object
        additionalProperties: false
        required: [K, dt, integrator, t_total, t_burn, realisations]
        properties:
          K: {type: integer, minimum: 1}
          dt: {type: number, exclusiveMinimum: 0}
          integrator: {type: string}
          t_total: {type: number, exclusiveMinimum: 0}
          t_burn: {type: number, minimum: 0}
          realisations: {type: integer, minimum: 2}
      cv:
        type: object
        additionalProperties: false
        required: [cases]
        properties:
          cases:
            type: array
            minItems: 1
            items:
              type: object
              additionalProperties: false
              required: [K, g, t_burn, block, blocks, realisations]
              allOf: [{$ref: "#/$defs/dt_choice"}]
              properties:
                K: {type: integer, minimum: 1}
                g: {type: array, items: {type: number, minimum: 0}, minItems: 1}
                dt: {type: number, exclusiveMinimum: 0}
                dt_fraction: {type: number, exclusiveMinimum: 0}
                t_burn: {type: number, minimum: 0}
                block: {type: number, exclusiveMinimum: 0, description: length of one block mean}
                blocks: {type: integer, minimum: 2}
                realisations: {type: integer, minimum: 1}
      burnin:
        type: object
        additionalProperties: false
        required: [K, g, t_total, block, realisations, inits]
        allOf: [{$ref: "#/$defs/dt_choice"}]
        properties:
          K: {type: integer, minimum: 1}
          g: {type: number, minimum: 0}
          dt: {type: number, exclusiveMinimum: 0}
          dt_fraction: {type: number, exclusiveMinimum: 0}
          t_total: {type: number, exclusiveMinimum: 0}
          block: {type: number, exclusiveMinimum: 0}
          realisations: {type: integer, minimum: 2}
          inits: {type: array, items: {type: string, enum: [flat, sce, bare]}, minItems: 1}
  dt_pair:
    description: >
      The time-step bias of a sweep's rates (fvk study dtpair; fvk fit --dt-bias corrects the sweep with it):
      a coupled ladder at dt/2^(levels-1), ..., dt/2, dt per g.
    type: object
    additionalProperties: false
    required: [K, g, dt, t_total, t_burn, realisations]
    properties:
      K: {type: integer, minimum: 1, description: the sweep's lattice half-width}
      g: {type: array, items: {type: number, minimum: 0}, minItems: 1}
      dt: {type: number, exclusiveMinimum: 0, description: the sweep's time step (the ladder's coarsest)}
      integrator: {type: string, description: "the sweep's integrator (default etd2)"}
      init: {enum: [flat, sce, bare], description: "the start (default sce)"}
      levels: {type: integer, minimum: 2, description: "rungs (default 2; 3 also observes the order)"}
      t_total: {type: number, exclusiveMinimum: 0, description: simulated time per realisation, burn-in included}
      t_burn: {type: number, minimum: 0, description: burn-in}
      realisations: {type: integer, minimum: 2, description: realisations (jackknife needs two)}
      seed: {type: integer, minimum: 0}
  start_bias:
    description: >
      The start's bias of a sweep's S(0) estimators (fvk study startbias; fvk paper budget --start-bias
      uses it): per g, rounds of R pairs, one from the sweep's start and one stationary, on one noise.
    type: object
    additionalProperties: false
    required: [K, g, dt, t_max, block, t_eq, realisations]
    properties:
      K: {type: integer, minimum: 1, description: the sweep's lattice half-width}
      g: {type: array, items: {type: number, minimum: 0}, minItems: 1}
      dt: {type: number, exclusiveMinimum: 0, description: the sweep's time step}
      integrator: {type: string, description: "the sweep's integrator (default etd2)"}
      init: {enum: [flat, sce, bare], description: "the sweep's start (default sce)"}
      init_scale: {type: number, exclusiveMinimum: 0, description: "the sweep's start scale (RunConfig init_scale; default 1)"}
      t_max: {type: number, exclusiveMinimum: 0, description: simulated time per pair after the start}
      block: {type: number, exclusiveMinimum: 0, description: "block length: windows are whole blocks"}
      t_eq: {type: number, exclusiveMinimum: 0, description: relaxation of the stationary states before the first round}
      realisations: {type: integer, minimum: 2, description: pairs per round (jackknife needs two)}
      rounds: {type: integer, minimum: 1, description: "rounds (default 1); each round's stationary runs go on from the last's"}
      shells: {type: number, exclusiveMinimum: 0, maximum: 1, description: "the shells n <= shells x n_max kept (default 1)"}
      seed: {type: integer, minimum: 0}
  stability:
    type: object
    additionalProperties: false
    required: [g, K, integrators, multiples, steps]
    properties:
      g: {type: array, items: {type: number, minimum: 0}, minItems: 1}
      K: {type: array, items: {type: integer, minimum: 1}, minItems: 1}
      integrators: {type: array, items: {type: string}, minItems: 1}
      multiples: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1, description: dt / predicted limit}
      steps: {type: integer, minimum: 1, description: steps per case}
