"""The RV reducer's physics: what the machine is, not how it is solved.

``geometry``
    The RV-80E's dimensions and the quantities derived from them (operating
    pressure angle, crank-axis radius, base radii, ratio).
``parameters``
    Contact laws, body inertias, damping, regularisation, the source's open
    readings of the stiffness and the dead zone, and the operating point.
``errors``
    The manufacturing errors and clearances of one unit (:class:`ErrorSet`).
``elements``
    The element list: which bodies each connection joins and its affine gap
    g = a(t) . q + b(t) (compiled: the solvers evaluate it at every step).
``model``
    :func:`build_model`: parameters, errors and operating point as the flat
    arrays the solvers consume.
"""
