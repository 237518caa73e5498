# The tests' and CI's scenario: three error types, coarse and small, so that the
# whole workflow runs in about a minute (tests/test_workflow.py).
name: tiny
error_types:
  cam_eccentricity:
    mode: pattern
    distribution: {kind: uniform, low: 0.0, high: 10.0}
  cam_bore_clearance:
    mode: pattern
    distribution: {kind: uniform, low: 0.0, high: 10.0}
  carrier_hole:
    mode: pattern
    distribution: {kind: uniform, low: 0.0, high: 10.0}
operating: {load_torque_n_m: 784.0, output_speed_rpm: 15.0}
solver: {name: quasistatic, steps_per_crank_rev: 8}
seeds: {sobol: 11, montecarlo: 12}
spec_metric: te_p2p
spec_limit_arcsec: 40.0
local: {magnitudes_um: [2.0, 6.0], rel_step: 0.05, nominal: true}
sobol: {n_base: 8, second_order: false, n_resamples: 20, conf_level: 0.95}
montecarlo: {n_samples: 16}
