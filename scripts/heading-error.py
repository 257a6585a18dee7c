#!/usr/bin/env python3
"""Heading (yaw about the world's vertical) error of an estimate against the truth, both in the same
world frame (no alignment): at the first pose, the largest, the RMS over the run, and the share of
the run above a bound; `--after T` takes the poses from time T on (a start without GNSS: from the
frame transform's fix).   scripts/heading-error.py GT.tum EST.tum [--bound-deg 2] [--after T]"""
import bisect
import math
import sys


def read(path):
    rows = []
    for line in open(path):
        v = line.split()
        if not v or v[0].startswith("#"):
            continue
        rows.append([float(x) for x in v[:8]])
    rows.sort()
    return rows


def rot(q):
    x, y, z, w = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def yaw_error(q_gt, q_est):
    # The world-frame error R_est R_gt^T; its rotation about the vertical.
    a, b = rot(q_est), rot(q_gt)
    d = [[sum(a[i][k] * b[j][k] for k in range(3)) for j in range(3)] for i in range(3)]
    return math.degrees(math.atan2(d[1][0] - d[0][1], d[0][0] + d[1][1]))


def main():
    args = sys.argv[1:]
    bound = 2.0
    if "--bound-deg" in args:
        i = args.index("--bound-deg")
        bound = float(args[i + 1])
        del args[i : i + 2]
    after = float("-inf")
    if "--after" in args:
        i = args.index("--after")
        after = float(args[i + 1])
        del args[i : i + 2]
    gt, est = read(args[0]), [r for r in read(args[1]) if r[0] >= after]
    ts = [r[0] for r in gt]
    errs = []
    for r in est:
        k = bisect.bisect_left(ts, r[0])
        best = min((j for j in (k - 1, k) if 0 <= j < len(gt)), key=lambda j: abs(ts[j] - r[0]))
        if abs(ts[best] - r[0]) <= 0.01:
            errs.append((r[0], yaw_error(gt[best][4:8], r[4:8])))
    if not errs:
        sys.exit("no poses match in time")
    rms = math.sqrt(sum(e * e for _, e in errs) / len(errs))
    worst = max(errs, key=lambda x: abs(x[1]))
    above = sum(1 for _, e in errs if abs(e) > bound) / len(errs)
    print(f"yaw error: first {errs[0][1]:+.2f} deg at t={errs[0][0]:.2f}, max {worst[1]:+.2f} deg at t={worst[0]:.2f}, "
          f"rms {rms:.2f} deg, {100 * above:.1f} % of the run above {bound} deg ({len(errs)} poses)")


main()
