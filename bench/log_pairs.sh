#!/usr/bin/env bash
# The log's overhead measured in pairs (docs/PERFORMANCE.md, "The `states` level's rows,
# and the targets measured in pairs"): each round runs, for each binary in turn, the
# scenario without --db and then with --db-level LEVEL, back to back; the figure is the
# median over the rounds of each pair's CPU ratio (user + sys, every thread), so that the
# host's drift between rounds cancels. Prints per binary the median CPU and wall overheads
# and the median CPU times without and with the log.
# Usage: bench/log_pairs.sh ROUNDS SCENARIO LEVEL BIN [BIN...]
#   e.g. bench/log_pairs.sh 10 /tmp/swarm1000_5.textproto states ../old/build/app/dmpcsim ./build/app/dmpcsim
#        bench/log_pairs.sh 30 scenarios/paper.textproto full ./build/app/dmpcsim
set -euo pipefail
[ $# -ge 4 ] || { echo "usage: $0 ROUNDS SCENARIO LEVEL BIN [BIN...]" >&2; exit 2; }
rounds=$1 scenario=$2 level=$3
shift 3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
TIMEFORMAT='%R %U %S'  # bash's time keyword: wall, user and sys seconds (every thread)
timed() { { time "$@" > /dev/null 2>&1; } 2>&1 | tail -1; }
for ((i = 0; i < rounds; i++)); do
  k=0
  for bin in "$@"; do
    k=$((k + 1))
    rm -f "$tmp/$k.sqlite"
    off=$(timed "$bin" run "$scenario" --quiet --allow-large)
    on=$(timed "$bin" run "$scenario" --quiet --allow-large --db "$tmp/$k.sqlite" --db-level "$level")
    echo "$k $off $on" >> "$tmp/pairs"
  done
done
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2 ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2)}'; }
k=0
for bin in "$@"; do
  k=$((k + 1))
  awk -v k=$k '$1 == k {c0 = $3 + $4; c1 = $6 + $7; printf "%.4f %.4f %.3f %.3f\n", 100 * (c1 - c0) / c0, 100 * ($5 - $2) / $2, c0, c1}' \
    "$tmp/pairs" > "$tmp/$k.txt"
  echo "$bin: $rounds pairs, level $level: CPU overhead $(cut -d' ' -f1 "$tmp/$k.txt" | median)%," \
    "wall overhead $(cut -d' ' -f2 "$tmp/$k.txt" | median)% (medians of the pairs);" \
    "CPU without the log $(cut -d' ' -f3 "$tmp/$k.txt" | median) s, with $(cut -d' ' -f4 "$tmp/$k.txt" | median) s"
done
