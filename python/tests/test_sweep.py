"""dmpcsim.sweep: the command's sweep (child processes), its results as a DataFrame."""
import os
import shutil
import signal
import sqlite3
import subprocess
import threading
import time

import pytest

import dmpcsim
from conftest import PAPER, command

PLAN = """name: "pysweep"
base: "paper.textproto"
set: "duration_s=1"
axes { field: "admm.n_max" values: ["1", "3"] name: "n_max" }
seeds: 2
"""


@pytest.fixture
def where(tmp_path):
    shutil.copy(PAPER, tmp_path / "paper.textproto")
    return tmp_path


def test_a_sweep_file_gives_the_runs_table_with_the_fingerprints_of_run(where):
    (where / "plan.textproto").write_text(PLAN)
    df = dmpcsim.sweep(where / "plan.textproto", jobs=2, out=where / "out")
    assert len(df) == 4 and list(df["status"]) == ["ok"] * 4
    assert list(df["n_max"]) == [1, 1, 3, 3] and list(df["seed"]) == [1, 2, 1, 2]
    sc = dmpcsim.Scenario.load(PAPER).set("duration_s", 1)
    for row in df.itertuples():
        assert row.fingerprint == dmpcsim.run(sc.copy().set("admm.n_max", row.n_max), seed=row.seed).fingerprint
    # results.csv holds the same runs
    csv = (where / "out" / "results.csv").read_text().splitlines()
    assert sum(l.startswith("run,") for l in csv) == 4
    # Again on the same directory: resumed, the same table.
    again = dmpcsim.sweep(where / "plan.textproto", out=where / "out", jobs=1)
    assert again.equals(df)
    comb = dmpcsim.sweep(where / "plan.textproto", out=where / "out", table="combinations")
    assert len(comb) == 2 and list(comb["runs"]) == [2, 2]


def test_sweep_text_and_set(where):
    df = dmpcsim.sweep(PLAN, out=where / "o2", base_dir=where, set=["admm.n_max=2"], jobs=1)
    # --set lines come after the file's own: the axis still sets n_max; duration_s from set
    assert len(df) == 4 and not list(where.glob(".dmpcsim-sweep-*"))
    df3 = dmpcsim.sweep(PLAN, out=where / "o3", base_dir=where, set="duration_s=2", jobs=2)
    assert list(df3["sim_time_s"]) == [2.0] * 4 and list(df["sim_time_s"]) == [1.0] * 4


def test_a_bad_sweep_raises_the_commands_message(exe, where):
    bad = where / "bad.textproto"
    bad.write_text(PLAN.replace('"admm.n_max"', '"admm.nmax"'))
    with pytest.raises(dmpcsim.ScenarioError) as e:
        dmpcsim.sweep(bad, out=where / "o")
    p = command(exe, "sweep", str(bad), "--out", str(where / "o"), "--quiet", check=False)
    assert p.returncode == 2 and p.stderr.strip().splitlines()[-1] == "dmpcsim sweep: error: " + str(e.value)
    with pytest.raises(dmpcsim.ScenarioError, match="^<sweep text>:"):
        dmpcsim.sweep(bad.read_text(), out=where / "o", base_dir=where)
    with pytest.raises(FileNotFoundError):
        dmpcsim.sweep(where / "none.textproto", out=where / "o")
    with pytest.raises(TypeError, match="out"):
        dmpcsim.sweep(bad)


def test_the_executable_is_found_or_named(monkeypatch, where, exe):
    assert os.path.samefile(dmpcsim.dmpcsim_executable(), exe)
    monkeypatch.setenv("DMPCSIM_EXE", str(where / "no-such-dmpcsim"))
    with pytest.raises(FileNotFoundError, match="DMPCSIM_EXE"):
        dmpcsim.sweep(PLAN, out=where / "o", base_dir=where)


def test_ctrl_c_interrupts_the_sweep_as_its_sigint_does(where):
    (where / "plan.textproto").write_text(PLAN.replace('set: "duration_s=1"', 'set: "duration_s=60"').replace("seeds: 2", "seeds: 4"))
    out = where / "out"

    def interrupt_after_the_first_run():
        for _ in range(6000):
            if list(out.glob("runs/*/summary.json")):
                return os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.005)

    t = threading.Thread(target=interrupt_after_the_first_run, daemon=True)
    t.start()
    with pytest.raises(KeyboardInterrupt):
        dmpcsim.sweep(where / "plan.textproto", out=out, jobs=1)
    t.join()
    with sqlite3.connect(out / "results.sqlite") as con:  # the results of the runs done
        done = con.execute("SELECT count(*) FROM runs").fetchone()[0]
    assert 1 <= done < 8
