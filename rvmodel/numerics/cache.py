"""Where numba keeps rvmodel's compiled kernels, and the one warm-up that fills it.

Cache directory.  numba's on-disk cache is keyed by each function's own source
file, but a cached kernel also contains the code of the kernels it calls from
other files (the solvers' time loops call the Newton iteration in newton.py,
which calls the force laws).  Edit laws.py alone and the cached time loops
would still run the old Newton code.  So rvmodel's kernels are cached in a
directory named by a hash of every kernel source file, the numba version and
the Python version (:func:`kernel_source_hash`): any change to any kernel
starts a fresh cache.

The base directory is ``$RVMODEL_CACHE_DIR``, else ``~/.cache/rvmodel/numba``
(a temporary directory if that is not writable).  A cache locator of rvmodel's
own (:class:`KernelCacheLocator`) places the kernels of files under this
package there, by their path inside the package and their content, not by
where the tree lies or when it was written: two copies of the same sources (a
git worktree, a CI clone) share one compiled cache.  numba's configuration
(``numba.config.CACHE_DIR``) is left alone, so the other libraries of the
process cache where they always do.

Warm-up.  The kernels numba compiles in a process and the ones it loads from
its cache can differ in the last bit of a result (docs/model.md,
"Reproducibility").  So that every process runs the same machine code, the
kernels of a group are compiled in a subprocess (:mod:`rvmodel.numerics.warmup`) the
first time a process on this machine needs them (:func:`ensure_kernels_cached`),
and the process then loads them from the cache like every later one.  The
groups are what a run needs: ``quasistatic`` (the one-set kernels: the
quasi-static solver and the element forces; asked for by
:func:`rvmodel.build_model`) and ``dynamic`` (the Newmark time loop and its
lockstep kernels; asked for by the dynamic solver), so that a quasi-static run
never waits for the dynamic kernels.  The dynamic group is compiled after the
quasi-static one, with its one-set kernels loaded from the cache, always in the
same way.  Concurrent processes (the jobs of a workflow, the tests) wait on a
file lock for the one warm-up, and a line on stderr says what is being compiled
and that it happens once per machine and kernel version.  A failed warm-up says
so, with its stderr; the process then compiles what it needs itself.
``RVMODEL_NO_WARMUP=1`` skips the warm-up (the warm-up subprocess sets it for
itself).  Importing the package (a dry run of the workflow) compiles nothing.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from numba.core import caching

__all__ = ["KERNEL_FILES", "GROUPS", "kernel_source_hash", "cache_directory", "install_cache_locator",
           "KernelCacheLocator", "ensure_kernels_cached", "warm_up"]

PACKAGE = Path(__file__).resolve().parents[1]  # rvmodel/
KERNEL_FILES = ("numerics/jit.py", "reducer/elements.py", "reducer/laws.py", "numerics/assembly.py",
                "numerics/linalg.py", "numerics/newton.py", "numerics/lanes.py",
                "solvers/quasistatic.py", "solvers/dynamic.py")

# each group: what it holds, the one-core compile time measured for it (s), the groups it
# needs first (a dynamic run starts from a quasi-static equilibrium)
GROUPS = {
    "quasistatic": ("the quasi-static solver's kernels", 60, ()),
    "dynamic": ("the dynamic solver's kernels", 150, ("quasistatic",)),
}


@functools.cache
def kernel_source_hash() -> str:
    """16 hex digits of a hash of every kernel source file, numba's and Python's versions."""
    import numba

    digest = hashlib.sha256(f"numba {numba.__version__} python {sys.version_info[:2]}".encode())
    for name in KERNEL_FILES:
        digest.update(name.encode())
        digest.update((PACKAGE / name).read_bytes())
    return digest.hexdigest()[:16]


@functools.cache
def cache_directory() -> str:
    """The directory of this version of the kernels (created; writable)."""
    base = os.environ.get("RVMODEL_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "rvmodel",
                                                                 "numba")
    path = os.path.join(base, kernel_source_hash())
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        path = os.path.join(tempfile.gettempdir(), "rvmodel-numba", kernel_source_hash())
        os.makedirs(path, exist_ok=True)
    return path


class KernelCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba cache locator for the functions of rvmodel's own source files.

    Entries go to ``cache_directory()/<the file's folder inside the package>``,
    stamped with a hash of the file's content: the tree's location and the
    files' mtimes play no part.  Other files get no locator from it (numba
    tries its own next).
    """

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        folder = Path(py_file).resolve().parent.relative_to(PACKAGE.parent)
        self._cache_path = os.path.join(cache_directory(), ".".join(folder.parts))

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return _content_hash(self._py_file)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not Path(py_file).resolve().is_relative_to(PACKAGE):
            return None
        return super().from_function(py_func, py_file)


