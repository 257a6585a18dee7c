#!/usr/bin/env bash
# The README's main command: installs what is needed, builds, runs GNSS/INS on the real EuRoC V1_01 IMU
# with its simulated 20 cm GNSS, and prints the accuracy against the truth.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh core
cargo build --release --locked
data=${ICGVINS_DATA:-$(cd .. && pwd)/shared/data}/euroc_v101
out=${1:-out/euroc_gins}
./target/release/icgvins run --config config/euroc.yaml --imu "$data/mav0/imu0/data.csv" \
  --gnss "$data/gnss_sim_sigma20cm_10hz.txt" --mode gins --out "$out"
echo "real-time output (trajectory.tum):"
./target/release/icgvins eval --gt "$data/groundtruth.tum" --est "$out/trajectory.tum" --plot "$out/trajectory.svg"
echo "window estimates (keyframes.tum):"
./target/release/icgvins eval --gt "$data/groundtruth.tum" --est "$out/keyframes.tum"
