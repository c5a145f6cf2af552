"""Runs from several Python threads: the GIL is released, they run at once, and each gives
the fingerprint it gives alone."""
import os
import sys
import threading
import time

import dmpcsim
from conftest import SOURCE


def scenario():
    return dmpcsim.Scenario.load(os.path.join(SOURCE, "scenarios", "paper_loss10.textproto")).set("duration_s", 10)


def test_two_threads_give_the_sequential_fingerprints(tmp_path):
    sc = scenario()
    seeds = [11, 12]
    sequential = [dmpcsim.run(sc, seed=s).fingerprint for s in seeds]
    assert sequential[0] != sequential[1]
    got = {}
    errors = []

    def work(s, db):
        try:
            got[s] = dmpcsim.run(sc, seed=s, db=db).fingerprint
        except BaseException as e:  # noqa: B902 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(s, tmp_path / f"r{s}.sqlite")) for s in seeds]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert [got[s] for s in seeds] == sequential


def test_the_gil_is_released_while_a_run_goes_on():
    # With a switch interval far longer than the run, Python code of another thread runs
    # during the run only if the run lets go of the GIL (the thread's sleep(0) gives it back).
    counter = [0]
    done = threading.Event()

    def spin():
        while not done.is_set():
            counter[0] += 1
            time.sleep(0)

    seen = []
    old = sys.getswitchinterval()
    sys.setswitchinterval(100)
    t = threading.Thread(target=spin)
    try:
        t.start()
        dmpcsim.run(scenario(), progress=lambda now, T: seen.append(counter[0]))
    finally:
        done.set()
        t.join()
        sys.setswitchinterval(old)
    grew = sum(b > a for a, b in zip(seen, seen[1:]))
    assert grew >= len(seen) // 2, seen
