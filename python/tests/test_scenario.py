"""Scenario: load, from_text, set and text, with the command's checks and its error text."""
import os

import pytest

import dmpcsim
from conftest import command


def command_error(exe, *args):
    """The message `dmpcsim run ARGS` prints after 'dmpcsim run: error: ' (exit status 2)."""
    p = command(exe, "run", *args, "--quiet", check=False)
    assert p.returncode == 2, p.stderr
    lines = [l for l in p.stderr.splitlines() if l.startswith("dmpcsim run: error: ")]
    assert len(lines) == 1, p.stderr
    return lines[0][len("dmpcsim run: error: "):]


@pytest.mark.parametrize("path,value,text,field", [
    ("admm.nmax", 3, "3", "admm.nmax"),                      # no such field
    ("admm.n_max", "abc", "abc", "admm.n_max"),              # not a uint32
    ("admm.n_max", -3, "-3", "admm.n_max"),
    ("admm.n_max", 0, "0", "admm.n_max"),                    # out of its range
    ("duration_s", float("nan"), "nan", "duration_s"),
    ("duration_s", float("inf"), "inf", "duration_s"),
    ("network.loss.p", 0.1, "0.1", "network.loss.p"),        # ignored without a loss model
    ("faults[3].t_s", 1, "1", "faults[3].t_s"),              # past the list's end
    ("robots.count", 10**30, str(10**30), "robots.count"),
])
def test_a_bad_set_raises_the_commands_message(exe, paper, path, value, text, field):
    sc = dmpcsim.Scenario.load(paper)
    before = sc.text()
    with pytest.raises(dmpcsim.ScenarioError) as e:
        sc.set(path, value)
    assert str(e.value) == command_error(exe, paper, "--set", f"{path}={text}")
    assert isinstance(e.value, ValueError)
    assert e.value.field is not None and e.value.field.startswith(field.split("[")[0].split(".")[0])
    assert e.value.sets == (path,) and e.value.file is None and e.value.line is None
    assert sc.text() == before and sc.sets == []  # left as it was


def test_several_sets_are_checked_together_as_the_commands_are(exe, paper):
    sc = dmpcsim.Scenario.load(paper)
    # Alone, p without a model is refused; in one group with the model after it, not.
    with pytest.raises(dmpcsim.ScenarioError):
        sc.set("network.loss.p", 0.25)
    sc.set({"network.loss.p": 0.25, "network.loss.model": "bernoulli", "duration_s": 2})
    assert sc.sets == ["network.loss.p=0.25", "network.loss.model=bernoulli", "duration_s=2"]
    j = dmpcsim.run(sc).summary
    assert j["provenance"]["overrides"] == sc.sets
    out = command(exe, "run", paper, *[a for s in sc.sets for a in ("--set", s)], "--quiet", "--summary", "-").stdout
    assert f'"fingerprint": "{dmpcsim.run(sc).fingerprint}"' in out


def test_values_of_every_python_type_are_written_as_the_command_takes_them(paper):
    sc = dmpcsim.Scenario.load(paper)
    sc.set("admm.n_max", 3).set("duration_s", 2.5).set("network.loss", '{model: "bernoulli" p: 0.1}')
    sc.set("network.loss.model", "bernoulli")  # a bare word for a string field
    assert "n_max: 3" in sc.text() and "duration_s: 2.5" in sc.text() and "p: 0.1" in sc.text()
    sc.set("duration_s", None)  # PATH=: cleared, back to its default
    assert "duration_s" not in sc.text() and sc.sets[-1] == "duration_s="
    with pytest.raises(dmpcsim.ScenarioError, match="'true' is not a valid uint32"):
        sc.set("admm.n_max", True)  # a bool is written true: not a uint32
    import numpy
    assert "n_max: 4" in sc.set("admm.n_max", numpy.int64(4)).text()
    assert "duration_s: 1.5" in sc.set("duration_s", numpy.float32(1.5)).text()


def test_text_is_the_effective_scenario_and_loads_back(paper):
    sc = dmpcsim.Scenario.load(paper).set("admm.n_max", 2).set("curve.params.a", 0.05)
    again = dmpcsim.Scenario.from_text(sc.text(), name="again")
    assert again.text() == sc.text()
    assert dmpcsim.run(again.set("duration_s", 2)).fingerprint == dmpcsim.run(sc.copy().set("duration_s", 2)).fingerprint
    assert "n_max: 2" not in dmpcsim.Scenario.load(paper).text()


def test_a_bad_file_names_file_line_column_and_field_as_the_command(exe, tmp_path, paper):
    text = open(paper).read().replace("n_max: 5", "n_max: 0")
    line = 1 + text[:text.index("n_max: 0")].count("\n")
    bad = tmp_path / "bad.textproto"
    bad.write_text(text)
    with pytest.raises(dmpcsim.ScenarioError) as e:
        dmpcsim.Scenario.load(bad)
    assert str(e.value) == command_error(exe, str(bad))
    assert (e.value.file, e.value.line, e.value.field) == (str(bad), line, "admm.n_max")
    assert e.value.column >= 1 and e.value.sets == ()
    syntax = tmp_path / "syntax.textproto"
    syntax.write_text('name: "x"\nrobots { count: 2 }\ndur: 3\n')
    with pytest.raises(dmpcsim.ScenarioError) as e:
        dmpcsim.Scenario.load(syntax)
    assert str(e.value) == command_error(exe, str(syntax))
    assert (e.value.file, e.value.line, e.value.column) == (str(syntax), 3, 4)  # protobuf points past "dur"
    with pytest.raises(dmpcsim.ScenarioError) as e:
        dmpcsim.Scenario.from_text(text, name="mine")
    assert str(e.value).startswith(f"mine:{line}:") and e.value.file == "mine" and e.value.line == line


def test_missing_empty_and_directory(exe, tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        dmpcsim.Scenario.load(tmp_path / "nope.textproto")
    assert e.value.filename == tmp_path / "nope.textproto"
    with pytest.raises(FileNotFoundError):
        dmpcsim.run(str(tmp_path / "nope.textproto"))
    empty = tmp_path / "empty.textproto"
    empty.write_text("  \n")
    with pytest.raises(dmpcsim.ScenarioError) as e:
        dmpcsim.Scenario.load(empty)
    assert str(e.value) == command_error(exe, str(empty))
    with pytest.raises(dmpcsim.ScenarioError) as e:
        dmpcsim.Scenario.load(tmp_path)
    assert str(e.value) == command_error(exe, str(tmp_path))


def test_properties(paper):
    sc = dmpcsim.Scenario.load(paper)
    assert (sc.name, sc.seed, sc.source, sc.warnings) == ("paper", 1, paper, [])
    short = dmpcsim.Scenario.load(paper).set("timing.beacon_window_s", 0.001).set("network.latency", "{base_s: 0.02}")
    assert short.warnings and dmpcsim.run(short.set("duration_s", 1)).warnings == short.warnings
    assert "paper" in repr(sc)
