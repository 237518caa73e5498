"""The kernel cache (rvmodel/numerics/cache.py): keyed by every kernel source, shared by
copies of the same sources, private to rvmodel, filled once by a warm-up subprocess
per kernel group while concurrent processes wait."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numba
import pytest

import rvmodel
from rvmodel.numerics import cache as kernel_cache
from rvmodel.numerics.cache import KERNEL_FILES, KernelCacheLocator, kernel_source_hash

ROOT = Path(rvmodel.__file__).parent
SECOND = list(kernel_cache.GROUPS)[1]  # the dynamic solver's group (not named: see conftest.py)


def test_the_cache_is_keyed_by_every_kernel_source():
    """A cached time loop embeds the Newton code it calls from another file: the cache
    directory must change whenever any kernel file changes."""
    assert Path(rvmodel.NUMBA_CACHE).name == kernel_source_hash()
    assert all((ROOT / name).is_file() for name in KERNEL_FILES)
    kernels = {p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*.py")
               if re.search(r"^@(njit|kernel)\b", p.read_text(), re.MULTILINE)}
    assert kernels and kernels <= set(KERNEL_FILES)  # no kernel file escapes the hash


def test_rvmodel_kernels_use_its_cache_and_other_code_numbas(tmp_path, monkeypatch):
    """Importing rvmodel leaves numba.config.CACHE_DIR as it was; only functions of files
    under the package go to rvmodel's cache directory."""
    from rvmodel.numerics.assembly import residual
    from rvmodel.solvers.quasistatic import _sweep

    assert numba.config.CACHE_DIR == os.environ.get("NUMBA_CACHE_DIR", "")
    assert isinstance(residual._cache._impl.locator, KernelCacheLocator)
    assert residual._cache.cache_path == os.path.join(rvmodel.NUMBA_CACHE, "rvmodel.numerics")
    assert _sweep._cache.cache_path == os.path.join(rvmodel.NUMBA_CACHE, "rvmodel.solvers")
    (tmp_path / "elsewhere.py").write_text("from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n"
                                           "    return 2 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import elsewhere
    assert not isinstance(elsewhere.twice._cache._impl.locator, KernelCacheLocator)
    assert not elsewhere.twice._cache.cache_path.startswith(rvmodel.NUMBA_CACHE)


def test_copies_of_the_sources_share_one_compiled_cache(tmp_path):
    """Two copies of the tree (two worktrees, a CI clone): a kernel compiled from the first
    is loaded from the cache by the second, not compiled again."""
    script = ("import rvmodel, sys\n"
              "assert rvmodel.__file__.startswith(sys.argv[1]), rvmodel.__file__\n"
              "from rvmodel.numerics.jit import unsigned_index\n"
              "unsigned_index(3)\n"
              "stats = unsigned_index.stats\n"
              "print(sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))\n")
    env = {**os.environ, "RVMODEL_CACHE_DIR": str(tmp_path / "cache"), "RVMODEL_NO_WARMUP": "1"}
    env.pop("NUMBA_DISABLE_JIT", None)
    counts = []
    for copy in ("a", "b"):
        shutil.copytree(ROOT, tmp_path / copy / "rvmodel", ignore=shutil.ignore_patterns("__pycache__"))
        env["PYTHONPATH"] = str(tmp_path / copy)
        done = subprocess.run([sys.executable, "-c", script, str(tmp_path / copy)], cwd=tmp_path / copy, env=env, capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        counts.append(done.stdout.split())
    assert counts == [["0", "1"], ["1", "0"]]  # (hits, misses): compiled once, then loaded


@pytest.fixture
def fake_warm_up(monkeypatch):
    """subprocess.run of the warm-up replaced by a recorder: returns the list of calls and
    the list of exit codes to give (the last one repeats)."""
    calls, codes = [], [0]

    def run(command, env, cwd, **kwargs):
        calls.append((command, env, cwd))
        time.sleep(0.2)  # long enough for a concurrent caller to find the lock taken
        code = codes[min(len(calls), len(codes)) - 1]
        return subprocess.CompletedProcess(command, code, "", "numba says why\n" if code else "")

    monkeypatch.setattr(kernel_cache.subprocess, "run", run)
    monkeypatch.delenv("RVMODEL_NO_WARMUP", raising=False)
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    return calls, codes


def test_a_kernel_group_is_compiled_by_one_subprocess_once(tmp_path, fake_warm_up, capsys, monkeypatch):
    """Kernels compiled in a process and kernels loaded from the cache can differ in the
    last bit (docs/model.md, Reproducibility): a fresh cache is filled by a subprocess,
    once per kernel group, so that every process loads the same code.  A failed warm-up
    says so and shows its stderr."""
    calls, codes = fake_warm_up
    codes[:] = [1, 0]  # fails, then succeeds
    path = tmp_path / "kernels"
    path.mkdir()
    kernel_cache.warm_up(str(path), ["quasistatic"])
    assert len(calls) == 1 and not list(path.glob("warm-*"))
    err = capsys.readouterr().err
    assert "compiling the quasi-static solver's kernels" in err and "once per machine" in err
    assert "failed (exit status 1)" in err and "numba says why" in err
    command, env, cwd = calls[0]
    assert command == [sys.executable, "-m", "rvmodel.numerics.warmup", "quasistatic"] and env["RVMODEL_NO_WARMUP"] == "1"
    assert env["RVMODEL_CACHE_DIR"] == str(tmp_path) and (Path(cwd) / "rvmodel" / "numerics" / "warmup.py").is_file()
    kernel_cache.warm_up(str(path), ["quasistatic"])  # tried again; succeeds and leaves its marker
    kernel_cache.warm_up(str(path), ["quasistatic"])  # the marker: no third run
    assert len(calls) == 2 and len(list(path.glob("warm-quasistatic-*"))) == 1
    assert "compiled the quasi-static solver's kernels in" in capsys.readouterr().err
    kernel_cache.warm_up(str(path), ["quasistatic", SECOND])  # only the group not yet there
    assert [c[0][-1] for c in calls] == ["quasistatic", "quasistatic", SECOND]
    # monkeypatch's delenv restores nothing when the variable was not set: set it through
    # monkeypatch, or every later test of this process would skip the warm-up
    monkeypatch.setenv("RVMODEL_NO_WARMUP", "1")
    kernel_cache.warm_up(str(tmp_path / "other"), ["quasistatic"])
    assert len(calls) == 3


def test_concurrent_processes_wait_for_one_warm_up(tmp_path, fake_warm_up, capsys):
    """Two callers at once (two workflow jobs): one compiles, the other waits on the lock
    and then finds the group cached."""
    calls, _ = fake_warm_up
    callers = [threading.Thread(target=kernel_cache.warm_up, args=(str(tmp_path), ["quasistatic"]))
               for _ in range(2)]
    for caller in callers:
        caller.start()
    for caller in callers:
        caller.join(timeout=30)
    assert len(calls) == 1
    assert "waiting for another process compiling the kernels" in capsys.readouterr().err


def test_a_run_asks_for_the_groups_its_solver_needs():
    assert kernel_cache._with_prerequisites(("quasistatic",)) == ["quasistatic"]
    assert kernel_cache._with_prerequisites((SECOND,)) == ["quasistatic", SECOND]
    with pytest.raises(ValueError, match="solvers"):
        kernel_cache.ensure_kernels_cached(("explicit",))