@functools.cache
def _content_hash(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def install_cache_locator() -> str:
    """Put :class:`KernelCacheLocator` first among numba's locators (before any kernel
    module is imported: a kernel finds its cache when it is decorated); returns the
    cache directory."""
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    if KernelCacheLocator not in impl._locator_classes:
        impl._locator_classes.insert(0, KernelCacheLocator)
    return cache_directory()


_ready: set[str] = set()  # the groups this process has made sure of


def ensure_kernels_cached(solvers=("quasistatic",)) -> None:
    """Make sure the kernel groups these solvers need are in the cache (see the module
    docstring), once per process; a no-op when they are.

    >>> ensure_kernels_cached(("quasistatic",))
    """
    groups = _with_prerequisites(solvers)
    missing = [group for group in groups if group not in _ready]
    if missing:
        warm_up(cache_directory(), missing)
        _ready.update(missing)


def _with_prerequisites(solvers) -> list[str]:
    ordered: list[str] = []
    for name in solvers:
        if name not in GROUPS:
            raise ValueError(f"solvers: expected some of {sorted(GROUPS)}, got {name!r}")
        for group in (*GROUPS[name][2], name):
            if group not in ordered:
                ordered.append(group)
    return ordered


def _machine() -> str:
    """What numba's cache entries are keyed by besides the source: target and CPU."""
    from numba.core.registry import cpu_target
    magic = cpu_target.target_context.codegen().magic_tuple()
    return hashlib.sha256(repr(magic).encode()).hexdigest()[:12]


def _say(message: str) -> None:
    print(f"rvmodel: {message}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def _locked(path: Path):
    """An exclusive lock on ``path`` (fcntl.flock; released when the process ends)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock, concurrent warm-ups compile side by side
        yield
        return
    with open(path, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            _say(f"waiting for another process compiling the kernels ({path.parent})")
            fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def warm_up(path: str, groups=("quasistatic",)) -> None:
    """Compile the kernel ``groups`` into the cache at ``path``, each in a subprocess
    (``python -m rvmodel.numerics.warmup GROUP``), unless its marker says it is there.

    One process at a time: the others wait on the lock and then find the marker.
    """
    if os.environ.get("RVMODEL_NO_WARMUP") or os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return
    folder = Path(path)
    machine = _machine()

    def marker(group):
        return folder / f"warm-{group}-{machine}"

    if all(marker(group).exists() for group in groups):
        return
    with _locked(folder / "warm.lock"):
        for group in groups:
            if marker(group).exists():  # done while this process waited
                continue
            what, seconds, _ = GROUPS[group]
            _say(f"compiling {what} (about {seconds} s of one core; once per machine and kernel version, "
                 f"into {folder})")
            started = time.monotonic()
            done = _run_warm_up(group, folder)
            elapsed = time.monotonic() - started
            if done.returncode == 0:
                marker(group).touch()
                _say(f"compiled {what} in {elapsed:.0f} s")
            else:
                _say(f"the warm-up compiling {what} failed (exit status {done.returncode}); this process "
                     f"compiles what it needs itself.  Its stderr:\n{done.stderr.rstrip()}")


def _run_warm_up(group: str, folder: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "RVMODEL_NO_WARMUP": "1", "RVMODEL_CACHE_DIR": str(folder.parent)}
    # run from the directory holding the package, so that it imports this very tree
    return subprocess.run([sys.executable, "-m", "rvmodel.numerics.warmup", group], env=env, cwd=str(PACKAGE.parent),
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
