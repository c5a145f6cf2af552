#!/usr/bin/env python3
"""Runs every example command of README.md (the lines of its ```sh blocks that run
./build/app/dmpcsim or sqlite3; the set-up block installs and builds) and of the `examples:`
sections of `dmpcsim --help` and `dmpcsim CMD --help`, in order, in a scratch directory
laid out like the source tree (scenarios/, app/examples/, build/app/dmpcsim), and checks
that each does what its text says: it exits with status 0 and writes the files it names
(--summary FILE, --db FILE, --csv DIR, --out/-o DIR, with the files such a directory
holds), each with content of its kind (check_content: a summary parses as JSON with its
fields, an event log opens with dmpcsim's application_id and holds a finished run and its
records, a results database holds its runs, a CSV a header and rows of its width, a report
an index.html whose images exist and are PNG/SVG files), and the replays print their verdict. Exit status 0 if all do; otherwise each
failure is printed. Registered with ctest as Examples.EveryExampleInTheReadmeAndTheHelpTextsRuns.

usage: examples_test.py --bin BUILD/app/dmpcsim --source SOURCE_DIR
"""
import argparse
import csv
import json
import os
import pathlib
import re
import shlex
import sqlite3
import subprocess
import sys
import tempfile

COMMANDS = ["run", "replay", "export", "sweep", "merge", "report", "live", "traffic"]

# What a directory written by a command holds, by the option that names it.
DIR_FILES = {
    ("export", "--csv"): ["trajectories.csv", "message_fates.csv", "events.csv"],
    ("sweep", "--out"): ["results.csv", "results.sqlite"],
    ("merge", "--out"): ["results.csv", "results.sqlite"],
    ("report", "-o"): ["index.html"],
}
# What a command prints when it did what it says (stdout), by a pattern on the command.
PRINTS = [
    (r"replay \S+ --verify", "verified:"),
    (r"replay \S+ --robot \d+", "match the log"),
    (r"--emit-slurm", "sbatch"),
    (r"(^| )--help", "Usage:"),
]


APPLICATION_ID = 0x444D5043  # eventlog/include/dmpc/eventlog/writer.hpp, kApplicationId
SUMMARY_FIELDS = ["scenario", "seed", "robots", "sim_time_s", "min_distance_m", "messages", "admm", "fingerprint"]


def check_sqlite(p):
    db = sqlite3.connect(f"file:{p}?mode=ro", uri=True)
    try:
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
        if "records" in tables:  # an event log (--db)
            app_id = db.execute("PRAGMA application_id").fetchone()[0]
            if app_id != APPLICATION_ID:
                return f"application_id {app_id:#x}, not dmpcsim's {APPLICATION_ID:#x}"
            status = db.execute("SELECT status FROM run").fetchall()
            if status != [("finished",)]:
                return f"run status {status}, not one finished run"
            if db.execute("SELECT count(*) FROM records").fetchone()[0] == 0:
                return "no records"
        elif "runs" in tables:  # a sweep's results
            if db.execute("SELECT count(*) FROM runs").fetchone()[0] == 0:
                return "no runs"
        else:
            return f"neither an event log nor sweep results (tables {sorted(tables)})"
        if db.execute("PRAGMA integrity_check").fetchone()[0] != "ok":
            return "fails PRAGMA integrity_check"
    except sqlite3.Error as e:
        return f"cannot be read as SQLite: {e}"
    finally:
        db.close()
    return None


def check_csv(p):
    with open(p, newline="") as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        return f"{len(rows)} lines: no header and rows"
    bad = [i for i, r in enumerate(rows) if len(r) != len(rows[0])]
    return f"rows {bad[:5]} differ from the header's width {len(rows[0])}" if bad else None


def check_html(p):
    text = p.read_text()
    if "<html" not in text.lower() or len(text) < 500:
        return f"{len(text)} characters, not an HTML report"
    images = re.findall(r"<img[^>]*src=['\"]([^'\"]+)['\"]", text)
    if not images:
        return "no images"
    for src in images:
        img = p.parent / src
        head = img.read_bytes()[:256] if img.is_file() else b""
        if not (head.startswith(b"\x89PNG\r\n\x1a\n") or b"<svg" in head) or img.stat().st_size < 1000:
            return f"image {src} missing, too small or not PNG/SVG"
    return None


