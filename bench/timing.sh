# Sourced by the bench/*.sh scripts that time whole processes (bash): a scratch directory
# $tmp, removed on exit, and
#   timed FILE CMD...   runs CMD, appends "wall user sys" (seconds) to FILE; CPU to the
#                       millisecond from bash's `time` (/usr/bin/time rounds it to 10 ms)
#   minimum FILE COL    the smallest value of column COL
#   median FILE COL     its median
#   cpu FILE            the median of user + sys
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
timed() {
  local out=$1
  shift
  local t0=$EPOCHREALTIME TIMEFORMAT='%3U %3S'
  { time "$@" 2>&3; } 3>&2 2> "$tmp/cpu"
  local t1=$EPOCHREALTIME
  echo "$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.4f", b - a}') $(cat "$tmp/cpu")" >> "$out"
}
minimum() { awk -v c="$2" '{print $c}' "$1" | sort -g | head -1; }
median() { awk -v c="$2" '{print ($c == "" ? 0 : $c)}' "$1" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
cpu() { awk '{print $2 + $3}' "$1" > "$1.cpu"; median "$1.cpu" 1; }
