# The tolerance scenario that examples/make_measured.py draws the synthetic
# measured parts of examples/measured/ from: every error type that a part
# table holds, in unit mode (each pin, tooth, bore, cam and bearing its own
# value; each eccentricity its own direction), at a commercial tolerance class.
name: measured_example
error_types:
  pin_radial:           {mode: unit, distribution: {kind: normal, mean: 0.0, sd: 1.0}}
  pin_pitch:            {mode: unit, distribution: {kind: normal, mean: 0.0, sd: 1.0}}
  pin_radius:           {mode: unit, distribution: {kind: normal, mean: 0.0, sd: 0.5}}
  disc_profile_radial:  {mode: unit, distribution: {kind: normal, mean: 0.0, sd: 1.0}}
  disc_pitch:           {mode: unit, distribution: {kind: normal, mean: 0.0, sd: 1.0}}
  disc_bore:            {mode: unit, distribution: {kind: truncnorm, low: 0.0, high: 8.0, mean: 2.0, sd: 2.0}}
  cam_eccentricity:     {mode: unit, distribution: {kind: truncnorm, low: 0.0, high: 8.0, mean: 2.0, sd: 2.0}}
  carrier_hole:         {mode: unit, distribution: {kind: truncnorm, low: 0.0, high: 8.0, mean: 2.0, sd: 2.0}}
  carrier_assembly:     {mode: unit, distribution: {kind: truncnorm, low: 0.0, high: 8.0, mean: 2.0, sd: 2.0}}
  cam_bore_clearance:   {mode: unit, distribution: {kind: truncnorm, low: 0.0, high: 6.0, mean: 2.0, sd: 1.5}}
  crank_hole_clearance: {mode: unit, distribution: {kind: truncnorm, low: 0.0, high: 6.0, mean: 2.0, sd: 1.5}}
  carrier_clearance:    {mode: unit, distribution: {kind: truncnorm, low: 0.0, high: 6.0, mean: 2.0, sd: 1.5}}
operating: {load_torque_n_m: 784.0, output_speed_rpm: 15.0}
solver: {name: quasistatic, steps_per_crank_rev: 32}
seeds: {sobol: 1, montecarlo: 4242}
spec_metric: te_p2p
spec_limit_arcsec: 30.0
montecarlo: {n_samples: 8}
