#!/usr/bin/env bash
# A start without GNSS (init.heading: vio) on the simulated euroc sequence (V1_01 track, 20 cm /
# 10 Hz GNSS) with the GNSS off for the first 60 s, against the same bag with every fix: when the
# output starts, when the frame transform was fixed and its yaw error there, ATE of the live output
# and of history.tum over the run and over the stretch with fixes.
#   scripts/vio-start.sh [out-dir] [seeds...]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=./target/release/icgvins
out=${1:-out/vio-start}; shift || true
seeds=("${@:-1 2 3}"); seeds=(${seeds[@]})
for seed in "${seeds[@]}"; do
  d=$out/euroc-$seed
  [[ -f $d/sequence.bag ]] || $bin sim --scenario euroc --seed $seed --out $d >/dev/null 2>&1
  python3 - $d <<'PY'
import re, sys
d = sys.argv[1]
c = open(d + '/config.yaml').read()
open(d + '/vio.yaml', 'w').write(re.sub(r'outages: \[\]', 'outages: [[0, 60]]', c.replace('heading: alignment', 'heading: vio')))
PY
  $bin run --config $d/config.yaml --bag $d/sequence.bag --mode gvins --out $d/full > $d/full.log 2>&1
  $bin run --config $d/vio.yaml --bag $d/sequence.bag --mode gvins --out $d/vio > $d/vio.log 2>&1
  fixed=$(grep fixed $d/vio/tgw.txt | awk '{print $1, $6}'); first=$(sed -n 2p $d/vio/tgw.txt | awk '{print $1}')
  echo "seed $seed: init $(python3 -c "import json; print(round(json.load(open('$d/vio/summary.json'))['init_time_s'],2))") s; first fix $first, fixed $fixed; $(python3 scripts/heading-error.py $d/groundtruth.tum $d/vio/trajectory.tum --after ${fixed%% *} | cut -d, -f1)"
  for r in full vio; do for f in trajectory history; do echo "  $r $f: all $($bin eval --gt $d/groundtruth.tum --est $d/$r/$f.tum --align none | cut -d'(' -f1) | 60-145 s $($bin eval --gt $d/groundtruth.tum --est $d/$r/$f.tum --align none --span 60 145 | cut -d'(' -f1)"; done; done
done
