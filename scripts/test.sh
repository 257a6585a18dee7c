#!/usr/bin/env bash
# The test command of the README: system packages, a build, then every test. Tests read the shared
# real data through ICGVINS_DATA (default ../shared/data); with CI=true a missing file fails.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh core ros
export ICGVINS_DATA=${ICGVINS_DATA:-$(cd .. && pwd)/shared/data}
cargo test --release --locked 2>&1
