#!/usr/bin/env bash
# Main job on a small embedded default: relax an L_N = 24 sheet with positive dilations and run a
# short zero-pressure NPT trajectory at T = 0.2. Outputs under out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p pucker-simulate -p pucker-analyze
bin="${CARGO_TARGET_DIR:-target}/release"
mkdir -p out/demo
"$bin/pucker-simulate" relax --size 24 --layout positive --out out/demo/relaxed.mcap
"$bin/pucker-simulate" run --size 24 --layout positive --temperature 0.2 --steps 50000 \
  --from out/demo/relaxed.mcap --frame-every 500 --out out/demo/run.mcap
echo "outputs: out/demo/relaxed.mcap (T = 0 state), out/demo/run.mcap (NPT trajectory)"
