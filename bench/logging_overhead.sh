#!/usr/bin/env bash
# Logging overhead: the paper scenario without and with --db, N alternating runs each.
# Prints the minimum and median wall seconds and the median CPU seconds (user + sys, both
# threads), all to the millisecond (bash's `time`: /usr/bin/time rounds CPU to 10 ms). This machine's neighbours make single runs vary by
# ±30%; the minimum is the least disturbed run. Usage: bench/logging_overhead.sh [N] [--set ...]
set -euo pipefail
bin=${DMPCSIM:-./build/app/dmpcsim}
n=${1:-21}
shift || true
source "$(dirname "$0")/timing.sh"  # tmp, timed, minimum, median, cpu
for ((i = 0; i < n; i++)); do
  timed "$tmp/off" "$bin" run scenarios/paper.textproto --quiet "$@"
  timed "$tmp/on" "$bin" run scenarios/paper.textproto --quiet --db "$tmp/p.sqlite" "$@"
done
pct() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%.0f", 100*(b-a)/a}'; }
w0=$(median "$tmp/off" 1); w1=$(median "$tmp/on" 1); c0=$(cpu "$tmp/off"); c1=$(cpu "$tmp/on")
m0=$(minimum "$tmp/off" 1); m1=$(minimum "$tmp/on" 1)
rows=$(sqlite3 "$tmp/p.sqlite" "select (select count(*) from records)+(select count(*) from broadcasts)+(select count(*) from arrivals)+(select count(*) from states)+(select count(*) from admm)")
events=$(sqlite3 "$tmp/p.sqlite" "select count(*) from events")
bytes=$(stat -c %s "$tmp/p.sqlite")
echo "runs: $n each, alternating"
echo "wall minimum: without --db ${m0} s, with --db ${m1} s, overhead $(pct "$m0" "$m1")%"
echo "wall median:  without --db ${w0} s, with --db ${w1} s, overhead $(pct "$w0" "$w1")%"
echo "CPU median:   without --db ${c0} s, with --db ${c1} s, extra $(awk -v a="$c0" -v b="$c1" 'BEGIN{printf "%.3f", b - a}') s ($(pct "$c0" "$c1")%)"
echo "log: $events events in $rows table rows (decisions stored with their broadcast are not rows), $bytes bytes, $(awk -v b="$bytes" -v e="$events" 'BEGIN{printf "%.0f", b/e}') bytes/event"
