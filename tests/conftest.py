"""Kernel warm-up of a test session with a cold cache (rvmodel/numerics/cache.py).

A session with tests that run the dynamic solver needs both kernel groups.  The
quasi-static group is compiled first (every model needs it); the dynamic group
is then compiled in the background, on the second core, while the test files
that do not name the dynamic solver run first.  A session of quasi-static
tests only never compiles the dynamic group.  With a warm cache all this is a
look at two marker files.
"""

from __future__ import annotations

import re
import threading

# how a test file names the dynamic solver: its name as a string, the solver, the lockstep kernels
_DYNAMIC = re.compile(r"[\"']dynamic[\"']|solve_dynamic|rvmodel\.numerics\.lanes|dynamic:|--solver dynamic")


def pytest_collection_modifyitems(session, config, items):
    needs = {}
    for item in items:
        if item.path not in needs:
            needs[item.path] = bool(_DYNAMIC.search(item.path.read_text()))
    if not any(needs.values()):
        return
    items.sort(key=lambda item: needs[item.path])  # stable: the order within each part is kept
    from rvmodel.numerics.cache import ensure_kernels_cached

    ensure_kernels_cached(("quasistatic",))
    threading.Thread(target=ensure_kernels_cached, args=(("dynamic",),), daemon=True,
                     name="rvmodel dynamic kernels").start()
