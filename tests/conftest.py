"""How a test session uses the machine's cores: one pytest-xdist worker per core
(pyproject's addopts), one thread in each, the kernels compiled beside the tests, the
longest files first.

Threads.  The workers, and every process a test starts, run one BLAS/OpenMP thread, as
the workflow's jobs do (workflow/rules/common.smk): the parallelism is one worker per
core.  Two OpenBLAS threads in each of two workers on two cores spin while they wait for
each other; the surrogate tests took ten times the CPU of one thread.

Kernel warm-up (rvmodel/numerics/cache.py).  A test file needs no kernels, the
quasi-static group, or the dynamic group too (:func:`needs`, by the names the file
uses).  With a cold cache, a background process started once the tests are collected
compiles the quasi-static group, then the dynamic group if a collected file needs it,
while the workers run the files that need no kernels.  Before each test, its worker
makes sure of the groups its file needs (a no-op once they are cached; while they
compile it waits on the warm-up's lock), so no kernel is ever compiled inside a test
process.  While the background process compiles, the workers run one test at a time
(a token lock): the compile is what the dynamic solver's tests wait for at the end, so
it gets a core to itself.  The background process is ended with the session if it is
still running (the groups it finished stay cached).  With a warm cache all this is a
look at two marker files.

Order.  With ``--dist loadfile --no-loadscope-reorder`` pytest-xdist hands the files to
the workers in the order of the collection; here they are sorted by what they need
(nothing first: they run while the kernels compile; the dynamic group's last), and
within that, the files with tests marked ``slow`` (the longest) first, so that no long
file starts when the other worker is nearly done (:func:`file_order`).
"""

from __future__ import annotations

import collections
import contextlib
import fcntl
import functools
import importlib.util
import os
import re
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

# Set before numpy is imported (no plugin imports it before this file); the workers and
# the subprocesses inherit them.
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

NO_KERNELS, QUASISTATIC, DYNAMIC = 0, 1, 2
GROUPS = {NO_KERNELS: (), QUASISTATIC: ("quasistatic",), DYNAMIC: ("quasistatic", "dynamic")}

# how a test file builds a model or runs one (in process, through the CLI or the workflow's
# clean run), or calls the kernel modules themselves
_MODEL = re.compile(r"build_model|\bsimulate\(|run_metrics|solve_\w+|static_equilibrium|evaluate_design"
                    r"|evaluate_error_sets|local_sensitivity|rvmodel\.cli|clean_run"
                    r"|rvmodel\.(reducer\.(elements|laws)|numerics\.(assembly|linalg|newton|lanes|jit)|solvers)")
# how it names the dynamic solver: its name as a string (not in a message listing the
# solvers), the solver, the lockstep kernels
_DYNAMIC = re.compile(r"[\"']dynamic[\"'](?!, [\"']quasistatic)|solve_dynamic|rvmodel\.numerics\.lanes|dynamic:"
                      r"|--solver dynamic")
_SLOW = re.compile(r"pytest\.mark\.slow\b")


@functools.cache
def needs(path: Path) -> int:
    """The kernels a test file needs: NO_KERNELS, QUASISTATIC or DYNAMIC (and quasi-static)."""
    text = Path(path).read_text()
    if not _MODEL.search(text):
        return NO_KERNELS
    return DYNAMIC if _DYNAMIC.search(text) else QUASISTATIC


@functools.cache
def _has_slow_tests(path: Path) -> bool:
    return bool(_SLOW.search(Path(path).read_text()))


def file_order(files, n_tests) -> list:
    """The order in which the workers get the test ``files`` (paths; ``n_tests``: a count
    per file): by :func:`needs`, and within that the files with tests marked slow first.
    pytest-xdist's scheduler keeps two tests ahead of each worker, so a worker that starts
    a file of one test takes the next file at once: a short file is put after each slow
    file of one test, so that the next long one goes to the other worker."""
    ordered = []
    for kind in (NO_KERNELS, QUASISTATIC, DYNAMIC):
        group = [path for path in files if needs(path) == kind]
        long = [path for path in group if _has_slow_tests(path)]
        short = [path for path in group if not _has_slow_tests(path)]
        for path in long:
            ordered.append(path)
            if n_tests[path] == 1 and short:
                ordered.append(short.pop(0))
        ordered += short
    return ordered


