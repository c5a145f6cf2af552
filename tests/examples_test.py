#!/usr/bin/env python3
"""Runs every example command of README.md (the lines of its ```sh blocks that run
./build/app/dmpcsim or sqlite3; the set-up block installs and builds) and of the `examples:`
sections of `dmpcsim --help` and `dmpcsim CMD --help`, in order, in a scratch directory
laid out like the source tree (scenarios/, app/examples/, build/app/dmpcsim), and checks
that each does what its text says: it exits with status 0 and writes the files it names
(--summary FILE, --db FILE, --csv DIR, --out/-o DIR, with the files such a directory
holds), and the replays print their verdict. Exit status 0 if all do; otherwise each
failure is printed. Registered with ctest as Examples.EveryExampleInTheReadmeAndTheHelpTextsRuns.

usage: examples_test.py --bin BUILD/app/dmpcsim --source SOURCE_DIR
"""
import argparse
import os
import pathlib
import re
import shlex
import subprocess
import sys
import tempfile

COMMANDS = ["run", "replay", "export", "sweep", "merge", "report", "live"]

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
