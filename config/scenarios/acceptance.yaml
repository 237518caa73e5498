# The catalogue's acceptance figures as tolerance metrics: peak-to-peak TE, lost
# motion and torsional rigidity, each unit's torsion test run beside its TE
# revolution (docs/analyses.md, "Acceptance ranking").
#
# Unit-to-unit variation at a precision tolerance class, with the clearances
# that open lost motion: every cam needle bearing's radial clearance and every
# sun-planet mesh's backlash drawn on its own, beside the pins', cams' and
# carrier holes' own deviations (random phases).  The crank bearings in the
# carrier are preloaded tapered roller bearings in the RV-E series: no clearance
# here.  (With a clearance in both a crank's bearings and its cam bearings the
# crank shaft floats at low torque and the torsion test's Newton iteration does
# not converge: docs/analyses.md, "Acceptance ranking".)  The compliance
# outside the contacts (crank bending, carrier torsion) is the RV-80E estimate,
# so the rigidity is judged against the catalogue's 196 N m/arcmin.
name: acceptance
error_types:
  pin_radial:           {mode: unit, distribution: {kind: normal, mean: 0.0, sd: 1.0}}
  cam_eccentricity:     {mode: unit, distribution: {kind: uniform, low: 0.0, high: 3.0}}
  carrier_hole:         {mode: unit, distribution: {kind: truncnorm, low: 0.0, high: 4.0, mean: 1.5, sd: 1.0}}
  cam_bore_clearance:   {mode: unit, distribution: {kind: uniform, low: 0.0, high: 4.0}}
  sun_planet_backlash:  {mode: unit, distribution: {kind: uniform, low: 0.0, high: 30.0}}
operating: {load_torque_n_m: 784.0, output_speed_rpm: 15.0}   # RV-80E rated torque and speed
solver: {name: quasistatic, steps_per_crank_rev: 64}
compliance: rv80e_estimate
# the torsion test of every run: 0 -> +784 -> -784 -> +784 N m in steps of 49 N m
# (86 points with the +-3 % and +-50 % reading points), the input locked at 0 deg
acceptance: {points_per_quarter: 16, output_angle_deg: 0}
seeds: {sobol: 20240604, montecarlo: 10}
spec_metric: te_p2p
spec_limit_arcsec: 60.0
# the catalogue's figures for the RV-80E: lost motion at most 1 arcmin, rigidity 196 N m/arcmin
limits:
  lost_motion_arcmin: {max: 1.0}
  torsional_rigidity_n_m_per_arcmin: {min: 196.0}
local: {magnitudes_um: {start: 0.5, stop: 15.0, num: 30}, rel_step: 0.05, nominal: true}
sobol: {n_base: 1024, second_order: false, n_resamples: 1000, conf_level: 0.95}
montecarlo: {n_samples: 2000}
