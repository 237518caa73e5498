"""Convergence study: TE metrics against steps per crank revolution.

For each case and each resolution S, prints max |TE| and peak-to-peak and their
relative change against the doubled resolution 2S.  The solvers' defaults are
chosen from this table (docs/model.md records the run).  The dynamic runs are
taken with the resolution check off (each at exactly its S).

    python benchmarks/convergence.py [--dynamic]
"""

import argparse
import time

import numpy as np

from rvmodel import ErrorSet, OperatingPoint, simulate, te_metrics

CASES = {
    "no errors": {},
    "cam eccentricity 5 um": {"cam_eccentricity": {"magnitude_um": 5, "phase_deg": [[90, 270, 0], [270, 180, 90]]}},
    "carrier hole 5 um": {"carrier_hole": {"magnitude_um": 5, "phase_deg": [60, 300, 180]}},
    "pin radial 0.5 um": {"pin_radial": {"deviation_um": (0.5 * np.sin(2 * 2 * np.pi * np.arange(40) / 40)).tolist()}},
    "cam-bore clearance 5 um": {"cam_bore_clearance": {"clearance_um": [[5, 5, 0], [5, 0, 5]]}},
}


# each run at exactly its resolution: the dynamic solver's check would refine the coarse ones
OPTIONS = {"quasistatic": {}, "dynamic": {"resolution_tolerance_arcsec": None}}


def study(solver, resolutions, operating):
    print(f"\n{solver} solver, {operating.load_torque:g} N m, {operating.output_speed_rpm:g} rpm")
    print(f"{'case':26s} {'S':>5s} {'max|TE| arcsec':>16s} {'p2p arcsec':>12s} {'d max|TE| vs 2S':>16s} "
          f"{'d p2p vs 2S':>12s} {'s/run':>7s}")
    for name, errors in CASES.items():
        values = []
        for steps in resolutions:
            start = time.perf_counter()
            m = te_metrics(simulate(ErrorSet.from_dict(errors), None, operating, solver,
                                    steps_per_crank_rev=steps, **OPTIONS[solver]).te)
            values.append((steps, m["te_max_abs_arcsec"], m["te_p2p_arcsec"], time.perf_counter() - start))
        for (s, mx, pp, dt), nxt in zip(values, values[1:] + [None]):
            dmx = f"{(mx - nxt[1]) / nxt[1]:+.2e}" if nxt else ""
            dpp = f"{(pp - nxt[2]) / nxt[2]:+.2e}" if nxt else ""
            print(f"{name:26s} {s:5d} {mx:16.6f} {pp:12.6f} {dmx:>16s} {dpp:>12s} {dt:7.3f}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--dynamic", action="store_true")
    args = parser.parse_args()
    simulate(steps_per_crank_rev=4)  # compile
    study("quasistatic", [8, 16, 32, 64, 128, 256, 512], OperatingPoint())
    if args.dynamic:
        simulate(solver="dynamic", steps_per_crank_rev=4)
        study("dynamic", [100, 200, 400, 800], OperatingPoint())
