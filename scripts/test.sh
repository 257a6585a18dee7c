#!/usr/bin/env bash
# The test command of the README: system packages, a build, then every test. Tests read the shared
# real data through ICGVINS_DATA (default ../shared/data); with CI=true a missing file fails.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh core ros
export ICGVINS_DATA=${ICGVINS_DATA:-$(cd .. && pwd)/shared/data}
# The build and the tests need about 6 GB of disk at their peak (5.8 GB measured: the build and two
# rendered 1280x1024 sequences at once); say what there is, so that a "No space left on device" is
# read as the machine's, not a bug.
echo "free disk for target/: $(df -h --output=avail . | tail -1 | tr -d ' ') (about 6 GB needed)"
# Habits, enforced: formatting (rustfmt.toml), every clippy warning an error, the import graph
# (no cycle, no module importing one above it: scripts/import-graph.py).
cargo fmt --check
cargo fmt --check --manifest-path fuzz/Cargo.toml
cargo clippy --release --locked --all-targets -- -D warnings
python3 scripts/import-graph.py
cargo test --release --locked 2>&1
# Every input reader under libFuzzer for 20 s each (the long runs: README, "Fuzzing").
bash scripts/fuzz.sh 20
