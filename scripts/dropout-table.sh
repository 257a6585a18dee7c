#!/usr/bin/env bash
# Seed 002's Table II patterns on the EuRoC truth tracks (simulated, gvins, 20 cm / 10 Hz GNSS):
# full GNSS, one dropout of the middle third, two of the 2nd and 4th fifths, no GNSS after the
# first 20 s (`gnss.outages`, one bag per track), each with the GNSS/INS start (`init.heading:
# alignment`, as IC-GVINS starts) and the start without GNSS (`vio`, as seed 002 starts). Prints the
# unaligned ATE of the live output and of history.tum (the final full-graph solve).
#   scripts/dropout-table.sh [out-dir] [seed]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/dropouts}; seed=${2:-1}
bin=./target/release/icgvins
mkdir -p "$out"
for track in V1_01_easy MH_03_medium V2_03_difficult; do
  spec=$out/$track.yaml d=$out/$track-$seed
  sed "s#file: euroc_v101/groundtruth.tum#file: trajectories/euroc_$track.txt#" src/sim/scenarios/euroc.yaml > "$spec"
  [[ -f $d/sequence.bag ]] || $bin sim --spec "$spec" --seed "$seed" --out "$d" >/dev/null
  T=$(python3 -c "import sys; r=[l.split()[0] for l in open(sys.argv[1]) if l[0] != '#']; print(float(r[-1]) - float(r[0]))" "$d/groundtruth.tum")
  for pattern in full third fifths after20; do
    spans=$(python3 -c "
T=$T; p='$pattern'
print({'full': '[]', 'third': f'[[{T/3:.1f}, {2*T/3:.1f}]]', 'fifths': f'[[{T/5:.1f}, {2*T/5:.1f}], [{3*T/5:.1f}, {4*T/5:.1f}]]', 'after20': f'[[20, {T+1:.1f}]]'}[p])")
    for start in alignment vio; do
      r=$d/$pattern-$start
      sed "s/^  outages: \[\]/  outages: $spans/; s/^  heading: alignment/  heading: $start/" "$d/config.yaml" > "$r.yaml"
      $bin run --config "$r.yaml" --bag "$d/sequence.bag" --mode gvins --out "$r" >/dev/null 2>&1 || { echo "$track $pattern $start: run failed"; continue; }
      live=$($bin eval --gt "$d/groundtruth.tum" --est "$r/trajectory.tum" --align none 2>/dev/null | awk '{print $2}' || true)
      hist=$($bin eval --gt "$d/groundtruth.tum" --est "$r/history.tum" --align none 2>/dev/null | awk '{print $2}' || true)
      printf '%-16s %-8s %-9s outages %-32s live %s m, history %s m\n' "$track" "$pattern" "$start" "$spans" "${live:-none}" "${hist:-none}"
    done
  done
done
