"""Ctrl-C: a signal delivered while a run goes on (from another thread, as a terminal's would
arrive) reaches Python's handlers; KeyboardInterrupt stops the run, and the log is kept,
marked interrupted, as `dmpcsim run` keeps it on SIGINT."""
import os
import signal
import sqlite3
import threading
import time

import pytest

import dmpcsim

DURATION = 300  # simulated seconds: about 1.5 s of wall time, far longer than the signal takes


def signal_once_running(db, send):
    """A thread that calls send() once the run's log holds its first simulated second
    (committed at each simulated second), the run going on meanwhile outside Python. No
    Python code runs on the main thread during the run (no progress callback, whose own
    bytecode would see the signal first)."""
    def wait_then_send():
        for _ in range(6000):
            try:
                with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
                    if con.execute("SELECT count(*) FROM records WHERE t_ns >= 1000000000").fetchone()[0]:
                        return send()
            except sqlite3.Error:
                pass  # not created yet
            time.sleep(0.005)

    thread = threading.Thread(target=wait_then_send, daemon=True)
    thread.start()
    return thread


@pytest.mark.parametrize("send", [
    lambda: os.kill(os.getpid(), signal.SIGINT),
    lambda: signal.raise_signal(signal.SIGINT),
], ids=["os.kill", "signal.raise_signal"])
def test_sigint_from_a_thread_interrupts_the_run_and_keeps_the_log(tmp_path, paper, send):
    sc = dmpcsim.Scenario.load(paper).set("duration_s", DURATION)
    db = tmp_path / "run.sqlite"
    thread = signal_once_running(db, send)
    with pytest.raises(KeyboardInterrupt):
        dmpcsim.run(sc, db=db)
    thread.join()
    with sqlite3.connect(db) as con:
        status, fp, events = con.execute("SELECT status, fingerprint, events FROM run").fetchone()
        t_max, n = con.execute("SELECT max(t_ns), count(*) FROM events").fetchone()
    assert status == "interrupted"
    assert len(fp) == 16 and events > 0 and n > 0
    assert 1e9 <= t_max < DURATION * 1e9
    # The next run is not disturbed: the signal was handled.
    assert dmpcsim.run(sc.set("duration_s", 1)).fingerprint


def test_a_handler_that_does_not_raise_runs_and_the_run_goes_on(tmp_path, paper):
    sc = dmpcsim.Scenario.load(paper).set("duration_s", 200)
    db = tmp_path / "run.sqlite"
    calls = []

    def handler(*_):  # on which thread, and while the run goes on (its log's status)?
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
            status = con.execute("SELECT status FROM run").fetchone()[0]
        calls.append((threading.current_thread() is threading.main_thread(), status))

    old = signal.signal(signal.SIGUSR1, handler)
    try:
        thread = signal_once_running(db, lambda: os.kill(os.getpid(), signal.SIGUSR1))
        r = dmpcsim.run(sc, db=db)
        thread.join()
    finally:
        signal.signal(signal.SIGUSR1, old)
    assert calls == [(True, "running")]  # handled once, on the main thread, during the run
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT status FROM run").fetchone() == ("finished",)
    assert r.fingerprint == dmpcsim.run(sc).fingerprint  # and the run is the whole run
