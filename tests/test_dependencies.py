"""Every dependency the package and its test extra declare is installed.

A missing one fails here, by name, instead of turning the tests that need it into
skips or import errors (snakemake drives the workflow tests, the SLURM plugin its
profile's dry run).
"""

import importlib.metadata
import re
import tomllib
from pathlib import Path

import pytest

PROJECT = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
DECLARED = PROJECT["dependencies"] + PROJECT["optional-dependencies"]["test"]


@pytest.mark.parametrize("requirement", DECLARED)
def test_declared_dependency_is_installed(requirement):
    name = re.match(r"[A-Za-z0-9_.-]+", requirement).group(0)
    try:
        importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        pytest.fail(f"{name} is not installed ({requirement}): pip install -e '.[test]'")


def test_the_list_holds_the_workflow_dependencies():
    names = {re.match(r"[A-Za-z0-9_.-]+", r).group(0) for r in DECLARED}
    assert {"snakemake", "snakemake-executor-plugin-slurm", "numba", "SALib"} <= names