def pytest_collection_modifyitems(session, config, items):
    n_tests = collections.Counter(item.path for item in items)
    rank = {path: index for index, path in enumerate(file_order(list(n_tests), n_tests))}
    items.sort(key=lambda item: rank[item.path])  # stable: a file's tests keep their order
    if not hasattr(config, "workerinput"):  # -n 0: this process runs the tests
        _start_warm_up(config, list(n_tests))


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_node_collection_finished(node, ids):
    """The controller: once the first worker has collected, warm up what its files need."""
    root = node.config.rootpath
    _start_warm_up(node.config, list(dict.fromkeys(root / nodeid.split("::")[0] for nodeid in ids)))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    groups = GROUPS[needs(item.path)]
    if groups:
        from rvmodel.numerics.cache import ensure_kernels_cached

        for group in groups:  # one at a time: the quasi-static tests need not wait for the dynamic group
            ensure_kernels_cached((group,))
    lock = getattr(item.config, "workerinput", {}).get("rvmodel_warm_up_lock")
    if lock is not None and _held(lock):  # a warm-up is compiling: one worker at a time
        token = open(lock + ".token", "a")
        fcntl.flock(token, fcntl.LOCK_EX)
        item.stash[_TOKEN] = token


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item, nextitem):
    yield
    token = item.stash.get(_TOKEN, None)
    if token is not None:
        token.close()  # and with it the lock


def _held(path: str) -> bool:
    """Whether another process holds an exclusive lock on ``path``."""
    with open(path) as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle, fcntl.LOCK_UN)
        return False


def pytest_configure(config):
    if not hasattr(config, "workerinput"):  # the controller (or, with -n 0, the only process)
        handle, path = tempfile.mkstemp(prefix="rvmodel-warm-up-", suffix=".lock")
        os.close(handle)
        config.stash[_LOCK] = path


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """The controller: tell each worker which lock the warm-up holds while it runs."""
    node.workerinput["rvmodel_warm_up_lock"] = node.config.stash[_LOCK]


# holds the warm-up's lock while it runs, then compiles each group in turn
_WARM_UP = ("import fcntl, sys\n"
            "lock = open(sys.argv[1], 'a')\n"
            "fcntl.flock(lock, fcntl.LOCK_EX)\n"
            "sys.path.insert(0, sys.argv[2])\n"
            "from rvmodel.numerics.cache import ensure_kernels_cached\n"
            "for group in sys.argv[3:]:\n"
            "    ensure_kernels_cached((group,))\n")
_LOCK, _PROCESS, _TOKEN = pytest.StashKey[str](), pytest.StashKey[subprocess.Popen](), pytest.StashKey[object]()


def _start_warm_up(config, files) -> None:
    """Start the background warm-up of the groups ``files`` need (once per session)."""
    if _PROCESS in config.stash or _LOCK not in config.stash:
        return
    groups = GROUPS[max((needs(path) for path in files), default=NO_KERNELS)]
    if groups:
        # the rvmodel the tests import, found without importing it (and numba) here
        home = Path(importlib.util.find_spec("rvmodel").origin).parents[1]
        config.stash[_PROCESS] = subprocess.Popen(
            [sys.executable, "-c", _WARM_UP, config.stash[_LOCK], str(home), *groups], stdin=subprocess.DEVNULL,
            start_new_session=True)


def pytest_unconfigure(config):
    process = config.stash.get(_PROCESS, None)
    if process is not None and process.poll() is None:  # the session ended first: stop its compile
        os.killpg(process.pid, signal.SIGTERM)
        process.wait()
    lock = config.stash.get(_LOCK, None)
    if lock is not None:
        for path in (lock, lock + ".token"):
            with contextlib.suppress(FileNotFoundError):
                os.remove(path)
