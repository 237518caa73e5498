# A tight tolerance class: precision-ground cams, bores and pins.
# Pattern mode keeps the source's shapes for the profile and bore errors;
# unit mode draws the pins' and the carrier holes' own values (and, for the
# holes, a random direction each), as real parts vary unit to unit.
name: tight
error_types:
  pin_radial:          {mode: unit,    distribution: {kind: normal, mean: 0.0, sd: 0.5}}
  pin_pitch:           {mode: unit,    distribution: {kind: normal, mean: 0.0, sd: 0.5}}
  disc_profile_radial: {mode: pattern, distribution: {kind: uniform, low: -2.0, high: 2.0}}
  disc_pitch:          {mode: pattern, distribution: {kind: uniform, low: -2.0, high: 2.0}}
  disc_bore:           {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 3.0}}
  cam_eccentricity:    {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 3.0}}
  carrier_hole:        {mode: unit,    distribution: {kind: truncnorm, low: 0.0, high: 3.0, mean: 1.0, sd: 1.0}}
  carrier_assembly:    {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 3.0}}
  carrier_clearance:   {mode: pattern, distribution: {kind: uniform, low: 0.0, high: 3.0}}
  cam_bore_clearance:  {mode: pattern, distribution: {kind: truncnorm, low: 0.0, high: 3.0, mean: 1.5, sd: 0.75}}
operating: {load_torque_n_m: 784.0, output_speed_rpm: 15.0}
solver: {name: quasistatic, steps_per_crank_rev: 64}
seeds: {sobol: 20240602, montecarlo: 8}
spec_metric: te_p2p
spec_limit_arcsec: 60.0
cam_missing_phase_deg: 0.0
local: {magnitudes_um: {start: 0.5, stop: 3.0, num: 30}, rel_step: 0.05, nominal: true}
sobol: {n_base: 1024, second_order: false, n_resamples: 1000, conf_level: 0.95}
montecarlo: {n_samples: 2000}
