#!/usr/bin/env bash
# Live mode: the fraction of robot-cycles with a deadline overrun (fewer than n_max ADMM
# iterations), at time scales 1, 2 and 4, with the Newton and the Ipopt backends, and
# the real loopback latency p50/p99 of the team's datagrams; wall and CPU seconds
# (user + sys, children included) beside each. docs/PERFORMANCE.md, "Live mode".
# The runs take --allow-lag: a scale this machine does not sustain is a row of the table
# (its exhausted windows, its real loss), not the end of the script (docs/LIVE.md).
# Usage: bench/live_overruns.sh [DURATION_S] [extra dmpcsim live options, e.g. --spawn]
set -euo pipefail
bin=${DMPCSIM:-./build/app/dmpcsim}
dur=${1:-10}
shift || true
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf "| backend | K | overruns / robot-cycles | fraction | exhausted windows | latency p50 / p99 [us] | lost for real | min distance [m] | collisions | wall [s] | CPU [s] |\n"
printf "|---|---|---|---|---|---|---|---|---|---|---|\n"
for backend in newton ipopt; do
  for k in 1 2 4; do
    t0=$EPOCHREALTIME
    /usr/bin/time -o "$tmp/cpu" -f "%U %S" "$bin" live scenarios/paper.textproto --quiet --allow-lag --time-scale "$k" \
      --set duration_s="$dur" --set solver.backend="$backend" --summary "$tmp/s.json" "$@" 2> /dev/null
    t1=$EPOCHREALTIME
    python3 - "$tmp/s.json" "$backend" "$k" "$t0" "$t1" "$(cat "$tmp/cpu")" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); l = s["live"]
o, c = int(l["deadline_overruns"]), int(l["robot_cycles"])
u, sy = map(float, sys.argv[6].split())
w = int(s.get("cycle_ends", {}).get("window_exhausted", 0))
print(f"| {sys.argv[2]} | {sys.argv[3]} | {o} / {c} | {o / c:.3f} | {w} | {l['latency_p50_s'] * 1e6:.0f} / {l['latency_p99_s'] * 1e6:.0f} | "
      f"{l['datagrams_lost']} | {s['min_distance_m']:.3f} | {s['collisions']} | {float(sys.argv[5]) - float(sys.argv[4]):.1f} | {u + sy:.1f} |")
PY
  done
done
