#!/usr/bin/env bash
# The main job (README): build in release, run the quick study's simulations, then reduce,
# summarize, fit and draw them. Everything lands under out/quick/.
set -euo pipefail
cd "$(dirname "$0")/.."
study="${1:-studies/quick.toml}"
cargo build --release -q -p pucker-simulate -p pucker-analyze
bin="${CARGO_TARGET_DIR:-target}/release"
"$bin/pucker-simulate" study "$study"
"$bin/pucker-analyze" study "$study"
