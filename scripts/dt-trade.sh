#!/usr/bin/env bash
# The dt trade of docs/accuracy.md ("Time step, from independent runs"): simulate the five studies of
# studies/dt/ (8 independent runs per layout and temperature, L_N = 24), reduce and summarize each, and
# print the tables of scripts/dt_trade.py. About 1 hour on 2 quiet cores (the dt = 0.0005 study is half).
# Usage: bash scripts/dt-trade.sh [WORK_DIR]   (default out/dt-trade; finished runs are kept and skipped)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-out/dt-trade}"
cargo build --release -q -p pucker-simulate -p pucker-analyze
bin="${CARGO_TARGET_DIR:-target}/release"
for dt in 0.005 0.004 0.002 0.001 0.0005; do
  "$bin/pucker-simulate" study "studies/dt/dt$dt.toml" --out "$work/dt$dt"
  for layout in positive negative; do
    [ -d "$work/red$dt/$layout" ] || "$bin/pucker-analyze" reduce "$work/dt$dt/runs/${layout}_L24" --out "$work/red$dt/$layout"
  done
  [ -d "$work/sum$dt" ] || "$bin/pucker-analyze" summarize "$work/red$dt/positive" "$work/red$dt/negative" --discard 0.2 --out "$work/sum$dt"
done
python3 scripts/dt_trade.py "$work"
