#!/bin/bash
# Peer baseline for dmpcsim's shared channel: ns-3 3.37 802.11a 6 Mb/s broadcast DCF
# (ns3_wifi.cc) on the workloads of wifi_workloads.py, one process at a time.
# Writes bench/peers/ns3_wifi_results.csv and ns3_wifi_config.txt (the attribute values
# ns-3 ran with; both committed as the reference) and keeps the raw
# output, workload files and per-pair CSVs in ${TMPDIR:-/tmp}/ns3_wifi_runs.
# Usage: ns3_wifi.sh [case-name-regex]   (default: all cases; a subset does not
#        overwrite the committed CSV but writes the table to stdout)
#
# CSV columns: case, kind, n, period_s, distance_m (cluster: circle diameter; line:
# spacing, or hop distance on the _hopK rows; pair: separation), duration_s,
# frames (frames handed to the MAC), expected (receptions expected: sum over frames of
# the receivers in reach, rx power >= -82 dBm), delivered (of those, received by the
# MAC), delivery_ratio (delivered/expected; pair rows: delivered/frames, reach not
# applied, so the curve shows where the edge really is), mac_drop (queue full +
# expired), rx_error (PHY decode failures), the PHY drop counts by
# WifiPhyRxfailureReason for in-reach pairs, unaccounted (in-reach receptions with no
# trace at all: below RxSensitivity, or still queued), access_at_difs (frames sent
# exactly DIFS = 34 us after reaching the MAC, i.e. without backoff), access_mean_us /
# access_max_us (MAC hand-over to PhyTxBegin), events (ns-3 events executed), cpu_s
# (process CPU inside Simulator::Run), cpu_per_frame_us (cpu_s / frames).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
tmp=${TMPDIR:-/tmp}
bin=$tmp/ns3_wifi
runs=$tmp/ns3_wifi_runs
filter=${1:-.}
. "$here/ns3_peer.sh"
build_ns3_peer "$bin"
rm -rf "$runs"
mkdir -p "$runs"
python3 "$here/wifi_workloads.py" "$runs"
# The configuration ns-3 actually ran with, once (docs/CHANNEL_NS3.md quotes it).
"$bin" "$runs/pair_10.txt" | grep -v '^RESULT' >"$runs/config.txt"
[[ $filter != . ]] || cp "$runs/config.txt" "$here/ns3_wifi_config.txt"
tail -n +2 "$runs/cases.tsv" | while IFS=$'\t' read -r name kind n per dist dur; do
    [[ $name =~ $filter ]] || continue
    "$bin" "$runs/$name.txt" --quiet --pairs="$runs/$name.pairs.csv" >"$runs/$name.out"
    grep '^RESULT' "$runs/$name.out" | sed 's/.*delivery_ratio=\([^ ]*\).*run_cpu_s=\([^ ]*\).*/'"$name"' ratio \1 cpu \2/'
done >&2
out=$here/ns3_wifi_results.csv
[[ $filter == . ]] || out=/dev/stdout
python3 - "$runs" "$out" <<'EOF'
import csv, sys, os
runs, out = sys.argv[1], sys.argv[2]
REASONS = ["PREAMBLE_DETECT_FAILURE", "BUSY_DECODING_PREAMBLE",
           "PREAMBLE_DETECTION_PACKET_SWITCH", "RXING", "TXING", "RECEPTION_ABORTED_BY_TX",
           "L_SIG_FAILURE"]
cols = ["case", "kind", "n", "period_s", "distance_m", "duration_s", "frames", "expected",
        "delivered", "delivery_ratio", "mac_drop", "rx_error"] + \
       [r.lower() for r in REASONS] + ["other_drop", "unaccounted", "access_at_difs",
                                       "access_mean_us", "access_max_us", "events", "cpu_s",
                                       "cpu_per_frame_us"]
rows = []
for c in csv.DictReader(open(os.path.join(runs, "cases.tsv")), delimiter="\t"):
    path = os.path.join(runs, c["case"] + ".out")
    if not os.path.exists(path):
        continue
    res, drops = {}, {}
    for line in open(path):
        f = line.split()
        kv = dict(x.split("=", 1) for x in f[1:] if "=" in x)
        if f[0] == "RESULT":
            res = kv
        elif f[0] == "DROP":
            drops[kv["reason"]] = int(kv["in_reach"])
    pairs = list(csv.DictReader(open(os.path.join(runs, c["case"] + ".pairs.csv"))))
    frames = int(res["sent"])
    if c["kind"] == "pair":
        p = [r for r in pairs if r["sender"] == "0" and r["receiver"] == "1"]
        exp = frames
        dlv = int(p[0]["delivered"]) if p else 0
        # out of reach the program does not count drops as in-reach: take them per pair
        drops = {k: int(p[0][k]) for k in p[0] if k in REASONS or k.isupper()} if p else {}
        rxe = int(p[0]["rx_error"]) if p else 0
        unacc = exp - dlv - rxe - sum(drops.values())
    else:
        exp, dlv, rxe = int(res["expected"]), int(res["delivered_in_reach"]), int(res["rx_error_in_reach"])
        unacc = int(res["unaccounted_in_reach"])
    row = dict(case=c["case"], kind=c["kind"], n=c["n"], period_s=c["period_s"],
               distance_m=c["distance_m"], duration_s=c["duration_s"], frames=frames,
               expected=exp, delivered=dlv,
               delivery_ratio=f"{dlv / exp:.4f}" if exp else "",
               mac_drop=int(res["mac_drop_full"]) + int(res["mac_drop_expired"]),
               rx_error=rxe, other_drop=sum(v for k, v in drops.items() if k not in REASONS),
               unaccounted=unacc, access_at_difs=res["access_at_difs"],
               access_mean_us=res["access_delay_us_mean"], access_max_us=res["access_delay_us_max"],
               events=res["events"], cpu_s=res["run_cpu_s"],
               cpu_per_frame_us=res["cpu_per_frame_us"])
    for r in REASONS:
        row[r.lower()] = drops.get(r, 0)
    rows.append(row)
    if c["kind"].startswith("line"):
        # delivery per hop distance, over all (sender, receiver) pairs that far apart
        sp = float(c["distance_m"])
        for hop in range(1, 5):
            sel = [r for r in pairs if round(float(r["distance_m"]) / sp) == hop]
            s = sum(int(r["sent"]) for r in sel)
            d = sum(int(r["delivered"]) for r in sel)
            hr = {k: "" for k in cols}
            hr.update(case=f"{c['case']}_hop{hop}", kind="line_hop", n=c["n"],
                      period_s=c["period_s"], distance_m=hop * sp, duration_s=c["duration_s"],
                      frames=frames, expected=s, delivered=d,
                      delivery_ratio=f"{d / s:.4f}" if s else "",
                      rx_error=sum(int(r["rx_error"]) for r in sel))
            for k in REASONS:
                hr[k.lower()] = sum(int(r.get(k, 0)) for r in sel)
            rows.append(hr)
with open(out, "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=cols)
    w.writeheader()
    w.writerows(rows)
EOF
