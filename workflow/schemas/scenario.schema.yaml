$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Basic structure of a tolerance scenario (config/scenarios/*.yaml) after the
  workflow's scenario_overrides are merged in.  Checked at parse time so that
  a malformed scenario fails before any job runs; the full check (power-of-two
  n_base, distribution bounds, ...) is rvmodel.study.scenario.Scenario's.
type: object
additionalProperties: false
required: [error_types]
anyOf: [{required: [spec_limit_arcsec]}, {required: [limits]}]
properties:
  name: {type: string}
  error_types:
    description: Error types varied in the study, by id (spec section 8), magnitudes in um.
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/error_type_id"}
    additionalProperties: {$ref: "#/$defs/error_type"}
  operating:
    type: object
    additionalProperties: false
    properties:
      load_torque_n_m:
        description: Load on the carrier, N m; negative loads the back flanks.
        type: number
      output_speed_rpm:
        description: Output speed, rpm; negative turns the input the other way.
        type: number
        not: {const: 0}
  solver:
    type: object
    additionalProperties: false
    properties:
      name: {enum: [quasistatic, dynamic]}
      steps_per_crank_rev: {type: integer, minimum: 4}
      # dynamic solver only (rvmodel.solve_dynamic)
      numerical_damping: {type: number, minimum: 0, exclusiveMaximum: 0.5}
      run_in_revolutions: {type: number, minimum: 0}
      max_refinements: {type: integer, minimum: 0}
      resolution_tolerance_arcsec:
        description: TE change (arcsec) the resolution check accepts; null switches it off.
        oneOf: [{type: number, exclusiveMinimum: 0}, {type: "null"}]
  seeds:
    type: object
    additionalProperties: false
    properties:
      sobol: {type: integer, minimum: 0}
      montecarlo: {type: integer, minimum: 0}
  spec_limit_arcsec:
    description: Upper specification limit of spec_metric, arcsec.
    type: number
    exclusiveMinimum: 0
  spec_metric: {enum: [te_max_abs, te_p2p]}
  limits:
    description: >
      Metric column (unit in its name) -> {min, max}, in that unit; with
      spec_metric/spec_limit_arcsec, the scenario's limits.  The column names
      are checked by rvmodel (rvmodel.study.runner.LIMIT_METRICS).
    type: object
    additionalProperties:
      type: object
      additionalProperties: false
      minProperties: 1
      properties:
        min: {type: number}
        max: {type: number}
  acceptance:
    description: >
      The catalogue's torsion test in every run (lost motion, torsional rigidity
      beside the TE metrics); absent: TE only.  {} for the defaults.
    type: object
    additionalProperties: false
    properties:
      points_per_quarter:
        description: Torque steps from 0 to the rated torque; the path has 5 n + 1 points.
        type: integer
        minimum: 1
      output_angle_deg:
        description: Output angle(s), deg, at which the input is locked.
        oneOf: [{type: number}, {type: array, minItems: 1, items: {type: number}}]
      angles_per_revolution:
        description: Instead of output_angle_deg, this many angles evenly over a revolution.
        type: integer
        minimum: 1
      rated_torque_n_m:
        description: T_r of the load path, N m; default the magnitude of the operating load.
        type: number
        exclusiveMinimum: 0
  compliance:
    description: Parameter set of the parts outside the contacts (rvmodel.reducer.parameters.COMPLIANCE_SETS).
    enum: [contact_only, rv80e_estimate]
  surrogate: {type: object}     # fields: rvmodel.study.scenario.DECIDE_DEFAULTS
  rare_event: {type: object}
  allocation: {type: object}
  cam_missing_phase_deg: {type: number}
  readings:
    description: The source study's open readings (docs/model.md).
    type: object
    additionalProperties: false
    properties:
      cam_phases:
        oneOf:
          - enum: [disc1_cams_1_and_2, disc2_is_disc1_plus_180]
          - type: array
            minItems: 2
            maxItems: 2
            items: {type: array, minItems: 3, maxItems: 3, items: {type: number}}
      clearance_shape: {enum: [circular, per_axis]}
      palmgren_reading: {enum: [secant, slope]}
  compare_readings:
    description: Run the local study under every combination of the readings, at one magnitude (um).
    type: object
    additionalProperties: false
    required: [magnitude_um]
    properties:
      magnitude_um: {type: number, exclusiveMinimum: 0}
  local:
    type: object
    additionalProperties: false
    properties:
      magnitudes_um:
        oneOf:
          - type: array
            minItems: 1
            items: {type: number, exclusiveMinimum: 0}
          - type: object
            required: [start, stop, num]
            additionalProperties: false
            properties:
              start: {type: number, exclusiveMinimum: 0}
              stop: {type: number, exclusiveMinimum: 0}
              num: {type: integer, minimum: 1}
      rel_step: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5}
      nominal: {type: boolean}
      steps_per_crank_rev: {type: integer, minimum: 4}
  sobol:
    type: object
    additionalProperties: false
    properties:
      n_base: {type: integer, minimum: 2}
      second_order: {type: boolean}
      n_resamples: {type: integer, minimum: 2}
      conf_level: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      convergence_min_k: {type: integer, minimum: 1}
  montecarlo:
    type: object
    additionalProperties: false
    properties:
      n_samples: {type: integer, minimum: 2}

$defs:
  error_type_id:
    enum: [pin_radial, pin_pitch, pin_radius, disc_profile_radial, disc_pitch,
           disc_bore, cam_eccentricity, carrier_hole, carrier_assembly,
           carrier_clearance, cam_bore_clearance, crank_hole_clearance,
           sun_eccentricity, sun_assembly, planet_eccentricity, sun_planet_backlash]
  error_type:
    type: object
    additionalProperties: false
    required: [distribution]
    properties:
      mode: {enum: [pattern, unit]}
      distribution:
        type: object
        required: [kind]
        properties:
          kind: {enum: [uniform, normal, truncnorm]}
          low: {type: number}
          high: {type: number}
          mean: {type: number}
          sd: {type: number, exclusiveMinimum: 0}
        allOf:
          - if: {properties: {kind: {const: uniform}}}
            then: {required: [low, high]}
          - if: {properties: {kind: {const: normal}}}
            then: {required: [mean, sd]}
          - if: {properties: {kind: {const: truncnorm}}}
            then: {required: [low, high, mean, sd]}
