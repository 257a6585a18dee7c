#!/usr/bin/env bash
# Seed 002's Table II on the EuRoC truth tracks (simulated, gvins, 20 cm / 10 Hz GNSS): full GNSS,
# one dropout of the middle third, two of the 2nd and 4th fifths, no GNSS after the first 20 s
# (`gnss.outages`, one bag per track). Rows:
#   alignment   the GNSS/INS start (IC-GVINS's), dropouts handled      -> history.tum
#   criterion   the start without GNSS, seed 002's "SVD crit. & LC"    -> history.tum
#   svd_once    the start without GNSS, frame fixed at the first fit  -> keyframes.tum
#   svd_always  ... and fitted again at every fix                      -> keyframes.tum
# The baselines have no loop closure (no dropout handling, no full-graph solve): their final
# estimates are the window's (keyframes.tum); their history.tum (the final batch alone) is printed
# beside. Unaligned ATE (m): the estimate and the truth share the world frame.
#   scripts/dropout-table.sh [out-dir] [seed]      (BIN=... for another binary; 2 runs at a time)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/dropouts}; seed=${2:-1}
bin=${BIN:-./target/release/icgvins}
export ICGVINS_DATA=${ICGVINS_DATA:-../shared/data}
mkdir -p "$out"
jobs=$out/jobs.txt; : > "$jobs"
tracks="V1_01_easy MH_03_medium V2_03_difficult"
rows="alignment criterion svd_once svd_always"
patterns="full third fifths after20"
for track in $tracks; do
  spec=$out/$track.yaml d=$out/$track-$seed
  sed "s#file: euroc_v101/groundtruth.tum#file: trajectories/euroc_$track.txt#" src/sim/scenarios/euroc.yaml > "$spec"
  [[ -f $d/sequence.bag ]] || $bin sim --spec "$spec" --seed "$seed" --out "$d" >/dev/null
  T=$(python3 -c "import sys; r=[l.split()[0] for l in open(sys.argv[1]) if l[0] != '#']; print(float(r[-1]) - float(r[0]))" "$d/groundtruth.tum")
  for pattern in $patterns; do
    spans=$(python3 -c "
T=$T; p='$pattern'
print({'full': '[]', 'third': f'[[{T/3:.1f}, {2*T/3:.1f}]]', 'fifths': f'[[{T/5:.1f}, {2*T/5:.1f}], [{3*T/5:.1f}, {4*T/5:.1f}]]', 'after20': f'[[20, {T+1:.1f}]]'}[p])")
    for row in $rows; do
      r=$d/$pattern-$row
      if [[ $row == alignment ]]; then heading=alignment frame=criterion; else heading=vio frame=$row; fi
      sed "s/^  outages: \[\]/  outages: $spans/; s/^  heading: alignment/  heading: $heading/; s/^  frame_init: criterion/  frame_init: $frame/" "$d/config.yaml" > "$r.yaml"
      grep -q "frame_init: $frame" "$r.yaml" || { echo "$r.yaml: no gnss.frame_init to set" >&2; exit 1; }
      echo "$r" >> "$jobs"
    done
  done
done
xargs -P 2 -I{} sh -c "'$bin' run --config {}.yaml --bag \$(dirname {})/sequence.bag --mode gvins --out {} > {}.log 2>&1 || echo '{}: run failed' >&2" < "$jobs"
ate() { $bin eval --gt "$1" --est "$2" --align none 2>/dev/null | awk '{print $2}' || true; }
printf '%-16s %-8s %-11s %9s %9s %9s\n' track pattern row final keyframes history
for track in $tracks; do
  d=$out/$track-$seed
  for pattern in $patterns; do
    for row in $rows; do
      r=$d/$pattern-$row
      kf=$(ate "$d/groundtruth.tum" "$r/keyframes.tum"); hist=$(ate "$d/groundtruth.tum" "$r/history.tum")
      case $row in alignment|criterion) final=$hist ;; *) final=$kf ;; esac
      printf '%-16s %-8s %-11s %9s %9s %9s\n' "$track" "$pattern" "$row" "${final:-none}" "${kf:-none}" "${hist:-none}"
    done
  done
done
