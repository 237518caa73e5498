"""Where numba keeps the compiled kernels.

numba's on-disk cache is keyed by each function's own source file, but a cached
kernel also contains the code of the kernels it calls from other files
(the solvers' time loops call the Newton iteration in assembly.py, which calls
the force laws).  Edit assembly.py alone and the cached time loops would still
run the old Newton code.  So the cache lives in a directory named by a hash of
every kernel source file and the numba version: any change to any kernel
starts a fresh cache.

The base directory is ``$RVMODEL_CACHE_DIR``, else ``$NUMBA_CACHE_DIR``, else
``~/.cache/rvmodel/numba`` (a temporary directory if that is not writable).

Warm-up.  The kernels numba compiles in a process and the ones it loads from
its cache can differ in the last bit of a result (docs/model.md,
"Reproducibility").  So that every process runs the same machine code, the
first model built with a new kernel version (:func:`ensure_kernels_cached`,
called by :func:`rvmodel.build_model` before any kernel runs) has the kernels
compiled in a subprocess (:mod:`rvmodel._warmup`, which runs both solvers on a
tiny case), and the process then loads them from the cache like every later
one.  Importing the package (a dry run of the workflow) compiles nothing.
``RVMODEL_NO_WARMUP=1`` skips it (the warm-up subprocess sets it for itself).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

KERNEL_FILES = ("_jit.py", "elements.py", "assembly.py", "lanes.py", "solvers/quasistatic.py",
                "solvers/dynamic.py")


def kernel_source_hash() -> str:
    import numba

    root = Path(__file__).parent
    digest = hashlib.sha256(numba.__version__.encode())
    for name in KERNEL_FILES:
        digest.update(name.encode())
        digest.update((root / name).read_bytes())
    return digest.hexdigest()[:16]


def configure_numba_cache() -> str:
    """Point numba's cache at the directory of this version of the kernels; returns it."""
    import numba

    base = os.environ.get("RVMODEL_CACHE_DIR") or os.environ.get("NUMBA_CACHE_DIR")
    if not base:
        base = os.path.join(os.path.expanduser("~"), ".cache", "rvmodel", "numba")
    path = os.path.join(base, kernel_source_hash())
    try:
        os.makedirs(path, exist_ok=True)
        if not os.access(path, os.W_OK):
            raise PermissionError(path)
    except OSError:
        path = os.path.join(tempfile.gettempdir(), "rvmodel-numba", kernel_source_hash())
        os.makedirs(path, exist_ok=True)
    numba.config.CACHE_DIR = path
    return path


_checked = False  # this process has made sure of the cache


def ensure_kernels_cached() -> None:
    """Run :func:`warm_up` on the configured cache, once per process."""
    global _checked
    if not _checked:
        import numba
        _checked = True
        warm_up(numba.config.CACHE_DIR)


def warm_up(path: str) -> None:
    """Compile the kernels into the cache at ``path`` in a subprocess, once per kernel
    version and source tree (numba keys its cache entries by the source's location)."""
    if os.environ.get("RVMODEL_NO_WARMUP") or os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return
    tree = str(Path(__file__).resolve().parent)
    marker = Path(path) / f"warm-{hashlib.sha256(tree.encode()).hexdigest()[:16]}"
    if marker.exists():
        return
    env = {**os.environ, "RVMODEL_NO_WARMUP": "1", "RVMODEL_CACHE_DIR": str(Path(path).parent)}
    env.pop("NUMBA_CACHE_DIR", None)
    # run from the directory holding the package, so that it imports this very tree
    done = subprocess.run([sys.executable, "-m", "rvmodel._warmup"], env=env, cwd=str(Path(tree).parent),
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if done.returncode == 0:
        marker.touch()
    # else: this process compiles the kernels itself, as it would without the warm-up
