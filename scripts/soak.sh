#!/usr/bin/env bash
# Soak: an hour of the `robot` scenario (its route repeated) replayed, gins and gvins; the process's
# resident memory sampled every 0.1 s beside the data time it has reached (the newest pose written),
# and printed at 5, 30 and 60 min of data, with the history's size from summary.json. Anonymous
# memory (the heap) is what counts: the bag reader maps the bag, and the pages it has read count in
# the RSS as file-backed pages (reclaimable, gone when the reading ends). Each mode runs twice:
# with the kept history (default; it grows by design, summary.json counts its bytes, and the growth
# is reported without them) and with `history: false`. The camera renders a sixteenth of the
# Mako's pixels at 10 Hz so that the hour's bag is 3 GB.
#   scripts/soak.sh [OUT_DIR] [DURATION_S]     (ICGVINS_BIN=path: that binary instead of a fresh build;
#                                               RUNS="gins gvins_nohistory": those runs only)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/icgvins-soak}
duration=${2:-3600}
export ICGVINS_DATA=${ICGVINS_DATA:-$PWD/../shared/data}
# The rendered world's textures are real photographs; without them the camera sees another world.
[ -d "$ICGVINS_DATA/euroc_v101/mav0/cam0/data" ] || { echo "no $ICGVINS_DATA/euroc_v101/mav0/cam0/data (set ICGVINS_DATA)" >&2; exit 1; }
if [ -n "${ICGVINS_BIN:-}" ]; then
  bin=$ICGVINS_BIN
else
  cargo build --release -q
  bin=$PWD/target/release/icgvins
fi
mkdir -p "$out"
python3 - "$out/spec.yaml" <<'EOF'
import sys, re
text = open("src/sim/scenarios/robot.yaml").read()
text = re.sub(r"\n  rate_hz: 20\n", "\n  rate_hz: 10\n", text)
text = re.sub(r"resolution: \[1280, 1024\]", "resolution: [320, 256]", text)
text = re.sub(r"intrinsic: \[787.16, 787.39, 640.0, 512.0\]", "intrinsic: [196.79, 196.8475, 160.0, 128.0]", text)
open(sys.argv[1], "w").write(text)
EOF
[ -f "$out/gins/sequence.bag" ] || "$bin" -q sim --scenario robot --no-camera --duration "$duration" --seed 5 --out "$out/gins"
[ -f "$out/gvins/sequence.bag" ] || "$bin" -q sim --spec "$out/spec.yaml" --duration "$duration" --seed 5 --out "$out/gvins"

# Data time reached: the newest pose's stamp in trajectory.tum, since the truth's first pose.
reached() {
  local f=$1/trajectory.tum t0=$2
  [ -s "$f" ] || { echo 0; return; }
  tail -c 300 "$f" | tail -n 2 | head -n 1 | awk -v t0="$t0" '{printf "%.0f", $1 - t0}'
}

for mode in gins gvins; do
  sed 's/^history: true/history: false/' "$out/$mode/config.yaml" > "$out/$mode/config_nohistory.yaml"
  grep -q '^history: false' "$out/$mode/config_nohistory.yaml"
done
for run in ${RUNS:-gins gins_nohistory gvins gvins_nohistory}; do
  mode=${run%_nohistory}
  seq=$out/$mode
  config=$seq/config.yaml
  [ "$run" = "${mode}_nohistory" ] && config=$seq/config_nohistory.yaml
  t0=$(awk '!/^#/ {print $1; exit}' "$seq/groundtruth.tum")
  rm -rf "$out/run_$run"
  "$bin" -q run --mode "$mode" --config "$config" --bag "$seq/sequence.bag" --out "$out/run_$run" > "$out/run_$run.log" 2>&1 &
  pid=$!
  : > "$out/rss_$run.txt"
  while kill -0 $pid 2>/dev/null; do
    rss=$(awk '/RssAnon/ {a=$2} /RssFile/ {f=$2} END {if (a != "") print a, f}' /proc/$pid/status 2>/dev/null || true)
    [ -n "$rss" ] && echo "$(reached "$out/run_$run" "$t0") $rss" >> "$out/rss_$run.txt"
    sleep 0.1
  done
  wait $pid
  ate=$("$bin" eval --gt "$seq/groundtruth.tum" --est "$out/run_$run/trajectory.tum" --align none | head -n 1)
  echo "$run: $ate"
  python3 - "$out/rss_$run.txt" "$out/run_$run/summary.json" "$run" "$duration" "$out/run_$run/keyframes.tum" "$t0" <<'EOF'
import json, sys
rows = [tuple(map(float, l.split())) for l in open(sys.argv[1]) if len(l.split()) == 3]
s = json.load(open(sys.argv[2]))
run, duration, t0 = sys.argv[3], float(sys.argv[4]), float(sys.argv[6])
kf = [float(l.split()[0]) - t0 for l in open(sys.argv[5]) if not l.startswith("#")]
def at(t):
    # The last sample before the data reached t (within a minute of it: a fast run's samples are
    # far apart; the one after may be the teardown's).
    c = [r for r in rows if t - 60 <= r[0] <= t]
    return c[-1][1] / 1024 if c else float("nan")
# The kept history grows by design (issue 17); its bytes at a mark are its final count in
# summary.json times the share of the run's nodes made by then (keyframes.tum), an estimate.
hist = s.get("history") or {}
hist_mb = hist.get("heap_mb", 0.0)
def history_at(t):
    return hist_mb * sum(1 for k in kf if k <= t) / max(len(kf), 1)
# The last mark 10 s before the end: the end's full-graph solve is reported as the max.
marks = [m for m in (300, 1800, duration - 10) if m <= duration - 10]
line = ", ".join(f"{m / 60:.0f} min {at(m):.0f} MB" for m in marks)
rest = [at(m) - history_at(m) for m in marks]
growth = (max(rest[1:]) - rest[0]) / rest[0] * 100 if len(rest) > 1 else float("nan")
hline = f"; without the history ({hist_mb:.0f} MB at the end, {hist.get('nodes', 0)} nodes): " + ", ".join(f"{r:.0f}" for r in rest) + " MB" if hist_mb else ""
print(f"{run}: heap (RssAnon) {line}{hline}; {growth:+.1f} % after 5 min; max {max(r[1] for r in rows) / 1024:.0f} MB "
      f"(the final solve included); file-backed max {max(r[2] for r in rows) / 1024:.0f} MB; {s['keyframes']} keyframes")
EOF
done
