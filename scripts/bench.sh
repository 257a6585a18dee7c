#!/usr/bin/env bash
# Benchmarks (figures, not tests): full-length simulated sequences in gvins and vins mode with ATE/ARE
# against the exact truth and the timing of summary.json, and the front end alone at 1280x1024 and
# 1280x560. Release build, this machine. Usage: scripts/bench.sh [out-dir] [seed]
# Timings are ratios: the front end's to bare OpenCV on the same frames (printed by `bench
# frontend`), and with ICGVINS_BASELINE=path/to/the/previous/icgvins every run's timings to that
# binary's on the same sequence, run right after it (alternating, so that both see the same
# machine).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh core
cargo build --release --locked
out=${1:-out/bench}
seed=${2:-1}
bin=./target/release/icgvins
mkdir -p "$out"
echo "== front end alone (truth priors) =="
$bin bench frontend --scenario robot --from 12 --to 72 --measure-from 17
$bin bench frontend --scenario urban --from 0 --to 60 --measure-from 5
for s in robot urban euroc; do
  [[ -f $out/$s/sequence.bag ]] || $bin sim --scenario "$s" --duration 300 --seed "$seed" --out "$out/$s"
  for m in gvins vins; do
    $bin run --config "$out/$s/config.yaml" --bag "$out/$s/sequence.bag" --mode $m --out "$out/$s/$m" 2>/dev/null
    python3 - "$out/$s/$m/summary.json" "$s" "$m" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"== {sys.argv[2]} {sys.argv[3]}: {s['data_s']:.0f} s of data in {s['wall_s']:.1f} s ({s['data_s']/s['wall_s']:.1f}x real time); "
      f"front end {s['frontend_ms']['median']:.2f}/{s['frontend_ms']['p95']:.2f} ms, FGO {s['fgo_ms']['median']:.2f}/{s['fgo_ms']['p95']:.2f} ms (median/p95); "
      f"landmarks/keyframe {s['landmarks_per_keyframe']['mean']:.1f}; dropped {s['dropped_frames']}; anomalies {s['anomalies']}")
PY
    $bin eval --gt "$out/$s/groundtruth.tum" --est "$out/$s/$m/trajectory.tum"
    if [[ -n ${ICGVINS_BASELINE:-} ]]; then
      "$ICGVINS_BASELINE" run --config "$out/$s/config.yaml" --bag "$out/$s/sequence.bag" --mode $m --out "$out/$s/${m}_baseline" 2>/dev/null >/dev/null
      python3 - "$out/$s/$m/summary.json" "$out/$s/${m}_baseline/summary.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
r = lambda x, y: f"{x / y:.2f}x" if y else "-"
print(f"   against the baseline binary: wall {r(a['wall_s'], b['wall_s'])} ({a['wall_s']:.1f} / {b['wall_s']:.1f} s), "
      f"front end median {r(a['frontend_ms']['median'], b['frontend_ms']['median'])}, FGO median {r(a['fgo_ms']['median'], b['fgo_ms']['median'])}")
PY
      printf '   baseline: '
      $bin eval --gt "$out/$s/groundtruth.tum" --est "$out/$s/${m}_baseline/trajectory.tum"
    fi
  done
done
# The hard conditions (scenario robot-hard: 13 mg accelerometer turn-on bias, slow start, fixes off
# the frames): gvins, and the final bias estimates against the simulated ones.
h=$out/robot-hard
[[ -f $h/sequence.bag ]] || $bin sim --scenario robot-hard --duration 300 --seed "$seed" --out "$h"
$bin run --config "$h/config.yaml" --bag "$h/sequence.bag" --mode gvins --out "$h/gvins" 2>/dev/null | grep -E 'initialized|wall'
printf '== robot-hard gvins: '
$bin eval --gt "$h/groundtruth.tum" --est "$h/gvins/trajectory.tum"
echo "   final biases (t, gyro deg/h xyz, accel mGal xyz): estimate / truth"
tail -1 "$h/gvins/imu_err.txt"
tail -1 "$h/groundtruth_biases.txt"
# Ablations on `robot` with 30 features, as the paper's Tables III and IV (vins and gvins): the full
# system, without Earth-rotation compensation (-E), without INS aiding of the tracking (-I) and
# without the strict outlier culling (-O).
r=$out/robot
for m in vins gvins; do
  for v in full E I O; do
    c=$r/ablation_$v.yaml
    { grep -v '^track_max_features' "$r/config.yaml"; echo "track_max_features: 30"; } > "$c"
    case $v in
      E) sed -i 's/^iswithearth: true/iswithearth: false/' "$c" ;;
      I) sed -i 's/^  ins_aided: true/  ins_aided: false/' "$c" ;;
      O) sed -i 's/^strict_culling: true/strict_culling: false/' "$c" ;;
    esac
    $bin run --config "$c" --bag "$r/sequence.bag" --mode $m --out "$r/ablation_${m}_$v" 2>/dev/null >/dev/null
    printf '== robot %s, 30 features, %s: ' "$m" "$v"
    $bin eval --gt "$r/groundtruth.tum" --est "$r/ablation_${m}_$v/trajectory.tum"
  done
done
