"""Issue #29, the analysis side: units, fates from the log's own tables, staleness beside
the losses, fault times on the figures, the module structure. One small run with a node
crash (paper_crash, crash at 15 s) made with the built dmpcsim (DMPCSIM, set by ctest;
else build/app/dmpcsim), reported with this tree's report.py."""
import ast
import os
import pathlib
import sqlite3
import subprocess
import sys

import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import run_plots  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
PACKAGE = ROOT / "analysis" / "dmpc_analysis"


@pytest.fixture(scope="module")
def crash(tmp_path_factory):
    d = tmp_path_factory.mktemp("i29")
    log = d / "crash.sqlite"
    r = subprocess.run([DMPCSIM, "run", str(ROOT / "scenarios" / "paper_crash.textproto"), "--set", "duration_s=16",
                        "--set", "network.loss.model=bernoulli", "--set", "network.loss.p=0.1",
                        "--quiet", "--db", str(log)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = d / "report"
    data = run_plots.report(log, out)
    return log, out, data


# ---- B5: theta is in m/s --------------------------------------------------------------

def test_theta_and_the_residuals_are_labelled_in_m_per_s(crash):
    _, out, _ = crash
    theta = (out / "theta.svg").read_text()
    assert "θ [m/s]" in theta and "dimensionless" not in theta
    assert "[m/s]" in (out / "residuals.svg").read_text()
    for f in PACKAGE.glob("*.*"):  # no label anywhere calls theta dimensionless
        text = f.read_text(encoding="utf-8")
        assert "θ (dimensionless)" not in text and "\\u03b8 (dimensionless)" not in text, f
    js = (PACKAGE / "replay.js").read_text(encoding="utf-8") if (PACKAGE / "replay.js").exists() else \
        "".join(p.read_text(encoding="utf-8") for p in sorted((PACKAGE / "replay").glob("*.js")))
    assert "fmt(p.theta1, 3) + ' m/s" in js and "\\u03b8(t) [m/s]" in js
