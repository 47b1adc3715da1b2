"""Shared fixtures: the tiny study of tests/app (a 700-ball cube, one 0.4 mm particle, four
realizations in about a second) copied into a scratch folder, and the command-line binary the
Python results are compared with."""

import os
import pathlib
import shutil
import subprocess

import pytest

SOURCE = pathlib.Path(os.environ.get("RFTDEM_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
TINY = SOURCE / "tests" / "app" / "studies" / "tiny.toml"
BAD = SOURCE / "tests" / "app" / "bad_studies"


def _binary():
    if "RFTDEM_BIN" in os.environ:
        return os.environ["RFTDEM_BIN"]
    for build in ("build", "build-py"):
        candidate = SOURCE / build / "app" / "rftdem"
        if candidate.exists():
            return str(candidate)
    pytest.skip("the rftdem binary is not built (set RFTDEM_BIN)")


@pytest.fixture(scope="session")
def rftdem_bin():
    return _binary()


@pytest.fixture
def work(tmp_path):
    """A scratch folder holding tiny.toml and its packing cache."""
    shutil.copy(TINY, tmp_path / "tiny.toml")
    shutil.copytree(TINY.parent / "cache", tmp_path / "cache")
    return tmp_path


@pytest.fixture
def cli(rftdem_bin):
    """Runs the command, returns (exit code, stdout, stderr)."""

    def call(*args, cwd=None):
        p = subprocess.run([rftdem_bin, *map(str, args)], capture_output=True, text=True, cwd=cwd)
        return p.returncode, p.stdout, p.stderr

    return call
