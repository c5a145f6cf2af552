#!/usr/bin/env bash
# Log levels (docs/PERFORMANCE.md, "Log levels"): for one scenario, N alternating runs
# without --db and with --db-level LEVEL (default states), and one run at each level for
# the log's size. Prints the median CPU seconds (user + sys, every thread) and wall
# seconds, the overhead, and the bytes per robot-second of each level.
# Usage: bench/log_levels.sh SCENARIO [N] [LEVEL] [--set ...]
#   e.g. ./build/bench/bench_swarm --print-scenario 1000 5 > /tmp/swarm1000.textproto
#        bench/log_levels.sh /tmp/swarm1000.textproto 3 states --allow-large
set -euo pipefail
bin=${DMPCSIM:-./build/app/dmpcsim}
scenario=$1
n=${2:-5}
level=${3:-states}
shift $(( $# < 3 ? $# : 3 ))
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
TIMEFORMAT='%R %U %S'  # bash's time keyword: wall, user and sys seconds (every thread)
timed() {  # timed FILE CMD...: appends "wall user sys" to FILE
  local out=$1
  shift
  { time "$@" 2>&3; } 3>&2 2>> "$out"
}
for ((i = 0; i < n; i++)); do
  timed "$tmp/off" "$bin" run "$scenario" --quiet "$@"
  timed "$tmp/on" "$bin" run "$scenario" --quiet --db "$tmp/on.sqlite" --db-level "$level" "$@"
done
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
cpu() { awk '{print $2 + $3}' "$1" | median; }
wall() { awk '{print $1}' "$1" | median; }
pct() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%.1f", 100*(b-a)/a}'; }
c0=$(cpu "$tmp/off"); c1=$(cpu "$tmp/on"); w0=$(wall "$tmp/off"); w1=$(wall "$tmp/on")
echo "runs: $n each, alternating; load average $(cut -d' ' -f1-3 /proc/loadavg)"
echo "CPU median (user+sys):  without --db ${c0} s, --db-level $level ${c1} s, overhead $(pct "$c0" "$c1")%"
echo "wall median:            without --db ${w0} s, --db-level $level ${w1} s, overhead $(pct "$w0" "$w1")%"
robot_s=$(sqlite3 "$tmp/on.sqlite" "SELECT (SELECT count(*) FROM robots) * json_extract(summary_json, '$.sim_time_s') FROM run")
for l in full states summary; do
  "$bin" run "$scenario" --quiet --db "$tmp/$l.sqlite" --db-level "$l" "$@"
  bytes=$(stat -c %s "$tmp/$l.sqlite")
  echo "level $l: $bytes bytes, $(awk -v b="$bytes" -v r="$robot_s" 'BEGIN{printf "%.0f", b/r}') bytes per robot-second ($robot_s robot-seconds)"
done
