#!/usr/bin/env bash
# The Python module's cost: dmpcsim.run() against `dmpcsim run` on the paper scenario
# (docs/PERFORMANCE.md, "The Python module"). N alternating rounds (default 21) of
#   command  dmpcsim run scenarios/paper.textproto --quiet                (whole process)
#   python   python3 -c 'import dmpcsim; dmpcsim.run(...)', same scenario  (whole process)
#   start    dmpcsim --version: the command's own start (loading, no run)
# and, inside each python process, the run() call alone (time.perf_counter and
# time.process_time around it). Prints medians and minima of wall and CPU (user + sys)
# seconds, to the millisecond (bash's `time`), and two overheads:
#   whole process  python / command: with the interpreter's start and `import dmpcsim`
#   the call       run() / (command - start): what a run costs in a Python session
# This machine's neighbours make single runs vary by ±30%; the minimum is the least
# disturbed run. Usage: bench/python_overhead.sh [N] [--set PATH=VALUE ...]
set -euo pipefail
bin=${DMPCSIM:-./build/app/dmpcsim}
py=${PYTHON:-/usr/bin/python3}
export PYTHONPATH=${PYTHONPATH:-./build/python}
n=${1:-21}
shift || true
source "$(dirname "$0")/timing.sh"  # tmp, timed, minimum, median, cpu
# The Python side: the same run, its --set arguments as one set() group; the call's own
# wall and CPU seconds appended to $tmp/call.
code='import sys, time, dmpcsim
sc = dmpcsim.Scenario.load("scenarios/paper.textproto")
sets = dict(a.split("=", 1) for a in sys.argv[2:] if a != "--set")
if sets: sc.set(sets)
w, c = time.perf_counter(), time.process_time()
dmpcsim.run(sc)
w, c = time.perf_counter() - w, time.process_time() - c
open(sys.argv[1], "a").write(f"{w:.4f} {c:.4f} 0\n")'
"$py" -c "$code" "$tmp/warm" "$@"  # the check that it runs, and a warm page cache
for ((i = 0; i < n; i++)); do
  timed "$tmp/command" "$bin" run scenarios/paper.textproto --quiet "$@"
  timed "$tmp/python" "$py" -c "$code" "$tmp/call" "$@"
  timed "$tmp/start" "$bin" --version > /dev/null
done
cpumin() { awk '{print $2 + $3}' "$1" > "$1.cpu"; minimum "$1.cpu" 1; }
pct() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%+.1f", 100*(b-a)/a}'; }
less() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%.4f", a - b}'; }
echo "rounds: $n, alternating (command, python, start)"
for f in command python start call; do
  printf '%-8s wall median %s s, minimum %s s; CPU median %s s, minimum %s s\n' "$f" \
    "$(median "$tmp/$f" 1)" "$(minimum "$tmp/$f" 1)" "$(cpu "$tmp/$f")" "$(cpumin "$tmp/$f")"
done
wc=$(median "$tmp/command" 1) wp=$(median "$tmp/python" 1) ws=$(median "$tmp/start" 1) wk=$(median "$tmp/call" 1)
cc=$(cpu "$tmp/command") cp=$(cpu "$tmp/python") cs=$(cpu "$tmp/start") ck=$(cpu "$tmp/call")
mc=$(minimum "$tmp/command" 1) mp=$(minimum "$tmp/python" 1) ms=$(minimum "$tmp/start" 1) mk=$(minimum "$tmp/call" 1)
echo "whole process, python against command: wall median $(pct "$wc" "$wp")%, minimum $(pct "$mc" "$mp")%; CPU median $(pct "$cc" "$cp")%"
echo "the call, run() against command - start: wall median $(pct "$(less "$wc" "$ws")" "$wk")%, minimum $(pct "$(less "$mc" "$ms")" "$mk")%; CPU median $(pct "$(less "$cc" "$cs")" "$ck")%"
