#!/usr/bin/env bash
# Consistency over Monte-Carlo runs (figures, not tests): one simulated sequence per seed, each mode
# run with `output_covariance: true`, then `icgvins nees` over the seeds: the averaged NEES of the
# newest window node's position, attitude and yaw against its 95 % chi-square band, a table and an
# SVG per mode. A 60 s robot bag is ~1.6 GB: it is deleted after its runs unless KEEP=1.
# Usage: scripts/nees.sh [out-dir] [scenario] [duration-s] [seed...]   (default: robot 60 1..10)
# MODES (default "gvins vins gins"), FROM (s after the truth's start, default 20), BIN (default 1).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${BIN_PATH:-./target/release/icgvins}
if [[ -z ${BIN_PATH:-} ]]; then
  bash scripts/install-deps.sh core
  cargo build --release --locked
fi
out=${1:-out/nees}
scenario=${2:-robot}
duration=${3:-60}
shift $(( $# < 3 ? $# : 3 ))
seeds=("$@")
[[ ${#seeds[@]} -gt 0 ]] || seeds=(1 2 3 4 5 6 7 8 9 10)
modes=(${MODES:-gvins vins gins})
export ICGVINS_DATA=${ICGVINS_DATA:-$PWD/../shared/data}
for seed in "${seeds[@]}"; do
  d=$out/$scenario-$seed
  if [[ ! -f $d/config.yaml || ( ! -f $d/sequence.bag && ! -f $d/done ) ]]; then
    $bin -q sim --scenario "$scenario" --duration "$duration" --seed "$seed" --out "$d" >/dev/null
  fi
  sed -i 's/^output_covariance: false/output_covariance: true/' "$d/config.yaml"
  grep -q '^output_covariance: true' "$d/config.yaml" || echo 'output_covariance: true' >> "$d/config.yaml"
  for m in "${modes[@]}"; do
    [[ -f $d/$m/covariance.txt ]] || $bin -q run --config "$d/config.yaml" --bag "$d/sequence.bag" --mode "$m" --out "$d/$m" >/dev/null
    printf '== %s seed %s %s: ' "$scenario" "$seed" "$m"
    $bin eval --gt "$d/groundtruth.tum" --est "$d/$m/trajectory.tum" --align none 2>/dev/null
  done
  touch "$d/done"
  [[ ${KEEP:-0} == 1 ]] || rm -f "$d/sequence.bag"
done
for m in "${modes[@]}"; do
  gts=() covs=()
  for seed in "${seeds[@]}"; do
    gts+=("$out/$scenario-$seed/groundtruth.tum")
    covs+=("$out/$scenario-$seed/$m/covariance.txt")
  done
  echo "== NEES $scenario $m, seeds ${seeds[*]}, from ${FROM:-20} s"
  $bin nees --gt "${gts[@]}" --cov "${covs[@]}" --from "${FROM:-20}" --bin "${BIN:-1}" \
    --json "$out/nees-$scenario-$m.json" --plot "$out/nees-$scenario-$m.svg"
done
