#!/usr/bin/env bash
# Bench of `pucker-analyze reduce` against the numpy + gsd pipeline on the files users have: GSD
# written by the real `gsd` package as HOOMD-blue writes it (bonds in frame 0, no logged energy, so
# reduce recomputes energies by default), measured back to back in one run:
#   1. one L_N x L_N file of FRAMES frames: reduce (default: energies recomputed) and
#      reduce --energy none, both with the FFT spectrum, against numpy with the FFT; frames/s, MB/s
#      of position data, peak RSS, and the ratios;
#   2. 100 files of L_N = 64 (20 frames each) in one folder: frames/s and peak RSS.
# pucker's time is the whole command (start-up, lattice, writing the tables); numpy's is its loop.
# The three are interleaved ROUNDS times and each keeps its best (the machines are shared and a
# sub-second run is easily disturbed).
# Usage: bash analyze/bench/run.sh [L_N] [FRAMES] [ROUNDS]      (needs: pip install gsd numpy)
set -euo pipefail
cd "$(dirname "$0")/../.."
n="${1:-192}"; frames="${2:-1000}"; rounds="${3:-3}"
cargo build --release -q -p pucker-analyze
bin="${CARGO_TARGET_DIR:-target}/release/pucker-analyze"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
python3 tests/fixtures/gsd/make_sheets.py "$work/one" "$n" "$frames" 1
file="$work/one/sheet_T0.15_r1.gsd"
mb=$(python3 -c "print($n*$n*3*4*$frames/1e6)")
# reduce ARGS…: sets $fps and $rss (MB) of one whole-process run.
reduce() {
  rm -rf "$work/out"
  local t0 t1; t0=$(date +%s.%N)
  /usr/bin/time -f "%M" -o "$work/mem" "$bin" reduce "$@" --out "$work/out" >/dev/null 2>"$work/err" || { cat "$work/err"; exit 1; }
  t1=$(date +%s.%N)
  elapsed=$(python3 -c "print($t1-$t0)")
  rss=$(python3 -c "print(f'{int(open(\"$work/mem\").read())/1024:.1f}')")
}
a0=$((n*n))   # any A0: the bench times the frames, not the relaxation
best() { python3 -c "print(f'{max($1, $2):.1f}')"; }
fps_default=0; fps_none=0; theirs=0
for _ in $(seq "$rounds"); do
  reduce "$file" --layout positive --temperature 0.15 --a0 "$a0"
  fps_default=$(best "$fps_default" "$frames/$elapsed"); rss_default=$rss
  reduce "$file" --layout positive --temperature 0.15 --a0 "$a0" --energy none
  fps_none=$(best "$fps_none" "$frames/$elapsed"); rss_none=$rss
  line=$(python3 analyze/bench/numpy_baseline.py "$file" --fft)
  theirs=$(best "$theirs" "$(echo "$line" | sed -E 's/.*: ([0-9.]+) frames\/s.*/\1/')")
done
echo "file: L_N = $n, $frames frames, bonds in frame 0, no logged energy ($(du -m "$file" | cut -f1) MB); best of $rounds rounds"
echo "pucker reduce (energies recomputed + FFT spectrum): $fps_default frames/s, $(python3 -c "print(f'{$mb*$fps_default/$frames:.1f}')") MB/s, peak RSS $rss_default MB"
echo "pucker reduce --energy none (+ FFT spectrum):       $fps_none frames/s, $(python3 -c "print(f'{$mb*$fps_none/$frames:.1f}')") MB/s, peak RSS $rss_none MB"
echo "numpy + fft: $theirs frames/s, $(python3 -c "print(f'{$mb*$theirs/$frames:.1f}')") MB/s"
echo "ratio default / numpy: $(python3 -c "print(f'{$fps_default/$theirs:.1f}')")x   ratio --energy none / numpy: $(python3 -c "print(f'{$fps_none/$theirs:.1f}')")x"
python3 tests/fixtures/gsd/make_sheets.py "$work/many" 64 20 100 >/dev/null
reduce "$work/many" --layout positive --a0 4096
echo "100 files of L_N = 64 x 20 frames, as one folder: $(python3 -c "print(f'{2000/$elapsed:.1f}')") frames/s, peak RSS $rss MB"