def check_content(p):
    """Why the file at p does not hold what its name says, or None."""
    if p.is_dir():
        return None
    if p.stat().st_size == 0:
        return "empty"
    if p.suffix == ".json":
        try:
            doc = json.loads(p.read_text())
        except ValueError as e:
            return f"not JSON: {e}"
        missing = [k for k in SUMMARY_FIELDS if k not in doc]
        if missing or not doc["fingerprint"]:
            return f"summary without {missing or ['a fingerprint']}"
        return None
    if p.suffix == ".sqlite":
        return check_sqlite(p)
    if p.suffix == ".csv":
        return check_csv(p)
    if p.suffix == ".html":
        return check_html(p)
    if p.suffix == ".slurm":
        return None if "#SBATCH" in p.read_text() else "no #SBATCH lines"
    return None


def readme_examples(source):
    out, block = [], False
    for line in (source / "README.md").read_text().splitlines():
        if line.startswith("```"):
            block = line.strip() == "```sh" if not block else False
            continue
        # The set-up and build blocks install packages and build: not examples of use.
        if block and line.strip().startswith(("./build/app/dmpcsim ", "sqlite3 ")):
            out.append(("README.md", line.strip()))
    return out


def help_examples(binary):
    out = []
    for cmd in [None] + COMMANDS:
        args = [binary] + ([cmd] if cmd else []) + ["--help"]
        text = subprocess.run(args, capture_output=True, text=True, check=True).stdout
        inside = False
        for line in text.splitlines():
            if line.strip() == "examples:":
                inside = True
            elif inside and line.startswith("  dmpcsim "):
                out.append((f"dmpcsim {cmd or ''} --help".replace("  ", " "), "./build/app/" + line.strip()))
            elif inside and not line.strip():
                inside = False
    return out


def claimed_outputs(words):
    """(path, files it must hold) for every output the command names."""
    if len(words) < 2 or not words[0].endswith("dmpcsim"):
        return []
    cmd = words[1]
    outs = []
    for i, w in enumerate(words[:-1]):
        opt, val = w, words[i + 1]
        if opt in ("--summary", "--db"):
            outs.append((val, []))
        elif opt in ("--csv", "--out", "-o"):
            key = (cmd, "-o" if cmd == "report" else opt)
            files = DIR_FILES.get(key, [])
            if cmd == "sweep" and "--emit-slurm" in words:
                files = ["sweep.slurm", "merge.slurm"]
            outs.append((val, files))
    return outs


def run_one(where, line, scratch):
    words = shlex.split(line, comments=True)
    if not words:
        return None
    r = subprocess.run(words, cwd=scratch, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        return f"{where}: `{line}` exited with {r.returncode}:\n{r.stderr.strip()}"
    for path, files in claimed_outputs(words):
        p = scratch / path
        if not p.exists():
            return f"{where}: `{line}` did not write {path}"
        for f in files:
            if not (p / f).exists():
                return f"{where}: `{line}` did not write {path}/{f}"
        for f in [p] + [p / f for f in files]:
            why = check_content(f)
            if why:
                return f"{where}: `{line}` wrote {f.relative_to(scratch)}, but it is {why}"
    for pattern, text in PRINTS:
        if re.search(pattern, line) and text not in r.stdout:
            return f"{where}: `{line}` did not print '{text}':\n{r.stdout.strip()}"
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--source", required=True)
    a = ap.parse_args()
    source = pathlib.Path(a.source).resolve()
    examples = readme_examples(source) + help_examples(a.bin)
    with tempfile.TemporaryDirectory(prefix="dmpcsim-examples-") as tmp:
        scratch = pathlib.Path(tmp)
        (scratch / "scenarios").symlink_to(source / "scenarios")
        (scratch / "app").mkdir()
        (scratch / "app" / "examples").symlink_to(source / "app" / "examples")
        (scratch / "build" / "app").mkdir(parents=True)
        (scratch / "build" / "app" / "dmpcsim").symlink_to(pathlib.Path(a.bin).resolve())
        env_ok = all(os.access(scratch / p, os.R_OK) for p in ("scenarios", "app/examples"))
        assert env_ok, "scratch layout"
        failures = []
        for where, line in examples:
            print(f"{where}: {line}", flush=True)
            err = run_one(where, line, scratch)
            if err:
                failures.append(err)
                print("  FAILED", flush=True)
    print(f"{len(examples)} examples, {len(failures)} failed")
    for f in failures:
        print(f, file=sys.stderr)
    if len(examples) < 20:
        print(f"only {len(examples)} examples found: the README's ```sh blocks or the help texts' examples: moved?", file=sys.stderr)
        return 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
