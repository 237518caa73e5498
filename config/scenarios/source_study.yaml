# The source's sensitivity study (spec section 6): its ten error types, each
# in the source's fixed pattern (phases, sin(2 phi) shapes) scaled by one
# magnitude e, at the rated point of the RV-80E.
#
# Local study: e swept over the source's 0.5..15 um.  Global (Sobol', Monte
# Carlo): every magnitude uniform over the same 0..15 um band, independently.
# Resolution and sample sizes here are the paper-scale ones; config/config.yaml
# shrinks them for the default run through scenario_overrides.
name: source_study
error_types:
  pin_radial:          {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  pin_pitch:           {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  disc_profile_radial: {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  disc_pitch:          {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  disc_bore:           {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  cam_eccentricity:    {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  carrier_hole:        {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  carrier_assembly:    {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  carrier_clearance:   {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
  cam_bore_clearance:  {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 15.0}}
operating: {load_torque_n_m: 784.0, output_speed_rpm: 15.0}   # RV-80E rated torque and speed
solver: {name: quasistatic, steps_per_crank_rev: 64}
seeds: {sobol: 20240601, montecarlo: 7}
# Assumed acceptance limit on the peak-to-peak TE (the catalogue's convention
# for angular transmission error; max |TE| would include the load's wind-up).
spec_metric: te_p2p
spec_limit_arcsec: 60.0
cam_missing_phase_deg: 0.0        # disc 1 cam 3: phase missing in the source
# The source's open readings (docs/model.md): the defaults, and the local study
# at 5 um under every combination of them (results/source_study/readings.md).
readings: {cam_phases: disc1_cams_1_and_2, clearance_shape: circular, palmgren_reading: secant}
compare_readings: {magnitude_um: 5.0}
local: {magnitudes_um: {start: 0.5, stop: 15.0, num: 30}, rel_step: 0.05, nominal: true}
sobol: {n_base: 1024, second_order: false, n_resamples: 1000, conf_level: 0.95}
montecarlo: {n_samples: 2000}
# Deciding tolerances (docs/analyses.md): a polynomial-chaos surrogate of each
# metric, the yield at ppm by importance sampling of the model, and the
# least-cost widths for 99.73 % (cams twice as dear to tighten as the rest).
surrogate: {max_degree: 4, q_norm: 1.0, n_bootstrap: 200, conf_level: 0.95, seed: 11}
rare_event: {n_samples: 2000, conf_level: 0.95, seed: 12}
allocation:
  target_yield: 0.9973
  cost_weights: {cam_eccentricity: 2.0, cam_bore_clearance: 2.0}
  metrics: [te_p2p_arcsec]
  min_scale: 0.25
  max_scale: 2.0
  n_train: 800
  n_test: 200
  n_samples: 50000
  n_verify: 2000
  n_crude: 4000
  seed: 13
