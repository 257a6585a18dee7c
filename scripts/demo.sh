#!/usr/bin/env bash
# The README's main command: installs what is needed, builds, simulates a 90 s `robot` sequence
# (rendered 1280x1024 camera at 20 Hz, ADIS16465 IMU, 1 Hz RTK), runs IC-GVINS (gvins mode) on its bag
# and prints the accuracy against the exact truth, with an SVG plot. With the shared data beside the
# repo it also runs GNSS/INS on the real EuRoC V1_01 IMU with 20 cm GNSS.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh core
cargo build --release --locked
out=${1:-out/demo}
bin=./target/release/icgvins
$bin sim --scenario robot --duration 90 --seed 1 --out "$out/robot"
$bin run --config "$out/robot/config.yaml" --bag "$out/robot/sequence.bag" --mode gvins --out "$out/robot/run"
echo "simulated robot, IC-GVINS real-time output against the truth (plot: $out/robot/run/trajectory.svg):"
$bin eval --gt "$out/robot/groundtruth.tum" --est "$out/robot/run/trajectory.tum" --plot "$out/robot/run/trajectory.svg"
data=${ICGVINS_DATA:-$(cd .. && pwd)/shared/data}/euroc_v101
if [[ -f $data/mav0/imu0/data.csv ]]; then
  $bin run --config config/euroc.yaml --imu "$data/mav0/imu0/data.csv" \
    --gnss "$data/gnss_sim_sigma20cm_10hz.txt" --mode gins --out "$out/euroc" 2>/dev/null
  echo "real EuRoC V1_01 IMU, real-time output / window estimates against the truth (SE3-aligned):"
  $bin eval --gt "$data/groundtruth.tum" --est "$out/euroc/trajectory.tum"
  $bin eval --gt "$data/groundtruth.tum" --est "$out/euroc/keyframes.tum"
fi
