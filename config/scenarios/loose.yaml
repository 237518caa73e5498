# A loose (commercial) tolerance class: the same families as tight.yaml with
# about three times the spread.
name: loose
error_types:
  pin_radial:          {mode: unit,    distribution: {kind: normal, mean: 0.0, sd: 2.0}}
  pin_pitch:           {mode: unit,    distribution: {kind: normal, mean: 0.0, sd: 2.0}}
  disc_profile_radial: {mode: pattern, distribution: {kind: uniform, low: -8.0, high: 8.0}}
  disc_pitch:          {mode: pattern, distribution: {kind: uniform, low: -8.0, high: 8.0}}
  disc_bore:           {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 10.0}}
  cam_eccentricity:    {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 10.0}}
  carrier_hole:        {mode: unit,    distribution: {kind: truncnorm, low: 0.0, high: 10.0, mean: 3.0, sd: 3.0}}
  carrier_assembly:    {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 10.0}}
  carrier_clearance:   {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 10.0}}
  cam_bore_clearance:  {mode: pattern, distribution: {kind: truncnorm, low: 0.0, high: 10.0, mean: 5.0, sd: 2.5}}
operating: {load_torque_n_m: 784.0, output_speed_rpm: 15.0}
solver: {name: quasistatic, steps_per_crank_rev: 64}
seeds: {sobol: 20240603, montecarlo: 9}
spec_metric: te_p2p
spec_limit_arcsec: 60.0
cam_missing_phase_deg: 0.0
local: {magnitudes_um: {start: 0.5, stop: 10.0, num: 30}, rel_step: 0.05, nominal: true}
sobol: {n_base: 1024, second_order: false, n_resamples: 1000, conf_level: 0.95}
montecarlo: {n_samples: 2000}
