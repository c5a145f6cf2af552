#!/bin/bash
# Side by side with ns-3 3.37 on workloads that are not in the tree: COUNT random
# workloads drawn from SEED (positions in a square of random side, so that some pairs are
# out of reach and hidden terminals appear; a period and an offset per node; a frame size
# per workload), each run by ns3_wifi and by `dmpcsim traffic`. It prints, per workload,
# the delivery ratio over in-reach pairs of both and their difference, and over every
# in-reach pair with at least 200 frames sent, how many pairs differ by more than binomial
# noise allows (|z| > 3). The check
# of issue 26 ("the delivery ratio must agree within 0.03 absolute at every point") on
# cases nobody tuned for: a new SEED gives new workloads. Nothing is written but stdout;
# the workloads and raw outputs stay in ${TMPDIR:-/tmp}/compare_ns3_random.
#
# usage: compare_ns3_random.sh [SEED [COUNT]]   (default 1 and 12; BUILD=dir as compare_ns3.sh)
#   needs dmpcsim built (cmake --build build --target dmpcsim); installs libns3-dev if absent
set -eu
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
build=${BUILD:-$repo/build}
dmpcsim=$build/app/dmpcsim
tmp=${TMPDIR:-/tmp}
work=$tmp/compare_ns3_random
ns3bin=$tmp/ns3_wifi
seed=${1:-1}
count=${2:-12}
[[ -x $dmpcsim ]] || { echo "compare_ns3_random.sh: $dmpcsim not built" >&2; exit 2; }
[[ $seed =~ ^[0-9]+$ && $count =~ ^[0-9]+$ ]] || { echo "usage: compare_ns3_random.sh [SEED [COUNT]] (integers)" >&2; exit 2; }
. "$here/ns3_peer.sh"
build_ns3_peer "$ns3bin"
rm -rf "$work"
mkdir -p "$work"

python3 - "$work" "$dmpcsim" "$ns3bin" "$seed" "$count" <<'EOF'
import csv, json, math, os, random, subprocess, sys
work, dmpcsim, ns3, seed, count = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
rng = random.Random(seed)   # Mersenne Twister: the same SEED gives the same workloads
rows, worst_case, worst_pair = [], 0.0, (0.0, "")
for k in range(count):
    n = rng.randint(3, 40)
    side = rng.choice([5, 20, 50, 80, 120])          # reach is 51.45 m at -82 dBm
    mpdu = rng.randint(48, 1500)
    periods = [rng.uniform(2e-3, 0.1) for _ in range(n)]
    listeners = rng.randint(0, n // 4)                # some nodes only listen
    # at most ~8000 frames, and at most 10 s: each side takes seconds, not minutes
    rate = sum(1 / p for p in periods[listeners:])
    dur = round(min(10.0, 8000 / rate), 3)
    name = f"rand{seed}_{k:02d}_n{n}_side{side}_b{mpdu}"
    path = os.path.join(work, name + ".txt")
    with open(path, "w") as f:
        f.write(f"# {name}: random workload {k} of seed {seed}\n")
        f.write(f"duration_s {dur:.9f}\nmpdu_bytes {mpdu}\n")
        for i in range(n):
            x, y = rng.uniform(0, side), rng.uniform(0, side)
            per = 0.0 if i < listeners else round(periods[i], 9)
            off = round(rng.uniform(0, per), 9) if per else 0.0
            f.write(f"node {i} {x:.6f} {y:.6f} {off:.9f} {per:.9f}\n")
    ours_json = os.path.join(work, name + ".json")
    subprocess.run([dmpcsim, "traffic", path, "--json", ours_json], check=True, stdout=subprocess.DEVNULL)
    ns3_pairs = os.path.join(work, name + ".ns3.csv")
    out = subprocess.run([ns3, path, f"--pairs={ns3_pairs}", "--quiet"], check=True, capture_output=True, text=True).stdout
    res = {}
    for line in out.splitlines():
        if line.startswith("RESULT"):
            res = dict(x.split("=", 1) for x in line.split()[1:] if "=" in x)
    ours = json.load(open(ours_json))
    if int(res["expected"]) != ours["expected"]:
        sys.exit(f"{name}: ns-3 expected {res['expected']} receptions, we {ours['expected']}: not the same workload")
    a, b = float(res["delivery_ratio"]), float(ours["delivery_ratio"])
    # Per in-reach pair with at least 200 frames: the difference and its z score against
    # the two runs' binomial noise (pooled p; each side is one random realisation, so a
    # per-pair difference of a few hundredths is noise: |z| > 3 should be about 0.3 % of
    # pairs if the two channels are the same).
    theirs = {(int(r["sender"]), int(r["receiver"])): r for r in csv.DictReader(open(ns3_pairs)) if r["in_reach"] == "1"}
    zs, pw = [], (0.0, 0.0, "")
    for q in ours["pairs"]:
        key = (q["sender"], q["receiver"])
        if not q["in_reach"] or q["sent"] < 200 or key not in theirs:
            continue
        n1, n2 = q["sent"], int(theirs[key]["sent"])
        p1, p2 = q["delivered"] / n1, int(theirs[key]["delivered"]) / n2
        pp = (q["delivered"] + int(theirs[key]["delivered"])) / (n1 + n2)
        sd = math.sqrt(pp * (1 - pp) * (1 / n1 + 1 / n2))
        z = (p1 - p2) / sd if sd > 0 else (0.0 if p1 == p2 else math.inf)
        zs.append(z)
        if abs(z) > abs(pw[1]):
            pw = (p1 - p2, z, f"{key[0]}->{key[1]}, {q['distance_m']:.1f} m")
    rows.append((name, ours["expected"], a, b, b - a, len(zs), sum(abs(z) > 3 for z in zs), pw))
    worst_case = max(worst_case, abs(b - a))
    print(name, file=sys.stderr)

print(f"Random workloads of seed {seed}: delivery ratio over in-reach pairs (ns-3 3.37 against dmpcsim traffic)\n")
print("| workload | expected | ns-3 | ours | ours − ns-3 | pairs ≥ 200 frames | of them \\|z\\| > 3 | largest \\|z\\|: difference (pair) |")
print("|---|---|---|---|---|---|---|---|")
for name, exp, a, b, d, m, big, (pd, pz, pname) in rows:
    mark = " **>0.03**" if abs(d) > 0.03 else (" (>0.01)" if abs(d) > 0.01 else "")
    print(f"| {name} | {exp} | {a:.4f} | {b:.4f} | {d:+.4f}{mark} | {m} | {big} | z {pz:+.2f}: {pd:+.4f} ({pname}) |")
pairs = sum(r[5] for r in rows)
print(f"\n{len(rows)} workloads; largest |difference| {worst_case:.4f}; "
      f"{sum(abs(r[4]) > 0.01 for r in rows)} above 0.01, {sum(abs(r[4]) > 0.03 for r in rows)} above 0.03; "
      f"{pairs} pairs with >= 200 frames, {sum(r[6] for r in rows)} of them with |z| > 3 "
      f"(about {0.0027 * pairs:.1f} expected by chance if the channels are the same)")
EOF
