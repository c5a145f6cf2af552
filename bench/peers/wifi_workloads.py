#!/usr/bin/env python3
"""Write the shared-channel validation workloads (format: header of ns3_wifi.cc) into a
directory, plus cases.tsv listing them.  dmpcsim's side runs the very same files, so
everything that varies between runs (positions, offsets) is written out in the file.

usage: wifi_workloads.py OUTDIR

Cases
  cluster_<n>_<period_ms>_{stag,rand}: n in 5 10 20 40 on a circle of radius 3 m,
      period 100 50 20 10 5 2 ms, 100-byte MPDUs, duration min(10 s, 500 periods,
      10000 frames in all) so each case stays a few CPU seconds.  stag: node i at offset i*period/n.  rand:
      offsets uniform in [0, period) from the LCG below keyed by (n, period).
  line_20_{stag,rand}: 20 nodes on the x axis, SPACING_M apart, period 20 ms, 10 s.
  pair_<d>: node 0 at the origin sends every 10 ms for 10 s; node 1 at d m never sends.
  micro_defer_{idle,busy}: three senders queued within 105 us, see the code.

Reach at 6 Mb/s: rx power = 16.0206 - 46.6777 - 30 log10(d) dBm (LogDistance, 1 m,
exponent 3) must reach the preamble detection floor of -82 dBm (ns-3's
ThresholdPreambleDetectionModel MinimumRssi; its 4 dB SNR condition is met far earlier
since the noise floor is -93.97 dBm), so REACH_M = 10^((16.0206-46.6777+82)/30) = 51.45 m.
"""
import math
import os
import sys

TX_DBM, REF_LOSS_DB, EXPONENT, PD_DBM = 16.0206, 46.6777, 3.0, -82.0
REACH_M = 10 ** ((TX_DBM - REF_LOSS_DB - PD_DBM) / (10 * EXPONENT))
# 2 neighbours each side in reach (40 m, -78.7 dBm), the 3rd (60 m, -84.0 dBm) heard
# only as interference: nodes 3 apart cannot sense each other but share neighbours.
SPACING_M = 20.0
MPDU = 100


class Lcg:
    """64-bit LCG (Knuth's MMIX constants); uniform() takes the top 53 bits."""

    def __init__(self, key):
        self.s = (key * 0x9E3779B97F4A7C15 + 1) % 2**64

    def uniform(self):
        self.s = (self.s * 6364136223846793005 + 1442695040888963407) % 2**64
        return (self.s >> 11) / 2**53


def t(x):
    return f"{x:.9f}"  # nanoseconds, ns-3's time resolution


def write(path, comment, duration, nodes):
    with open(path, "w") as f:
        f.write(f"# {comment}\n")
        f.write(f"duration_s {t(duration)}\nmpdu_bytes {MPDU}\n")
        f.write("# node id x_m y_m offset_s period_s\n")
        for i, (x, y, off, per) in enumerate(nodes):
            f.write(f"node {i} {x:.6f} {y:.6f} {t(off)} {t(per)}\n")


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    cases = []  # name, kind, n, period_s, distance_m, duration_s

    for n in (5, 10, 20, 40):
        for per_ms in (100, 50, 20, 10, 5, 2):
            per = per_ms / 1000
            # at most 500 periods and 10000 frames: the costliest case stays ~5 CPU s
            dur = min(10.0, 500 * per, 10000 * per / n)
            xy = [(3 * math.cos(2 * math.pi * i / n), 3 * math.sin(2 * math.pi * i / n))
                  for i in range(n)]
            for variant in ("stag", "rand"):
                if variant == "stag":
                    offs = [i * per / n for i in range(n)]
                else:
                    rng = Lcg(n * 1000003 + per_ms)
                    # rounded to whole ns so the file is the exact schedule
                    offs = [round(rng.uniform() * per * 1e9) / 1e9 for _ in range(n)]
                name = f"cluster_{n}_{per_ms}_{variant}"
                write(os.path.join(out, name + ".txt"),
                      f"{name}: {n} nodes on a 3 m circle, period {per_ms} ms, {variant} offsets",
                      dur, [(x, y, o, per) for (x, y), o in zip(xy, offs)])
                # diameter 6 m: the farthest pair is at 6 m, rx -53.99 dBm
                cases.append((name, "cluster_" + variant, n, per, 6.0, dur))

    n, per = 20, 0.020
    for variant in ("stag", "rand"):
        # staggered offsets are 1 ms apart, longer than a frame (160 us): no overlap at
        # all, so the rand variant is the one where hidden terminals show
        if variant == "stag":
            offs = [i * per / n for i in range(n)]
        else:
            rng = Lcg(n * 1000003 + 20 + 777)
            offs = [round(rng.uniform() * per * 1e9) / 1e9 for _ in range(n)]
        name = f"line_20_{variant}"
        write(os.path.join(out, name + ".txt"),
              f"{name}: 20 nodes {SPACING_M} m apart (reach {REACH_M:.2f} m), period 20 ms, "
              f"{variant} offsets", 10.0,
              [(i * SPACING_M, 0.0, o, per) for i, o in enumerate(offs)])
        cases.append((name, "line_" + variant, n, per, SPACING_M, 10.0))

    # 250 m: -102.6 dBm, under RxSensitivity (-101 dBm): the channel never hands it to the PHY
    for d in (10, 15, 20, 25, 30, 35, 40, 45, 48, 50, 51, 51.4, 51.5, 52, 55, 60, 80, 250):
        name = f"pair_{d:g}"
        write(os.path.join(out, name + ".txt"),
              f"{name}: node 0 sends every 10 ms, node 1 at {d} m listens", 10.0,
              [(0.0, 0.0, 0.0, 0.010), (float(d), 0.0, 0.0, 0.0)])
        cases.append((name, "pair", 2, 0.010, float(d), 10.0))

    # Micro cases pinning the DCF access rules: 4 nodes on the 3 m circle, node 3 only
    # listens; A (node 0) is queued at 1 ms, B and C 20/25 us after A (idle medium, A is
    # still waiting its DIFS: B and C take no backoff, then find A on the air and defer)
    # or 100/105 us after A (medium busy: each draws a backoff).  Period 10 ms, 10 s.
    xy = [(3 * math.cos(2 * math.pi * i / 4), 3 * math.sin(2 * math.pi * i / 4)) for i in range(4)]
    for name, db, dc in (("micro_defer_idle", 20e-6, 25e-6), ("micro_defer_busy", 100e-6, 105e-6)):
        offs = [0.001, 0.001 + db, 0.001 + dc]
        write(os.path.join(out, name + ".txt"),
              f"{name}: A at 1 ms, B {db * 1e6:.0f} us and C {dc * 1e6:.0f} us later, node 3 listens",
              10.0, [(x, y, o, 0.010) for (x, y), o in zip(xy, offs)] + [(xy[3][0], xy[3][1], 0.0, 0.0)])
        cases.append((name, "micro", 4, 0.010, 6.0, 10.0))

    with open(os.path.join(out, "cases.tsv"), "w") as f:
        f.write("case\tkind\tn\tperiod_s\tdistance_m\tduration_s\n")
        for c in cases:
            f.write("\t".join(str(v) for v in c) + "\n")


if __name__ == "__main__":
    main()
