#!/usr/bin/env bash
# Bench of `pucker-analyze reduce` against the numpy baseline on the same GSD file (issue 4):
# frames/s and MB/s of position data (f32 xyz), peak memory, measured back to back, and the ratio.
# pucker's time is the whole command (start-up, lattice, writing the tables); numpy's is its loop.
# Usage: bash analyze/bench/run.sh [L_N] [FRAMES]      (needs: pip install gsd numpy)
set -euo pipefail
cd "$(dirname "$0")/../.."
n="${1:-192}"; frames="${2:-1000}"
cargo build --release -q -p pucker-analyze
bin="${CARGO_TARGET_DIR:-target}/release/pucker-analyze"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
python3 analyze/bench/make_gsd.py "$work/bench.gsd" "$n" "$frames"
mb=$(python3 -c "print($n*$n*3*4*$frames/1e6)")
fps() { # frames/s of one reduce run
  rm -rf "$work/out"
  local t0 t1; t0=$(date +%s.%N)
  /usr/bin/time -f "%M" -o "$work/mem" "$bin" reduce "$work/bench.gsd" --layout positive --temperature 0.2 "$@" --out "$work/out" >/dev/null
  t1=$(date +%s.%N)
  python3 -c "print(f'{$frames/($t1-$t0):.1f}')"
}
for mode in plain fft; do
  if [ "$mode" = plain ]; then label="spins + m_st + area"; ours=$(fps --no-spectrum); else label="spins + m_st + area + FFT spectrum"; ours=$(fps); fi
  echo "pucker ($label): $ours frames/s, $(python3 -c "print(f'{$mb*$ours/$frames:.1f}')") MB/s, peak RSS $(python3 -c "print(f'{int(open(\"$work/mem\").read())/1024:.1f}')") MB"
  line=$(python3 analyze/bench/numpy_baseline.py "$work/bench.gsd" $([ "$mode" = fft ] && echo --fft))
  echo "$line"
  theirs=$(echo "$line" | sed -E 's/.*: ([0-9.]+) frames\/s.*/\1/')
  echo "ratio ($label): $(python3 -c "print(f'{$ours/$theirs:.1f}')")x"
done
