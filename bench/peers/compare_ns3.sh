#!/bin/bash
# Side by side with ns-3 3.37 (issue #26, point 6): runs `dmpcsim traffic` on every case
# file that wifi_workloads.py writes, and sets its delivery ratio against ns-3's reference
# (ns3_wifi_results.csv; deterministic, so not re-run): case, ns-3, ours, difference, and
# per hop distance on the line. Then the speed: ns-3 is re-run here on the BM_Channel
# cluster cases (cluster_<n>_<period>_stag, n 5 10 20 40, period 100 20 5 2 ms) and so is
# bench_channel, so that every CPU figure of the ratio comes from this one run on this
# machine. Writes bench/peers/compare_ns3_results.csv (delivery) and
# bench/peers/compare_ns3_speed.csv (speed) unless a case regex is given, and prints both
# tables (markdown) to stdout. Raw outputs stay in ${TMPDIR:-/tmp}/compare_ns3.
#
# usage: compare_ns3.sh [case-regex]      (BUILD=dir: the build tree, default ./build;
#        OURS_ARGS="...": extra options of dmpcsim traffic, e.g. --seed 2 or
#        --cca-at-signal-start; NO_SPEED=1: delivery only, no ns-3 or BM_Channel run;
#        with a regex, OURS_ARGS or NO_SPEED nothing is written but stdout)
#   needs dmpcsim and bench_channel built:
#   cmake --build build --target dmpcsim bench_channel
set -eu
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
build=${BUILD:-$repo/build}
dmpcsim=$build/app/dmpcsim
bench=$build/bench/bench_channel
tmp=${TMPDIR:-/tmp}
work=$tmp/compare_ns3
ns3bin=$tmp/ns3_wifi
filter=${1:-.}
for b in "$dmpcsim" "$bench"; do
    [[ -x $b ]] || { echo "compare_ns3.sh: $b not built" >&2; exit 2; }
done
. "$here/ns3_peer.sh"
build_ns3_peer "$ns3bin"
rm -rf "$work"
mkdir -p "$work/cases" "$work/ours" "$work/ns3"
python3 "$here/wifi_workloads.py" "$work/cases"

# Ours on every case; ns-3 (timing only) on the BM_Channel cases; each process timed
# from outside as well (wall, including start-up and set-up).
python3 - "$work" "$dmpcsim" "$ns3bin" "$filter" "${OURS_ARGS:-}" "${NO_SPEED:-}" <<'EOF'
import csv, os, re, subprocess, sys, time
work, dmpcsim, ns3, filt, extra, no_speed = sys.argv[1:]
bm = set() if no_speed else {f"cluster_{n}_{p}_stag" for n in (5, 10, 20, 40) for p in (100, 20, 5, 2)}
walls = open(os.path.join(work, "walls.tsv"), "w")
for c in csv.DictReader(open(os.path.join(work, "cases", "cases.tsv")), delimiter="\t"):
    name = c["case"]
    if not re.search(filt, name):
        continue
    f = os.path.join(work, "cases", name + ".txt")
    t0 = time.monotonic()
    subprocess.run([dmpcsim, "traffic", f, "--json", os.path.join(work, "ours", name + ".json")] + extra.split(),
                   check=True, stdout=subprocess.DEVNULL)
    walls.write(f"{name}\tours\t{time.monotonic() - t0:.6f}\n")
    if name in bm:
        t0 = time.monotonic()
        out = subprocess.run([ns3, f, "--quiet"], check=True, capture_output=True, text=True).stdout
        walls.write(f"{name}\tns3\t{time.monotonic() - t0:.6f}\n")
        open(os.path.join(work, "ns3", name + ".out"), "w").write(out)
    print(name, file=sys.stderr)
EOF
if [[ -z ${NO_SPEED:-} ]]; then
    "$bench" --benchmark_filter=BM_Channel --benchmark_format=json --benchmark_min_time=0.2 >"$work/bench.json" 2>/dev/null
else
    echo '{"benchmarks": []}' >"$work/bench.json"
fi

delivery=$here/compare_ns3_results.csv
speed=$here/compare_ns3_speed.csv
[[ $filter == . && -z ${OURS_ARGS:-} && -z ${NO_SPEED:-} ]] || { delivery=/dev/null; speed=/dev/null; }
python3 - "$work" "$here/ns3_wifi_results.csv" "$delivery" "$speed" <<'EOF'
import csv, json, os, sys
work, ref, out_d, out_s = sys.argv[1:]
ns3 = {r["case"]: r for r in csv.DictReader(open(ref))}
cases = list(csv.DictReader(open(os.path.join(work, "cases", "cases.tsv")), delimiter="\t"))
FATES = ["collision", "preamble_missed", "half_duplex", "below_sensitivity", "mac_queue_full"]
rows = []
for c in cases:
    p = os.path.join(work, "ours", c["case"] + ".json")
    if not os.path.exists(p):
        continue
    j = json.load(open(p))
    pairs = j["pairs"]
    if c["kind"] == "pair":  # as ns3_wifi.sh: delivered / frames of 0 -> 1, no reach test
        pr = [q for q in pairs if q["sender"] == 0 and q["receiver"] == 1][0]
        exp, dlv, fates = j["frames"], pr["delivered"], pr["fates"]
    else:
        exp, dlv, fates = j["expected"], j["delivered"], j["fates_in_reach"]
    rows.append((c["case"], c["kind"], exp, dlv, fates))
    if c["kind"].startswith("line"):
        sp = float(c["distance_m"])
        for hop in range(1, 5):
            sel = [q for q in pairs if round(q["distance_m"] / sp) == hop]
            f = {}
            for q in sel:
                for k, v in q["fates"].items():
                    f[k] = f.get(k, 0) + v
            rows.append((f"{c['case']}_hop{hop}", "line_hop", sum(q["sent"] for q in sel),
                         sum(q["delivered"] for q in sel), f))
