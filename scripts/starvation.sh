#!/usr/bin/env bash
# The live output under CPU starvation: `robot` 60 s (seed 3, GNSS off 20-40 s: one alignment and
# two full-graph solves) in `--realtime`, alone and with two busy loops keeping both cores busy, for
# each binary given (alternating, so that the machine's speed is the same for both): the output's
# lateness (`output_latency_ms`), frames dropped, and the live ATE against the truth.
#   scripts/starvation.sh [out-dir] [BIN ...]     (default: ./target/release/icgvins)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/starvation}; shift || true
bins=("${@:-./target/release/icgvins}")
export ICGVINS_DATA=${ICGVINS_DATA:-$(cd .. && pwd)/shared/data}
d=$out/robot-3
[[ -f $d/sequence.bag ]] || "${bins[0]}" sim --scenario robot --duration 60 --seed 3 --out "$d" >/dev/null
sed 's/outages: \[\]/outages: [[20.0, 40.0]]/' "$d/config.yaml" > "$d/dropout.yaml"
report() {
  python3 - "$1" <<'PY'
import json, sys
s = json.load(open(sys.argv[1] + '/summary.json'))
l = s['output_latency_ms']
print(f"latency p95 {l['p95']:.2f} ms, max {l['max']:.1f} ms, {l['over_one_period']} poses over one IMU period; "
      f"{s['dropped_frames']} of {s['frames'] + s['dropped_frames']} frames dropped; FGO median {s['fgo_ms']['median']:.1f} ms", end='')
PY
}
for load in idle busy; do
  for b in "${bins[@]}"; do
    name=$(basename "$b")-$load
    pids=()
    if [[ $load == busy ]]; then
      for _ in 1 2; do (while :; do :; done) & pids+=($!); done
    fi
    "$b" -q run --config "$d/dropout.yaml" --bag "$d/sequence.bag" --out "$out/$name" --realtime >/dev/null 2>&1
    ((${#pids[@]})) && kill "${pids[@]}" 2>/dev/null; wait 2>/dev/null || true
    echo "$name: $(report "$out/$name"); ATE $("$b" eval --gt "$d/groundtruth.tum" --est "$out/$name/trajectory.tum" --align none | cut -d' ' -f2-3)"
  done
done
