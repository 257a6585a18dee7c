#!/usr/bin/env bash
# Accuracy over several seeds (figures, not tests): one simulated sequence per seed, gvins and vins,
# the real-time output against the exact truth. One seed's ATE moves by tens of percent with the
# noise draws, so a change is judged on all of them. Each 300 s robot bag is ~8 GB: it is deleted
# after its runs unless KEEP=1.
# Usage: scripts/seeds.sh [out-dir] [scenario] [duration-s] [seed...]   (default: robot 300 1 2 3)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh core
cargo build --release --locked
out=${1:-out/seeds}
scenario=${2:-robot}
duration=${3:-300}
shift $(( $# < 3 ? $# : 3 ))
seeds=("$@")
[[ ${#seeds[@]} -gt 0 ]] || seeds=(1 2 3)
bin=./target/release/icgvins
for seed in "${seeds[@]}"; do
  d=$out/$scenario-$seed
  [[ -f $d/sequence.bag ]] || $bin sim --scenario "$scenario" --duration "$duration" --seed "$seed" --out "$d" >/dev/null
  for m in gvins vins; do
    $bin run --config "$d/config.yaml" --bag "$d/sequence.bag" --mode $m --out "$d/$m" >/dev/null 2>&1
    printf '== %s seed %s %s: ' "$scenario" "$seed" "$m"
    $bin eval --gt "$d/groundtruth.tum" --est "$d/$m/trajectory.tum" 2>/dev/null
  done
  [[ ${KEEP:-0} == 1 ]] || rm -f "$d/sequence.bag"
done