cols = ["case", "kind", "expected", "ns3_delivery", "ours_delivery", "difference", "ns3_delivered",
        "ours_delivered"] + ["ours_" + f for f in FATES]
table = []
for name, kind, exp, dlv, fates in rows:
    r = ns3.get(name)
    if r is None or r["delivery_ratio"] == "":
        continue
    a, b = float(r["delivery_ratio"]), (dlv / exp if exp else 0.0)
    if int(r["expected"]) != exp:
        sys.exit(f"{name}: ns-3 expected {r['expected']} receptions, we {exp}: not the same workload")
    table.append(dict(case=name, kind=kind, expected=exp, ns3_delivery=f"{a:.4f}", ours_delivery=f"{b:.4f}",
                      difference=f"{b - a:+.4f}", ns3_delivered=r["delivered"], ours_delivered=dlv,
                      **{"ours_" + f: fates.get(f, 0) for f in FATES}))
with open(out_d, "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=cols)
    w.writeheader()
    w.writerows(table)
print("| case | expected | ns-3 | ours | ours − ns-3 |")
print("|---|---|---|---|---|")
worst = 0
for t in table:
    d = float(t["difference"])
    worst = max(worst, abs(d))
    mark = " **>0.03**" if abs(d) > 0.03 else (" (>0.01)" if abs(d) > 0.01 else "")
    print(f"| {t['case']} | {t['expected']} | {t['ns3_delivery']} | {t['ours_delivery']} | {t['difference']}{mark} |")
print(f"\n{len(table)} rows; largest |difference| {worst:.4f}; "
      f"{sum(abs(float(t['difference'])) > 0.01 for t in table)} above 0.01, "
      f"{sum(abs(float(t['difference'])) > 0.03 for t in table)} above 0.03\n")

# Speed: ns-3's run_cpu_s from this run; ours from dmpcsim traffic (run_cpu_s) and BM_Channel.
walls = {}
for line in open(os.path.join(work, "walls.tsv")):
    n, who, s = line.split("\t")
    walls[(n, who)] = float(s)
bm = {}
bj = json.load(open(os.path.join(work, "bench.json")))
for b in bj["benchmarks"]:
    # BM_Channel/n:40/period_ms:2/process_time
    parts = dict(x.split(":") for x in b["name"].split("/")[1:] if ":" in x)
    bm[f"cluster_{parts['n']}_{parts['period_ms']}_stag"] = b["us_per_frame"]
scols = ["case", "frames", "ns3_cpu_s", "ns3_us_per_frame", "ours_cpu_s", "ours_us_per_frame", "bm_us_per_frame",
         "cpu_ratio", "ns3_wall_s", "ours_wall_s", "wall_ratio"]
srows = []
for name in sorted(bm, key=lambda s: (int(s.split("_")[1]), -int(s.split("_")[2]))):
    p = os.path.join(work, "ns3", name + ".out")
    if not os.path.exists(p):
        continue
    res = {}
    for line in open(p):
        if line.startswith("RESULT"):
            res = dict(x.split("=", 1) for x in line.split()[1:] if "=" in x)
    j = json.load(open(os.path.join(work, "ours", name + ".json")))
    ns3_us = float(res["run_cpu_s"]) * 1e6 / int(res["sent"])
    srows.append(dict(case=name, frames=j["frames"], ns3_cpu_s=res["run_cpu_s"], ns3_us_per_frame=f"{ns3_us:.2f}",
                      ours_cpu_s=f"{j['run_cpu_s']:.4f}", ours_us_per_frame=f"{j['cpu_per_frame_us']:.2f}",
                      bm_us_per_frame=f"{bm[name]:.2f}", cpu_ratio=f"{ns3_us / bm[name]:.1f}",
                      ns3_wall_s=f"{walls[(name, 'ns3')]:.3f}", ours_wall_s=f"{walls[(name, 'ours')]:.3f}",
                      wall_ratio=f"{walls[(name, 'ns3')] / walls[(name, 'ours')]:.1f}"))
with open(out_s, "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=scols)
    w.writeheader()
    w.writerows(srows)
print("| case | frames | ns-3 µs/frame | ours µs/frame (traffic) | ours µs/frame (BM_Channel) | CPU ratio | ns-3 wall s | ours wall s | wall ratio |")
print("|---|---|---|---|---|---|---|---|---|")
for s in srows:
    print(f"| {s['case']} | {s['frames']} | {s['ns3_us_per_frame']} | {s['ours_us_per_frame']} | {s['bm_us_per_frame']} | "
          f"{s['cpu_ratio']}× | {s['ns3_wall_s']} | {s['ours_wall_s']} | {s['wall_ratio']}× |")
if srows:
    tot_n = sum(float(s["ns3_cpu_s"]) for s in srows)
    tot_o = sum(float(s["bm_us_per_frame"]) * s["frames"] / 1e6 for s in srows)
    print(f"\nall {len(srows)} speed cases: ns-3 {tot_n:.3f} CPU s, ours (BM_Channel) {tot_o:.3f} CPU s: "
          f"{tot_n / tot_o:.1f}x; smallest per-case ratio {min(float(s['cpu_ratio']) for s in srows):.1f}x")
EOF
