#!/bin/sh
# Regenerates the single-run sections of docs/accuracy.md: builds validation/examples/accuracy.rs in release and runs it (about 10 minutes of
# one core; the machine's load, which the throughput column feels, is recorded before and after).
# Then appends the FIRE/L-BFGS relaxation section from validation/examples/minimizers.rs (a few minutes more).
# Usage: docs/make-accuracy.sh [PRODUCTION_TIME]   (default 1000 time units per run)
set -eu
cd "$(dirname "$0")/.."
production="${1:-1000}"
cargo build --release -p pucker-validation --example accuracy --example minimizers
exe="${CARGO_TARGET_DIR:-target}/release/examples/accuracy"
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
"$exe" "$production" > docs/accuracy.md.tmp
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
# The page's first part (the time step from independent runs, scripts/dt-trade.sh, up to the
# single-run heading) is kept; the single-run tables below it are regenerated.
kept="$(awk '/^### T = 0.15/ {exit} {print}' docs/accuracy.md)"
{
    printf '%s\n\n' "$kept"
    tail -n +2 docs/accuracy.md.tmp | sed 's/^## T = /### T = /'
    echo
    echo "---"
    echo "Command: \`docs/make-accuracy.sh $production\`; run $(date -u '+%Y-%m-%d %H:%M UTC') on"
    echo "$(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')),"
    echo "load average (1, 5, 15 min) $load_before before and $load_after after."
} > docs/accuracy.md
rm docs/accuracy.md.tmp
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
RAYON_NUM_THREADS=1 "${CARGO_TARGET_DIR:-target}/release/examples/minimizers" > docs/accuracy.md.tmp
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
{
    echo
    cat docs/accuracy.md.tmp
    echo
    echo "Command: the same; \`RAYON_NUM_THREADS=1 minimizers\` run $(date -u '+%Y-%m-%d %H:%M UTC'),"
    echo "load average $load_before before and $load_after after."
} >> docs/accuracy.md
rm docs/accuracy.md.tmp
