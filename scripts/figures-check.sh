#!/usr/bin/env bash
# Figure regression check (CI): run the reduced study studies/ci.toml, regenerate its figures and diff
# their data against the committed baselines in studies/baselines/ci/, in units of the error bars.
# A change that moves a figure fails with the figure and series named. After an intended change,
# refresh the baselines: rm -rf studies/baselines/ci && cp -r out/ci/figures studies/baselines/ci
set -euo pipefail
cd "$(dirname "$0")/.."
profile="${1:-debug}"
cargo build -q $([ "$profile" = release ] && echo --release) -p pucker-simulate -p pucker-analyze
bin="${CARGO_TARGET_DIR:-target}/$profile"
rm -rf out/ci
"$bin/pucker-simulate" study studies/ci.toml
"$bin/pucker-analyze" study studies/ci.toml
"$bin/pucker-analyze" diff studies/baselines/ci out/ci/figures --overlay out/ci/overlays
