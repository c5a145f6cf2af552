"""cmake --install: the package and the command, importable and runnable from the prefix."""
import os
import subprocess
import sys

import dmpcsim
from conftest import PAPER


def test_the_installed_package_imports_runs_and_finds_its_command(tmp_path):
    build, cmake = os.environ["DMPC_BUILD_DIR"], os.environ["CMAKE_COMMAND"]
    prefix = tmp_path / "prefix"
    subprocess.run([cmake, "--install", build, "--prefix", str(prefix)], check=True, capture_output=True)
    site = [p for p in prefix.rglob("dmpcsim/__init__.py")]
    assert len(site) == 1
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DMPCSIM_EXE")}
    env["PYTHONPATH"] = str(site[0].parent.parent)
    env["PATH"] = "/usr/bin:/bin"
    code = ("import dmpcsim, sys; sc = dmpcsim.Scenario.load(sys.argv[1]).set('duration_s', 2);"
            "print(dmpcsim.__file__); print(dmpcsim.dmpcsim_executable()); print(dmpcsim.run(sc).fingerprint)")
    p = subprocess.run([sys.executable, "-c", code, PAPER], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    where, exe, fp = p.stdout.split()
    assert where.startswith(str(prefix))
    assert exe == str(prefix / "bin" / "dmpcsim") and os.access(exe, os.X_OK)
    assert fp == dmpcsim.run(dmpcsim.Scenario.load(PAPER).set("duration_s", 2)).fingerprint
