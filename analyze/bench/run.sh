#!/usr/bin/env bash
# Bench of `pucker-analyze reduce` against the numpy baseline on the same GSD file (issue 4):
# frames/s and MB/s of position data (f32 xyz), peak memory, measured back to back.
# Usage: bash analyze/bench/run.sh [L_N] [FRAMES]      (needs: pip install gsd numpy)
set -euo pipefail
cd "$(dirname "$0")/../.."
n="${1:-192}"; frames="${2:-300}"
cargo build --release -q -p pucker-analyze
bin="${CARGO_TARGET_DIR:-target}/release/pucker-analyze"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
python3 analyze/bench/make_gsd.py "$work/bench.gsd" "$n" "$frames"
mb=$(python3 -c "print($n*$n*3*4*$frames/1e6)")
for mode in "--no-spectrum" ""; do
  label=$([ -n "$mode" ] && echo "spins + m_st + area" || echo "spins + m_st + area + FFT spectrum")
  rm -rf "$work/out"
  t0=$(date +%s.%N)
  /usr/bin/time -f "%M" -o "$work/mem" "$bin" reduce "$work/bench.gsd" --layout positive --temperature 0.2 $mode --out "$work/out" >/dev/null
  t1=$(date +%s.%N)
  python3 -c "t=$t1-$t0; print(f'pucker ($label): {$frames/t:.1f} frames/s, {$mb/t:.1f} MB/s, peak RSS {int(open(\"$work/mem\").read())/1024:.1f} MB')"
done
python3 analyze/bench/numpy_baseline.py "$work/bench.gsd"
python3 analyze/bench/numpy_baseline.py "$work/bench.gsd" --fft
