$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Workflow configuration of the rvmodel tolerance study (config/config.yaml,
  config/full.yaml): which scenarios to run, how to split and parallelise the
  work, where files go.  What a scenario contains is checked against
  workflow/schemas/scenario.schema.yaml and then by
  rvmodel.study.scenario.Scenario.
type: object
additionalProperties: false
required: [scenarios]
properties:
  scenarios:
    description: >
      Names of the scenarios to run; scenario NAME is read from
      <scenario_dir>/NAME.yaml and its outputs go to <results_dir>/NAME/.
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: string
      pattern: "^[A-Za-z0-9][A-Za-z0-9_-]*$"
  scenario_dir:
    description: >
      Folder of the scenario files, relative to the working directory (if it
      exists there) or else to the repository root.
    type: string
    minLength: 1
    default: config/scenarios
  scenario_overrides:
    description: >
      Deep-merged into every scenario before it is used (mappings are merged
      key by key, anything else replaced): the place to set the resolution and
      sample sizes of a run without editing the scenario files.
    $ref: "#/$defs/overrides"
    default: {}
  chunk_size:
    description: Design rows (model runs) per simulate job.
    type: integer
    minimum: 1
    default: 64
  threads:
    description: >
      Threads per job of the heavy rules; joblib runs n_jobs = threads model
      evaluations in parallel (BLAS, OpenMP and numba threads are capped at 1).
    type: object
    additionalProperties: false
    properties:
      simulate:
        type: integer
        minimum: 1
        default: 2
      local:
        type: integer
        minimum: 1
        default: 2
    default: {}
  results_dir:
    description: Root of the outputs (tables, plots, report, benchmarks).
    type: string
    minLength: 1
    default: results
  logs_dir:
    description: Root of the per-rule logs.
    type: string
    minLength: 1
    default: logs
  measured:
    description: >
      A measured data set (docs/measured.md): the TE of every unit of its
      assembly table and the selective assembly of its lots.  Left out: not run.
    type: object
    additionalProperties: false
    required: [dir, spec_limit_arcsec]
    properties:
      dir:
        description: The tables' folder, relative to the working directory (if it exists there) or the repository root.
        type: string
        minLength: 1
      simulation:
        description: How to run each unit, as the config of `rvmodel simulate` without errors (operating, solver, parameters).
        type: object
        propertyNames: {enum: [operating, solver, parameters]}
        default: {}
      spec_limit_arcsec: {type: number, exclusiveMinimum: 0}
      spec_metric: {enum: [te_p2p, te_max_abs], default: te_p2p}
      objective:
        description: yield (most units within spec) or worst (the least worst unit).
        enum: [yield, worst]
        default: yield
      n_random: {description: Random assemblies compared with., type: integer, minimum: 1, default: 200}
      seed: {description: Seed of the search's random starts and of the random assemblies., type: integer, minimum: 0, default: 0}

$defs:
  overrides:
    description: Partial scenario; the same sections as a scenario file, all optional.
    type: object
    additionalProperties: false
    properties:
      error_types:
        type: object
        propertyNames: {$ref: "scenario.schema.yaml#/$defs/error_type_id"}
        additionalProperties: {type: object}
      operating: {type: object}
      solver: {type: object}
      seeds: {type: object}
      spec_limit_arcsec: {type: number, exclusiveMinimum: 0}
      spec_metric: {enum: [te_max_abs, te_p2p]}
      limits: {type: object}
      surrogate: {type: object}
      rare_event: {type: object}
      allocation: {type: object}
      cam_missing_phase_deg: {type: number}
      readings: {type: object}
      compare_readings: {type: object}
      local: {type: object}
      sobol: {type: object}
      montecarlo: {type: object}
