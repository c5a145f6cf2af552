#!/usr/bin/env python3
"""θ has one unit: m/s (issue #29).

In the paper θ scales a unit vector in a velocity, κ(x, θ) = θ1 G(φ) n + θ2 H(φ) R n, so θ
is in m/s, and so are the ADMM residuals, which are differences of θ. This test reads the
places where a unit of θ is written for people (docs/, the C++ sources' messages, the proto
comments and analysis/'s figure labels) and fails on any clause that names θ together with
another unit ("rad/s", "dimensionless"), so that a wrong unit cannot come back unnoticed.

A clause is a line up to a ';' (a table row is one clause: its first cell names the field
and another cell its unit), so that "the log's theta1_m_s; phi dimensionless" passes.

usage: theta_unit_test.py SOURCE_DIR [--self-test]
"""
import pathlib
import re
import sys

THETA = re.compile(r"θ|Θ|theta", re.IGNORECASE)
WRONG = re.compile(r"rad\s*/\s*s|dimensionless", re.IGNORECASE)

# Where a unit of θ is written: documentation, every C++ source (messages and comments),
# the proto schemas, and the analysis code (plot labels).
GLOBS = [
    ("docs", "*.md"), (".", "README.md"), ("proto", "*.proto"),
    ("core", "*.[ch]pp"), ("netsim", "*.[ch]pp"), ("agents", "*.[ch]pp"), ("eventlog", "*.[ch]pp"),
    ("study", "*.[ch]pp"), ("app", "*.[ch]pp"), ("live", "*.[ch]pp"), ("analysis", "*.py"),
]


def clauses(line):
    if line.lstrip().startswith("|"):
        return [line]
    return line.split(";")


def violations(text):
    out = []
    for n, line in enumerate(text.splitlines(), 1):
        for c in clauses(line):
            if THETA.search(c) and WRONG.search(c):
                out.append((n, line.strip()))
                break
    return out


def self_test():
    # The check must fail on each kind of wrong unit it is meant to catch, and pass the
    # clauses where the other unit belongs to another quantity.
    bad = [
        "| `controller.theta_max` | 1 | rad/s | (0, 1000] |",
        'C.real(P({"controller", "theta_max"}), c.theta_max(), 0, 1e3, "rad/s", Check::open)',
        '_finish(fig, ax, "θ (dimensionless)")',
    ]
    good = ["in m/s, the log's `theta1_m_s`, `theta2_m_s`; phi dimensionless",
            "| `angular_speed` | polar angle rate [rad/s] |", "θ in m/s"]
    ok = all(violations(b) for b in bad) and not any(violations(g) for g in good)
    print("self-test", "passed" if ok else "FAILED")
    return 0 if ok else 1


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    if "--self-test" in sys.argv:
        return self_test()
    root = pathlib.Path(sys.argv[1])
    found = []
    for d, pattern in GLOBS:
        base = root / d
        files = [base / pattern] if "*" not in pattern else sorted(base.rglob(pattern))
        for f in files:
            if not f.is_file() or "tests" in f.relative_to(root).parts[1:]:
                continue
            for n, line in violations(f.read_text(encoding="utf-8", errors="replace")):
                found.append(f"{f.relative_to(root)}:{n}: θ with a unit other than m/s: {line}")
    for v in found:
        print(v)
    if found:
        print(f"{len(found)} place(s) give θ a unit other than m/s (see docs/MODEL.md)")
        return 1
    print("every unit of θ is m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
