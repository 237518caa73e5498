"""Are the finite-difference sensitivities converged in the resolution?

For the source's smallest magnitude (e = 0.5 um, h = 0.025 um) and a large one
(10 um), the five-point S of max |TE| and of the peak-to-peak for each error
type, at several steps per crank revolution; prints S and its relative
difference from the finest resolution.

    python benchmarks/fd_convergence.py
"""

import numpy as np

from rvmodel import OperatingPoint, simulate, te_metrics
from rvmodel.study.catalogue import SECTION_6_TYPES, pattern_error_set
from rvmodel.methods.stencil import five_point_derivative, five_point_points

RESOLUTIONS = (32, 64, 128, 400)


def sensitivity(type_id, e, steps):
    points, h = five_point_points(e, 0.05)
    values = np.array([[te_metrics(simulate(pattern_error_set(type_id, x), None, OperatingPoint(), "quasistatic",
                                            steps_per_crank_rev=steps).te)[k]
                        for k in ("te_max_abs_arcsec", "te_p2p_arcsec")] for x in points])
    return five_point_derivative(values[0], values[1], values[2], values[3], h)


def main():
    print(f"{'error type':22s} {'e um':>5s} {'S':>5s} " + " ".join(f"{s:>22d}" for s in RESOLUTIONS))
    for type_id in SECTION_6_TYPES:
        for e in (0.5, 10.0):
            table = np.array([sensitivity(type_id, e, s) for s in RESOLUTIONS])  # (resolutions, 2 metrics)
            for m, metric in enumerate(("max|TE|", "p2p")):
                finest = table[-1, m]
                cells = [f"{v:10.5f} ({(v - finest) / finest if finest else 0.0:+.1e})" for v in table[:, m]]
                print(f"{type_id:22s} {e:5.1f} {metric:>7s} " + " ".join(f"{c:>22s}" for c in cells))


if __name__ == "__main__":
    main()
