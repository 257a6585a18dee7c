#!/usr/bin/env bash
# Behaviour kept: runs one binary over a fixed set of sequences and compares every output file with
# another binary's (or an earlier run's) byte for byte. summary.json and frontend.csv carry wall-clock
# timings; they are compared with those fields taken out.
#   scripts/same-files.sh run BIN DIR     simulate (once, into DIR/seq) and run every case into DIR/BIN-NAME
#   scripts/same-files.sh cmp DIR/A DIR/B compare two runs' files
set -euo pipefail
cd "$(dirname "$0")/.."
data=${ICGVINS_DATA:-$(cd .. && pwd)/shared/data}
case ${1:-} in
  run)
    bin=$2 dir=$3 name=${4:-$(basename "$bin")}
    mkdir -p "$dir/seq"
    for s in robot euroc urban; do
      [[ -f $dir/seq/$s/sequence.bag ]] || "$bin" sim --scenario $s --duration 60 --seed 1 --out "$dir/seq/$s" >/dev/null
    done
    run() { "$bin" run "$@" >/dev/null 2>&1; }
    for m in gvins vins gins; do run --config "$dir/seq/robot/config.yaml" --bag "$dir/seq/robot/sequence.bag" --mode $m --out "$dir/$name/robot-$m"; done
    run --config "$dir/seq/euroc/config.yaml" --bag "$dir/seq/euroc/sequence.bag" --mode gvins --out "$dir/$name/euroc-gvins"
    run --config "$dir/seq/urban/config.yaml" --bag "$dir/seq/urban/sequence.bag" --mode gvins --out "$dir/$name/urban-gvins"
    run --config config/euroc.yaml --imu "$data/euroc_v101/mav0/imu0/data.csv" --gnss "$data/euroc_v101/gnss_sim_sigma20cm_10hz.txt" \
      --mode gins --out "$dir/$name/euroc-real-gins"
    ;;
  cmp)
    a=$2 b=$3 bad=0 n=0
    strip() { python3 -c '
import json, sys
p = sys.argv[1]
if p.endswith("summary.json"):
    s = json.load(open(p))
    # (memory: sampled on the wall clock, it varies with the load as the timings do)
    for k in ("wall_s", "frontend_ms", "fgo_ms", "memory"):
        s.pop(k, None)
    s.get("history", {}).pop("solve_s", None)
    print(json.dumps(s, sort_keys=True, indent=1))
else:  # frontend.csv: the three timing columns out
    for l in open(p):
        print(",".join(l.rstrip("\n").split(",")[:8]))
' "$1"; }
    for f in $(cd "$a" && find . -type f | sort); do
      n=$((n + 1))
      case $f in
        */summary.json|*/frontend.csv) cmp -s <(strip "$a/$f") <(strip "$b/$f") || { echo "differs: $f"; bad=1; } ;;
        *) cmp -s "$a/$f" "$b/$f" || { echo "differs: $f"; bad=1; } ;;
      esac
    done
    echo "$n files compared: $([[ $bad == 0 ]] && echo all identical || echo some differ)"
    exit $bad
    ;;
  *) sed -n 2,7p "$0"; exit 2 ;;
esac
