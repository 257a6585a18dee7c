#!/usr/bin/env bash
# The fuzz targets (fuzz/fuzz_targets: bag, messages, text, config) on a working copy of the seeds
# (fuzz/seeds, made by scripts/fuzz-corpus.sh) and the committed corpus (fuzz/corpus/<target>.tar.xz,
# the minimized corpus of the 10 min runs), so that a run never grows the repository. Needs the nightly toolchain and
# cargo-fuzz (installed here when missing). A crash leaves its input in fuzz/artifacts/<target>/
# and fails the run.
#   scripts/fuzz.sh [seconds per target, default 20] [targets...]
# The test command runs it with the default (a smoke run); the figures in the README are 600 s each.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-20}; shift || true
targets=("${@:-bag messages text config}"); targets=(${targets[@]})
if ! rustup toolchain list | grep -q '^nightly'; then
  if [[ ${CI:-} == true ]]; then echo "fuzz: no nightly toolchain (rustup toolchain install nightly)"; exit 1; fi
  echo "fuzz: skipped, no nightly toolchain"; exit 0
fi
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked --version 0.13.2
# No sanitizer: the parsers are safe Rust (the C++ of Ceres and OpenCV is not on these paths but for
# image decoding), and libFuzzer alone finds panics, hangs and runaway allocations (-rss_limit_mb).
cargo +nightly fuzz build -s none -O
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
declare -A max_len=([bag]=32768 [messages]=4096 [text]=4096 [config]=8192)
for t in "${targets[@]}"; do
  cp -r "fuzz/seeds/$t" "$work/$t"
  tar xJf "fuzz/corpus/$t.tar.xz" -C "$work"
  cargo +nightly fuzz run -s none -O "$t" "$work/$t" -- -max_total_time="$secs" -max_len="${max_len[$t]}" \
    -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 >"$work/$t.log" 2>&1 || { tail -40 "$work/$t.log"; echo "fuzz: $t failed"; exit 1; }
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$t.log" | grep -o '[0-9]*$')
  echo "fuzz: $t: $runs runs in $secs s, no crash"
done
