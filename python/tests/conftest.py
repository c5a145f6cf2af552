"""Fixtures of the module's tests (run by ctest as Python.*, tests/CMakeLists.txt): this
build's dmpcsim executable (DMPCSIM), the source tree (DMPC_SOURCE_DIR) and the module on
PYTHONPATH (build/python)."""
import json
import os
import subprocess

import pytest

SOURCE = os.environ.get("DMPC_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
PAPER = os.path.join(SOURCE, "scenarios", "paper.textproto")


@pytest.fixture(scope="session")
def exe():
    path = os.environ.get("DMPCSIM")
    assert path and os.access(path, os.X_OK), "DMPCSIM must name this build's dmpcsim executable"
    return path


@pytest.fixture(scope="session")
def paper():
    return PAPER


def command(exe, *args, check=True):
    """Runs the command; returns the CompletedProcess (text)."""
    p = subprocess.run([exe, *args], capture_output=True, text=True)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def command_summary(exe, tmp_path, *args):
    """`dmpcsim run ARGS --summary FILE --quiet`: the JSON summary, as a dict."""
    out = tmp_path / f"summary{len(list(tmp_path.iterdir()))}.json"
    command(exe, "run", *args, "--summary", str(out), "--quiet")
    return json.loads(out.read_text())
