#!/usr/bin/env bash
# The README's fault table: a rendered `robot` sequence (seed 3, 180 s so that the 120 s GNSS outage
# fits, the camera at half its resolution), damaged by `icgvins faults` one fault at a time (each copy
# is deleted after its run, so the disk holds two bags at once), each copy replayed in gvins mode;
# prints per fault the exit, the anomalies counted, the frames lost and the real-time output's error
# against the exact truth (max in the fault's span and 2 s after it, max elsewhere, RMS). The
# scenario's own GNSS outage and degraded zone are taken out: the injected fault is the only one.
#   scripts/fault-table.sh [OUT_DIR] [DURATION_S]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/icgvins-faults}
duration=${2:-180}
export ICGVINS_DATA=${ICGVINS_DATA:-$PWD/../shared/data}
# The rendered world's textures are real photographs; without them the camera sees another world.
[ -d "$ICGVINS_DATA/euroc_v101/mav0/cam0/data" ] || { echo "no $ICGVINS_DATA/euroc_v101/mav0/cam0/data (set ICGVINS_DATA)" >&2; exit 1; }
cargo build --release -q
bin=$PWD/target/release/icgvins
mkdir -p "$out"
python3 - "$out/spec.yaml" <<'EOF'
import sys, re
text = open("src/sim/scenarios/robot.yaml").read()
text = re.sub(r"resolution: \[1280, 1024\]", "resolution: [640, 512]", text)
text = re.sub(r"intrinsic: \[787.16, 787.39, 640.0, 512.0\]", "intrinsic: [393.58, 393.695, 320.0, 256.0]", text)
# The scenario's own corridor outage and degraded zone out: the injected fault is the only one.
text = re.sub(r"  zones:\n(    - .*\n)+", "  zones: []\n", text)
assert "zones: []" in text
open(sys.argv[1], "w").write(text)
EOF
if [ ! -f "$out/seq/sequence.bag" ]; then
  "$bin" -q sim --spec "$out/spec.yaml" --duration "$duration" --seed 3 --out "$out/seq"
fi
faults="imu_gap_0.5s imu_gap_5s imu_time_backwards imu_duplicate_stamps imu_nan_inf camera_blackout_10s image_corrupt image_unsupported image_wrong_size gnss_jump_50m gnss_bad_std gnss_outage_120s truncated corrupt_chunk damaged_header"
mkdir -p "$out/run"
"$bin" -q run --mode gvins --config "$out/seq/config.yaml" --bag "$out/seq/sequence.bag" --out "$out/run/clean" > "$out/run/clean.log" 2>&1
: > "$out/runs.txt"
for f in $faults; do
  "$bin" -q faults --bag "$out/seq/sequence.bag" --out "$out/f_$f" --only "$f" > /dev/null
  set +e
  "$bin" -q run --mode gvins --config "$out/seq/config.yaml" --bag "$out/f_$f/$f.bag" --out "$out/run/$f" > "$out/run/$f.log" 2>&1
  echo "$f $?" >> "$out/runs.txt"
  set -e
  rm -f "$out/f_$f/$f.bag"
done
python3 - "$out" <<'EOF'
import bisect, json, math, sys
out = sys.argv[1]
def rd(p):
    return [tuple(map(float, l.split()[:4])) for l in open(p) if l.strip() and not l.startswith('#')]
gt = rd(f"{out}/seq/groundtruth.tum"); gts = [g[0] for g in gt]; t0 = gt[0][0]
def errors(p):
    r = []
    for e in rd(p):
        i = bisect.bisect_left(gts, e[0])
        if i < len(gt) and abs(gt[i][0] - e[0]) < 0.003:
            g = gt[i]; r.append((e[0] - t0, math.dist(e[1:], g[1:])))
    return r
def rms(e):
    return math.sqrt(sum(x[1] ** 2 for x in e) / len(e)) if e else float("nan")
clean = json.load(open(f"{out}/run/clean/summary.json"))
ce = errors(f"{out}/run/clean/trajectory.tum")
ch = errors(f"{out}/run/clean/history.tum")
print(f"undamaged: {clean['frames']} frames, max error {max(x[1] for x in ce):.3f} m, RMS {rms(ce):.3f} m, history.tum RMS {rms(ch):.3f} m\n")
print("| fault | what the system did | max error in it (+2 s), m | elsewhere, m | RMS, m | `history.tum` RMS, m |")
print("| --- | --- | --- | --- | --- | --- |")
for line in open(f"{out}/runs.txt"):
    f, rc = line.split()
    manifest = json.load(open(f"{out}/f_{f}/faults.json"))
    m = manifest["faults"][0]
    s = json.load(open(f"{out}/run/{f}/summary.json")) if rc == "0" else None
    if s is None:
        last = open(f"{out}/run/{f}.log").read().strip().splitlines()[-1:]
        print(f"| `{f}` | exit {rc}: {last} | | | | |")
        continue
    e = errors(f"{out}/run/{f}/trajectory.tum")
    h = errors(f"{out}/run/{f}/history.tum")
    # File faults have no span of their own: their whole run is "elsewhere".
    w = m["window_s"]
    inside = [x[1] for x in e if w and w[0] <= x[0] < w[1] + 2]
    rest = [x[1] for x in e if not (w and w[0] <= x[0] < w[1] + 2)]
    an = ", ".join(f"{k} {v}" for k, v in s["anomalies"].items()) or "nothing counted"
    lost = clean["frames"] - s["frames"]
    extra = f"; {lost} frames lost" if lost else ""
    extra += f"; ran {e[-1][0]:.0f} s" if e and e[-1][0] < gt[-1][0] - t0 - 1 else ""
    ins = f"{max(inside):.3f}" if inside else "-"
    print(f"| `{f}` | exit 0; {an}{extra} | {ins} | {max(rest, default=0):.3f} | {rms(e):.3f} | {rms(h):.3f} |")
EOF
