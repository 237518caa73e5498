"""Faults of the machine, not of the input: a full disk, an unwritable output folder.

The command line says so in one line and leaves no partial file: every table and
plot goes to a temporary name in the target folder and is renamed into place
(:func:`rvmodel.io.tables.atomic_write`).
"""

import errno

import matplotlib.figure
import pytest

from rvmodel.io import tables
from rvmodel.cli import main


def _full_disk(*args, **kwargs):
    sink = args[1] if len(args) > 1 else args[0]
    if hasattr(sink, "write"):
        sink.write(b"PAR1 half a file")
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("target", ["table", "plot"])
def test_a_full_disk_is_one_line_and_leaves_no_partial_file(tmp_path, monkeypatch, capsys, target):
    if target == "table":
        monkeypatch.setattr(tables.pq, "write_table", _full_disk)
    else:
        monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda self, sink, **kw: _full_disk(sink))
    out = tmp_path / "out"
    assert main(["simulate", "--steps", "8", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("rvmodel simulate: cannot write") and "No space left on device" in err
    assert "Traceback" not in err and err.count("\n") == 1
    left = sorted(p.name for p in out.iterdir())
    assert not [name for name in left if name.endswith(".tmp")], left
    assert ("te.png" not in left) if target == "plot" else (left == [])


def test_an_unwritable_output_folder_is_refused_before_the_solve(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    for command in ("simulate", "stiffness"):
        assert main([command, "--steps", "8", "--out", str(blocker / "out")]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"rvmodel {command}: error: --out: cannot write to") and "Traceback" not in err
