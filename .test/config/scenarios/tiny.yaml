# The tests' and CI's scenario: three error types, coarse and small, so that the
# whole workflow runs in about a minute (tests/test_workflow.py), the decision
# analyses included (their rules, tables, figures and report sections).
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
surrogate: {max_degree: 3, q_norm: 0.75, n_bootstrap: 20, conf_level: 0.95, seed: 1}
rare_event: {n_samples: 40, conf_level: 0.95, seed: 2}
allocation:
  target_yield: 0.9
  metrics: [te_p2p_arcsec]
  n_train: 40
  n_test: 16
  n_samples: 2000
  n_verify: 40
  seed: 3
