"""Every Python snippet of docs/PYTHON.md, section "The compiled module", runs (in a scratch
directory that has the scenarios), and prints what its comments say it prints."""
import os
import re
import subprocess
import sys
import textwrap

import pytest

from conftest import SOURCE


def snippets():
    text = open(os.path.join(SOURCE, "docs", "PYTHON.md")).read()
    section = text.split("\n## The compiled module\n", 1)[1].split("\n## ", 1)[0]
    return [textwrap.dedent(m.group(2)) for m in re.finditer(r"^( *)```python\n(.*?)^\1```", section, re.S | re.M)]


def test_there_are_snippets():
    assert len(snippets()) >= 4


@pytest.mark.parametrize("i", range(len(snippets())))
def test_snippet_runs_and_prints_what_it_says(tmp_path, i):
    code = snippets()[i]
    os.symlink(os.path.join(SOURCE, "scenarios"), tmp_path / "scenarios")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(os.path.abspath(d) for d in os.environ["PYTHONPATH"].split(os.pathsep)))
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    # A comment after a print that quotes output ("# --set ..." or "# [...]") is checked.
    for said in re.findall(r"^\s*print\(.*\)\s+# ((?:--|\[).*)$", code, re.M):
        assert said in p.stdout.splitlines(), (said, p.stdout)


# ---- the tutorial (docs/PYTHON.md, "Tutorial: from a scenario to a DataFrame") ----------

def tutorial_section():
    text = open(os.path.join(SOURCE, "docs", "PYTHON.md")).read()
    return text.split("\n## Tutorial: from a scenario to a DataFrame\n", 1)[1].split("\n## ", 1)[0]


def tutorial():
    """The tutorial's Python snippets, in order: one session, as a reader runs them."""
    return [textwrap.dedent(m.group(2)) for m in re.finditer(r"^( *)```python\n(.*?)^\1```", tutorial_section(), re.S | re.M)]


def tutorial_outputs():
    """The tutorial's ```text blocks: what the snippet before each prints."""
    return [m.group(1) for m in re.finditer(r"^```text\n(.*?)^```", tutorial_section(), re.S | re.M)]


def test_the_tutorial_has_its_steps():
    code = "\n".join(tutorial())
    # The three steps: n_max and 5 seeds into a DataFrame; min distance against
    # loss; one log asked which robot lost the most updates.
    assert len(tutorial()) >= 5
    for needed in ('set("admm.n_max"', "range(1, 6)", "pd.json_normalize", "savefig(", "load_run(", "updates_expected", "idxmax()"):
        assert needed in code, needed
    assert len(re.findall(r"# prints: ", code)) >= 4


def test_the_tutorial_runs_top_to_bottom_and_prints_what_it_says(tmp_path):
    code = "\n".join(tutorial())
    os.symlink(os.path.join(SOURCE, "scenarios"), tmp_path / "scenarios")
    paths = [os.path.abspath(d) for d in os.environ["PYTHONPATH"].split(os.pathsep)]
    paths.append(os.path.join(SOURCE, "analysis"))      # the tutorial's export PYTHONPATH=...:analysis
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(paths), MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    out = p.stdout.splitlines()
    said = re.findall(r"^\s*print\(.*\)\s+# prints: (.*)$", code, re.M)
    assert len(said) >= 4
    printed = [" ".join(line.split()) for line in out]
    for s in said:
        assert " ".join(s.split()) in printed, (s, p.stdout)
    # Every line of the output blocks is printed (whitespace runs compared as one space:
    # pandas pads its columns to the widest cell).
    assert len(tutorial_outputs()) >= 2
    for block in tutorial_outputs():
        for line in block.splitlines():
            assert " ".join(line.split()) in printed, (line, p.stdout)
    # The figures it saves are PNGs with something in them.
    for png in ("min_distance_vs_loss.png", "sweep_min_distance.png"):
        data = (tmp_path / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, png
    # The last step names a robot, and that robot is the one whose updates the log shows
    # lost most: checked here with SQL on the log, not with the tutorial's pandas.
    m = re.search(r"^robot (\d+) lost most from robot (\d+)$", p.stdout, re.M)
    assert m, p.stdout
    import sqlite3
    con = sqlite3.connect(tmp_path / "loss30.sqlite")
    lost = con.execute(
        "SELECT robot, SUM(updates_expected - updates_received) AS l FROM robot_cycles GROUP BY robot ORDER BY l DESC, robot LIMIT 1").fetchone()
    assert int(m.group(1)) == lost[0]
    src = con.execute(
        "SELECT src, COUNT(*) AS n FROM message_fates WHERE dst = ? AND kind = 'update' AND fate NOT IN ('delivered', 'out_of_range') "
        "GROUP BY src ORDER BY n DESC, src LIMIT 1", (lost[0],)).fetchone()
    assert int(m.group(2)) == src[0]
