#!/usr/bin/env bash
# Figure regression check (CI): run the reduced study studies/ci.toml, regenerate its figures and diff
# their data against the committed baselines in studies/baselines/ci/, in units of the error bars.
# A change that moves a figure fails with the figure and series named. After an intended change,
# refresh the baselines: rm -rf studies/baselines/ci && cp -r out/ci/figures studies/baselines/ci
set -euo pipefail
cd "$(dirname "$0")/.."
profile="${1:-debug}"
# The binaries as the test command builds them (the same packages and features, with the H5MD
# reader where HDF5 is installed), so that after it nothing is rebuilt.
features=()
if pkg-config --exists hdf5 2>/dev/null; then features=(--features pucker-analyze/h5md); fi
cargo build -q $([ "$profile" = release ] && echo --release) --workspace --bins "${features[@]}"
bin="${CARGO_TARGET_DIR:-target}/$profile"
rm -rf out/ci
"$bin/pucker-simulate" study studies/ci.toml
"$bin/pucker-analyze" study studies/ci.toml
"$bin/pucker-analyze" diff studies/baselines/ci out/ci/figures --overlay out/ci/overlays
