#!/usr/bin/env bash
# Swarm scale (docs/PERFORMANCE.md, "Swarm scale"): `dmpcsim run` of the generated swarm of
# N robots (bench_swarm --print-scenario N SECONDS: two staggered rings at constant
# density, ideal network, no event log), once per thread count given. Prints, per run, the
# wall time, the CPU time (user + sys, every thread), the maximum resident memory and the
# fingerprint, which must be the same for every thread count.
# Usage: bench/swarm_scale.sh N SECONDS [THREADS ...]      (default threads: 1 2)
#   e.g. bench/swarm_scale.sh 1000 60 2 1
#        bench/swarm_scale.sh 10000 60 2                   # the 10 000-robot command (about 10 minutes)
set -euo pipefail
bin=${DMPCSIM:-./build/app/dmpcsim}
gen=${BENCH_SWARM:-./build/bench/bench_swarm}
n=$1
seconds=$2
shift 2
threads=("$@")
[[ ${#threads[@]} -gt 0 ]] || threads=(1 2)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$gen" --print-scenario "$n" "$seconds" > "$tmp/swarm.textproto"
printf '%-8s %-8s %10s %10s %12s  %s\n' robots threads wall_s cpu_s max_rss_MB fingerprint
for t in "${threads[@]}"; do
  /usr/bin/time -o "$tmp/time" -f '%e %U %S %M' "$bin" run "$tmp/swarm.textproto" --quiet --threads "$t" --summary "$tmp/summary.json" > /dev/null
  read -r wall user sys rss < "$tmp/time"
  fp=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["fingerprint"])' "$tmp/summary.json")
  printf '%-8s %-8s %10.1f %10.1f %12.0f  %s\n' "$n" "$t" "$wall" "$(awk -v a="$user" -v b="$sys" 'BEGIN{print a + b}')" \
    "$(awk -v k="$rss" 'BEGIN{print k / 1024}')" "$fp"
done
