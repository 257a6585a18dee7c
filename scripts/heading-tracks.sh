#!/usr/bin/env bash
# The heading on the EuRoC truth tracks: simulated ADIS16448 + 20 cm / 10 Hz GNSS on V1_01, MH_03 and
# V2_03, seeds 1-3, gins (no camera) and, with --gvins, gvins (rendered camera; slower). Prints the
# initialization time, the yaw error at the first output against the claimed std, the unaligned
# yaw error over the run (scripts/heading-error.py), ATE/ARE without alignment, the same for
# history.tum (the final full-graph solve) and anomalies.
#   scripts/heading-tracks.sh [out-dir] [--gvins] [seeds...]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/heading}; shift || true
modes=(gins); [[ ${1:-} == --gvins ]] && { modes=(gins gvins); shift; }
seeds=("${@:-1 2 3}"); seeds=(${seeds[@]})
bin=./target/release/icgvins
for track in V1_01_easy MH_03_medium V2_03_difficult; do
  spec=$out/$track.yaml
  mkdir -p "$out"
  sed "s#file: euroc_v101/groundtruth.tum#file: trajectories/euroc_$track.txt#" src/sim/scenarios/euroc.yaml > "$spec"
  for seed in "${seeds[@]}"; do
    d=$out/$track-$seed
    cam=(); [[ " ${modes[*]} " == *" gvins "* ]] || cam=(--no-camera)
    [[ -f $d/sequence.bag ]] || $bin sim --spec "$spec" --seed "$seed" "${cam[@]}" --out "$d" >/dev/null
    for m in "${modes[@]}"; do
      $bin run --config "$d/config.yaml" --bag "$d/sequence.bag" --mode $m --out "$d/$m" >"$d/$m.log" 2>&1 || { echo "$track seed $seed $m: run failed"; continue; }
      init=$(grep 'initialized at' "$d/$m.log" | grep -o 'yaw std [0-9.]* deg' | head -1 || true); t_init=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['init_time_s'])" "$d/$m/summary.json"); init="init ${t_init} s, ${init}"
      printf '%-16s seed %s %-5s %s | ' "$track" "$seed" "$m" "${init:-?}"
      { python3 scripts/heading-error.py "$d/groundtruth.tum" "$d/$m/trajectory.tum" || true; } | tr "\n" " "
      printf '| '
      { $bin eval --gt "$d/groundtruth.tum" --est "$d/$m/trajectory.tum" --align none 2>&1 || true; } | cut -d'(' -f1
      [[ -f $d/$m/history.tum ]] && echo "   history.tum: $($bin eval --gt "$d/groundtruth.tum" --est "$d/$m/history.tum" --align none | cut -d'(' -f1)"
      python3 -c "import json,sys; a=json.load(open(sys.argv[1]))['anomalies']; print('   anomalies', a) if a else None" "$d/$m/summary.json"
    done
  done
done
