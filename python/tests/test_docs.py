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
